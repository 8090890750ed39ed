"""Issue 17's goal figures on synthetic prototype rigs, over several rigs: held-out positioning error before and
after, anchors and offsets against the truth, density and EA, wall time of the fit; for Table 2's poses (+ home + 19
random) and for D-optimal poses (calibrate/design.py), with and without orientation measurements.

Every rig: the prototype with anchors moved by up to 15 mm per axis, offsets up to 20 mm, density +8 %, EA -15 %
(synthetic.true_values, seed = rig); tracker 0.05 mm (0.1 mrad when the orientation is measured), load cells 1 N;
10 random poses held out (frame shrunk by 0.5 m, angles up to 0.1 rad).

Run: .venv/bin/python benchmarks/calibration_goals.py [rigs] [candidates]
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
from cdpm_plan.calibrate.design import candidate_poses, d_optimal, pose_jacobians  # noqa: E402
from cdpm_plan.calibrate.fit import holdout_rows  # noqa: E402
from cdpm_plan.calibrate.identify import standard_errors  # noqa: E402
from cdpm_plan.description import load_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def with_holdout(poses: np.ndarray, held: np.ndarray) -> np.ndarray:
    """The fit poses and the held-out ones interleaved where calibrate(holdout=len(held)) takes them out."""
    n = len(poses) + len(held)
    mask = np.zeros(n, bool)
    mask[holdout_rows(n, len(held))] = True
    out = np.zeros((n, 6))
    out[mask], out[~mask] = held, poses
    return out


def run(robot, name: str, poses: np.ndarray, held: np.ndarray, rigs: int, rotation: bool, load_cells: bool) -> str:
    allp = with_holdout(poses, held)
    rows = []
    for rig in range(rigs):
        truth = S.true_values(robot, seed=1 + rig)
        meas, _ = S.measure(robot, truth, allp, sigma_rot_rad=1e-4 if rotation else None,
                            sigma_force_N=1.0 if load_cells else None, seed=3 + rig)
        cal = calibrate(robot, meas, holdout=len(held))
        err = cal.value - cal.params.physical(cal.params.theta_of(truth))
        true = cal.params.physical(cal.params.theta_of(truth))
        k = robot.n_cables
        rows.append((cal.holdout_before.stats()["position_mm"]["max"], cal.holdout_after.stats()["position_mm"]["max"],
                     np.abs(err[:3 * k]).max() * 1e3, np.abs(err[3 * k:4 * k]).max() * 1e3,
                     100 * np.abs(err[4 * k:] / true[4 * k:]).max(), len(cal.ident.held), cal.wall_s))
    r = np.array(rows)
    inside = int(np.sum((r[:, 2] <= 1.0) & (r[:, 3] <= 1.0)))
    return (f"| {name} | {len(poses)} | {r[:, 0].min():.1f}–{r[:, 0].max():.1f} → {r[:, 1].max():.3f} | "
            f"{np.median(r[:, 2]):.2f} / {r[:, 2].max():.2f} | {np.median(r[:, 3]):.2f} / {r[:, 3].max():.2f} | "
            f"{inside}/{rigs} | {r[:, 4].max():.2f} | {int(r[:, 5].max())} | {np.median(r[:, 6]):.2f} / "
            f"{r[:, 6].max():.2f} |")


def main(rigs: int = 10, n_candidates: int = 600) -> None:
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    print(f"# calibration_goals: {cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}, load average {os.getloadavg()[0]:.1f}, {rigs} rigs")
    base, _ = S.rig_poses(robot, 29, seed=2, angle_rad=0.1)
    held = base[holdout_rows(40, 10)]
    base = base[np.setdiff1d(np.arange(40), holdout_rows(40, 10))]     # Table 2, home, 19 random: as the tests
    t0 = time.perf_counter()
    cand = candidate_poses(robot, n_candidates, seed=11)
    jac = pose_jacobians(robot, cand)
    t1 = time.perf_counter()
    designs = {n: d_optimal(jac, n) for n in (30, 60)}
    t2 = time.perf_counter()
    print(f"design: {n_candidates} candidates and their Jacobians {t1 - t0:.1f} s, two greedy D-optimal choices "
          f"{t2 - t1:.1f} s")
    for n, ch in designs.items():
        se = standard_errors(jac[ch].reshape(-1, jac.shape[-1])) * 10.0
        print(f"  D-optimal {n}: predicted standard errors anchors <= {se[:24].max():.2f} mm, offsets <= "
              f"{se[24:32].max():.2f} mm")
    print("| poses | fitted | held-out max error nominal → calibrated (mm) | anchors err median / worst (mm) | "
          "offsets err median / worst (mm) | rigs with both ≤ 1 mm | density, EA worst (%) | held | fit s "
          "median / max |")
    print("|---|---:|---|---|---|---:|---:|---:|---|")
    cases = [("Table 2 + home + random: positions, orientation, load cells", base, True, True),
             ("Table 2 + home + random: positions, load cells", base, False, True),
             ("Table 2 + home + random: positions only", base, False, False),
             ("D-optimal 30: positions, load cells", cand[designs[30]], False, True),
             ("D-optimal 60: positions, load cells", cand[designs[60]], False, True)]
    for name, poses, rot, lc in cases:
        print(run(robot, name, poses, held, rigs, rot, lc), flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
