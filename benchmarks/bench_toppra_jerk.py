"""toppra with jerk limits (moving-average time law, trajectory/jerk_time_law.py) against toppra without them and
against ruckig: durations, peak jerk by finite differences of the output accelerations (relative to the file's
limit, worst axis), and generation wall time. Prints one row per case.

    python benchmarks/bench_toppra_jerk.py
"""
from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.trajectory import generate

ROOT = Path(__file__).resolve().parents[1]


def _peak_jerk(spec, s) -> float:
    j = np.abs(np.diff(s.acc, axis=0)) * s.rate_hz
    return float((j / np.asarray(spec.limits.jerk)).max())


def _run(spec, robot):
    t0 = time.perf_counter()
    s = generate(spec, robot=robot)
    return s, time.perf_counter() - t0


def main() -> None:
    cases = [("paper_sim (stops)", "paper_sim_toppra.yaml", "cogiro_sim.yaml", {}),
             ("paper_sim rounded 0.25 m", "paper_sim_rounded.yaml", "cogiro_sim.yaml", {}),
             ("paper_static_poses", "paper_static_poses.yaml", "paper_prototype.yaml", {"generator": "toppra"})]
    jerk = (2.0, 2.0, 2.0, 1.0, 1.0, 1.0)
    print(f"load average {os.getloadavg()[0]:.1f}")
    print("| path | ruckig s | toppra s | toppra + jerk s | peak jerk / limit: toppra | toppra + jerk | "
          "wall s: toppra | toppra + jerk |")
    print("|---|---|---|---|---|---|---|---|")
    for label, traj, robot_file, change in cases:
        spec = load_trajectory(ROOT / "trajectories" / traj)
        robot = load_robot(ROOT / "robots" / robot_file)
        spec = dataclasses.replace(spec, **change,
                                   waypoints=tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints),
                                   limits=dataclasses.replace(spec.limits, jerk=jerk))
        free = dataclasses.replace(spec, limits=dataclasses.replace(spec.limits, jerk=None))
        s_free, w_free = _run(free, robot)
        s_jerk, w_jerk = _run(spec, robot)
        r = generate(dataclasses.replace(spec, generator="ruckig"))
        print(f"| {label} | {r.duration_s:.2f} | {s_free.duration_s:.2f} | {s_jerk.duration_s:.2f} | "
              f"{_peak_jerk(spec, s_free):.0f} | {_peak_jerk(spec, s_jerk):.3f} | {w_free:.2f} | {w_jerk:.2f} |")


if __name__ == "__main__":
    main()
