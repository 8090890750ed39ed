"""PC requests to emulated PLCs on virtual time (rig.clock.SteppedClock), from a thread outside virtual time and
from one taking part in it (issue 12: the cause of the Receive-timeout flake).

    python benchmarks/bench_clock_requests.py [--writes 300]

The emulated PLCs of the prototype (4 S7 servers and their PLC programs, one thread) run on a SteppedClock; this
script writes control words to each of them ``--writes`` times and prints the latency of one write (p50 / p99 / max)
and how far virtual time moved meanwhile. Before the fix, an emulated PLC program alone on the clock (the PC not
taking part, as for the last NONE writes after a run) jumped from scan to scan as fast as the CPU allowed, holding its
DB lock and the interpreter lock; now the PLCs are followers and wait for a driver.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from machine import cpu_model

    from cdpm_plan.description import load_robot
    from cdpm_plan.rig import protocol as p
    from cdpm_plan.rig.clock import SteppedClock
    from cdpm_plan.rig.emulator import EmulatedRig, PlannedLoadCell
    from cdpm_plan.rig.setpoints import synthetic_setpoints
    from cdpm_plan.rig.transports import link_for

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--writes", type=int, default=300, help="control writes per PLC and mode (default 300)")
    args = ap.parse_args()
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    sp = synthetic_setpoints(robot, 1.0, 100.0)
    print(f"# bench_clock_requests: {cpu_model()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    for mode in ("writer outside virtual time", "writer a participant"):
        clock = SteppedClock()
        rig = EmulatedRig(robot, PlannedLoadCell(sp.length_m, sp.tension_N), sp.length_m[0], clock=clock)
        rig.start()
        links = [link_for(q, connect_timeout_s=3.0, io_timeout_s=5.0) for q in rig.plcs]
        try:
            for lk in links:
                lk.connect()
                lk.handshake()
            lat = []
            ctx = clock.participant() if mode.endswith("participant") else None
            if ctx is not None:
                ctx.__enter__()
            t_virtual = clock.now()
            for i in range(args.writes):
                for lk in links:
                    t0 = time.perf_counter()
                    lk.write_control(p.Control(i, p.Command.NONE, 250, 10000, 0, 100, 1))
                    lat.append(time.perf_counter() - t0)
            if ctx is not None:
                ctx.__exit__(None, None, None)
            lat_ms = np.array(lat) * 1e3
            print(f"{mode}: {lat_ms.size} writes, latency p50 / p99 / max {np.percentile(lat_ms, 50):.2f} / "
                  f"{np.percentile(lat_ms, 99):.2f} / {lat_ms.max():.1f} ms, virtual time moved "
                  f"{clock.now() - t_virtual:.3f} s, load average {os.getloadavg()[0]:.1f}", flush=True)
        finally:
            for lk in links:
                lk.close()
            rig.stop()


if __name__ == "__main__":
    main()
