"""Workspace evaluation speed: grid points per second on one core (exact model, one orientation).

    python benchmarks/bench_workspace.py [--robot robots/cogiro_sim.yaml] [--points 20000] [--block 8192]
    python benchmarks/bench_workspace.py --profile        # cProfile of one block
    python benchmarks/bench_workspace.py --numpy          # the batched NumPy path (before the compiled kernels)
    python benchmarks/bench_workspace.py --compile-cost   # first call in a fresh process with an empty JIT cache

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
    ap.add_argument("--numpy", action="store_true", help="the batched NumPy path instead of the compiled kernels")
    ap.add_argument("--batched", action="store_true",
                    help="compiled kernels inside the batched SLP loop instead of the fused per-point SLP")
    ap.add_argument("--compile-cost", action="store_true",
                    help="time the first call (JIT compilation) with an empty numba cache, then with the cache")
    args = ap.parse_args()
    if args.compile_cost:
        compile_cost(args.robot)
        return

    import scipy.optimize  # noqa: F401  (import cost outside the timing)

    from cdpm_plan.description import load_robot
    from cdpm_plan.workspace import evaluate
    from cdpm_plan.workspace.evaluate import evaluate_points
    from cdpm_plan.workspace.grid import Grid
    from cdpm_plan.workspace.run import resolve_model

    robot = load_robot(args.robot)
    model = resolve_model(robot, args.model)
    grid = Grid.for_robot(robot, target_points=args.points)
    pts = grid.points(0, grid.size)
    orient = np.zeros((1, 3))
    evaluate.COMPILED = not args.numpy
    evaluate.FUSED = not args.batched
    evaluate_points(robot, model, pts[:500], orient)                      # warm-up (and JIT compilation)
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
    path = "numpy" if args.numpy else "compiled, batched SLP" if args.batched else "compiled, fused SLP"
    print(f"path {path}; robot {robot.name}, model {args.model}, {n} grid points (step {grid.step_m:.4g} m), block {args.block}, "
          f"feasible {n_feas}")
    print(f"wall {best_wall:.3f} s: {n / best_wall:,.0f} points/s ({best_wall / n * 1e6:.1f} us/point)")
    print(f"cpu  {best_cpu:.3f} s: {n / best_cpu:,.0f} points/s ({best_cpu / n * 1e6:.1f} us/point)")
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")


def compile_cost(robot_path: str) -> None:
    """Wall and CPU time of the first evaluate_points call in fresh processes: with an empty numba cache (the JIT
    compiles every kernel), then with the cache just written (machine code loaded from disk)."""
    import subprocess
    import tempfile

    code = ("import time, numpy as np; t0 = time.perf_counter(); c0 = time.process_time()\n"
            "from cdpm_plan.description import load_robot\n"
            "from cdpm_plan.workspace.evaluate import evaluate_points\n"
            "from cdpm_plan.workspace.grid import Grid\n"
            "from cdpm_plan.workspace.run import resolve_model\n"
            f"robot = load_robot({robot_path!r}); model = resolve_model(robot, 'exact')\n"
            "pts = Grid.for_robot(robot, target_points=200).points(0, 200)\n"
            "t1 = time.perf_counter(); c1 = time.process_time()\n"
            "evaluate_points(robot, model, pts, np.zeros((1, 3)))\n"
            "t2 = time.perf_counter(); c2 = time.process_time()\n"
            "evaluate_points(robot, model, pts, np.zeros((1, 3)))\n"
            "t3 = time.perf_counter()\n"
            "print(f'{t2 - t1:.2f} s wall, {c2 - c1:.2f} s CPU (the second call: {t3 - t2:.3f} s; imports and "
            "set-up {t1 - t0:.2f} s)')\n")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "OPENBLAS_NUM_THREADS": "1"}
        for what in ("empty cache (compiles)", "cache written (loads)"):
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                 check=True, cwd=ROOT).stdout.strip()
            print(f"first call, {what}: {out}")
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
