"""Near the walls of the frame: the taut branch only (against the independent LP and the model's own tensions), no
numpy warnings on a whole block, and a bounded, recorded stop for the points that converge slowly."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from cdpm_plan.cable import catenary
from cdpm_plan.description import load_robot
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.workspace import evaluate
from cdpm_plan.workspace.evaluate import MAX_ITERATIONS, evaluate_points, most_robust
from cdpm_plan.workspace.grid import Grid
from cdpm_plan.workspace.run import resolve_model

from helpers.workspace_lp import lp_feasible as _lp_feasible

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]

# grid points of cogiro_sim at its x walls (20,910-point grid) that the previous iteration reported feasible with
# margins of 60-250 N on the other branch of the catenary (cables of 300-1000 m hanging below the platform at
# Tx < 1 N); the planner's independent LP finds no distribution for them
WALL_POINTS = np.array([[7.34, 3.1195, 3.0], [7.34, -0.9175, 3.734], [-7.34, -4.9545, 0.064],
                        [-7.34, 2.3855, 1.899], [7.34, -3.8535, 0.064], [-7.34, -2.0185, 4.101],
                        [-0.367, -5.3215, 0.064], [7.34, -5.3215, 0.798]])


@pytest.fixture(scope="module")
def cogiro():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    return robot, resolve_model(robot, "exact")


def _poses(pts):
    poses = np.zeros((len(pts), 6))
    poses[:, :3] = pts
    return poses


def test_wall_points_on_the_deep_sag_branch_are_not_feasible(cogiro):
    robot, model = cogiro
    poses = _poses(WALL_POINTS)
    margin, resolved, _, _ = most_robust(robot, model, poses)
    for k in range(len(poses)):
        assert not _lp_feasible(robot, poses[k], None), k            # the independent check first
        assert not (resolved[k] and margin[k] >= -1e-6), (k, margin[k])


def test_every_resolved_distribution_is_on_the_taut_branch(cogiro):
    """dT/dTx > 0 at both ends of every cable, by central differences of the exact catenary (not the workspace's
    own gradients), on a slab of grid points along a wall and the floor."""
    robot, model = cogiro
    grid = Grid.for_robot(robot, target_points=20000)
    pts = grid.points(0, grid.size)
    near = pts[(np.abs(pts[:, 0]) > 6.9) | (pts[:, 2] < 0.5)][::3]
    poses = _poses(near)
    margin, resolved, state, _ = most_robust(robot, model, poses)
    k = np.flatnonzero(resolved)
    assert k.size > 100
    geo = cable_geometry(robot, poses[k])
    w, ea = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]

    def tensions(tx):
        st = catenary.tz_and_length(tx, geo.span_m, geo.dz_m, w, ea)
        return np.hypot(tx, st.tz_N), np.hypot(tx, st.tz_N + w * st.length_m)

    tx = state["tx_N"][k]
    d = 1e-6 * tx
    (bp, ap), (bm, am) = tensions(tx + d), tensions(tx - d)
    assert np.all(bp > bm) and np.all(ap > am)


def test_a_whole_block_emits_no_numpy_warning(cogiro):
    """The first 8,192-point block of cogiro_sim's default-size grid passes through cables in deep sag (Tz ~ 1e164 N)
    while iterating: no overflow may surface (it did from the tension gradients and the LP's step norm)."""
    robot, model = cogiro
    grid = Grid.for_robot(robot, target_points=20000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = evaluate_points(robot, model, grid.points(0, 8192), np.zeros((1, 3)))
    assert np.all(np.isfinite(res.margin_N)) and np.all(np.isfinite(res.kmin_Npm))


def test_slow_points_stop_by_the_stated_rules_with_a_recorded_gap(cogiro, monkeypatch):
    """The stop rules near the walls: at most MAX_ITERATIONS model evaluations; a balanced taut point whose margin
    has not risen for STALL iterations stops; a point still off the taut branch after TAUT_BY iterations is given
    up; a point that has not converged reports its best exactly balanced taut distribution (a lower bound of the
    margin) with its optimality gap, or is unresolved."""
    robot, model = cogiro
    trace: list = []
    monkeypatch.setattr(evaluate, "_TRACE", trace)
    grid = Grid.for_robot(robot, target_points=20000)
    poses = _poses(grid.points(0, 4096))
    margin, resolved, state, gap = most_robust(robot, model, poses)
    assert max(t[0] for t in trace) <= MAX_ITERATIONS - 1
    history: dict[int, list] = {}
    for it, run, res, _, m, _, taut in trace:
        for j, p in enumerate(run):
            history.setdefault(int(p), []).append((it, res[j], m[j], taut[j]))
    for p, hist in history.items():
        its = [h[0] for h in hist]
        assert not any(it >= evaluate.TAUT_BY and not taut for it, _, _, taut in hist[:-1]), p
        # no run of STALL + 1 balanced taut iterations without a rise of the margin
        flat = 0
        for (_, _, m0, _), (_, res, m1, taut) in zip(hist, hist[1:]):
            flat = flat + 1 if (m1 <= m0 + evaluate.MARGIN_TOL_N and res <= evaluate.WRENCH_TOL and taut) else 0
            assert flat <= evaluate.STALL + 1, (p, its)
    assert resolved.sum() > 3000
    # resolved points balance exactly and their margin is the exact one of their distribution
    k = np.flatnonzero(resolved)
    geo = cable_geometry(robot, poses[k])
    st = catenary.tz_and_length(state["tx_N"][k], geo.span_m, geo.dz_m, robot.weight_per_length_Npm[None, :],
                                robot.stiffness_N[None, :])
    tb = np.hypot(state["tx_N"][k], st.tz_N)
    ta = np.hypot(state["tx_N"][k], st.tz_N + robot.weight_per_length_Npm[None, :] * st.length_m)
    tmin, tmax = robot.tension_min_N, robot.tension_max_N
    exact = np.minimum(np.minimum(tb - tmin, tmax - tb), np.minimum(ta - tmin, tmax - ta)).min(axis=1)
    np.testing.assert_allclose(margin[k], exact, atol=1e-6)
    assert np.all(gap[k] >= 0)
