"""Certified tension check (trajectory.certify): on certified cells the exact check (dense exact facets, linprog)
never rejects a sample, near the boundary included (hypothesis); the derivative bounds it rests on hold (dense
finite differences); adversarial structures fool the old factor-of-8 certificate (tests/helpers/old_certificate)
but not this one; the rows dropped from toppra are implied; the planner's sag-aware structure end to end."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from cdpm_plan.trajectory.sag_bounds import sag_structure
from cdpm_plan.statics.wrench import path_wrench_coefficients, required_wrench
from cdpm_plan.trajectory import certify, generate
from cdpm_plan.trajectory.tension import (straight_structure, subset_cables, subset_facets, time_scale_needed,
                                          unit_facets)

from helpers.old_certificate import old_cell_margins, old_grid_tension
from helpers.trajectory import FAST, assert_trajectory_ok
from helpers.trajectory import vertical_toppra_spec as _vertical

N_SUB = 16          # dense points per cell (plus both ends)


@pytest.fixture(scope="module")
def robot(cogiro):
    return cogiro


def _cubic_path(seed: int, tilt: float = 0.05):
    """One cubic q(s) = q0 + d s + e s^2 + f s^3 in cogiro's workspace (every cell is one cubic, as toppra's)."""
    rng = np.random.default_rng(seed)
    scale = np.array([1.0, 1.0, 1.0, tilt, tilt, tilt])
    q0 = np.array([0.0, 0.0, 2.5, 0.0, 0.0, 0.0]) + rng.uniform(-1, 1, 6) * [2, 2, 0.5, 0.05, 0.05, 0.05]
    d, e, f = (rng.normal(size=6) * scale * k for k in (1.5, 0.8, 0.5))
    q = lambda s: q0 + s[:, None] * d + s[:, None] ** 2 * e + s[:, None] ** 3 * f                 # noqa: E731
    q1 = lambda s: d + 2.0 * s[:, None] * e + 3.0 * s[:, None] ** 2 * f                           # noqa: E731
    q2 = lambda s: 2.0 * e + 6.0 * s[:, None] * f                                                  # noqa: E731
    q3 = lambda s: np.broadcast_to(6.0 * f, (s.size, 6))                                          # noqa: E731
    return q, q1, q2, q3


def _near_active_law(robot, fn, s, q, q1, q2, seed: int, lo: float = 0.3, hi: float = 1.03):
    """Per cell a constant u and x from x_a to x_b = x_a + 2 u h, scaled so that the wrench at the cell's middle
    lies at a time scale between lo and hi times the one putting it on the zonotope's boundary."""
    rng = np.random.default_rng(seed)
    n_cell = s.size - 1
    h = np.diff(s)
    u0 = rng.normal(size=n_cell) * 2.0
    x_a0 = np.maximum(rng.uniform(0.0, 2.0, n_cell), -2.0 * u0 * h + 1e-3)        # keep x_b >= 0
    mid = s[:-1] + 0.5 * h
    a, b, c = path_wrench_coefficients(robot, q(mid), q1(mid), q2(mid))
    H, off, tlo, thi = fn(q(mid))
    k2, bad = time_scale_needed(H, off, tlo, thi, c, a * u0[:, None] + b * (x_a0 + u0 * h)[:, None])
    if bad.any():
        return None                                                              # the path left the workspace
    lam = np.where(k2 > 0, 1.0 / np.maximum(k2, 1e-12), 50.0) * rng.uniform(lo, hi, n_cell)
    return u0 * lam, x_a0 * lam, (x_a0 + 2.0 * u0 * h) * lam


def _dense(s: np.ndarray, u, x_a, x_b):
    """Dense points of every cell: cell index, path point, s_ddot and s_dot^2 there (K,)."""
    n_cell = s.size - 1
    th = np.tile(np.linspace(0.0, 1.0, N_SUB + 1), n_cell)
    cells = np.repeat(np.arange(n_cell), N_SUB + 1)
    return cells, s[cells] + th * np.diff(s)[cells], u[cells], x_a[cells] + th * (x_b - x_a)[cells]


