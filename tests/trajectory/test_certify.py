"""Certified tension check (trajectory.certify): its margin is a lower bound of the exact distance inside the
zonotope at every point of a cell (dense exact facets, linprog), near the boundary included; the rows dropped
from toppra are implied; toppra's result does not change; the planner's sag-aware structure end to end."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import linprog

from cdpm_plan.statics.structure import linear_structure
from cdpm_plan.statics.wrench import path_wrench_coefficients, required_wrench
from cdpm_plan.trajectory import certify, generate
from cdpm_plan.trajectory.tension import straight_structure, time_scale_needed, unit_facets

from helpers.trajectory import FAST, assert_trajectory_ok
from helpers.trajectory import vertical_toppra_spec as _vertical


@pytest.fixture(scope="module")
def robot(cogiro):
    return cogiro


def _random_structure(robot, seed: int, kink: bool):
    """A smooth pose-dependent structure around the straight cables' one, with random generators; with kink,
    tx_hi is the minimum of two smooth functions (a kink in s, like a bound switching cable ends)."""
    rng = np.random.default_rng(seed)
    base = straight_structure(robot)
    K = rng.normal(size=(6, 3)) * 2.0
    E = rng.normal(size=(3, 6, robot.n_cables)) * np.array([0.05, 0.05, 0.05, 0.005, 0.005, 0.005])[:, None]
    off_e = rng.normal(size=(3, 6)) * [10.0, 10.0, 10.0, 0.5, 0.5, 0.5]

    def fn(poses):
        H, off, lo, hi = base(poses)
        ph = np.sin(poses @ K)                                                    # (N, 3)
        H = H + np.einsum("pf,fdn->pdn", ph, E)
        off = off + ph @ off_e
        hi = hi * (1.0 + 0.1 * ph[:, :1])
        if kink:
            hi = np.minimum(hi, 900.0 + 300.0 * ph[:, 1:2])
        return H, off, lo, hi

    return fn


def _path(seed: int, n_cell: int, h: float):
    rng = np.random.default_rng(seed)
    q0 = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0]) + rng.uniform(-1, 1, 6) * [2, 2, 0.5, 0.05, 0.05, 0.05]
    d = rng.normal(size=6) * [0.4, 0.4, 0.4, 0.05, 0.05, 0.05]
    e = rng.normal(size=6) * [0.3, 0.3, 0.3, 0.05, 0.05, 0.05]
    q = lambda s: q0 + s[:, None] * d + s[:, None] ** 2 * e                      # noqa: E731
    q1 = lambda s: d + 2.0 * s[:, None] * e                                      # noqa: E731
    q2 = lambda s: np.broadcast_to(2.0 * e, (s.size, 6))                         # noqa: E731
    return np.linspace(0.0, n_cell * h, n_cell + 1), q, q1, q2


def _near_active_motion(robot, fn, s, q, q1, q2, seed: int):
    """Per cell a constant u and x = x_a + 2 u (s - s_i), scaled so that the wrench at the cell's middle lies at a
    time scale between 0.3 and 1.03 times the one that puts it on the zonotope's boundary."""
    rng = np.random.default_rng(seed)
    n_cell = s.size - 1
    h = np.diff(s)
    u0 = rng.normal(size=n_cell) * 2.0
    x_a0 = rng.uniform(0.0, 2.0, n_cell)
    x_a0 = np.maximum(x_a0, -2.0 * u0 * h + 1e-3)                                # keep x_b >= 0
    mid = s[:-1] + 0.5 * h
    a, b, c = path_wrench_coefficients(robot, q(mid), q1(mid), q2(mid))
    H, off, lo, hi = fn(q(mid))
    k2, bad = time_scale_needed(H, off, lo, hi, c, a * u0[:, None] + b * (x_a0 + u0 * h)[:, None])
    assert not bad.any()
    lam = np.where(k2 > 0, 1.0 / np.maximum(k2, 1e-12), 50.0) * rng.uniform(0.3, 1.03, n_cell)
    return u0 * lam, x_a0 * lam, (x_a0 + 2.0 * u0 * h) * lam


def _exact_distance(robot, fn, s, q, q1, q2, u, x):
    """Distance inside the zonotope (negative: outside) of the required wrench at path points s, from the exact
    facets at q(s)."""
    a, b, c = path_wrench_coefficients(robot, q(s), q1(s), q2(s))
    w = a * u[:, None] + b * x[:, None] + c
    normal, bound, centre, ok = unit_facets(*fn(q(s)))
    slack = bound - np.abs(np.einsum("prd,pd->pr", normal, w - centre))
    return np.where(ok, slack, np.inf).min(axis=1), w


