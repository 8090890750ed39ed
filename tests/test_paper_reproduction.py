"""End to end on the bundled files: the paper's simulation and static-pose test, verified by the exact simulator."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.plan import plan
from cdpm_plan.result import PlanOptions

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("robot", ["cogiro_sim", "ipanema_sim"])
def test_paper_simulation_errors(robot):
    r = load_robot(ROOT / "robots" / f"{robot}.yaml")
    s = load_trajectory(ROOT / "trajectories" / "paper_sim.yaml")
    exact = plan(r, s, PlanOptions(cable_model="exact", rate_hz=5.0, verify_every=1))
    assert np.isfinite(exact.err_mm).all()                # every sample verified (and stable, or plan raises)
    assert exact.err_mm.max() < 1e-3                      # < 1e-6 m: the exact model is exact
    paper = plan(r, s, PlanOptions(cable_model="paper", rate_hz=5.0, verify_every=5))
    e = paper.err_mm[np.isfinite(paper.err_mm)]
    # the paper reports about +-6 mm for its model on these robots (Fig. 22)
    assert 1.0 < e.max() < 10.0
    # limits hold at both ends of every cable
    assert exact.tension_platform_N.min() >= r.tension_min_N.min() - 1e-6
    assert exact.tension_anchor_N.max() <= r.tension_max_N.max() + 1e-6


def test_static_poses_on_the_prototype():
    r = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    s = load_trajectory(ROOT / "trajectories" / "paper_static_poses.yaml")
    p = plan(r, s, PlanOptions(cable_model="exact", rate_hz=10.0))
    at = np.searchsorted(p.t_s, p.waypoint_times_s - 1e-9)
    np.testing.assert_allclose(p.pose[at], [w.pose for w in s.waypoints], atol=1e-12)
    assert np.isfinite(p.err_mm[at]).all() and p.err_mm[at].max() < 1e-3
    np.testing.assert_allclose(p.sim_pose[at, :3], p.pose[at, :3], atol=1e-9)
    # winch setpoints follow the lengths
    w = r.cables[0].winch
    np.testing.assert_allclose(p.winch_counts[:, 0], np.rint(p.length_m[:, 0] * w.counts_per_metre()))
