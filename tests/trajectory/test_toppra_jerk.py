"""toppra with jerk limits: toppra's time law smoothed by a moving average (trajectory/jerk_time_law.py), checked
and slowed. The jerk is checked here independently of the generator, by finite differences of the output samples'
accelerations (assert_trajectory_ok with check_jerk), on the bundled, random (test_generators) and adversarial
paths; the smoothed law against numerical integration."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import linprog

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.statics.wrench import required_wrench
from cdpm_plan.trajectory import generate
from cdpm_plan.trajectory.jerk_time_law import SmoothedLaw
from cdpm_plan.trajectory.tension import straight_structure

from helpers.trajectory import FAST, assert_trajectory_ok
from helpers.trajectory import vertical_toppra_spec as _vertical


def _jerk(spec, s) -> float:
    return float((np.abs(np.diff(s.acc, axis=0)) * s.rate_hz / np.asarray(spec.limits.jerk)).max())


def test_smoothed_law_is_the_moving_average_of_toppras_law():
    # A toppra-like law: constant s_ddot per cell, s_dot from the grid; 0 -> L at rest at both ends.
    grid = np.linspace(0.0, 2.0, 41)
    sd = np.sqrt(np.clip(np.minimum(grid, 2.0 - grid) * 1.5, 0.0, 0.8))
    t_grid = np.concatenate([[0.0], np.cumsum(2.0 * np.diff(grid) / (sd[:-1] + sd[1:]))])
    law = SmoothedLaw(grid, sd, t_grid, 0.3)
    t = np.linspace(-0.1, law.duration_s + 0.1, 4001)
    sig, d1, d2, d3 = law.at(t)
    # Reference: average of s over [t - w, t] by a fine trapezoid rule of toppra's own s(t).
    tau = np.linspace(-0.5, law.duration_s + 0.5, 400001)
    s_raw = law._raw(tau)[0]
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (s_raw[1:] + s_raw[:-1]) * np.diff(tau))])
    ref = (np.interp(t, tau, cum) - np.interp(t - 0.3, tau, cum)) / 0.3
    np.testing.assert_allclose(sig, ref, atol=1e-6)
    # Derivatives against central differences of sigma.
    h = 1e-5
    for d, order in ((d1, 1), (d2, 2)):
        lower = law.at(t - h)[order - 1]
        upper = law.at(t + h)[order - 1]
        fd = (upper - lower) / (2 * h)
        ok = np.abs(fd - d) <= 1e-3 * (1 + np.abs(d).max())
        assert ok.mean() > 0.99          # except where the next derivative jumps
    assert (np.diff(sig) >= -1e-12).all() and sig[0] == 0.0 and sig[-1] == pytest.approx(2.0, abs=1e-12)
    sdd = law.sdd
    assert np.abs(d3).max() <= (sdd.max() - min(sdd.min(), 0.0)) / 0.3 + 1e-9
    assert d1[[0, -1]] == pytest.approx([0.0, 0.0]) and d2[[0, -1]] == pytest.approx([0.0, 0.0])
    at = law.times_at(np.array([0.0, 0.5, 1.0, 1.5, 2.0]), np.linspace(0.0, law.duration_s, 50))
    np.testing.assert_allclose(law.at(at[1:-1])[0], [0.5, 1.0, 1.5], atol=1e-12)
    assert at[0] == 0.0 and at[-1] == law.duration_s


def test_bundled_rectangle_keeps_its_jerk_limit(root, cogiro):
    spec = load_trajectory(root / "trajectories" / "paper_sim_toppra.yaml")
    s = generate(spec, robot=cogiro)
    assert_trajectory_ok(spec, s, check_jerk=True, acc_continuous=True)
    free = dataclasses.replace(spec, limits=dataclasses.replace(spec.limits, jerk=None))
    f = generate(free, robot=cogiro)
    assert _jerk(spec, f) > 10.0 and _jerk(spec, s) <= 1.0 + 1e-6
    assert f.duration_s <= s.duration_s <= 1.1 * f.duration_s


@pytest.mark.parametrize("case", ["vertical, tensions binding", "sharp blends", "short segments", "yaw zigzag"])
def test_adversarial_paths_keep_the_jerk_limit(case, cogiro):
    robot = None
    jerk = (20.0, 20.0, 20.0, 5.0, 5.0, 5.0)
    if case == "vertical, tensions binding":
        spec = dataclasses.replace(_vertical(FAST), limits=dataclasses.replace(FAST, jerk=(60.0,) * 3 + (20.0,) * 3))
        robot = cogiro
    else:
        limits = Limits(velocity=(1.0, 1.0, 1.0, 0.5, 0.5, 0.5), acceleration=(2.0, 2.0, 2.0, 1.0, 1.0, 1.0),
                        jerk=jerk)
        if case == "sharp blends":     # near-reversals rounded within 2 mm: tight, sharply bent blends
            poses = [(1.0, 0.0, 2.0), (1.0, 0.05, 2.0), (0.0, 0.1, 2.0), (1.0, 0.15, 2.1)]
            wps = [Waypoint(pose=p + (0.0, 0.0, 0.0), tolerance_m=0.002) for p in poses]
        elif case == "short segments":
            x = np.cumsum([0.3, 0.004, 0.003, 0.3, 0.002, 0.2])
            wps = [Waypoint(pose=(float(xi), 0.01 * i, 2.0 + 0.001 * i, 0.0, 0.0, 0.0)) for i, xi in enumerate(x)]
        else:
            yaw = [0.15, -0.15, 0.15, -0.15, 0.0]
            wps = [Waypoint(pose=(0.1 * (i + 1), 0.0, 2.0, 0.0, 0.0, y), tolerance_rad=0.01)
                   for i, y in enumerate(yaw)]
        spec = TrajectorySpec(name="adv", generator="toppra", rate_hz=500.0, start=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0),
                              waypoints=tuple(wps), limits=limits, stop_at_waypoints=False, source="adv.yaml")
    s = generate(spec, robot=robot)
    assert_trajectory_ok(spec, s, check_jerk=True, acc_continuous=True)
    assert _jerk(spec, s) <= 1.0 + 1e-6
    if robot is not None:       # the tensions still hold at every checked sample (linprog, independent)
        w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
        H, off, lo, hi = straight_structure(robot)(s.pose)
        for k in range(0, s.n_samples, 13):
            r = linprog(np.zeros(robot.n_cables), A_eq=H[k], b_eq=w[k] - off[k], bounds=list(zip(lo[k], hi[k])),
                        method="highs")
            assert r.status == 0, (k, s.t_s[k])
