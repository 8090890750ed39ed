"""One MCAP file written: channels by topic, messages (one at a time or a whole column), attachments, metadata."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Sequence

from ...errors import InputError


class McapWriter:
    """Writes one MCAP file (zstd chunks by default). `topics` maps topic -> a message type of `records`
    (JsonMessage or ProtoMessage). Use as a context manager, or call `close()`; `close()` also runs on an error."""

    def __init__(self, path: str | Path, topics: dict[str, Any], *, compression: str = "zstd",
                 chunk_size: int = 1024 * 1024) -> None:
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        try:
            self._fp = open(self.path, "wb")
        except OSError as err:
            raise InputError(f"{self.path}: cannot write ({err.strerror or err})", file=str(self.path)) from err
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._fp, compression=kind, chunk_size=chunk_size)
        self._writer.start(profile="", library="cdpm")
        self.types = dict(topics)
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        schema_ids: dict[str, int] = {}
        for topic, mtype in self.types.items():
            if mtype.name not in schema_ids:
                schema_ids[mtype.name] = self._writer.register_schema(
                    name=mtype.name, encoding=mtype.schema_encoding, data=mtype.schema_data())
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=mtype.encoding, schema_id=schema_ids[mtype.name])
            self._seq[topic] = 0
        self._closed = False

    def add(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One encoded message on topic."""
        self._seq[topic] += 1
        self._writer.add_message(channel_id=self._channels[topic], log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns, sequence=self._seq[topic])

    def add_many(self, topic: str, messages: Sequence[bytes], log_times_ns: Iterable[int]) -> None:
        """Encoded messages on topic with their log times (ns)."""
        add = self._writer.add_message
        ch = self._channels[topic]
        seq = self._seq[topic]
        for m, t in zip(messages, log_times_ns):
            seq += 1
            add(channel_id=ch, log_time=t, data=m, publish_time=t, sequence=seq)
        self._seq[topic] = seq

    def attach(self, name: str, media_type: str, data: bytes, time_ns: int = 0) -> None:
        self._writer.add_attachment(create_time=time_ns, log_time=time_ns, name=name, media_type=media_type,
                                    data=data)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, values)

    def flush(self) -> None:
        """End the current chunk and push it to the file (a reader of a cut-short file gets everything before)."""
        self._writer.flush()
        self._fp.flush()

    def close(self) -> None:
        """Write the summary section and close the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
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