@pytest.mark.parametrize("seed,kink,h", [(0, False, 0.02), (1, True, 0.02), (2, True, 0.05), (3, False, 0.005)])
def test_margin_is_a_lower_bound_of_the_exact_distance(robot, seed, kink, h):
    fn = _random_structure(robot, seed, kink)
    s, q, q1, q2 = _path(seed, 60, h)
    gt = certify.grid_tension(robot, fn, q(s), q1(s), q2(s), s)
    u, x_a, x_b = _near_active_motion(robot, fn, s, q, q1, q2, seed)
    margin = certify.cell_margins(gt, u, x_a, x_b)
    theta = np.linspace(0.0, 1.0, 21)
    n_cell = s.size - 1
    cells = np.repeat(np.arange(n_cell), theta.size)
    th = np.tile(theta, n_cell)
    s_d = s[cells] + th * np.diff(s)[cells]
    x_d = x_a[cells] + th * (x_b - x_a)[cells]
    dist, w = _exact_distance(robot, fn, s_d, q, q1, q2, u[cells], x_d)
    true_min = np.minimum.reduceat(dist, np.arange(0, dist.size, theta.size))
    scale = 1e-9 * (1.0 + gt.bound.max())
    assert (margin <= true_min + scale).all()
    # Near-active on both sides: some cells are outside somewhere (never certified), some are certified.
    assert (true_min < 0).any() and (margin > 0).any()
    assert not ((margin > 0) & (true_min < 0)).any()
    # Independent check of certified points with linprog on the tensions.
    cert = np.flatnonzero(margin[cells] > 0)
    for k in cert[:: max(1, cert.size // 15)]:
        H, off, lo, hi = fn(q(s_d[[k]]))
        r = linprog(np.zeros(robot.n_cables), A_eq=H[0], b_eq=w[k] - off[0], bounds=list(zip(lo[0], hi[0])),
                    method="highs")
        assert r.status == 0


def test_far_from_active_cells_are_certified(robot):
    # Slow motion: the wrench is near the static one, well inside; every cell certified (the check is useful).
    fn = straight_structure(robot)
    s, q, q1, q2 = _path(7, 80, 0.02)
    gt = certify.grid_tension(robot, fn, q(s), q1(s), q2(s), s)
    u = np.full(80, 0.05)
    x_a = 0.01 + 2 * u * (s[:-1] - s[0])
    margin = certify.cell_margins(gt, u, x_a, x_a + 2 * u * 0.02)
    assert (margin > 0).all()


def test_dropped_toppra_rows_are_implied(robot):
    fn = _random_structure(robot, 4, True)
    s, q, q1, q2 = _path(4, 40, 0.02)
    gt = certify.grid_tension(robot, fn, q(s), q1(s), q2(s), s)
    v, acc = np.array([3.0, 3.0, 3.0, 1.0, 1.0, 1.0]), np.array([30.0, 30.0, 30.0, 5.0, 5.0, 5.0])
    shrink = 0.995
    rows = certify.toppra_rows(gt, q1(s), q2(s), v, acc, shrink)
    assert rows is not None and rows[0].shape[1] < gt.alpha.shape[1]
    rng = np.random.default_rng(0)
    all_c = np.where(gt.valid, -(gt.gamma - (1 - shrink) * gt.bound), -1.0)
    for i in range(s.size):
        # Random points of the kinematic feasible set at this grid point (rejection sampling in a box).
        xm = np.min((shrink * v / np.abs(q1(s[[i]])[0])) ** 2)
        um = 400.0
        pts = np.column_stack([rng.uniform(-um, um, 4000), rng.uniform(0, xm, 4000)])
        accel = pts[:, :1] * q1(s[[i]])[0] + pts[:, 1:] * q2(s[[i]])[0]
        pts = pts[(np.abs(accel) <= shrink * acc).all(axis=1)]
        assert pts.shape[0] > 10
        val_all = pts[:, :1] * gt.alpha[i] + pts[:, 1:] * gt.beta[i] + all_c[i]          # (P, 2 m)
        val_kept = pts[:, :1] * rows[0][i] + pts[:, 1:] * rows[1][i] + rows[2][i]
        # Points satisfying the kept rows satisfy all of them.
        ok = (val_kept <= 0).all(axis=1)
        assert (val_all[ok] <= 1e-9 * (1 + np.abs(all_c[i][np.isfinite(all_c[i])]).max())).all()


def test_dropping_implied_rows_leaves_toppra_unchanged(robot, monkeypatch):
    spec = _vertical(FAST)
    pruned = generate(spec, robot=robot)
    orig = certify.toppra_rows

    def keep_all(gt, q1, q2, v, a, shrink):
        c = np.where(gt.valid, -(gt.gamma - (1.0 - shrink) * gt.bound), -1.0)
        assert orig(gt, q1, q2, v, a, shrink)[0].shape[1] <= c.shape[1]
        return gt.alpha, gt.beta, c

    import cdpm_plan.trajectory.time_optimal as to
    monkeypatch.setattr(to, "toppra_rows", keep_all)
    full = generate(spec, robot=robot)
    assert full.n_samples == pruned.n_samples
    np.testing.assert_allclose(full.pose, pruned.pose, atol=1e-6)


def test_sag_aware_structure_end_to_end(robot, monkeypatch):
    """The planner's structure (exact catenary): tensions hold at the samples (linprog); on this tension-limited
    move the certificate covers part of the samples and the exact check the rest (near the active limits)."""
    import cdpm_plan.trajectory.time_optimal as to
    checked = []
    orig = to._exact_tension_need

    def spy(*args):
        checked.append(args[-1].size)
        return orig(*args)

    monkeypatch.setattr(to, "_exact_tension_need", spy)
    fn = lambda poses: linear_structure(robot, poses, "exact")                    # noqa: E731
    spec = dataclasses.replace(_vertical(FAST), rate_hz=200.0)
    s = generate(spec, robot=robot, structure_fn=fn)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    assert 0 < checked[-1] < s.n_samples
    w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
    H, off, lo, hi = fn(s.pose)
    for k in np.unique(np.r_[np.arange(0, s.n_samples, 5), np.argmin(s.acc[:, 2])]):
        r = linprog(np.zeros(robot.n_cables), A_eq=H[k], b_eq=w[k] - off[k], bounds=list(zip(lo[k], hi[k])),
                    method="highs")
        assert r.status == 0, k
