"""The PC cycles of an execution, counted once: the executor's summary line, the log's summary record and the
report all take their cycle count and latency figures from ``cycle_stats`` over the logged cycles.

A PC cycle is one ``/rig/cycle`` record of the execution log (the monitor's cycle; one more is logged with the
readings that showed a fault). Its latency is the longest PLC exchange (read, ring top-up, control write) since
the previous record (s). ``executing`` counts the cycles at which every PLC was executing a plan sample (the
cycles the report's tracking figures use).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CycleStats:
    """Cycles logged, of them with every PLC executing, and the cycle latency over all of them (s; 0 when no
    cycle was logged)."""

    cycles: int
    executing: int
    latency_p50_s: float
    latency_p99_s: float
    latency_max_s: float


def cycle_stats(latency_s, executing) -> CycleStats:
    """CycleStats of the logged cycles: ``latency_s`` (M,) each cycle's latency (s), ``executing`` (M,) bool."""
    lat = np.asarray(latency_s, dtype=float).reshape(-1)
    run = np.asarray(executing, dtype=bool).reshape(-1)
    lat = lat[np.isfinite(lat)]
    if not lat.size:
        return CycleStats(int(run.size), int(run.sum()), 0.0, 0.0, 0.0)
    p50, p99 = np.percentile(lat, [50, 99])
    return CycleStats(int(run.size), int(run.sum()), float(p50), float(p99), float(lat.max()))


EXECUTING = ("RUNNING", "DONE")     # PLC states in which it follows the plan (after a fault it holds)


def log_cycle_stats(log) -> CycleStats:
    """CycleStats of an ExecutionLog (cdpm_plan.rig.log): executing = every cable's PLC at a sample >= 0 and every
    PLC RUNNING or DONE."""
    sample = np.asarray(log.sample)
    run = (sample >= 0).all(axis=1) if sample.size else np.zeros(len(log.latency_s), bool)
    states = np.asarray(log.plc_state)
    if states.size and states.shape[0] == run.size:
        run &= np.isin(states, EXECUTING).all(axis=1)
    return cycle_stats(log.latency_s, run)
