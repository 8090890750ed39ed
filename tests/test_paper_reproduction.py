"""End to end on the bundled files: the paper's simulation and static-pose test, verified by the exact simulator."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.plan import plan
from cdpm_plan.result import PlanOptions

from helpers import bundled_robot, bundled_trajectory


# The README's table (`make paper`): the paper model's largest positioning error on each simulation robot (mm).
README_PAPER_MAX_MM = {"cogiro_sim": 6.33, "ipanema_sim": 3.21}


def _limits_hold_at_both_ends(p, r) -> None:
    """Every cable's tension within its own [min, max] at the platform end and at the anchor end."""
    lo, hi = np.asarray(r.tension_min_N), np.asarray(r.tension_max_N)
    for end in (p.tension_platform_N, p.tension_anchor_N):
        assert (end.min(axis=0) >= lo - 1e-6).all(), (end.min(axis=0), lo)
        assert (end.max(axis=0) <= hi + 1e-6).all(), (end.max(axis=0), hi)


@pytest.mark.parametrize("robot", ["cogiro_sim", "ipanema_sim"])
def test_paper_simulation_errors(robot):
    """What the README claims, with `make paper`'s settings (the file's rate, every 10th sample verified)."""
    r = bundled_robot(robot)
    s = bundled_trajectory("paper_sim")
    exact = plan(r, s, PlanOptions(cable_model="exact", verify_every=10))
    verified = np.isfinite(exact.err_mm)
    assert verified[::10].all()                                  # every 10th sample verified (and stable)
    assert exact.err_mm[verified].max() < 1e-6                   # mm: the exact model is exact
    paper = plan(r, s, PlanOptions(cable_model="paper", verify_every=10))
    e = paper.err_mm[np.isfinite(paper.err_mm)]
    assert e.max() == pytest.approx(README_PAPER_MAX_MM[robot], rel=0.05)
    for p in (exact, paper):
        _limits_hold_at_both_ends(p, r)


def test_static_poses_on_the_prototype():
    r = bundled_robot("paper_prototype")
    s = bundled_trajectory("paper_static_poses")
    p = plan(r, s, PlanOptions(cable_model="exact", rate_hz=10.0))
    at = np.searchsorted(p.t_s, p.waypoint_times_s - 1e-9)
    np.testing.assert_allclose(p.pose[at], [w.pose for w in s.waypoints], atol=1e-12)
    assert np.isfinite(p.err_mm[at]).all() and p.err_mm[at].max() < 1e-6     # mm
    _limits_hold_at_both_ends(p, r)
    np.testing.assert_allclose(p.sim_pose[at, :3], p.pose[at, :3], atol=1e-9)
    # winch setpoints follow the lengths
    w = r.cables[0].winch
    np.testing.assert_allclose(p.winch_counts[:, 0], np.rint(p.length_m[:, 0] * w.counts_per_metre()))


# The README's pulley table (`make paper`): fixed-anchor lengths on the pulley prototype, winch zeros at the start.
README_PULLEY_MM = {"max": 28.4, "mean": 18.1}


def test_ignoring_the_pulleys_costs_what_the_readme_says():
    from cdpm_plan.statics.simulate import simulate_equilibrium

    s = bundled_trajectory("paper_static_poses")
    with_p = plan(bundled_robot("paper_prototype_pulleys"), s, PlanOptions(cable_model="exact", rate_hz=10.0))
    fixed = plan(bundled_robot("paper_prototype"), s, PlanOptions(cable_model="exact", rate_hz=10.0))
    verified = np.isfinite(with_p.err_mm)
    assert with_p.err_mm[verified].max() < 1e-6                    # mm: exact with the pulleys
    _limits_hold_at_both_ends(with_p, with_p.robot)
    at = np.searchsorted(with_p.t_s, with_p.waypoint_times_s[:10] - 1e-9)
    zeroed = fixed.length_m[at] + (with_p.length_m[0] - fixed.length_m[0])[None, :]
    start = with_p.pose[at] + np.array([0.005, -0.005, 0.005, 0.002, -0.002, 0.002])
    sim = simulate_equilibrium(with_p.robot, zeroed, start, desired_poses=with_p.pose[at])
    assert sim.converged.all() and sim.stable.all()
    assert sim.error_mm.max() == pytest.approx(README_PULLEY_MM["max"], rel=0.05)
    assert sim.error_mm.mean() == pytest.approx(README_PULLEY_MM["mean"], rel=0.05)
