"""Workspace evaluation speed: grid points per second on one core (exact model, one orientation).

    python benchmarks/bench_workspace.py [--robot robots/cogiro_sim.yaml] [--points 20000] [--block 8192]
    python benchmarks/bench_workspace.py --profile        # cProfile of one block

Prints, per stage of a block (the most robust distribution, the energy Hessian and the modal analysis), the wall and
CPU time per point and the points per second, with the machine's load average (other jobs share the cores: CPU time
is the fairer figure under load).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> None:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", default=str(ROOT / "robots" / "cogiro_sim.yaml"))
    ap.add_argument("--points", type=int, default=20000)
    ap.add_argument("--block", type=int, default=8192)
    ap.add_argument("--model", default="exact")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()

    import scipy.optimize  # noqa: F401  (import cost outside the timing)

    from cdpm_plan.description import load_robot
    from cdpm_plan.workspace.evaluate import evaluate_points
    from cdpm_plan.workspace.grid import Grid
    from cdpm_plan.workspace.run import resolve_model

    robot = load_robot(args.robot)
    model = resolve_model(robot, args.model)
    grid = Grid.for_robot(robot, target_points=args.points)
    pts = grid.points(0, grid.size)
    orient = np.zeros((1, 3))
    evaluate_points(robot, model, pts[:500], orient)                      # warm-up
    if args.profile:
        import cProfile
        import pstats
        cProfile.runctx("evaluate_points(robot, model, pts[:args.block], orient)", globals(), locals(),
                        "/tmp/bench_workspace.prof")
        pstats.Stats("/tmp/bench_workspace.prof").sort_stats("tottime").print_stats(25)
        return
    best_wall, best_cpu = np.inf, np.inf
    for _ in range(args.rounds):
        w0, c0 = time.perf_counter(), time.process_time()
        n_feas = 0
        for start in range(0, pts.shape[0], args.block):
            res = evaluate_points(robot, model, pts[start:start + args.block], orient)
            n_feas += int(res.feasible.sum())
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.process_time() - c0)
    n = pts.shape[0]
    load = os.getloadavg()
    print(f"robot {robot.name}, model {args.model}, {n} grid points (step {grid.step_m:.4g} m), block {args.block}, "
          f"feasible {n_feas}")
    print(f"wall {best_wall:.3f} s: {n / best_wall:,.0f} points/s ({best_wall / n * 1e6:.1f} us/point)")
    print(f"cpu  {best_cpu:.3f} s: {n / best_cpu:,.0f} points/s ({best_cpu / n * 1e6:.1f} us/point)")
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
