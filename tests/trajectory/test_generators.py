"""One test body for every generator: bundled files and random waypoint sets (hypothesis)."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.errors import InfeasiblePlanError
from cdpm_plan.trajectory import generate
from cdpm_plan.trajectory.time_optimal import MARGIN

from helpers.trajectory import assert_trajectory_ok

import os

from helpers import ROOT
MULT = int(os.environ.get("CDPM_HYPOTHESIS_MULT", "1"))
# generator, robot file (toppra's tension limits) or None
CASES = [("quintic", None), ("ruckig", None), ("toppra", None), ("toppra", "cogiro_sim.yaml")]
BUNDLED = {"paper_sim.yaml": "cogiro_sim.yaml", "paper_static_poses.yaml": "paper_prototype.yaml"}


def _check(spec, s):
    # assert_trajectory_ok also checks that no coordinate leaves the range of its two waypoints beyond their
    # tolerances (assert_no_overshoot)
    # toppra's acceleration jumps at its grid points unless jerk limits are given
    smooth = spec.generator != "toppra" or spec.limits.jerk is not None
    assert_trajectory_ok(spec, s, check_jerk=smooth, acc_continuous=smooth)


@pytest.mark.parametrize("generator", ["quintic", "ruckig", "toppra"])
@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled(generator, name):
    spec = load_trajectory(ROOT / "trajectories" / name)
    robot = load_robot(ROOT / "robots" / BUNDLED[name]) if generator == "toppra" else None
    if generator != "quintic":
        spec = dataclasses.replace(spec, generator=generator,
                                   waypoints=tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints))
    for stop in (True, False):
        if generator == "toppra" and name == "paper_sim.yaml" and not stop:
            continue  # the rounded rectangle leaves the feasible workspace: tested in test_toppra
        sp = dataclasses.replace(spec, stop_at_waypoints=stop)
        _check(sp, generate(sp, robot=robot))


_unit = st.floats(-1.0, 1.0, allow_nan=False)
CENTRE = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
HALF = np.array([3.0, 2.0, 1.0, 0.15, 0.15, 0.15])     # inside cogiro_sim's statically feasible workspace


@st.composite
def specs(draw, generator):
    n = draw(st.integers(1, 4))
    poses = [CENTRE + HALF * np.array(draw(st.lists(_unit, min_size=6, max_size=6)))]
    for _ in range(n):
        new = CENTRE + HALF * np.array(draw(st.lists(_unit, min_size=6, max_size=6)))
        # Some axes stay put, as in real paths; at least one moves.
        keep = np.array(draw(st.lists(st.booleans(), min_size=6, max_size=6)))
        new = np.where(keep, poses[-1], new)
        if np.abs(new - poses[-1]).max() < 1e-3:
            new[0] = -poses[-1][0] if abs(poses[-1][0]) > 0.1 else poses[-1][0] + 0.5
        poses.append(new)
    vmax = draw(st.floats(0.2, 1.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    amax = draw(st.floats(0.2, 1.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    jmax = draw(st.floats(1.0, 4.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    dwells = draw(st.lists(st.sampled_from([0.0, 0.0, 0.3]), min_size=n, max_size=n))
    tol_m = draw(st.lists(st.sampled_from([0.0, 0.0, 0.05, 0.3]), min_size=n, max_size=n))
    tol_rad = draw(st.lists(st.sampled_from([0.0, 0.0, 0.02, 0.1]), min_size=n, max_size=n))
    wps = tuple(Waypoint(pose=tuple(p), dwell_s=d, tolerance_m=a, tolerance_rad=b)
                for p, d, a, b in zip(poses[1:], dwells, tol_m, tol_rad))
    return TrajectorySpec(name="h", generator=generator, rate_hz=draw(st.sampled_from([50.0, 100.0, 200.0])),
                          start=tuple(poses[0]), waypoints=wps,
                          limits=Limits(velocity=tuple(vmax), acceleration=tuple(amax), jerk=tuple(jmax)),
                          stop_at_waypoints=draw(st.booleans()), source="h.yaml")


@pytest.mark.parametrize("generator,robot_file", CASES)
def test_random_waypoints(generator, robot_file):
    robot = load_robot(ROOT / "robots" / robot_file) if robot_file else None

    @settings(max_examples=(8 if generator == "toppra" else 25) * MULT, deadline=None,
              suppress_health_check=[HealthCheck.too_slow])
    @given(specs(generator))
    def check(spec):
        try:
            samples = generate(spec, robot=robot)
        except InfeasiblePlanError as err:
            # a random path may leave the workspace (a spline bulges past its waypoints); accept the refusal only
            # when an independent LP confirms that the reported pose cannot be held even at rest (with toppra's margin,
            # MARGIN of each tension range's half-width): a statically feasible path always has a slow enough motion
            assert generator == "toppra", err
            pose = np.array([float(v) for v in re.search(r"pose \[([^\]]*)\]", str(err)).group(1).split(",")])
            assert not _statically_feasible(robot, pose, shrink=MARGIN / 2), f"{err}: but an LP holds it"
            return
        _check(spec, samples)

    check()


def _statically_feasible(robot, pose, shrink: float = 0.0) -> bool:
    """Straight cables within [tension_min, tension_max] (each end moved inward by shrink times the range) can hold
    the platform's weight at pose (scipy linprog)."""
    from scipy.optimize import linprog

    from cdpm_plan.statics.geometry import cable_geometry
    from cdpm_plan.statics.wrench import required_wrench

    geo = cable_geometry(robot, pose[None])
    b = geo.attach_world_m[0]
    u = robot.anchor_world_m - b
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.vstack([u.T, np.cross(geo.arm_world_m[0], u).T])
    lp = linprog(np.zeros(robot.n_cables), A_eq=w, b_eq=required_wrench(robot, pose[None])[0],
                 bounds=list(zip(robot.tension_min_N + shrink * (robot.tension_max_N - robot.tension_min_N),
                                 robot.tension_max_N - shrink * (robot.tension_max_N - robot.tension_min_N))),
                 method="highs")
    return lp.status == 0
