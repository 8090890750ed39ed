"""A strict check of JSON messages against Foxglove's own message definitions (package foxglove-schemas-protobuf),
written independently of cdpm_plan.io.foxglove: every field present, no other, each of its type."""
from __future__ import annotations

import base64
import importlib
import math

from google.protobuf.descriptor import FieldDescriptor as F

_INT_TYPES = (F.TYPE_FIXED32, F.TYPE_UINT32, F.TYPE_INT32, F.TYPE_INT64, F.TYPE_UINT64, F.TYPE_FIXED64)


def descriptor(name: str):
    """The protobuf descriptor of Foxglove message `name` ("foxglove.SceneUpdate")."""
    short = name.split(".", 1)[1]
    return getattr(importlib.import_module(f"foxglove_schemas_protobuf.{short}_pb2"), short).DESCRIPTOR


def _fail(where: str, why: str):
    raise AssertionError(f"{where}: {why}")


def _check_value(fd, value, where: str) -> None:
    if fd.type == F.TYPE_MESSAGE:
        full = fd.message_type.full_name
        if full in ("google.protobuf.Timestamp", "google.protobuf.Duration"):
            if not isinstance(value, dict) or set(value) != {"sec", "nsec"}:
                _fail(where, f"a time is {{sec, nsec}}, got {value!r}")
            for k in ("sec", "nsec"):
                if not isinstance(value[k], int) or isinstance(value[k], bool):
                    _fail(f"{where}.{k}", f"not an integer: {value[k]!r}")
            if not 0 <= value["nsec"] < 10**9 or (full.endswith("Timestamp") and value["sec"] < 0):
                _fail(where, f"time out of range: {value!r}")
            return
        check_message(fd.message_type, value, where)
    elif fd.type in (F.TYPE_DOUBLE, F.TYPE_FLOAT):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            _fail(where, f"not a finite number: {value!r}")
    elif fd.type == F.TYPE_BOOL:
        if not isinstance(value, bool):
            _fail(where, f"not a boolean: {value!r}")
    elif fd.type == F.TYPE_STRING:
        if not isinstance(value, str):
            _fail(where, f"not a string: {value!r}")
    elif fd.type == F.TYPE_BYTES:
        if not isinstance(value, str):
            _fail(where, f"bytes are base64 text: {value!r}")
        base64.b64decode(value, validate=True)
    elif fd.type == F.TYPE_ENUM:
        if not isinstance(value, int) or isinstance(value, bool) or value not in fd.enum_type.values_by_number:
            _fail(where, f"not a value of enum {fd.enum_type.name}: {value!r}")
    elif fd.type in _INT_TYPES:
        if not isinstance(value, int) or isinstance(value, bool) or value < 0 and fd.type != F.TYPE_INT32:
            _fail(where, f"not an unsigned integer: {value!r}")
    else:
        _fail(where, f"field type {fd.type} not handled by this check")


def check_message(desc, msg, where: str = "") -> None:
    """AssertionError naming the field unless msg (decoded JSON) is a complete, well-typed `desc` message."""
    where = where or desc.full_name
    if not isinstance(msg, dict):
        _fail(where, f"not an object: {msg!r}")
    names = [f.name for f in desc.fields]
    missing, extra = set(names) - set(msg), set(msg) - set(names)
    if missing or extra:
        _fail(where, f"missing {sorted(missing)}, unknown {sorted(extra)}")
    for fd in desc.fields:
        value = msg[fd.name]
        if fd.is_repeated:
            if not isinstance(value, list):
                _fail(f"{where}.{fd.name}", "not an array")
            for k, item in enumerate(value):
                _check_value(fd, item, f"{where}.{fd.name}[{k}]")
        else:
            _check_value(fd, value, f"{where}.{fd.name}")
