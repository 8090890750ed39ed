"""Cost of the truth-simulator load cells (rig.loadcell.TruthLoadCell) and whether the emulated rig keeps up with them.

    python benchmarks/bench_loadcell.py [--rates 100,1000] [--no-execute]

Part 1, per call on the prototype: a Newton solve of simulate_equilibrium for one sample (cold and warm), the
load cell at rest, between solves (the linear expansion) and along a planned path as the emulator's 2 ms tick sees
it. Part 2: `cdpm execute`'s path (plan -> setpoints -> execute on the emulated rig) with the truth load cells and
with the planned-tension ones, at each rate: underruns, latency and the load-cell calls per second the emulator
achieved (its tick is 2 ms: 500 calls/s when it keeps up).
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot, trajectory_from_document
from cdpm_plan.errors import RigError
from cdpm_plan.plan import plan as run_plan
from cdpm_plan.result import PlanOptions
from cdpm_plan.rig import PlannedLoadCell, SimOptions, StreamOptions, execute, read_execution_log
from cdpm_plan.rig.fromplan import choose_buffer_s, ring_slots_for, setpoints_from_plan
from cdpm_plan.rig.loadcell import TruthLoadCell
from cdpm_plan.statics.simulate import simulate_equilibrium
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py)

ROOT = Path(__file__).resolve().parents[1]
TICK_S = 0.002
PATH = {"name": "bench-p1-p3", "generator": "quintic", "rate": 100, "start": [0, 0, 1.5, 0, 0, 0],
        "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3,
                   "jerk": [1.0] * 3 + [0.5] * 3},
        "waypoints": [{"pose": [0.22, -0.45, 1.43, 0, 0, 0]}, {"pose": [-0.29, -0.25, 1.52, 0, 0, 0]},
                      {"pose": [0, 0, 1.5, 0, 0, 0]}]}


def per_call(fn, reps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="100,1000", help="plan rates for part 2, Hz (default 100,1000)")
    ap.add_argument("--no-execute", action="store_true", help="part 1 only")
    args = ap.parse_args()
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    spec = trajectory_from_document(PATH, "<bench>")
    plan = run_plan(robot, spec, PlanOptions(rate_hz=100.0))
    L, pose = plan.length_m, plan.pose
    print(f"# bench_loadcell: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"# path home -> P1 -> P3 -> home, {plan.duration_s:.1f} s, max cable speed "
          f"{np.abs(np.diff(L, axis=0)).max() * 100:.3f} m/s")
    eq = simulate_equilibrium(robot, L[:1], pose[:1])
    k = L.shape[0] // 3
    eq_k = simulate_equilibrium(robot, L[k:k + 1], pose[k:k + 1])
    rows = [
        ("simulate_equilibrium, 1 sample, cold (plan pose)",
         per_call(lambda: simulate_equilibrium(robot, L[k + 1:k + 2], pose[k + 1:k + 2]), 50)),
        ("simulate_equilibrium, 1 sample, warm (previous equilibrium)",
         per_call(lambda: simulate_equilibrium(robot, L[k + 1:k + 2], eq_k.poses, eq_k.tx_N, eq_k.tz_N), 50)),
        ("simulate_equilibrium, 1 sample, already at equilibrium",
         per_call(lambda: simulate_equilibrium(robot, L[:1], eq.poses, eq.tx_N, eq.tz_N), 50)),
    ]
    lc = TruthLoadCell(robot, pose, L)
    lc(L[0])
    rows.append(("TruthLoadCell at rest", per_call(lambda: lc(L[0]), 2000)))
    rows.append(("TruthLoadCell between solves (0.5 mm away)", per_call(lambda: lc(L[0] + 5e-4), 2000)))
    eager = TruthLoadCell(robot, pose, L, resolve_m=0.0, max_extrapolate_m=0.0, min_interval_s=0.0)
    eager(L[0])
    t_tick = np.arange(0.0, plan.duration_s, TICK_S)
    L_tick = np.column_stack([np.interp(t_tick, plan.t_s, L[:, i]) for i in range(L.shape[1])])
    rows.append(("TruthLoadCell solving every call (a 2 ms tick)", per_call(lambda: eager(L_tick[len(t_tick) // 3]
                                                                                           + 1e-4 * eager.calls), 50)))
    along = TruthLoadCell(robot, pose, L, min_interval_s=0.0)
    t0 = time.perf_counter()
    for row in L_tick:
        along(row)
    mean = (time.perf_counter() - t0) / len(t_tick)
    rows.append((f"TruthLoadCell along the path at 2 ms ticks ({along.solves} solves / {along.calls} calls)", mean))
    width = max(len(r[0]) for r in rows)
    print(f"{'per call':<{width}}  ms")
    for name, s in rows:
        print(f"{name:<{width}}  {s * 1e3:.3f}")
    if args.no_execute:
        return
    print()
    print("| rate | load cells | outcome | underruns | cycle latency p50 / p99 / max ms | load-cell calls/s | "
          "solves/s | max load-cell dev N |")
    print("|---:|---|---|---:|---|---:|---:|---:|")
    for rate in [float(r) for r in args.rates.split(",")]:
        p = run_plan(robot, spec, PlanOptions(rate_hz=rate))
        sp = setpoints_from_plan(p, robot)
        buf = choose_buffer_s(rate, StreamOptions().cycle_s)
        for kind in ("truth", "planned"):
            cell = (TruthLoadCell(robot, p.pose, p.length_m) if kind == "truth"
                    else PlannedLoadCell(p.length_m, p.tension_anchor_N))
            calls = [0]

            def counted(length, cell=cell):
                calls[0] += 1
                return cell(length)
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                try:
                    execute(robot, sp, "sim", Path(tmp) / "execute.mcap", options=StreamOptions(lookahead_s=buf),
                            sim=SimOptions(loadcell=counted, ring_slots=ring_slots_for(buf, rate)))
                    outcome = "done"
                except RigError as err:
                    outcome = f"FAULT ({str(err)[:60]})"
                wall = time.perf_counter() - t0
                log = read_execution_log(Path(tmp) / "execute.mcap")
            s = log.summary
            run = (log.sample >= 0).all(axis=1)
            dev = np.abs(log.tension_measured_N[run] - log.tension_planned_N[run]).max()
            solves = f"{cell.solves / wall:.0f}" if kind == "truth" else "-"
            print(f"| {rate:g} Hz | {kind} | {outcome} | {s['underruns']} | {s['latency_p50_s'] * 1e3:.2f} / "
                  f"{s['latency_p99_s'] * 1e3:.1f} / {s['latency_max_s'] * 1e3:.1f} | {calls[0] / wall:.0f} | "
                  f"{solves} | {dev:.2f} |")


if __name__ == "__main__":
    main()