def _exact_distance(robot, fn, q, q1, q2, s_d, u_d, x_d):
    """The exact check at path points s_d: distance inside the zonotope (negative: outside) and the wrench."""
    a, b, c = path_wrench_coefficients(robot, q(s_d), q1(s_d), q2(s_d))
    w = a * u_d[:, None] + b * x_d[:, None] + c
    normal, bound, centre, ok = unit_facets(*fn(q(s_d)))
    slack = bound - np.abs(np.einsum("prd,pd->pr", normal, w - centre))
    return np.where(ok, slack, np.inf).min(axis=1), w


def _check(robot, fn, s, q, q1, q2, q3, u, x_a, x_b):
    """Margins of the certificate and the exact distance at every dense point; asserts the bound."""
    gt = certify.grid_tension(robot, fn, [q(s), q1(s), q2(s), q3(s)], s)
    cells, s_d, u_d, x_d = _dense(s, u, x_a, x_b)
    dist, w = _exact_distance(robot, fn, q, q1, q2, s_d, u_d, x_d)
    delta = certify.wrench_deviation(gt, u, x_a, x_b, cells, s_d, w)
    margin = certify.cell_margins(gt, u, x_a, x_b, delta)
    true_min = np.minimum.reduceat(dist, np.arange(0, dist.size, N_SUB + 1))
    tol = 1e-9 * (1.0 + np.abs(gt.bound).max())
    certified = margin > tol
    assert (true_min[certified] >= margin[certified] - tol).all()
    return gt, margin, true_min, w, cells, s_d


