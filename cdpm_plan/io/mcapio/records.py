"""Message schemas for cdpm's MCAP files and their encodings.

Two encodings, both read by Foxglove and the mcap package:
- `JsonMessage`: JSON text with a JSON schema (the execution log, the 3D scene): one `encode` per message.
- `ProtoMessage`: protobuf (proto2) with a fixed field layout: scalars as `double`, arrays as packed `double` or
  `sfixed64`, so that every message of a topic has the same bytes layout and whole columns encode and decode with
  numpy (no per-message Python). A field may be absent from some messages (`optional`: "not computed here").
  The schema data is the FileDescriptorSet Foxglove and `mcap_protobuf.decoder` read.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class JsonMessage:
    """A JSON-encoded message type: its name and JSON schema."""

    name: str
    schema: dict

    encoding = "json"
    schema_encoding = "jsonschema"

    def schema_data(self) -> bytes:
        return json.dumps({"title": self.name, **self.schema}).encode()

    @staticmethod
    def encode(message: Any) -> bytes:
        return json.dumps(message, separators=(",", ":"), allow_nan=False).encode()


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        low, value = value & 0x7F, value >> 7
        out.append(low | (0x80 if value else 0))
        if not value:
            return bytes(out)


@dataclass(frozen=True)
class ProtoField:
    """One protobuf field: key (its name), kind "double" or "sfixed64", count (None: a scalar; k: a packed array of
    k values), optional (absent from the messages where the caller says so)."""

    key: str
    kind: str = "double"
    count: int | None = None
    optional: bool = False
    description: str = ""

    @property
    def dtype(self) -> str:
        return "<f8" if self.kind == "double" else "<i8"


class ProtoMessage:
    """A protobuf message type of fixed layout (see the module docstring): full_name "cdpm.PlatformSample"."""

    encoding = "protobuf"
    schema_encoding = "protobuf"

    def __init__(self, full_name: str, fields: Sequence[ProtoField], description: str = "") -> None:
        self.name = full_name
        self.fields = tuple(fields)
        self.description = description
        self._heads = []
        for number, f in enumerate(self.fields, start=1):
            if f.count is None:
                self._heads.append(_varint(number << 3 | 1))                       # wire type 1: 64 bit
            else:
                self._heads.append(_varint(number << 3 | 2) + _varint(8 * f.count))  # wire type 2: packed
        self._widths = [len(h) + 8 * (f.count or 1) for h, f in zip(self._heads, self.fields)]

    def schema_data(self) -> bytes:
        """The FileDescriptorSet of this message (proto2, package = the name's prefix)."""
        from google.protobuf import descriptor_pb2

        package, _, short = self.name.rpartition(".")
        fds = descriptor_pb2.FileDescriptorSet()
        fd = fds.file.add(name=f"{self.name}.proto", package=package, syntax="proto2")
        msg = fd.message_type.add(name=short)
        T = descriptor_pb2.FieldDescriptorProto
        for number, f in enumerate(self.fields, start=1):
            fld = msg.field.add(name=f.key, number=number,
                                type=T.TYPE_DOUBLE if f.kind == "double" else T.TYPE_SFIXED64,
                                label=T.LABEL_OPTIONAL if f.count is None else T.LABEL_REPEATED)
            if f.count is not None:
                fld.options.packed = True
        return fds.SerializeToString()

    def encode_many(self, columns: dict[str, np.ndarray], present: dict[str, np.ndarray] | None = None) -> list[bytes]:
        """One message per row: columns[key] is (N,) for a scalar, (N, count) for an array; present[key] (N,) bool
        says where an optional field is written (default: everywhere)."""
        present = present or {}
        n = next(iter(columns.values())).shape[0]
        blocks = []
        for f, head in zip(self.fields, self._heads):
            values = np.ascontiguousarray(np.asarray(columns[f.key]).astype(f.dtype).reshape(n, f.count or 1))
            block = np.empty((n, len(head) + values.shape[1] * 8), dtype=np.uint8)
            block[:, :len(head)] = np.frombuffer(head, dtype=np.uint8)
            block[:, len(head):] = values.view(np.uint8)
            blocks.append(block)
        mask = np.column_stack([present.get(f.key, np.ones(n, bool)) if f.optional else np.ones(n, bool)
                                for f in self.fields]) if n else np.zeros((0, len(self.fields)), bool)
        out: list[bytes] = [b""] * n
        for pattern, rows in _groups(mask):
            mat = np.concatenate([b[rows] for b, keep in zip(blocks, pattern) if keep], axis=1)
            width = mat.shape[1]
            buf = mat.tobytes()
            for j, r in enumerate(rows.tolist()):
                out[r] = buf[j * width:(j + 1) * width]
        return out

    def decode_many(self, messages: Sequence[bytes]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The inverse of encode_many: columns and presence masks. ValueError for a message of another layout.

        Messages of one length are decoded together as a (rows, length) byte matrix: their layout (which optional
        fields are present) is found from the field keys, then each field is a slice of the matrix."""
        n = len(messages)
        columns = {f.key: np.zeros((n, f.count or 1), dtype=f.dtype) for f in self.fields}
        present = {f.key: np.zeros(n, dtype=bool) for f in self.fields}
        lengths = np.fromiter((len(m) for m in messages), dtype=np.int64, count=n)
        for length in np.unique(lengths).tolist():
            rows = np.flatnonzero(lengths == length)
            mat = np.frombuffer(b"".join([messages[i] for i in rows.tolist()]), dtype=np.uint8)
            mat = mat.reshape(rows.size, length)
            mask = self._layout(mat)
            for pattern, sub in _groups(mask):
                offset = 0
                for f, head, width, keep in zip(self.fields, self._heads, self._widths, pattern):
                    if keep:
                        raw = np.ascontiguousarray(mat[sub, offset + len(head):offset + width])
                        columns[f.key][rows[sub]] = raw.view(f.dtype).reshape(sub.size, -1)
                        present[f.key][rows[sub]] = True
                        offset += width
        return {f.key: columns[f.key][:, 0] if f.count is None else columns[f.key] for f in self.fields}, present

    def _layout(self, mat: np.ndarray) -> np.ndarray:
        """(rows, n_fields) bool: which fields each row of the byte matrix holds, in order."""
        rows, length = mat.shape
        at = np.arange(rows)
        cursor = np.zeros(rows, dtype=np.int64)
        mask = np.zeros((rows, len(self.fields)), dtype=bool)
        for j, (f, head, width) in enumerate(zip(self.fields, self._heads, self._widths)):
            here = cursor + width <= length
            for b, byte in enumerate(head):
                if here.any():
                    here[here] &= mat[at[here], cursor[here] + b] == byte
            if not f.optional and not here.all():
                raise ValueError(f"{self.name}: field {f.key} is missing or of another layout")
            mask[:, j] = here
            cursor += np.where(here, width, 0)
        if not np.all(cursor == length):
            raise ValueError(f"{self.name}: bytes left after the last field")
        return mask


def _groups(mask: np.ndarray):
    """(pattern, rows) for each distinct row of a (n, k) bool mask (k <= 63), rows in order."""
    code = (mask.astype(np.int64) << np.arange(mask.shape[1], dtype=np.int64)).sum(axis=1)
    for value in np.unique(code).tolist():
        rows = np.flatnonzero(code == value)
        yield mask[rows[0]], rows
