"""One MCAP file written (format: the MCAP specification, version 0): channels by topic, messages one at a time or
whole columns at once, attachments, metadata, and the summary section (statistics, chunk, attachment and
metadata indexes) that readers seek with.

Why not `mcap.writer.Writer`: it builds every record in Python, about 4 us a message, which was 80 % of writing a
600,000-sample plan. Here the message records of a chunk are built with numpy from the encoded messages (one
header array per chunk), and chunks are compressed with zstd (level 1: doubles barely compress further at 3, and
3 is three times slower). Chunk and data CRCs are written, so a reader that checks them (ours does) refuses a
flipped bit. The mcap package reads these files (the tests read them with it).
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ...errors import InputError

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, \
    0x07, 0x08
ATTACHMENT, ATTACHMENT_INDEX, STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = 0x09, 0x0A, 0x0B, \
    0x0C, 0x0D, 0x0E, 0x0F

# opcode, record length, channel id, sequence, log time, publish time: the 31 bytes before a message's data
_MESSAGE_HEAD = np.dtype([("op", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                          ("log_time", "<u8"), ("publish_time", "<u8")])


def _str(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _map(values: dict[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


class McapWriter:
    """Writes one MCAP file. `topics` maps topic -> a message type of `records` (JsonMessage or ProtoMessage).
    Use as a context manager, or call `close()` (which writes the summary section)."""

    def __init__(self, path: str | Path, topics: dict[str, Any], *, compression: str = "zstd",
                 chunk_size: int = 4 * 1024 * 1024, level: int = 1) -> None:
        self.path = Path(path)
        try:
            self._fp = open(self.path, "wb")
        except OSError as err:
            raise InputError(f"{self.path}: cannot write ({err.strerror or err})", file=str(self.path)) from err
        if compression == "zstd":
            import zstandard

            self._compress = zstandard.ZstdCompressor(level=level).compress
        elif compression == "none":
            self._compress = None
        else:
            raise ValueError(f"compression {compression!r}: zstd or none")
        self._compression = compression if compression != "none" else ""
        self._chunk_size = int(chunk_size)
        self._pos = 0
        self._crc = 0
        self._chunk_parts: list[bytes] = []
        self._chunk_len = 0
        self._chunk_index: dict[int, list[np.ndarray]] = {}
        self._chunk_times: list[int] = []
        self._chunk_indexes: list[bytes] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._first: int | None = None
        self._last = 0
        self._closed = False
        self.types = dict(topics)
        self._write(MAGIC + _record(HEADER, _str("") + _str("cdpm")))
        self._schemas: list[bytes] = []
        self._channel_records: list[bytes] = []
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        schema_ids: dict[str, int] = {}
        for topic, mtype in self.types.items():
            if mtype.name not in schema_ids:
                schema_ids[mtype.name] = len(schema_ids) + 1
                data = mtype.schema_data()
                self._schemas.append(_record(SCHEMA, struct.pack("<H", schema_ids[mtype.name]) + _str(mtype.name)
                                             + _str(mtype.schema_encoding) + struct.pack("<I", len(data)) + data))
            cid = len(self._channels) + 1
            self._channels[topic] = cid
            self._seq[topic] = 0
            self._counts[cid] = 0
            self._channel_records.append(_record(CHANNEL, struct.pack("<HH", cid, schema_ids[mtype.name])
                                                 + _str(topic) + _str(mtype.encoding) + _map({})))
        self._write(b"".join(self._schemas + self._channel_records))

    def _write(self, data: bytes) -> None:
        self._fp.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._pos += len(data)

    # messages -------------------------------------------------------------------------------------------------

    def add(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One encoded message on topic (the execution log's path: no numpy per message)."""
        cid = self._channels[topic]
        self._seq[topic] += 1
        self._counts[cid] += 1
        t = int(log_time_ns)
        self._chunk_index.setdefault(cid, []).append(np.array([[t, self._chunk_len]], dtype=np.int64))
        record = struct.pack("<BQHIQQ", MESSAGE, 22 + len(data), cid, self._seq[topic], t, t) + data
        self._chunk_parts.append(record)
        self._chunk_len += len(record)
        self._chunk_times += [t, t]
        self._first = t if self._first is None else min(self._first, t)
        self._last = max(self._last, t)
        if self._chunk_len >= self._chunk_size:
            self._finish_chunk()

    def add_many(self, topic: str, messages: Sequence[bytes], log_times_ns) -> None:
        """Encoded messages on one topic with their log times (ns), in order."""
        self.add_rows([topic], [messages], log_times_ns)

    def add_rows(self, topics: Sequence[str], messages: Sequence[Sequence[bytes]], log_times_ns) -> None:
        """Row-aligned messages on several topics (messages[k][i] on topics[k] at log_times_ns[i]), written
        interleaved in row order, in chunks of about chunk_size bytes."""
        times = np.asarray(log_times_ns, dtype=np.int64).reshape(-1)
        n = times.size
        if n == 0:
            return
        lengths = np.array([[len(m) for m in msgs] for msgs in messages], dtype=np.int64)   # (topics, n)
        per_row = (lengths + _MESSAGE_HEAD.itemsize).sum(axis=0)
        ends = np.cumsum(per_row)
        start = 0
        while start < n:
            room = max(self._chunk_size - self._chunk_len, 1)
            base = ends[start - 1] if start else 0
            stop = int(np.searchsorted(ends, base + room, side="right"))
            stop = min(n, max(stop, start + 1))
            self._append(topics, messages, times, lengths, slice(start, stop))
            if self._chunk_len >= self._chunk_size:
                self._finish_chunk()
            start = stop

    def _append(self, topics, messages, times, lengths, rows: slice) -> None:
        k, m = len(topics), rows.stop - rows.start
        head = np.zeros((m, k), dtype=_MESSAGE_HEAD)
        head["op"] = MESSAGE
        head["length"] = (lengths[:, rows].T + _MESSAGE_HEAD.itemsize - 9)
        head["log_time"] = head["publish_time"] = times[rows, None]
        sizes = (lengths[:, rows].T + _MESSAGE_HEAD.itemsize).ravel()          # row-major: row, then topic
        offsets = self._chunk_len + np.concatenate([[0], np.cumsum(sizes)[:-1]]).reshape(m, k)
        for j, topic in enumerate(topics):
            cid = self._channels[topic]
            head["channel"][:, j] = cid
            head["sequence"][:, j] = self._seq[topic] + 1 + np.arange(m)
            self._seq[topic] += m
            self._counts[cid] += m
            self._chunk_index.setdefault(cid, []).append(np.column_stack([times[rows], offsets[:, j]]))
        hb = head.tobytes()
        w = _MESSAGE_HEAD.itemsize
        parts: list[bytes] = [b""] * (2 * m * k)
        parts[0::2] = [hb[i * w:(i + 1) * w] for i in range(m * k)]
        parts[1::2] = [messages[j][r] for r in range(rows.start, rows.stop) for j in range(k)]
        data = b"".join(parts)
        self._chunk_parts.append(data)
        self._chunk_len += len(data)
        t0, t1 = int(times[rows].min()), int(times[rows].max())
        self._chunk_times += [t0, t1]
        self._first = t0 if self._first is None else min(self._first, t0)
        self._last = max(self._last, t1)

    def _finish_chunk(self) -> None:
        if not self._chunk_parts:
            return
        raw = b"".join(self._chunk_parts)
        data = self._compress(raw) if self._compress else raw
        t0, t1 = min(self._chunk_times), max(self._chunk_times)
        body = (struct.pack("<QQQI", t0, t1, len(raw), zlib.crc32(raw)) + _str(self._compression)
                + struct.pack("<Q", len(data)) + data)
        chunk_start = self._pos
        self._write(_record(CHUNK, body))
        chunk_length = self._pos - chunk_start
        index_start = self._pos
        offsets = []
        for cid, pieces in sorted(self._chunk_index.items()):
            entries = np.ascontiguousarray(np.concatenate(pieces).astype("<u8")).tobytes()
            offsets.append(struct.pack("<HQ", cid, self._pos))
            self._write(_record(MESSAGE_INDEX, struct.pack("<HI", cid, len(entries)) + entries))
        offs = b"".join(offsets)
        self._chunk_indexes.append(_record(CHUNK_INDEX, struct.pack("<QQQQ", t0, t1, chunk_start, chunk_length)
                                           + struct.pack("<I", len(offs)) + offs
                                           + struct.pack("<Q", self._pos - index_start) + _str(self._compression)
                                           + struct.pack("<QQ", len(data), len(raw))))
        self._chunk_parts, self._chunk_len, self._chunk_index, self._chunk_times = [], 0, {}, []

    # attachments, metadata, end -------------------------------------------------------------------------------

    def attach(self, name: str, media_type: str, data: bytes, time_ns: int = 0) -> None:
        self._finish_chunk()
        fields = struct.pack("<QQ", time_ns, time_ns) + _str(name) + _str(media_type) + struct.pack("<Q", len(data)) \
            + data
        start = self._pos
        self._write(_record(ATTACHMENT, fields + struct.pack("<I", zlib.crc32(fields))))
        self._attachment_indexes.append(_record(ATTACHMENT_INDEX, struct.pack("<QQQQQ", start, self._pos - start,
                                                                              time_ns, time_ns, len(data))
                                                + _str(name) + _str(media_type)))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._finish_chunk()
        start = self._pos
        self._write(_record(METADATA, _str(name) + _map(values)))
        self._metadata_indexes.append(_record(METADATA_INDEX, struct.pack("<QQ", start, self._pos - start)
                                              + _str(name)))

    def flush(self) -> None:
        """End the current chunk and push it to the file (a reader of a cut-short file gets everything before)."""
        self._finish_chunk()
        self._fp.flush()

    def close(self) -> None:
        """Write the summary section and close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._finish_chunk()
            self._write(_record(DATA_END, struct.pack("<I", self._crc)))
            summary_start = self._pos
            counts = b"".join(struct.pack("<HQ", cid, c) for cid, c in sorted(self._counts.items()))
            stats = _record(STATISTICS, struct.pack("<QHIIII", sum(self._counts.values()), len(self._schemas),
                                                    len(self._channels), len(self._attachment_indexes),
                                                    len(self._metadata_indexes), len(self._chunk_indexes))
                            + struct.pack("<QQ", self._first or 0, self._last)
                            + struct.pack("<I", len(counts)) + counts)
            groups = [(SCHEMA, self._schemas), (CHANNEL, self._channel_records), (STATISTICS, [stats]),
                      (CHUNK_INDEX, self._chunk_indexes), (ATTACHMENT_INDEX, self._attachment_indexes),
                      (METADATA_INDEX, self._metadata_indexes)]
            summary = bytearray()
            offsets = []
            for op, records in groups:
                if records:
                    block = b"".join(records)
                    offsets.append(_record(SUMMARY_OFFSET, struct.pack("<BQQ", op, summary_start + len(summary),
                                                                       len(block))))
                    summary += block
            offset_start = summary_start + len(summary)
            tail = bytes(summary) + b"".join(offsets)
            footer_head = struct.pack("<BQQQ", FOOTER, 20, summary_start, offset_start)
            crc = zlib.crc32(tail + footer_head)
            self._write(tail + footer_head + struct.pack("<I", crc) + MAGIC)
        finally:
            self._fp.close()

    def __enter__(self) -> "McapWriter":
        return self

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self.close()
        else:                       # an error: close the file without hiding the error behind another one
            self._closed = True
            self._fp.close()