def test_subset_facets_are_the_cofactor_normals(robot):
    rng = np.random.default_rng(0)
    q = np.array([0, 0, 2, 0, 0, 0.0]) + rng.uniform(-1, 1, (20, 6)) * [3, 2, 0.8, 0.1, 0.1, 0.1]
    H, off, lo, hi = straight_structure(robot)(q)
    unit, bound, centre, ok, nu, val = subset_facets(H, off, lo, hi)
    ref = unit_facets(H, off, lo, hi)
    for x, y in zip((unit, bound, centre, ok), ref):
        np.testing.assert_array_equal(x, y)
    gen = H * (0.5 * (hi - lo))[:, None, :]
    subs = subset_cables(robot.n_cables, robot.dof)
    for p in range(0, 20, 3):
        for k in range(0, subs.shape[0], 5):
            G = gen[p][:, subs[k]]
            cof = np.array([(-1) ** i * np.linalg.det(np.delete(G, i, axis=0)) for i in range(6)])
            np.testing.assert_allclose(np.abs(cof @ nu[p, k]), cof @ cof, rtol=1e-8)       # nu = +-cofactors
            np.testing.assert_allclose(val[p, k], nu[p, k] @ gen[p], rtol=1e-12, atol=1e-9 * np.abs(val[p, k]).max())
    # half-widths over |nu| are the unit facets' bounds (same facets, canonical order)
    hw = np.abs(val).sum(axis=2) / np.linalg.norm(nu, axis=2)
    np.testing.assert_allclose(np.sort(hw, axis=1), np.sort(bound, axis=1), rtol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_path_and_chord_derivative_bounds_hold(robot, seed):
    """Dense finite differences of the straight cables' columns stay within chord_column_bounds per cell."""
    q, q1, q2, q3 = _cubic_path(seed, tilt=0.3)
    s = np.linspace(0.0, 1.0, 21)
    m1, m2 = certify.path_derivative_bounds([q(s), q1(s), q2(s), q3(s)], s)
    H0, H1, H2 = certify.chord_column_bounds(robot, q(s), m1, m2, s)
    fn = straight_structure(robot)
    k = 400
    fine = np.linspace(0.0, 1.0, 20 * k + 1)
    d = fine[1] - fine[0]
    cell = np.minimum((np.arange(fine.size) // k), 19)
    assert (np.abs(q1(fine)) <= m1[cell] * (1 + 1e-12)).all() and (np.abs(q2(fine)) <= m2[cell] + 1e-12).all()
    H = fn(q(fine))[0]                                                            # (K, 6, n)
    dH = np.linalg.norm(np.gradient(H, d, axis=0), axis=1)
    d2H = np.linalg.norm((H[2:] - 2 * H[1:-1] + H[:-2]) / d ** 2, axis=1)
    assert (np.linalg.norm(H, axis=1) <= H0[cell] * (1 + 1e-12)).all()
    assert (dH[1:-1] <= H1[cell[1:-1]] * 1.001).all()
    assert (d2H <= H2[cell[1:-1]] * 1.001).all()
    assert (d2H > 0.05 * H2[cell[1:-1]]).any()                                   # the bound is not vacuous


def test_path_derivative_bounds_hold_for_quintic_pieces():
    """Any polynomial degree per cell (a quintic here): the bounds of |q'| and |q''| hold at dense points."""
    rng = np.random.default_rng(7)
    c = rng.normal(size=(6, 6))                                                  # coefficients of s^0..s^5 per axis
    deriv = lambda s, m: sum(c[k] * (math.factorial(k) / math.factorial(k - m)) * s[:, None] ** (k - m)  # noqa
                             for k in range(m, 6))
    s = np.linspace(0.0, 2.0, 9)
    m1, m2 = certify.path_derivative_bounds([deriv(s, m) for m in range(6)], s)
    fine = np.linspace(0.0, 2.0, 8001)
    cell = np.minimum(np.searchsorted(s, fine, side="right") - 1, 7)
    assert (np.abs(deriv(fine, 1)) <= m1[cell] * (1 + 1e-12)).all()
    assert (np.abs(deriv(fine, 2)) <= m2[cell] * (1 + 1e-12)).all()
    with pytest.raises(ValueError):
        certify.path_derivative_bounds([deriv(s, 0), deriv(s, 1)], s)
    # Piecewise (scipy PPoly, as toppra's path): the higher derivatives jump at the breaks, which are grid points.
    from scipy.interpolate import PPoly
    pp = PPoly(rng.normal(size=(6, 8, 6)), s)
    m1, m2 = certify.path_derivative_bounds([pp(s, m) for m in range(6)], s)
    assert (np.abs(pp(fine, 1)) <= m1[cell] * (1 + 1e-12)).all()
    assert (np.abs(pp(fine, 2)) <= m2[cell] * (1 + 1e-12)).all()


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6), h=st.sampled_from([0.004, 0.01, 0.02, 0.04]),
       tilt=st.sampled_from([0.0, 0.05, 0.2]))
def test_certified_cells_keep_the_limits_at_every_dense_point(cogiro, seed, h, tilt):
    """Straight cables, random cubic paths and laws near the boundary on both sides: wherever the certificate
    certifies a cell, the exact check accepts all its dense points, and the margin bounds their distance."""
    fn = straight_structure(cogiro)
    q, q1, q2, q3 = _cubic_path(seed, tilt)
    s = np.linspace(0.0, 30 * h, 31)
    law = _near_active_law(cogiro, fn, s, q, q1, q2, seed)
    assume(law is not None)
    _check(cogiro, fn, s, q, q1, q2, q3, *law)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6), h=st.sampled_from([0.005, 0.01, 0.02, 0.04]),
       tilt=st.sampled_from([0.0, 0.05, 0.2]))
def test_catenary_certified_cells_keep_the_limits_at_every_dense_point(cogiro, seed, h, tilt):
    """The planner's sag-aware structure (exact catenary), with its derived bounds: a proof (cells.proven), and
    wherever it certifies a cell the exact check accepts all its dense points."""
    fn = sag_structure(cogiro, "exact")
    q, q1, q2, q3 = _cubic_path(seed, tilt)
    s = np.linspace(0.0, 20 * h, 21)
    law = _near_active_law(cogiro, fn, s, q, q1, q2, seed)
    assume(law is not None)
    gt, margin, true_min, *_ = _check(cogiro, fn, s, q, q1, q2, q3, *law)
    assert gt.cells.proven


def test_catenary_certificate_is_useful_near_the_boundary(robot):
    fn = sag_structure(robot, "exact")
    q, q1, q2, q3 = _cubic_path(3)
    s = np.linspace(0.0, 60 * 0.02, 61)
    u, x_a, x_b = _near_active_law(robot, fn, s, q, q1, q2, 3, lo=0.5, hi=1.02)
    gt, margin, true_min, *_ = _check(robot, fn, s, q, q1, q2, q3, u, x_a, x_b)
    assert gt.cells.proven and (true_min < 0).any()
    assert (margin[true_min > 0] > 0).mean() > 0.7


