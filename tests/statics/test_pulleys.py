"""Statics and the truth simulator with swivel pulleys at the anchors (issue 15): exact plans close to round-off in
the simulator, R -> 0 is the fixed anchor, the simulator's Jacobian and stiffness, rigid and point-mass robots,
inlets below and above, and the infeasible exit point named by cable and time."""
from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from helpers.paths import ROOT

from cdpm_plan.description import load_robot, robot_from_document
from cdpm_plan.description.load import read_yaml
from cdpm_plan.description.robot import Pulley
from cdpm_plan.errors import InfeasiblePlanError
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.statics.simulate import _reduced, residual_and_jacobian, simulate_equilibrium
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.wrench import required_wrench

PULLEYS = load_robot(ROOT / "robots" / "paper_prototype_pulleys.yaml")
FIXED = load_robot(ROOT / "robots" / "paper_prototype.yaml")
POSES = np.array([[0.0, 0.0, 1.5, 0, 0, 0], [0.22, -0.45, 1.43, 0, 0, 0], [-0.13, 1.42, 0.68, 0, 0, 0],
                  [0.30, 1.26, 2.31, 0, 0, 0], [0.48, -0.85, 0.72, 0, 0, 0], [-1.08, -0.75, 2.54, 0, 0, 0],
                  [0.45, -1.73, 1.71, 0.02, -0.01, 0.03]])
OFFSET = np.array([0.005, -0.005, 0.005, 0.002, -0.002, 0.002])


def _with_pulleys(robot, radius, inlets):
    cables = tuple(replace(c, pulley=None if r == 0 else Pulley(r, inlet))
                   for c, r, inlet in zip(robot.cables, np.broadcast_to(radius, robot.n_cables),
                                          np.broadcast_to(inlets, robot.n_cables)))
    return replace(robot, cables=cables)


def _point_mass_robot():
    doc = copy.deepcopy(read_yaml(ROOT / "robots" / "paper_prototype_pulleys.yaml")[0])
    doc["platform"] = {"type": "point", "mass": 20.0}
    doc["cables"] = doc["cables"][::2]
    for c in doc["cables"]:
        c["attachment"] = [0.0, 0.0, 0.0]
    doc["cables"][1]["pulley"]["inlet"] = "above"
    return robot_from_document(doc, "point.yaml")


def _plan_and_verify(robot, poses, model="exact"):
    # disjoint poses, not a path: the min-norm distribution (the smoother would carry tensions across the jumps)
    res = solve_statics(robot, poses, required_wrench(robot, poses), model, "min-norm")
    start = poses + OFFSET[None, :]
    if robot.platform.type == "point":
        start[:, 3:] = 0.0
    sim = simulate_equilibrium(robot, res.length_m, start, desired_poses=poses)
    return res, sim


@pytest.mark.parametrize("robot", [PULLEYS, _with_pulleys(FIXED, [0.04, 0.06] * 4, ["below", "above"] * 4),
                                   _with_pulleys(FIXED, [0.05, 0.0] * 4, "below"), _point_mass_robot()],
                         ids=["prototype", "mixed-inlets", "some-pulleys", "point-mass"])
def test_exact_plan_is_the_simulators_equilibrium(robot):
    poses = POSES if robot.dof == 6 else np.c_[POSES[:, :3], np.zeros((len(POSES), 3))]
    res, sim = _plan_and_verify(robot, poses)
    assert res.wrench_residual.max() < 1e-7 and res.closure_m.max() < 1e-12
    assert np.all(sim.converged & sim.stable)
    assert sim.error_mm.max() < 1e-6
    # the outputs: wrap in (0, pi), E on its wheel, D = |B - E|, the tension at E within the limits
    r = robot.pulley_radius_m
    geo = cable_geometry(robot, poses)
    has = r > 0
    assert np.all((res.wrap_rad[:, has] > 0) & (res.wrap_rad[:, has] < np.pi))
    np.testing.assert_array_equal(res.wrap_rad[:, ~has], 0.0)
    centre = robot.anchor_world_m[None] - r[None, :, None] * geo.horizontal
    np.testing.assert_allclose(np.linalg.norm(res.exit_m - centre, axis=-1), r[None, :].repeat(len(poses), 0),
                               atol=1e-13)
    np.testing.assert_allclose(res.chord_m, np.linalg.norm(geo.attach_world_m - res.exit_m, axis=-1), rtol=1e-13)
    assert np.all(res.tension_anchor_N >= robot.tension_min_N - 1e-6)
    assert np.all(res.tension_anchor_N <= robot.tension_max_N + 1e-6)


def test_vanishing_pulleys_are_the_fixed_anchors():
    ref = solve_statics(FIXED, POSES, required_wrench(FIXED, POSES), "exact")
    errs = []
    for radius in (1e-3, 1e-5, 1e-7):
        res = solve_statics(_with_pulleys(FIXED, radius, "below"), POSES, required_wrench(FIXED, POSES), "exact")
        errs.append(np.abs(res.length_m - ref.length_m).max())
        np.testing.assert_allclose(res.tx_N, ref.tx_N, atol=5e3 * radius)
    assert errs[2] < 2e-6 and errs[1] < 2e-2 * errs[0] and errs[2] < 2e-2 * errs[1]


@pytest.mark.parametrize("model", ["paper", "parabolic", "straight"])
def test_approximate_models_plan_over_pulleys_within_their_model_error(model):
    res, sim = _plan_and_verify(PULLEYS, POSES, model)
    assert res.wrench_residual.max() < 1e-7
    assert np.all(sim.converged)
    # the same order as without pulleys (the model's own sag error), far below the pulley's own effect (~100 mm)
    _, sim_fixed = _plan_and_verify(FIXED, POSES, model)
    assert sim.error_mm.max() < 3 * sim_fixed.error_mm.max() + 0.5


