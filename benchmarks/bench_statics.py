"""Throughput of the sag-aware statics: tension distribution + IK (poses/s) and the truth simulator (ms/pose).

Poses: the bundled paper_sim rectangle (z = 1.5 m) sampled densely, as a planner sees a trajectory.
Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_statics.py [n_poses [pulleys]]
(``pulleys``: only the swivel-pulley case, which the full run also ends with)
"""
from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot
from cdpm_plan.errors import InputError
from cdpm_plan.registry import OBJECTIVES
from cdpm_plan.statics.distribution import _project_enumerate, constraints, particular_and_null, project
from cdpm_plan.statics.polygon import edges_centroid, strip_edges
from cdpm_plan.statics.simulate import simulate_equilibrium
from cdpm_plan.statics.structure import linear_structure
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.wrench import required_wrench

ROOT = Path(__file__).resolve().parents[1]


def rectangle_poses(n: int) -> np.ndarray:
    corners = np.array([[5, -3.5], [5, 3.5], [-5, 3.5], [-5, -3.5], [5, -3.5]])
    s = np.linspace(0, 4, n, endpoint=False)
    seg = s.astype(int)
    xy = corners[seg] + (s - seg)[:, None] * (corners[seg + 1] - corners[seg])
    return np.column_stack([xy, np.full(n, 1.5), np.zeros((n, 3))])


def best_of(fun, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    poses = rectangle_poses(n)
    print(f"# statics benchmark, {n} poses, {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print(f"{'robot':<12} {'model':<10} {'objective':<9} {'iter':>4} {'us/pose':>8} {'poses/s':>9} {'max resid':>9}")
    for name in ("cogiro_sim", "ipanema_sim"):
        robot = load_robot(ROOT / "robots" / f"{name}.yaml")
        wr = required_wrench(robot, poses)
        per_model = {}
        for model in ("exact", "paper", "parabolic"):
            for objective in OBJECTIVES.names():
                count = n if objective != "centroid" else n // 10
                try:
                    res = solve_statics(robot, poses[:count], wr[:count], model, objective)
                except InputError:
                    print(f"{name:<12} {model:<10} {objective:<9} (model not available)")
                    break
                el = best_of(lambda: solve_statics(robot, poses[:count], wr[:count], model, objective),
                             1 if count < n else 2)
                per_model[(model, objective)] = el / count
                print(f"{name:<12} {model:<10} {objective:<9} {res.iterations:>4} {el / count * 1e6:>8.1f} "
                      f"{count / el:>9.0f} {res.wrench_residual.max():>9.1e}")
        if ("paper", "smooth") in per_model:
            print(f"{name:<12} exact / paper (smooth): {per_model['exact', 'smooth'] / per_model['paper', 'smooth']:.2f}x")
        # the r = 2 polygon alone, on this robot's paper-model structures: projection of the min-norm point,
        # full polygon + centroid, and the brute-force enumeration they replaced
        m = min(n, 20_000)
        h, off, lo, hi = linear_structure(robot, poses[:m], "paper")
        t0, basis, _ = particular_and_null(h, wr[:m, :robot.dof] - off)
        c, d = constraints(t0, basis, lo, hi)
        q = np.zeros((m, 2))
        t_proj = best_of(lambda: project(c, d, q))
        t_cen = best_of(lambda: edges_centroid(strip_edges(c, d)))
        t_enum = best_of(lambda: _project_enumerate(c, d, q), 1)
        print(f"{name:<12} polygon ({m} poses): min-norm projection {t_proj / m * 1e6:.2f} us/pose, edges + "
              f"centroid {t_cen / m * 1e6:.2f} us/pose, face enumeration (before) {t_enum / m * 1e6:.1f} us/pose")
        # simulator: warm (start at the desired pose with the planned forces) and cold (1 cm off, forces from L)
        m = 2000
        sub = poses[:: max(1, n // m)][:m]
        res = solve_statics(robot, sub, required_wrench(robot, sub), "exact")
        warm = best_of(lambda: simulate_equilibrium(robot, res.length_m, sub, res.tx_N, res.tz_N))
        start = sub + np.r_[0.01, -0.01, 0.01, 0.01, 0.0, -0.01]
        cold = best_of(lambda: simulate_equilibrium(robot, res.length_m, start, desired_poses=sub))
        sim = simulate_equilibrium(robot, res.length_m, start, desired_poses=sub)
        print(f"{name:<12} simulator: warm {warm / len(sub) * 1e3:.4f} ms/pose, from 1 cm off "
              f"{cold / len(sub) * 1e3:.4f} ms/pose ({sim.iterations} Newton iterations), "
              f"max error {sim.error_mm.max():.2e} mm, unstable poses {int((~sim.stable).sum())}/{len(sub)}")

    pulley_case(poses)


def pulley_case(poses: np.ndarray) -> None:
    """The same robots and poses with 40 mm swivel pulleys at every anchor (inlet below), in the same run: exact
    smooth statics with IK (poses/s) with and without pulleys, and the pulley simulator's error on the plan."""
    from dataclasses import replace

    from cdpm_plan.description.robot import Pulley

    n = len(poses)
    print(f"{'robot':<12} {'pulleys':<8} {'iter':>4} {'us/pose':>8} {'poses/s':>9} {'max resid':>9}")
    for name in ("cogiro_sim", "ipanema_sim"):
        robot = load_robot(ROOT / "robots" / f"{name}.yaml")
        with_p = replace(robot, cables=tuple(replace(c, pulley=Pulley(0.04, "below")) for c in robot.cables))
        wr = required_wrench(robot, poses)
        per = {}
        for label, r in (("none", robot), ("40 mm", with_p)):
            res = solve_statics(r, poses, wr, "exact", "smooth")
            el = best_of(lambda: solve_statics(r, poses, wr, "exact", "smooth"), 2)
            per[label] = el
            print(f"{name:<12} {label:<8} {res.iterations:>4} {el / n * 1e6:>8.1f} {n / el:>9.0f} "
                  f"{res.wrench_residual.max():>9.1e}")
        sub = poses[:: max(1, n // 1000)][:1000]
        res = solve_statics(with_p, sub, required_wrench(with_p, sub), "exact")
        start = sub + np.r_[0.005, -0.005, 0.005, 0.002, -0.002, 0.002]
        el = best_of(lambda: simulate_equilibrium(with_p, res.length_m, start, desired_poses=sub), 1)
        sim = simulate_equilibrium(with_p, res.length_m, start, desired_poses=sub)
        print(f"{name:<12} pulleys: throughput {per['none'] / per['40 mm']:.2f} of the fixed anchors'; simulator "
              f"{el / len(sub) * 1e3:.3f} ms/pose, max error {sim.error_mm.max():.2e} mm, "
              f"converged {int(sim.converged.sum())}/{len(sub)}, unstable {int((~sim.stable).sum())}")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[2] == "pulleys":
        pulley_case(rectangle_poses(int(sys.argv[1])))
    else:
        main()
