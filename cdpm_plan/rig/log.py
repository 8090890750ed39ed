"""The execution log ``execute.mcap``: JSON messages with jsonschema schemas, flushed as it goes.

Topics:

* ``/rig/cycle``: one message per PC cycle: per cable (robot order) the sample each cable's PLC executes, its plan
  time, planned and measured length, counts and tension; per PLC state, fault word, sample, buffer, latency, skew.
* ``/rig/setpoints``: every batch of setpoints written to a PLC's ring (first sample, counts, tensions).
* ``/rig/event``: connections, state changes, faults, stops, in words.
* ``/rig/summary``: once, at the end: the outcome and the latency statistics.
* ``/scene/static``, ``/scene``, ``/tf``, ``/scene/planned`` (foxglove): the platform where the measured lengths
  put it and the planned one beside it, 10 Hz, plan times from the run's start on plan.mcap's epoch (rig.scene);
  written when the run ends.

Metadata ``cdpm.execute`` holds the robot, the cable and PLC names, the rate and the options. The writer closes
the current chunk every ``flush_every_s`` (``maybe_flush``) so that a crash loses at most that much; ``read_execution_log`` reads a
complete file or, up to its last whole chunk, one that was cut short.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}


def _arr(item: dict, nullable: bool = False) -> dict:
    return {"type": "array", "items": {"type": [item["type"], "null"]} if nullable else item}


SCHEMAS: dict[str, tuple[str, dict]] = {
    "/rig/cycle": ("cdpm.rig.Cycle", {
        "type": "object",
        "description": "One PC cycle. Per-cable arrays follow the robot's cable order, per-PLC arrays the PLC order.",
        "properties": {
            "cycle": _INT, "wall_s": _NUM, "latency_s": _NUM, "lateness_s": _NUM, "heartbeat": _INT,
            "plc_state": _arr(_STR), "plc_fault": _arr(_INT), "plc_sample": _arr(_INT), "plc_latency_s": _arr(_NUM),
            "buffer_samples": _arr(_INT), "heartbeat_echo": _arr(_INT), "underruns": _arr(_INT),
            "skew_s": _arr(_NUM, True),
            "sample": _arr(_INT), "t_s": _arr(_NUM, True),
            "length_planned_m": _arr(_NUM), "length_measured_m": _arr(_NUM),
            "counts_planned": _arr(_INT), "counts_measured": _arr(_INT),
            "tension_planned_N": _arr(_NUM), "tension_measured_N": _arr(_NUM),
        },
    }),
    "/rig/setpoints": ("cdpm.rig.SetpointBatch", {
        "type": "object",
        "properties": {"wall_s": _NUM, "plc": _STR, "first_sample": _INT, "n_samples": _INT,
                       "counts": {"type": "array", "items": _arr(_INT)},
                       "tension_ff_N": {"type": "array", "items": _arr(_NUM)}},
    }),
    "/rig/event": ("cdpm.rig.Event", {
        "type": "object",
        "properties": {"wall_s": _NUM, "level": {"enum": ["info", "warning", "fault"]}, "plc": _STR, "text": _STR},
    }),
    "/rig/summary": ("cdpm.rig.Summary", {
        "type": "object",
        "properties": {"outcome": {"enum": ["done", "fault", "aborted"]}, "message": _STR,
                       "moved": {"type": "boolean", "description": "START reached a PLC: the rig may have moved"},
                       "cycles": _INT,
                       "samples": _INT, "duration_s": _NUM, "underruns": _INT, "latency_p50_s": _NUM,
                       "latency_p99_s": _NUM, "latency_max_s": _NUM, "min_buffer_s": {"type": ["number", "null"]},
                       "skew_p50_s": {"type": ["number", "null"]}},
    }),
}


def _clean(value: Any) -> Any:
    """JSON-ready: numpy to Python, NaN and inf to None (never a NaN in an output)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            return [_clean(v) for v in value.tolist()]
        return value.tolist()
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


class ExecutionLogWriter:
    """Writes ``execute.mcap``; ``close()`` (also on error) writes the summary section and closes the file."""

    def __init__(self, path: str | Path, metadata: dict[str, Any], *, flush_every_s: float = 0.5) -> None:
        from ..io.mcapio.records import JsonMessage
        from ..io.mcapio.writer import McapWriter

        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InputError(f"{self.path}: cannot write the execution log: {err.strerror or err}") from err
        from .scene import scene_topics

        self._types = {topic: JsonMessage(name, schema) for topic, (name, schema) in SCHEMAS.items()}
        self._types.update({topic: JsonMessage(name, schema) for topic, (name, schema) in scene_topics().items()})
        self._mcap = McapWriter(self.path, self._types, chunk_size=4 * 1024 * 1024)
        self._mcap.metadata("cdpm.execute", {k: json.dumps(_clean(v)) for k, v in metadata.items()})
        self._flush_every_s = float(flush_every_s)
        self._flush_t: float | None = None      # maybe_flush's last flush, on its caller's clock

    def write(self, topic: str, message: dict[str, Any]) -> None:
        """Append one message on ``topic`` (log time: now)."""
        self._mcap.add(topic, self._types[topic].encode(_clean(message)), time.time_ns())

    def write_encoded(self, topic: str, messages: list[bytes], log_times_ns) -> None:
        """Append messages already encoded (the scene's) at their own log times (ns)."""
        self._mcap.add_many(topic, messages, [int(t) for t in log_times_ns])

    def maybe_flush(self, now: float | None = None) -> None:
        """Flush if the last flush is ``flush_every_s`` old, on the caller's clock ``now`` (s; default monotonic
        time). The streamer calls this outside its timed I/O."""
        now = time.monotonic() if now is None else now
        if self._flush_t is None:
            self._flush_t = now
        elif now - self._flush_t >= self._flush_every_s:
            self.flush()
            self._flush_t = now

    def flush(self) -> None:
        """End the current chunk and push it to the file."""
        self._mcap.flush()

    def close(self) -> None:
        """Finish the file (idempotent)."""
        self._mcap.close()


