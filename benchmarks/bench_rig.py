"""Sustained streaming to the 4 emulated PLCs of the prototype over S7 on 127.0.0.1.

    python benchmarks/bench_rig.py [--seconds 60] [--rate 1000] [--cycle 0.01]

Prints the PC cycle latency (all requests of one cycle to the 4 PLCs), the PLC underruns, the least buffer left
before a top-up, and, as the machine's own floor, how late a bare ``time.sleep`` loop wakes up. Setpoints are sent
in batches: each 10 ms cycle writes the new samples of every PLC's ring in one or two requests (per-sample requests
would need 4000 round trips/s, beyond pure-Python snap7 on 2 cores).
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot
from cdpm_plan.errors import RigError
from cdpm_plan.rig import SimOptions, StreamOptions, execute, read_execution_log, synthetic_setpoints
from cdpm_plan.rig.fromplan import ring_slots_for
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py)

ROOT = Path(__file__).resolve().parents[1]


def sleep_floor(seconds: float, period_s: float) -> np.ndarray:
    """Wake-up lateness of a bare sleep loop, s."""
    late = []
    t_next = time.perf_counter()
    t_end = t_next + seconds
    while t_next < t_end:
        t_next += period_s
        pause = t_next - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        late.append(time.perf_counter() - t_next)
    return np.array(late)



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="plan duration, s (default 60)")
    ap.add_argument("--rate", type=float, default=1000.0, help="setpoint rate, Hz (default 1000)")
    ap.add_argument("--cycle", type=float, default=0.01, help="PC cycle, s (default 0.01)")
    ap.add_argument("--lookahead", type=float, default=0.25, help="ring kept filled this far ahead, s (default 0.25)")
    ap.add_argument("--watchdog-ms", type=int, default=250, help="PLC watchdog on the PC heartbeat (default 250)")
    ap.add_argument("--log", type=Path, default=None, help="keep the execution log here (default: a temporary file)")
    args = ap.parse_args()

    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    sp = synthetic_setpoints(robot, args.seconds, args.rate, amplitude_m=0.05)
    load_before = os.getloadavg()[0]
    floor = sleep_floor(min(args.seconds, 10.0), args.cycle)
    options = StreamOptions(cycle_s=args.cycle, lookahead_s=args.lookahead, watchdog_ms=args.watchdog_ms,
                            plc_timeout_s=max(0.5, 2 * args.watchdog_ms * 1e-3))
    with tempfile.TemporaryDirectory() as tmp:
        log_path = args.log or Path(tmp) / "execute.mcap"
        t0, cpu0 = time.perf_counter(), time.process_time()
        try:
            execute(robot, sp, "sim", log_path, options=options,     # rings that hold the lookahead
                    sim=SimOptions(ring_slots=ring_slots_for(args.lookahead, args.rate)))
            outcome = "done"
        except RigError as err:
            outcome = f"FAULT: {err}"
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        log = read_execution_log(log_path)
        size_mb = os.path.getsize(log_path) / 1e6
    s = log.summary
    lat = log.latency_s
    print(f"# bench_rig: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"load average {load_before:.1f} before, {os.getloadavg()[0]:.1f} after")
    print(f"# {robot.n_cables} cables on {len(log.plc_names)} emulated PLCs, {args.rate:g} Hz for {args.seconds:g} s "
          f"({sp.n_samples} samples), PC cycle {args.cycle * 1e3:g} ms, lookahead {args.lookahead:g} s, "
          f"PLC watchdog {args.watchdog_ms} ms")
    rows = [
        ("outcome", outcome),
        ("cycles", f"{s['cycles']}"),
        ("setpoints sent per PLC per s", f"{args.rate:g} (batched, ~{args.rate * args.cycle:g} per cycle)"),
        ("cycle latency p50 / p99 / max", f"{np.percentile(lat, 50) * 1e3:.2f} / {np.percentile(lat, 99) * 1e3:.2f} / "
                                          f"{lat.max() * 1e3:.2f} ms"),
        ("longest gap between cycles", f"{np.diff(log.wall_s).max() * 1e3:.1f} ms"),
        ("PLC underruns", f"{int(log.underruns[-1].sum())}"),
        ("least buffer before a top-up", f"{(s['min_buffer_s'] or 0) * 1e3:.0f} ms"),
        ("PLC plan-time spread p50", f"{(s['skew_p50_s'] or 0) * 1e3:.2f} ms (PC estimate, +-half a sample)"),
        ("wall time / plan time", f"{wall:.1f} s / {sp.duration_s:.1f} s"),
        ("CPU (PC side and 4 emulated PLCs)", f"{cpu / wall * 100:.0f} % of one core"),
        ("log size", f"{size_mb:.1f} MB"),
        ("bare sleep loop lateness p50 / p99 / max", f"{np.percentile(floor, 50) * 1e3:.2f} / "
                                                     f"{np.percentile(floor, 99) * 1e3:.2f} / {floor.max() * 1e3:.2f} ms"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")


if __name__ == "__main__":
    main()
