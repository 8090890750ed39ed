"""Wall time of `cdpm calibrate`'s fit: a 30-pose, 8-cable, 34-parameter calibration of the synthetic prototype rig,
and the cost of one analytic Jacobian (implicit function theorem) against finite differences over the simulator.

Run: .venv/bin/python benchmarks/bench_calibrate.py [rounds]  (calibrate() itself limits BLAS to one thread)
"""
from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py)

from cdpm_plan.calibrate import calibrate  # noqa: E402
from cdpm_plan.calibrate import synthetic as S  # noqa: E402
from cdpm_plan.calibrate.parameters import ParameterSet  # noqa: E402
from cdpm_plan.calibrate.residuals import Residuals, Sigmas  # noqa: E402
from cdpm_plan.description import load_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(rounds: int = 3) -> None:
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    truth = S.true_values(robot, seed=1)
    poses, labels = S.rig_poses(robot, 19, seed=2, angle_rad=0.1)             # 11 + 19 = 30 poses
    full, _ = S.measure(robot, truth, poses, sigma_rot_rad=1e-4, labels=labels)
    no_rot = type(full)(full.labels, full.position_m, None, full.length_cmd_m, full.tension_N, full.lines)
    print(f"# bench_calibrate: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}, load average {os.getloadavg()[0]:.1f}")
    print("| data (30 poses, 8 cables, 34 parameters) | residuals | evaluations | wall s (best / median) |")
    print("|---|---:|---:|---:|")
    for name, meas in (("positions, orientations, load cells", full), ("positions, load cells", no_rot)):
        walls = []
        for _ in range(rounds):
            t0 = time.perf_counter()
            cal = calibrate(robot, meas)
            walls.append(time.perf_counter() - t0)
        print(f"| {name} | {cal.n_residuals} | {cal.nfev} | {min(walls):.2f} / {np.median(walls):.2f} |")
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):      # as calibrate() does
        _evaluation_costs(robot, full)


def _evaluation_costs(robot, full) -> None:
    params = ParameterSet(robot, ("anchors", "offsets", "density", "modulus"))
    res = Residuals(robot, full, params, Sigmas())
    theta = np.zeros(len(params))
    res.evaluate(theta)
    n = 5
    t0 = time.perf_counter()
    for k in range(n):
        res._cache = None
        res.evaluate(theta + 1e-9 * k, derivatives=False)
    t_res = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for k in range(n):
        res._cache = None
        res.evaluate(theta + 1e-9 * k, derivatives=True)
    t_jac = (time.perf_counter() - t0) / n - t_res
    t_fd = 2 * len(params) * t_res
    print(f"one evaluation (30 equilibria, warm start): residuals {t_res * 1e3:.1f} ms; analytic Jacobian "
          f"{t_jac * 1e3:.1f} ms more; central differences over the simulator would take {t_fd * 1e3:.0f} ms "
          f"({t_fd / max(t_jac, 1e-9):.0f} x); load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
