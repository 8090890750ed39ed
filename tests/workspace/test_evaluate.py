"""The per-point physics: feasibility and margin against an independent LP on the exact sag-aware structure, a
closed form for a point mass on straight cables, K against finite differences of the simulator's restoring
wrench, natural frequencies against a hand-derived case."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.cable import catenary
from cdpm_plan.description import load_robot
from cdpm_plan.description.load import robot_from_document
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.simulate import energy_hessian
from cdpm_plan.statics.wrench import euler_rate_matrix, required_wrench
from cdpm_plan.workspace.evaluate import evaluate_points, most_robust
from cdpm_plan.workspace.run import resolve_model
from helpers.workspace_lp import lp_feasible as _lp_feasible, shifted as _shifted

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["cogiro_sim", "ipanema_sim"])
def test_feasibility_and_margin_against_an_independent_lp(name):
    robot = load_robot(ROOT / "robots" / f"{name}.yaml")
    rng = np.random.default_rng(11)
    lo, hi = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    pts = lo + rng.uniform(size=(80, 3)) * (hi - lo)
    poses = np.zeros((80, 6))
    poses[:, :3] = pts
    margin, resolved, state, gap = most_robust(robot, resolve_model(robot, "exact"), poses)
    checked_feasible = checked_infeasible = checked_margin = 0
    for k in range(80):
        tx = state["tx_N"][k] if resolved[k] else None
        m = margin[k] if resolved[k] else -np.inf
        if abs(m) < 1e-3:
            continue                                   # on the boundary to the tolerance: either answer is right
        feas = _lp_feasible(robot, poses[k], tx)
        assert feas == (m > 0), (k, m)
        checked_feasible += feas
        checked_infeasible += not feas
        tmin = float(robot.tension_min_N.min())
        if resolved[k] and m - 0.01 > -tmin + 0.01:
            # the margin is the largest: limits moved in by m - 0.01 N hold, by m + 0.01 N they do not
            assert _lp_feasible(_shifted(robot, m - 0.01), poses[k], tx)
            assert not _lp_feasible(_shifted(robot, m + 0.01), poses[k], tx)
            checked_margin += 1
    assert checked_feasible >= 10 and checked_infeasible >= 5 and checked_margin >= 20


def _closed_form_point_mass(robot, p):
    """Max-margin of a point mass on 4 straight weightless cables: T = T_p + lam nu (nu the null vector of the
    3 x 4 matrix of unit vectors, by cofactors); the margin min_i min(T_i - tmin, tmax - T_i) is concave and
    piecewise linear in lam, so its maximum is at an intersection of two of its 8 lines."""
    d = robot.anchor_world_m - p[None, :]
    u = (d / np.linalg.norm(d, axis=1)[:, None]).T                       # (3, 4)
    mg = np.array([0.0, 0.0, robot.platform.mass_kg * robot.gravity_mps2])
    nu = np.array([(-1) ** i * np.linalg.det(np.delete(u, i, axis=1)) for i in range(4)])
    tp = np.zeros(4)
    tp[:3] = np.linalg.solve(u[:, :3], mg)
    tmin, tmax = robot.tension_min_N, robot.tension_max_N
    slopes = np.concatenate([nu, -nu])                                    # lines c + s lam
    consts = np.concatenate([tp - tmin, tmax - tp])
    best = -np.inf
    for i in range(8):
        for j in range(i + 1, 8):
            if abs(slopes[i] - slopes[j]) < 1e-14:
                continue
            lam = (consts[j] - consts[i]) / (slopes[i] - slopes[j])
            best = max(best, float(np.min(consts + slopes * lam)))
    return best


def test_point_mass_on_four_straight_cables_against_its_closed_form(point4):
    robot = point4
    xs, ys, zs = np.linspace(-1.9, 1.9, 9), np.linspace(-1.4, 1.4, 7), np.linspace(0.2, 2.8, 8)
    pts = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), -1).reshape(-1, 3)
    res = evaluate_points(robot, resolve_model(robot, "straight"), pts, np.zeros((1, 3)))
    ref = np.array([_closed_form_point_mass(robot, p) for p in pts])
    floor = -robot.tension_max_N.max()
    ok = res.resolved
    assert ok.mean() > 0.8
    np.testing.assert_allclose(res.margin_N[ok], ref[ok], atol=1e-6)
    # unresolved points are those whose best distribution needs a slack cable: far outside
    assert np.all(ref[~ok] < -robot.tension_min_N.min() + 1e-6) or np.all(res.margin_N[~ok] == floor)
    assert np.all(res.feasible == (np.where(ok, ref, -np.inf) >= -1e-6))
    assert 0 < res.feasible.sum() < pts.shape[0]


def _restoring(robot, pose, length):
    """Generalized restoring force Q = diag(I, E^T) (cable wrench - weight) at pose, lengths held fixed: the
    forces from the exact catenary inverse (the truth simulator's cable model)."""
    geo = cable_geometry(robot, pose[None, :])
    tx, tz = catenary.forces(geo.span_m, geo.dz_m, length[None, :], robot.weight_per_length_Npm[None, :],
                             robot.stiffness_N[None, :])
    w = (cable_wrench(geo, tx, tz) - required_wrench(robot, pose[None, :]))[0]
    if robot.dof == 3:
        return w[:3]
    return np.concatenate([w[:3], euler_rate_matrix(pose[3:6]).T @ w[3:]])


@pytest.mark.parametrize("name,orient", [("cogiro_sim", (0.0, 0.0, 0.0)), ("ipanema_sim", (0.05, -0.02, 0.03))])
def test_stiffness_against_finite_differences_of_the_restoring_wrench(name, orient):
    robot = load_robot(ROOT / "robots" / f"{name}.yaml")
    pts = np.array([[0.3, -0.2, 1.5], [-2.0, 1.0, 2.5], [4.0, 2.0, 1.0], [0.0, 0.0, 3.0], [-1.0, -1.0, 2.0],
                    [1.5, 0.5, 2.0]])
    poses = np.zeros((6, 6))
    poses[:, :3], poses[:, 3:] = pts, orient
    margin, resolved, st, _ = most_robust(robot, resolve_model(robot, "exact"), poses)
    use = np.flatnonzero(resolved & (margin > 0))[:3]
    assert use.size == 3
    poses, st = poses[use], {k: v[use] for k, v in st.items()}
    k = energy_hessian(robot, poses, st["tx_N"], st["tz_N"], st["length_m"])
    for i in range(3):
        assert np.abs(_restoring(robot, poses[i], st["length_m"][i])).max() < 1e-6     # an equilibrium
        fd = np.empty((6, 6))
        for j in range(6):
            h = 1e-6
            dp = np.zeros(6)
            dp[j] = h
            fd[:, j] = -(_restoring(robot, poses[i] + dp, st["length_m"][i])
                         - _restoring(robot, poses[i] - dp, st["length_m"][i])) / (2 * h)
        scale = np.abs(k[i]).max()
        np.testing.assert_allclose(k[i], fd, atol=2e-6 * scale)


def test_natural_frequencies_of_a_symmetric_point_mass_against_the_hand_derived_case(point_mass_doc):
    """4 weightless elastic cables from (+-a, +-a, H) to a point mass m at the origin, equal tensions T (the
    max-margin distribution by symmetry). Each cable's stiffness at its end: (EA/L) u u^T along the chord plus the
    geometric T/D (I - u u^T) across it, so K = diag(kxx, kxx, kzz) with
    kxx = 4 (EA/L - T/D) a^2/D^2 + 4 T/D,  kzz = 4 (EA/L - T/D) H^2/D^2 + 4 T/D,  f = sqrt(k/m) / 2 pi."""
    a, height, mass = 1.5, 3.0, 20.0
    doc = point_mass_doc(mass=mass)
    doc["frame"] = {"min": [-a, -a, 0.0], "max": [a, a, height]}
    doc["cables"] = [{"name": f"c{i}", "anchor": [sx * a, sy * a, height], "attachment": [0, 0, 0]}
                     for i, (sx, sy) in enumerate([(1, 1), (-1, 1), (-1, -1), (1, -1)])]
    robot = robot_from_document(doc, "sym4.yaml")
    res = evaluate_points(robot, resolve_model(robot, "straight"), np.zeros((1, 3)), np.zeros((1, 3)))
    d = np.sqrt(2 * a * a + height * height)
    t = mass * 9.81 / (4 * height / d)
    ea = 2.0e9 * 2.0e-6
    length = d / (1 + t / ea)
    kxx = 4 * (ea / length - t / d) * a * a / d ** 2 + 4 * t / d
    kzz = 4 * (ea / length - t / d) * height ** 2 / d ** 2 + 4 * t / d
    assert res.resolved[0] and res.stable[0]
    assert res.tx_N[0] == pytest.approx(np.full(4, t * np.sqrt(2) * a / d), rel=1e-9)
    assert res.kmin_Npm[0] == pytest.approx(min(kxx, kzz), rel=1e-7)
    assert res.f1_hz[0] == pytest.approx(np.sqrt(min(kxx, kzz) / mass) / (2 * np.pi), rel=1e-7)