@dataclass(frozen=True)
class ExecutionLog:
    """An execution log read back. Per-cycle arrays: (n_cycles,) or (n_cycles, n_cables) / (n_cycles, n_plcs).

    ``t_s`` is the plan time of the sample each cable's PLC was executing (NaN before the start); ``complete`` is
    False for a file cut short (no summary).
    """

    metadata: dict[str, Any]
    cable_names: tuple[str, ...]
    plc_names: tuple[str, ...]
    wall_s: np.ndarray
    latency_s: np.ndarray
    sample: np.ndarray
    t_s: np.ndarray
    length_planned_m: np.ndarray
    length_measured_m: np.ndarray
    counts_planned: np.ndarray
    counts_measured: np.ndarray
    tension_planned_N: np.ndarray
    tension_measured_N: np.ndarray
    plc_state: np.ndarray
    plc_fault: np.ndarray
    plc_sample: np.ndarray
    buffer_samples: np.ndarray
    underruns: np.ndarray
    events: tuple[dict[str, Any], ...]
    setpoint_batches: int
    summary: dict[str, Any] | None
    complete: bool


def read_execution_log(path: str | Path) -> ExecutionLog:
    """Read ``execute.mcap`` into arrays (see ExecutionLog). Raises InputError for a file that is not one, or a
    corrupt chunk; a file cut short is read up to its last whole chunk."""
    from ..io.mcapio.reader import stream_records

    path = Path(path)
    metadata: dict[str, Any] = {}
    cycles: list[dict] = []
    events: list[dict] = []
    batches = 0
    summary = None
    try:
        for topic, record in stream_records(path):
            if topic == "metadata":
                if record.name == "cdpm.execute":
                    metadata = {k: json.loads(v) for k, v in record.metadata.items()}
                continue
            if topic == "/rig/cycle":
                cycles.append(json.loads(record.data))
            elif topic == "/rig/event":
                events.append(json.loads(record.data))
            elif topic == "/rig/setpoints":
                batches += 1
            elif topic == "/rig/summary":
                summary = json.loads(record.data)
    except (ValueError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: corrupt execution log: {err}", file=str(path)) from err
    except InputError as err:
        if metadata or "no such file" in str(err) or "cannot read" in str(err):
            raise
        raise InputError(f"{path}: not a cdpm execution log (not MCAP)", file=str(path)) from err
    if not metadata:
        raise InputError(f"{path}: not a cdpm execution log (no cdpm.execute metadata)", file=str(path))
    cables = tuple(metadata.get("cable_names", ()))
    plcs = tuple(metadata.get("plc_names", ()))

    def col(key: str, width: int, dtype: type) -> np.ndarray:
        if not cycles:
            return np.zeros((0, width), dtype)
        fill = np.nan if dtype is float else -1
        return np.array([[fill if v is None else v for v in c[key]] for c in cycles], dtype=dtype).reshape(-1, width)

    n, m = len(cables), len(plcs)
    return ExecutionLog(
        metadata=metadata, cable_names=cables, plc_names=plcs,
        wall_s=np.array([c["wall_s"] for c in cycles], float),
        latency_s=np.array([c["latency_s"] for c in cycles], float),
        sample=col("sample", n, np.int64), t_s=col("t_s", n, float),
        length_planned_m=col("length_planned_m", n, float), length_measured_m=col("length_measured_m", n, float),
        counts_planned=col("counts_planned", n, np.int64), counts_measured=col("counts_measured", n, np.int64),
        tension_planned_N=col("tension_planned_N", n, float), tension_measured_N=col("tension_measured_N", n, float),
        plc_state=np.array([c["plc_state"] for c in cycles], dtype=object).reshape(-1, m),
        plc_fault=col("plc_fault", m, np.int64), plc_sample=col("plc_sample", m, np.int64),
        buffer_samples=col("buffer_samples", m, np.int64), underruns=col("underruns", m, np.int64),
        events=tuple(events), setpoint_batches=batches, summary=summary, complete=summary is not None,
    )