def test_simulator_jacobian_with_pulleys_against_finite_differences():
    robot = _with_pulleys(FIXED, [0.04, 0.06] * 4, ["below", "above"] * 4)
    p = np.array([[0.2, -0.3, 1.6, 0.05, -0.03, 0.04]])
    rng = np.random.default_rng(1)
    tx, tz = rng.uniform(50, 150, (1, 8)), rng.uniform(30, 100, (1, 8))
    length = cable_geometry(robot, p).chord_m * 1.02
    lf = length - 0.1
    c, b, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, p, tx, tz, length, hanging_m=lf)
    assert c.shape == (1, 8, 3) and jac.shape == (1, 8, 3, 3) and b_mat.shape == (1, 6, 8, 3)
    eps = 1e-6
    for j in range(6):
        dp = np.zeros((1, 6))
        dp[0, j] = eps
        c1, b1, *_ = residual_and_jacobian(robot, p + dp, tx, tz, length, hanging_m=lf)
        c0, b0, *_ = residual_and_jacobian(robot, p - dp, tx, tz, length, hanging_m=lf)
        np.testing.assert_allclose(-(c1 - c0)[0] / (2 * eps), g_mat[0, :, :, j], atol=1e-7)
        np.testing.assert_allclose((b1 - b0)[0] / (2 * eps), wp[0, :, j], atol=1e-5)
    x = [tx, tz, lf]
    for a in range(3):
        for i in range(8):
            h = 1e-4 * max(abs(x[a][0, i]), 1.0)
            xp = [v.copy() for v in x]
            xm = [v.copy() for v in x]
            xp[a][0, i] += h
            xm[a][0, i] -= h
            c1, b1, *_ = residual_and_jacobian(robot, p, xp[0], xp[1], length, hanging_m=xp[2])
            c0, b0, *_ = residual_and_jacobian(robot, p, xm[0], xm[1], length, hanging_m=xm[2])
            np.testing.assert_allclose((b1 - b0)[0] / (2 * h), b_mat[0, :, i, a], atol=1e-7)
            np.testing.assert_allclose((c1 - c0)[0, i] / (2 * h), jac[0, i, :, a], rtol=1e-5, atol=1e-11)


def test_stiffness_with_pulleys_is_symmetric_and_matches_finite_differences():
    """The frictionless pulley keeps the system conservative: the reduced stiffness is a symmetric Hessian, and it
    equals the finite-difference derivative of the generalized force along the equilibrium of the cables."""
    res, sim = _plan_and_verify(PULLEYS, POSES[1:2])
    p = sim.poses
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(PULLEYS, p, sim.tx_N, sim.tz_N, res.length_m)
    _, red = _reduced(jac, g_mat, b_mat, wp, 6)
    # the balance as a function of the pose alone (cables re-solved at each pose), by central differences
    from cdpm_plan.cable import pulley as pl

    def balance(pose):
        geo = cable_geometry(PULLEYS, pose)
        tx, tz, lf, st = pl.forces_status(geo.span_m, geo.dz_m, res.length_m, PULLEYS.weight_per_length_Npm,
                                          PULLEYS.stiffness_N, PULLEYS.pulley_radius_m, PULLEYS.pulley_sign)
        assert np.all(st == 0)
        return residual_and_jacobian(PULLEYS, pose, tx, tz, res.length_m, hanging_m=lf)[1][0]

    fd = np.empty((6, 6))
    for j in range(6):
        dp = np.zeros((1, 6))
        dp[0, j] = 1e-6
        fd[:, j] = (balance(p + dp) - balance(p - dp)) / 2e-6
    np.testing.assert_allclose(red[0], fd, rtol=1e-5, atol=1e-3)
    t = np.eye(6)
    from cdpm_plan.statics.wrench import euler_rate_matrix
    t[3:, 3:] = euler_rate_matrix(p[:, 3:6])[0].T
    hess = -t @ red[0]
    np.testing.assert_allclose(hess, hess.T, rtol=1e-6, atol=1e-6 * np.abs(hess).max())


def test_exit_point_beyond_the_attachment_is_infeasible_naming_cable_and_time():
    robot = _with_pulleys(FIXED, [0.04] * 7 + [0.8], "below")
    poses = POSES[[0, 1, 6]]          # c8's attachment is 1.57 m from its anchor's line at the last one
    with pytest.raises(InfeasiblePlanError) as err:
        solve_statics(robot, poses, required_wrench(robot, poses), "exact", t_s=np.array([0.0, 0.5, 1.0]))
    assert err.value.exit_code == 3
    assert err.value.where["cable"] == "c8" and err.value.where["t_s"] == 1.0
    assert "t = 1 s (sample 2), cable c8: the pulley's exit point would lie beyond the attachment" in str(err.value)


def test_drawn_cable_ends_at_the_exit_point():
    from cdpm_plan.statics.geometry import cable_curves

    res = solve_statics(PULLEYS, POSES, required_wrench(PULLEYS, POSES), "exact", "min-norm")
    pts = cable_curves(PULLEYS, POSES, res.tx_N, res.tz_N, res.length_m, n_points=5)
    np.testing.assert_allclose(pts[:, :, 0], cable_geometry(PULLEYS, POSES).attach_world_m, atol=1e-12)
    np.testing.assert_allclose(pts[:, :, -1], res.exit_m, atol=1e-9)
