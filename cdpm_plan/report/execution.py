"""The execution log (execute.mcap, written by `cdpm execute`) as the report uses it.

The rig module's `read_execution_log(path)` does the reading; this module only maps its result onto one time base
with the plan, so that the figures need to know nothing about the log's layout.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..result import Plan


@dataclass(frozen=True)
class ExecutionTrace:
    """An execution on the plan's cables, on one time base.

    t_s (M,) time from the start of the plan (s); per cable (M, n_cables):
    planned_length_m / measured_length_m unstrained length sent and read back from the encoders (m),
    planned_tension_N / measured_tension_N anchor tension planned and read by the load cells (N);
    latency_s (M,) per-cycle streaming latency (s), NaN where not logged;
    events: faults and stops, one line each; underruns: buffer underruns counted by the client (None if unknown).
    """

    cable_names: tuple[str, ...]
    t_s: np.ndarray
    planned_length_m: np.ndarray
    measured_length_m: np.ndarray
    planned_tension_N: np.ndarray
    measured_tension_N: np.ndarray
    latency_s: np.ndarray
    events: tuple[str, ...] = ()
    underruns: int | None = None


def _get(log: object, *names: str):
    for n in names:
        v = log.get(n) if isinstance(log, dict) else getattr(log, n, None)
        if v is not None:
            return v
    return None


def _on_plan_time(plan: Plan, t_s: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t_s, plan.t_s, y[:, i]) for i in range(y.shape[1])])


def trace_from_log(log: object, plan: Plan, path: Path) -> ExecutionTrace:
    """An ExecutionTrace from what read_execution_log returns; missing planned values come from the plan itself
    (interpolated onto the log's times). InputError naming the missing field."""
    def need(*names: str) -> np.ndarray:
        v = _get(log, *names)
        if v is None:
            raise InputError(f"{path}: the execution log has no {names[0]}")
        return np.asarray(v, dtype=float)

    t = need("t_s").reshape(-1)
    n = plan.robot.n_cables
    measured_len = need("measured_length_m", "length_m", "encoder_length_m").reshape(t.size, -1)
    measured_t = need("measured_tension_N", "tension_N", "load_cell_N", "loadcell_N").reshape(t.size, -1)
    if measured_len.shape[1] != n or measured_t.shape[1] != n:
        raise InputError(f"{path}: the execution log has {measured_len.shape[1]} cables, the plan {n}")
    planned_len = _get(log, "planned_length_m", "setpoint_length_m")
    planned_len = (np.asarray(planned_len, dtype=float).reshape(t.size, n) if planned_len is not None
                   else _on_plan_time(plan, t, plan.length_m))
    planned_t = _get(log, "planned_tension_N", "feedforward_tension_N")
    planned_t = (np.asarray(planned_t, dtype=float).reshape(t.size, n) if planned_t is not None
                 else _on_plan_time(plan, t, plan.tension_anchor_N))
    latency = _get(log, "latency_s", "cycle_latency_s")
    latency = np.asarray(latency, dtype=float).reshape(-1) if latency is not None else np.full(t.size, np.nan)
    if latency.size != t.size:
        latency = np.full(t.size, np.nan)
    events = tuple(str(e) for e in (_get(log, "events", "faults") or ()))
    underruns = _get(log, "underruns")
    return ExecutionTrace(cable_names=plan.robot.cable_names, t_s=t, planned_length_m=planned_len,
                          measured_length_m=measured_len, planned_tension_N=planned_t, measured_tension_N=measured_t,
                          latency_s=latency, events=events, underruns=None if underruns is None else int(underruns))


def load_execution(path: Path, plan: Plan) -> tuple[ExecutionTrace | None, str]:
    """The trace of OUTDIR/execute.mcap, or (None, why not) when the log cannot be read by this build."""
    try:
        from ..rig import read_execution_log
    except ImportError:
        return None, (f"{path.name} is present but this build has no execution log reader "
                      "(cdpm_plan.rig.read_execution_log)")
    return trace_from_log(read_execution_log(path), plan, path), ""


def tracking_stats(trace: ExecutionTrace) -> dict:
    """Per cable: largest |measured - planned| length (mm) and tension (N); latency p50/p99/max (ms)."""
    dl = np.abs(trace.measured_length_m - trace.planned_length_m) * 1e3
    dt = np.abs(trace.measured_tension_N - trace.planned_tension_N)
    lat = trace.latency_s[np.isfinite(trace.latency_s)] * 1e3
    out = {"length_mm": {c: float(np.nanmax(dl[:, i], initial=0.0)) for i, c in enumerate(trace.cable_names)},
           "tension_N": {c: float(np.nanmax(dt[:, i], initial=0.0)) for i, c in enumerate(trace.cable_names)}}
    out["latency_ms"] = ({"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)),
                          "max": float(lat.max())} if lat.size else None)
    return out
