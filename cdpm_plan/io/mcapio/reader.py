"""One MCAP file read: metadata, attachments, messages by topic. Every failure (no file, not MCAP, truncated, a
corrupt compressed chunk) is an InputError naming the file, never a traceback."""
from __future__ import annotations

import contextlib
import os
import stat
import struct
from pathlib import Path
from typing import Iterator

from ...errors import InputError


def _read_errors() -> tuple[type[BaseException], ...]:
    from mcap.exceptions import McapError

    errors: list[type[BaseException]] = [McapError, EOFError, struct.error, ValueError, KeyError, IndexError,
                                         OSError, TypeError]
    with contextlib.suppress(ImportError):
        import zstandard
        errors.append(zstandard.ZstdError)
    with contextlib.suppress(ImportError):
        import lz4.frame  # noqa: F401
        errors.append(RuntimeError)      # lz4.frame reports corrupt frames as RuntimeError
    return tuple(errors)


def _describe(path: Path, err: BaseException) -> InputError:
    if isinstance(err, FileNotFoundError):
        return InputError(f"{path}: no such file", file=str(path))
    if isinstance(err, OSError) and not isinstance(err, EOFError):
        return InputError(f"{path}: cannot read ({err.strerror or err})", file=str(path))
    name = type(err).__name__
    detail = str(err).splitlines()[0] if str(err) else "the file is empty or truncated"
    low = f"{name} {detail}".lower()
    if "zstd" in low or "lz4" in low or "frame" in low or "crc" in low:
        detail = f"a chunk is corrupt: {detail}"
    return InputError(f"{path}: not a readable MCAP file ({detail})", file=str(path))


def _open(path: Path):
    """``path`` opened for binary reading if it is a regular file (a FIFO would block the reader forever, a device
    would be read without end); InputError naming the file otherwise."""
    try:
        st = os.stat(path)
    except OSError as err:
        raise _describe(path, err) from err
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, socket or device)"
        raise InputError(f"{path}: cannot read: {kind}", file=str(path))
    try:
        return open(path, "rb")
    except OSError as err:
        raise _describe(path, err) from err


class McapReader:
    """An MCAP file opened for reading through its summary index (`make_reader`)."""

    def __init__(self, path: str | Path) -> None:
        from mcap.reader import make_reader

        self.path = Path(path)
        self._errors = _read_errors()
        self._fp = _open(self.path)
        try:
            self._reader = make_reader(self._fp, validate_crcs=True)   # a flipped bit is an error, not data
        except self._errors as err:
            self._fp.close()
            raise _describe(self.path, err) from err

    @contextlib.contextmanager
    def _guard(self) -> Iterator[None]:
        try:
            yield
        except InputError:
            raise
        except self._errors as err:
            raise _describe(self.path, err) from err

    def metadata(self) -> dict[str, dict[str, str]]:
        """name -> metadata record."""
        with self._guard():
            return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}

    def attachments(self) -> dict[str, bytes]:
        """name -> data."""
        with self._guard():
            return {a.name: a.data for a in self._reader.iter_attachments()}

    def messages(self, topics: list[str]) -> dict[str, tuple[list[bytes], list[int]]]:
        """topic -> (message data, log times ns) in file order (writers write in time order).

        Chunks are read through the summary's chunk index, decompressed, CRC-checked and split into records
        here (about ten times faster than the mcap package's reader, which builds an object per message); a file
        without a summary, or with another compression, goes through the mcap package's reader."""
        out: dict[str, tuple[list[bytes], list[int]]] = {t: ([], []) for t in topics}
        with self._guard():
            summary = self._reader.get_summary()
            fast = summary is not None and summary.chunk_indexes and \
                all(c.compression in ("", "zstd") for c in summary.chunk_indexes)
            if fast:
                wanted = {cid: out[ch.topic] for cid, ch in summary.channels.items() if ch.topic in out}
                for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    self._chunk_messages(index, wanted)
                return out
            for _, channel, message in self._reader.iter_messages(topics=topics, log_time_order=False):
                data, times = out[channel.topic]
                data.append(message.data)
                times.append(message.log_time)
        return out

    def _chunk_messages(self, index, wanted: dict) -> None:
        """Append the messages of one chunk to wanted[channel id] = (data, times)."""
        import zlib

        self._fp.seek(index.chunk_start_offset)
        rec = self._fp.read(index.chunk_length)
        if len(rec) != index.chunk_length or rec[0] != 0x06:
            raise ValueError(f"chunk at byte {index.chunk_start_offset} is truncated or not a chunk")
        _, uncompressed_size, crc = struct.unpack_from("<QQI", rec, 17)
        name_len = struct.unpack_from("<I", rec, 37)[0]
        compression = rec[41:41 + name_len].decode()
        pos = 41 + name_len
        size = struct.unpack_from("<Q", rec, pos)[0]
        data = rec[pos + 8:pos + 8 + size]
        if compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=uncompressed_size)
        if len(data) != uncompressed_size or (crc and zlib.crc32(data) != crc):
            raise ValueError(f"chunk at byte {index.chunk_start_offset}: CRC mismatch (corrupt data)")
        unpack = struct.Struct("<BQH").unpack_from
        time_of = struct.Struct("<Q").unpack_from
        pos, end = 0, len(data)
        while pos < end:
            op, length, cid = unpack(data, pos)
            if op == 0x05 and cid in wanted:
                target = wanted[cid]
                target[0].append(data[pos + 31:pos + 9 + length])
                target[1].append(time_of(data, pos + 15)[0])
            pos += 9 + length
        if pos != end:
            raise ValueError(f"chunk at byte {index.chunk_start_offset}: a record runs past its end")

    def close(self) -> None:
        self._fp.close()

    def __enter__(self) -> "McapReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def stream_records(path: str | Path) -> Iterator[tuple[str, object]]:
    """("metadata", Metadata) and (topic, Message) records in file order, without the summary index: a file cut
    short (an execution log of a run that was killed) yields everything before the cut and ends quietly. A file
    that is not MCAP at all, or a corrupt compressed chunk, raises InputError."""
    from mcap.records import Channel, Message, Metadata
    from mcap.stream_reader import StreamReader

    path = Path(path)
    errors = _read_errors()
    topics: dict[int, str] = {}
    fp = _open(path)
    with fp:
        seen = False
        records = StreamReader(fp, validate_crcs=True).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except (EOFError, struct.error) as err:
                if seen:
                    return                               # cut short: everything before is good
                raise _describe(path, err) from err
            except errors as err:
                if seen and _truncated(err):
                    return
                raise _describe(path, err) from err
            seen = True
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                yield topics.get(record.channel_id, ""), record
            elif isinstance(record, Metadata):
                yield "metadata", record


def _truncated(err: BaseException) -> bool:
    """Whether a stream error means the file ends early (as opposed to corrupt bytes)."""
    from mcap.exceptions import EndOfFile

    return isinstance(err, EndOfFile) or "end of file" in str(err).lower() or "truncat" in str(err).lower()