def _bump_path(h: float, n_cell: int, bump_cell: int, height: float):
    """x from -0.2 m at 1 m per unit of s, y = 4.7 m, z = 1.5 m (cogiro: statically feasible up to y = 5.05 m),
    plus on one cell only the bump y += 16 height t^2 (1 - t)^2 (t = (s - s_i) / h): the path is one polynomial
    per cell, the bump invisible at the grid points. Returns s, q (callable) and the grid derivatives (each
    cell's own polynomial's)."""
    s = np.linspace(0.0, n_cell * h, n_cell + 1)
    lo_b = s[bump_cell]

    def q(sv):
        t = np.clip((sv - lo_b) / h, 0.0, 1.0)
        out = np.zeros((sv.size, 6))
        out[:, 0] = -0.2 + sv
        out[:, 1] = 4.7 + 16.0 * height * t * t * (1 - t) ** 2
        out[:, 2] = 1.5
        return out

    derivs = [q(s)] + [np.zeros((s.size, 6)) for _ in range(4)]
    derivs[1][:, 0] = 1.0
    for k, c in ((2, 2.0), (3, -12.0), (4, 24.0)):           # 16 height (t^2 - 2 t^3 + t^4) at t = 0, in s
        derivs[k][bump_cell, 1] = 16.0 * height * c / h ** k
    return s, q, derivs


def test_old_certificate_passes_a_catenary_violation_the_bound_refuses(robot):
    """The exact catenary structure on a path whose one cell bulges past the workspace's edge between two grid
    points (at rest: the static wrench): the old factor-of-8 certificate certifies that cell, the dense exact check
    rejects its middle, and the derived bound refuses it (and certifies the cells away from it)."""
    h, n_cell, bump = 0.02, 20, 10
    s, q, derivs = _bump_path(h, n_cell, bump, 0.5)
    fn = sag_structure(robot, "exact")
    u = np.zeros(n_cell)
    x = np.zeros(n_cell)
    cells, s_d, u_d, x_d = _dense(s, u, x, x)
    zero = lambda sv: np.zeros((sv.size, 6))                                                       # noqa: E731
    dist, w = _exact_distance(robot, fn, q, zero, zero, s_d, u_d, x_d)
    assert np.unique(cells[dist < 0]).tolist() == [bump]
    old = old_cell_margins(old_grid_tension(robot, fn, derivs, s), u, x, x)
    assert old[bump] > 0                                      # the old certificate passes the violating cell
    gt = certify.grid_tension(robot, fn, derivs, s)
    delta = certify.wrench_deviation(gt, u, x, x, cells, s_d, w)
    margin = certify.cell_margins(gt, u, x, x, delta)
    assert gt.cells.proven and not margin[bump] > 0
    assert (margin[np.abs(np.arange(n_cell) - bump) > 1] > 0).all()


