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
    """An execution on the plan's cables, the cycles during which every PLC was executing the plan.

    t_s (M, n_cables) plan time of the sample each cable's PLC was executing (s); per cable (M, n_cables):
    planned_length_m / measured_length_m unstrained length sent and read back from the encoders (m),
    planned_tension_N / measured_tension_N anchor tension planned and read by the load cells (N);
    latency_s (M,) per-cycle streaming latency (s); events: one line each ("level plc: text");
    underruns: buffer underruns (None if unknown); outcome, message: how the run ended (None for a cut-short log);
    end_t_s: the last plan time recorded with every PLC executing (None: none), where a failed run's plots end;
    summary: the log's /rig/summary (the cycle count and latency statistics `cdpm execute` printed), None if cut.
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
    outcome: str | None = None
    message: str = ""
    end_t_s: float | None = None
    summary: dict | None = None

    @property
    def cycle_t_s(self) -> np.ndarray:
        """(M,) one plan time per cycle: the median over the cables (they differ by the PLCs' skew)."""
        return np.median(self.t_s, axis=1) if self.t_s.size else np.zeros(0)


EXECUTING = ("RUNNING", "DONE")   # PLC states in which the measured values follow the plan (after a fault: HOLD)


def trace_from_log(log, plan: Plan, path: Path) -> ExecutionTrace:
    """An ExecutionTrace from cdpm_plan.rig.log.ExecutionLog: the cycles at which every PLC was RUNNING or DONE
    and every cable's PLC executing a plan sample, so a failed run ends at its fault. InputError when the log is of
    other cables than the plan's."""
    names = tuple(log.cable_names)
    if names != plan.robot.cable_names:
        raise InputError(f"{path}: the log's cables ({', '.join(names) or 'none'}) are not the plan's "
                         f"({', '.join(plan.robot.cable_names)})")
    t = np.asarray(log.t_s, dtype=float)
    running = np.all(np.isfinite(t), axis=1) if t.size else np.zeros(0, dtype=bool)
    states = np.asarray(log.plc_state, dtype=object)
    if states.size:
        running &= np.isin(states, EXECUTING).all(axis=1)
    for name in ("length_planned_m", "length_measured_m", "tension_planned_N", "tension_measured_N"):
        a = np.asarray(getattr(log, name), dtype=float)
        running &= np.all(np.isfinite(a), axis=1) if a.size else np.zeros(0, dtype=bool)

    def rows(name: str) -> np.ndarray:
        return np.asarray(getattr(log, name), dtype=float)[running]

    events = tuple(f"{e.get('level', '')} {e.get('plc', '')}: {e.get('text', '')}".replace(" :", ":").strip()
                   for e in log.events)
    summary = log.summary or {}
    underruns = summary.get("underruns")
    if underruns is None and np.asarray(log.underruns).size:
        underruns = int(np.asarray(log.underruns)[-1].sum())
    return ExecutionTrace(cable_names=names, t_s=t[running], planned_length_m=rows("length_planned_m"),
                          measured_length_m=rows("length_measured_m"), planned_tension_N=rows("tension_planned_N"),
                          measured_tension_N=rows("tension_measured_N"),
                          latency_s=np.asarray(log.latency_s, dtype=float)[running], events=events,
                          underruns=None if underruns is None else int(underruns),
                          outcome=summary.get("outcome"), message=str(summary.get("message", "") or ""),
                          end_t_s=float(np.nanmax(t[running])) if running.any() else None,
                          summary=log.summary)


def load_execution(path: Path, plan: Plan) -> ExecutionTrace:
    """The trace of OUTDIR/execute.mcap against its plan."""
    from ..rig import read_execution_log

    return trace_from_log(read_execution_log(path), plan, path)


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
