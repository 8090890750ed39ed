"""The workspace of a robot with swivel pulleys: the same checks as with fixed anchors, against the planner's exact
pulley structure (HiGHS on `linear_structure`, whose tension limits at the exit points are exact), the planner's
own solve (`solve_statics`) and the pulley model's tensions recomputed at the reported distribution."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cable import pulley
from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_robot
from cdpm_plan.errors import InfeasiblePlanError
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.simulate import energy_hessian, residual_and_jacobian
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.wrench import euler_rate_matrix, required_wrench
from cdpm_plan.workspace.evaluate import most_robust
from cdpm_plan.workspace.run import resolve_model
from helpers.workspace_lp import lp_feasible, shifted

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
PULLEYS = ROOT / "robots" / "paper_prototype_pulleys.yaml"


@pytest.fixture(scope="module")
def sampled():
    robot = load_robot(PULLEYS)
    rng = np.random.default_rng(3)
    lo, hi = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    poses = np.zeros((60, 6))
    poses[:, :3] = lo + rng.uniform(size=(60, 3)) * (hi - lo)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        margin, resolved, state, gap = most_robust(robot, resolve_model(robot, "exact"), poses)
    return robot, poses, margin, resolved, state, gap


def test_feasibility_and_margin_against_the_planners_structure(sampled):
    robot, poses, margin, resolved, state, _ = sampled
    feasible = infeasible = margins = 0
    for k in range(len(poses)):
        m = margin[k] if resolved[k] else -np.inf
        if abs(m) < 1e-3:
            continue                                   # on the boundary to the tolerance
        tx = state["tx_N"][k] if resolved[k] else None
        assert lp_feasible(robot, poses[k], tx) == (m > 0), (k, m)
        feasible += m > 0
        infeasible += m < 0
        if m > 0.02:
            # the largest margin: limits moved in by m - 0.01 N hold, by m + 0.01 N they do not
            assert lp_feasible(shifted(robot, m - 0.01), poses[k], tx)
            assert not lp_feasible(shifted(robot, m + 0.01), poses[k], tx)
            margins += 1
    assert feasible >= 20 and margins >= 20


def test_the_planner_solves_exactly_the_feasible_points(sampled):
    robot, poses, margin, resolved, _, _ = sampled
    w = required_wrench(robot, poses)
    tested = 0
    for k in range(len(poses)):
        m = margin[k] if resolved[k] else -np.inf
        if abs(m) < 1e-3:
            continue
        if m > 0:
            res = solve_statics(robot, poses[k:k + 1], w[k:k + 1], "exact", "centroid")
            for t in (res.tension_platform_N, res.tension_anchor_N):       # the anchor end: the exit point
                assert np.all(t >= robot.tension_min_N - 1e-6) and np.all(t <= robot.tension_max_N + 1e-6)
        else:
            with pytest.raises(InfeasiblePlanError):
                solve_statics(robot, poses[k:k + 1], w[k:k + 1], "exact", "centroid")
        tested += 1
    assert tested >= 30


def test_reported_distribution_balances_over_the_pulleys_with_its_margin(sampled):
    """At the reported (Tx, Tz, L): the pulley model's own tensions (platform and exit point) give the margin, the
    wrench balances the weight, and the simulator's closure over the wheels (free cable + wrap) vanishes."""
    robot, poses, margin, resolved, state, _ = sampled
    k = np.flatnonzero(resolved)
    geo = cable_geometry(robot, poses[k])
    tx, tz, length = state["tx_N"][k], state["tz_N"][k], state["length_m"][k]
    w, ea = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]
    ps = pulley.tz_and_length(resolve_model(robot, "exact"), tx, geo.span_m, geo.dz_m, w, ea,
                              robot.pulley_radius_m[None, :], robot.pulley_sign[None, :])
    np.testing.assert_allclose(ps.state.tz_N, tz, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ps.state.length_m, length, rtol=1e-12)
    tb, te = np.hypot(tx, tz), np.hypot(tx, ps.tz_exit_N)
    tmin, tmax = robot.tension_min_N, robot.tension_max_N
    exact = np.minimum(np.minimum(tb - tmin, tmax - tb), np.minimum(te - tmin, tmax - te)).min(axis=1)
    np.testing.assert_allclose(margin[k], exact, atol=1e-6)
    bal = cable_wrench(geo, tx, tz) - required_wrench(robot, poses[k])
    assert np.abs(bal[:, :robot.dof]).max() < 1e-6
    closure = residual_and_jacobian(robot, poses[k], tx, tz, length)[0]
    assert np.abs(closure).max() < 1e-8


def test_cli_workspace_of_the_pulley_robot(tmp_path):
    out = tmp_path / "ws"
    res = CliRunner().invoke(cli, ["workspace", str(PULLEYS), "--step", "0.5", "--workers", "1", "-o", str(out)],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "workspace.json").read_text())
    assert summary["counts"]["feasible"] > 0
    assert (out / "workspace.csv").exists() and (out / "workspace.vti").exists()


def _restoring(robot, pose, length):
    """Generalized restoring force diag(I, E^T) (cable wrench - weight) at pose with the unstrained lengths held
    fixed: the forces of the exact catenary over each pulley from its length (``pulley.forces_status``, the inverse
    problem: independent of the Jacobians the stiffness is built from)."""
    geo = cable_geometry(robot, pose[None, :])
    tx, tz, _, status = pulley.forces_status(geo.span_m, geo.dz_m, length[None, :],
                                             robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :],
                                             robot.pulley_radius_m[None, :], robot.pulley_sign[None, :])
    assert np.all(status == 0)
    w = (cable_wrench(geo, tx, tz) - required_wrench(robot, pose[None, :]))[0]
    return np.concatenate([w[:3], euler_rate_matrix(pose[3:6]).T @ w[3:]])


def test_stiffness_over_the_pulleys_against_finite_differences(sampled):
    robot, poses, margin, resolved, state, _ = sampled
    use = np.flatnonzero(resolved & (margin > 0))[:3]
    assert use.size == 3
    k = energy_hessian(robot, poses[use], state["tx_N"][use], state["tz_N"][use], state["length_m"][use])
    for i, p in enumerate(use):
        length = state["length_m"][p]
        assert np.abs(_restoring(robot, poses[p], length)).max() < 1e-6               # an equilibrium
        fd = np.empty((6, 6))
        for j in range(6):
            dp = np.zeros(6)
            dp[j] = 1e-6
            fd[:, j] = -(_restoring(robot, poses[p] + dp, length) - _restoring(robot, poses[p] - dp, length)) / 2e-6
        np.testing.assert_allclose(k[i], fd, atol=2e-6 * np.abs(k[i]).max())