@pytest.mark.parametrize("seed,h", [(0, 0.01), (3, 0.02), (5, 0.005)])
def test_the_certificate_is_useful_near_the_boundary(robot, seed, h):
    # Laws near the boundary on both sides: some cells leave the zonotope (never certified), most others are.
    fn = straight_structure(robot)
    q, q1, q2, q3 = _cubic_path(seed)
    s = np.linspace(0.0, 60 * h, 61)
    u, x_a, x_b = _near_active_law(robot, fn, s, q, q1, q2, seed, lo=0.5, hi=1.02)
    gt, margin, true_min, w, cells, s_d = _check(robot, fn, s, q, q1, q2, q3, u, x_a, x_b)
    assert (true_min < 0).any()
    inside = true_min > 0
    assert (margin[inside] > 0).mean() > 0.7
    # linprog on the tensions at some certified dense points (independent of the facets)
    H, off, lo, hi = fn(q(s_d))
    cert = np.flatnonzero(margin[cells] > 0)
    for k in cert[:: max(1, cert.size // 12)]:
        r = linprog(np.zeros(robot.n_cables), A_eq=H[k], b_eq=w[k] - off[k], bounds=list(zip(lo[k], hi[k])),
                    method="highs")
        assert r.status == 0


def _dip_structure(robot, z0: float, sigma: float, depth: float, declare: bool):
    """Columns fixed (the straight cables' at a reference pose), tension_max dipping by the fraction depth in a
    Gaussian of width sigma (m) around height z0: a feature narrower than a cell. declare: with its exact
    column_curvature (|hi''| <= hi depth (z'^2 |dip''| + |z''| |dip'|))."""
    H0 = straight_structure(robot)(np.array([[0.0, 0.0, 2.5, 0.0, 0.0, 0.0]]))[0][0]
    tmin, tmax = robot.tension_min_N, robot.tension_max_N

    def fn(poses):
        n = poses.shape[0]
        dip = np.exp(-0.5 * ((poses[:, 2] - z0) / sigma) ** 2)
        hi = tmax[None, :] * (1.0 - depth * dip)[:, None]
        return np.broadcast_to(H0, (n,) + H0.shape).copy(), np.zeros((n, 6)), np.broadcast_to(tmin, hi.shape).copy(), hi

    def column_curvature(derivs, s, lo, hi):
        q = derivs[0]
        m1, m2 = certify.path_derivative_bounds(derivs, s)
        # |dip'| and |dip''| on the cell: their values at the cell's nearest height to z0 where both decrease
        # with the distance (x = distance / sigma > sqrt 3), else their maxima e^-1/2 / sigma and 1 / sigma^2.
        z_lo = np.minimum(q[:-1, 2], q[1:, 2]) - np.diff(s) * m1[:, 2]
        z_hi = np.maximum(q[:-1, 2], q[1:, 2]) + np.diff(s) * m1[:, 2]
        x = np.maximum(np.maximum(z_lo - z0, z0 - z_hi), 0.0) / sigma
        far = x > np.sqrt(3.0)
        d1 = np.where(far, x * np.exp(-0.5 * x * x), np.exp(-0.5)) / sigma
        d2 = np.where(far, (x * x - 1.0) * np.exp(-0.5 * x * x), 1.0) / sigma ** 2
        hi2 = tmax[None, :] * depth * (m1[:, 2:3] ** 2 * d2[:, None] + m2[:, 2:3] * d1[:, None])
        col = np.linalg.norm(H0, axis=0)[None, :]
        return 0.5 * hi2 * col, (0.5 * hi2 * col).sum(axis=1)

    if declare:
        fn.column_curvature = column_curvature
    return fn


def _vertical_line(z_start: float, rate: float):
    q = lambda s: np.column_stack([np.zeros((s.size, 2)), z_start + rate * s, np.zeros((s.size, 3))])  # noqa: E731
    q1 = lambda s: np.broadcast_to([0, 0, rate, 0, 0, 0.0], (s.size, 6)).astype(float)               # noqa: E731
    q2 = lambda s: np.zeros((s.size, 6))                                                              # noqa: E731
    return q, q1, q2, q2


def test_old_certificate_passes_a_violation_the_new_one_refuses(robot):
    """A tension limit dipping between two grid points: invisible to the grid's second differences, so the old
    factor-of-8 certificate certifies the cell while its middle violates the limits; the bound refuses it."""
    h, n_cell = 0.02, 20
    s = np.linspace(0.0, n_cell * h, n_cell + 1)
    q, q1, q2, q3 = _vertical_line(2.0, 1.0)
    z0 = 2.0 + 10.5 * h                                       # the middle of cell 10
    u = np.zeros(n_cell)
    x = np.full(n_cell, 0.05)
    fn_old = _dip_structure(robot, z0, 0.1 * h, 0.98, declare=False)
    cells, s_d, u_d, x_d = _dense(s, u, x, x)
    dist, w = _exact_distance(robot, fn_old, q, q1, q2, s_d, u_d, x_d)
    violating = np.unique(cells[dist < 0])
    assert violating.tolist() == [10]
    old = old_cell_margins(old_grid_tension(robot, fn_old, [q(s), q1(s), q2(s), q3(s)], s), u, x, x)
    assert old[10] > 0                                        # the old certificate passes the violating cell
    fn = _dip_structure(robot, z0, 0.1 * h, 0.98, declare=True)
    gt, margin, true_min, *_ = _check(robot, fn, s, q, q1, q2, q3, u, x, x)
    assert not margin[10] > 0 and gt.cells.proven
    assert (margin[np.abs(np.arange(n_cell) - 10) > 2] > 0).all()       # far from the dip, certified


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(where=st.floats(0.0, 1.0), width=st.floats(0.02, 3.0), depth=st.floats(0.5, 0.99),
       speed=st.floats(0.2, 2.0), load=st.floats(0.0, 1.0))
def test_dips_between_grid_points_are_never_certified_when_they_violate(robot, where, width, depth, speed, load):
    h, n_cell = 0.02, 12
    s = np.linspace(0.0, n_cell * h, n_cell + 1)
    q, q1, q2, q3 = _vertical_line(2.0, speed)
    fn = _dip_structure(robot, 2.0 + speed * (5 + where) * h, width * speed * h, depth, declare=True)
    u = np.full(n_cell, -load * 4.0)
    x_a = 1.0 + np.concatenate([[0.0], np.cumsum(2.0 * u * h)])[:-1]
    _check(robot, fn, s, q, q1, q2, q3, u, x_a, x_a + 2.0 * u * h)


def test_a_structure_without_derivative_bounds_is_marked_unproven(robot):
    fn = _dip_structure(robot, 2.0, 0.01, 0.5, declare=False)
    q, q1, q2, q3 = _vertical_line(2.0, 1.0)
    s = np.linspace(0.0, 0.2, 11)
    derivs = [q(s), q1(s), q2(s), q3(s)]
    assert not certify.grid_tension(robot, fn, derivs, s).cells.proven
    assert certify.grid_tension(robot, straight_structure(robot), derivs, s).cells.proven


def test_dropped_toppra_rows_are_implied(robot):
    fn = straight_structure(robot)
    q, q1, q2, q3 = _cubic_path(4)
    s = np.linspace(0.0, 0.8, 41)
    gt = certify.grid_tension(robot, fn, [q(s), q1(s), q2(s), q3(s)], s)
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


def _count_exact(monkeypatch):
    import cdpm_plan.trajectory.time_optimal as to
    checked = []
    orig = to._exact_tension_need

    def spy(*args):
        checked.append(args[-1].size)
        return orig(*args)

    monkeypatch.setattr(to, "_exact_tension_need", spy)
    return checked


def test_straight_cables_tension_limited_move_is_certified_almost_everywhere(robot, monkeypatch):
    """The tests' vertical move, where the tension limits bind: the bound certifies all but a few samples, and
    the tensions hold at the samples (linprog)."""
    checked = _count_exact(monkeypatch)
    spec = dataclasses.replace(_vertical(FAST), rate_hz=500.0)
    s = generate(spec, robot=robot)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    assert sum(checked) < 0.1 * s.n_samples
    fn = straight_structure(robot)
    w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
    H, off, lo, hi = fn(s.pose)
    for k in np.unique(np.r_[np.arange(0, s.n_samples, 7), np.argmin(s.acc[:, 2])]):
        r = linprog(np.zeros(robot.n_cables), A_eq=H[k], b_eq=w[k] - off[k], bounds=list(zip(lo[k], hi[k])),
                    method="highs")
        assert r.status == 0, k


def test_sag_aware_structure_end_to_end(robot, monkeypatch):
    """The planner's structure (exact catenary, with its derived bounds): every piece's certificate is a proof,
    tensions hold at the samples (linprog); the certificate covers most samples and the exact check the rest."""
    import cdpm_plan.trajectory.time_optimal as to
    checked = _count_exact(monkeypatch)
    proven = []
    orig = to.grid_tensions

    def spy(*args, **kwargs):
        gts = orig(*args, **kwargs)
        proven.extend(gt.cells.proven for gt in gts)
        return gts

    monkeypatch.setattr(to, "grid_tensions", spy)
    fn = sag_structure(robot, "exact")
    spec = dataclasses.replace(_vertical(FAST), rate_hz=200.0)
    s = generate(spec, robot=robot, structure_fn=fn)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    assert proven and all(proven)
    assert sum(checked) < 0.1 * s.n_samples
    w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
    H, off, lo, hi = fn(s.pose)
    for k in np.unique(np.r_[np.arange(0, s.n_samples, 5), np.argmin(s.acc[:, 2])]):
        r = linprog(np.zeros(robot.n_cables), A_eq=H[k], b_eq=w[k] - off[k], bounds=list(zip(lo[k], hi[k])),
                    method="highs")
        assert r.status == 0, k
