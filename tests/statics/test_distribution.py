"""Tension distribution on random affine structures, checked against scipy (HiGHS linprog, SLSQP, Qhull)."""
import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, HalfspaceIntersection

from cdpm_plan.errors import InfeasiblePlanError, InputError
from cdpm_plan.registry import OBJECTIVES
from cdpm_plan.statics.distribution import constraints, distribute, feasible_polygon, polygon_centroid
from helpers.distribution import check_balance_and_limits, moving_case, random_case, slsqp_nearest


def lp_range(h, rhs, lo, hi, i):
    e = np.zeros(h.shape[1])
    e[i] = 1.0
    b = list(zip(lo, hi))
    a = linprog(e, A_eq=h, b_eq=rhs, bounds=b, method="highs")
    z = linprog(-e, A_eq=h, b_eq=rhs, bounds=b, method="highs")
    assert a.status == 0 and z.status == 0
    return a.fun, -z.fun


@pytest.mark.parametrize("dof,n", [(6, 6), (6, 7), (6, 8), (6, 10), (3, 3), (3, 4), (3, 5)])
@pytest.mark.parametrize("objective", OBJECTIVES.names())
def test_balance_and_limits_every_objective(dof, n, objective):
    rng = np.random.default_rng(dof * 100 + n)
    n_s = 40 if n - dof <= 2 else 6
    h, off, w, lo, hi = random_case(rng, n_s, dof, n, spread=0.0 if n == dof else 1.0)
    dist = distribute(h, off, w, lo, hi, objective)
    check_balance_and_limits(h, off, w, lo, hi, dist.tx_N)


def test_polygon_vertices_and_tension_ranges_agree_with_linprog():
    rng = np.random.default_rng(11)
    h, off, w, lo, hi = random_case(rng, 25, 6, 8)
    dist = distribute(h, off, w, lo, hi, "min-norm")
    c, d = constraints(dist.tx0_N, dist.null_basis, lo, hi)
    poly = feasible_polygon(c, d)
    tv = poly.tx_vertices_N(dist)
    for k in range(h.shape[0]):
        cnt = poly.count[k]
        assert cnt >= 3
        for i in range(8):
            t_min, t_max = lp_range(h[k], w[k] - off[k], lo[k], hi[k], i)
            assert tv[k, :cnt, i].min() == pytest.approx(t_min, abs=1e-6)
            assert tv[k, :cnt, i].max() == pytest.approx(t_max, abs=1e-6)
        # every vertex is an LP optimum for some direction: compare the vertex set with Qhull's
        hs = HalfspaceIntersection(np.column_stack([c[k], -d[k]]), poly.vertices[k, :cnt].mean(axis=0))
        hull = ConvexHull(hs.intersections)
        ref = hs.intersections[hull.vertices]
        got = poly.vertices[k, :cnt]
        assert len(ref) == cnt
        dmat = np.linalg.norm(ref[:, None] - got[None], axis=2)
        assert dmat.min(axis=1).max() < 1e-7
        # counter-clockwise order: positive signed area equal to Qhull's area
        x, y = got[:, 0], got[:, 1]
        area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        assert area == pytest.approx(hull.volume, rel=1e-9)


def test_centroid_matches_qhull_triangulation():
    rng = np.random.default_rng(5)
    h, off, w, lo, hi = random_case(rng, 10, 6, 8)
    dist = distribute(h, off, w, lo, hi, "centroid")
    for k in range(10):
        c, d = constraints(dist.tx0_N[k:k + 1], dist.null_basis[k:k + 1], lo[k:k + 1], hi[k:k + 1])
        hs = HalfspaceIntersection(np.column_stack([c[0], -d[0]]), dist.lam[k])   # centroid is interior
        pts = hs.intersections[ConvexHull(hs.intersections).vertices]
        o = pts[0]
        tri_c, tri_a = [], []
        for a, b in zip(pts[1:-1], pts[2:]):
            area = 0.5 * abs((a - o)[0] * (b - o)[1] - (a - o)[1] * (b - o)[0])
            tri_c.append((o + a + b) / 3)
            tri_a.append(area)
        ref = np.average(tri_c, axis=0, weights=tri_a)
        np.testing.assert_allclose(dist.lam[k], ref, atol=1e-8)


@pytest.mark.parametrize("dof,n", [(6, 7), (6, 8), (3, 5), (6, 9)])
def test_min_norm_is_the_least_norm_feasible_point(dof, n):
    rng = np.random.default_rng(n)
    h, off, w, lo, hi = random_case(rng, 8, dof, n)
    dist = distribute(h, off, w, lo, hi, "min-norm")
    for k in range(8):
        ref = slsqp_nearest(h[k], off[k], w[k], lo[k], hi[k], np.zeros(n), start=dist.tx0_N[k])
        assert np.linalg.norm(dist.tx_N[k]) <= np.linalg.norm(ref) + 1e-6
        np.testing.assert_allclose(dist.tx_N[k], ref, atol=1e-4)


@pytest.mark.parametrize("dof,n", [(6, 7), (6, 8), (3, 5)])
def test_smooth_is_the_projection_of_the_previous_solution(dof, n):
    h, off, w, lo, hi = moving_case(60, dof, n)
    dist = distribute(h, off, w, lo, hi, "smooth")
    check_balance_and_limits(h, off, w, lo, hi, dist.tx_N)
    mn = distribute(h, off, w, lo, hi, "min-norm")
    np.testing.assert_allclose(dist.tx_N[0], mn.tx_N[0], atol=1e-9)       # starts from the min-norm solution
    for k in range(1, 60):
        prev = dist.tx_N[k - 1]
        ref = slsqp_nearest(h[k], off[k], w[k], lo[k], hi[k], prev)
        assert np.linalg.norm(dist.tx_N[k] - prev) <= np.linalg.norm(ref - prev) + 1e-6
        np.testing.assert_allclose(dist.tx_N[k], ref, atol=1e-4)


def test_smooth_series_has_no_jumps_and_uses_active_limits():
    """With the feasible set moving continuously, the step between samples shrinks with the sampling step."""
    steps = []
    for n_s in (400, 1600):
        h, off, w, lo, hi = moving_case(n_s, 6, 8)
        tx = distribute(h, off, w, lo, hi, "smooth").tx_N
        check_balance_and_limits(h, off, w, lo, hi, tx)
        steps.append(np.abs(np.diff(tx, axis=0)).max())
        assert np.any(np.isclose(tx, lo, atol=1e-6))        # a lower limit is active somewhere: the test is real
    assert steps[1] < 0.3 * steps[0]                         # Lipschitz: 4x finer sampling, ~4x smaller steps


def test_smooth_continues_from_a_given_start():
    h, off, w, lo, hi = moving_case(200, 6, 8)
    whole = distribute(h, off, w, lo, hi, "smooth").tx_N
    first = distribute(h[:120], off[:120], w[:120], lo[:120], hi[:120], "smooth").tx_N
    rest = distribute(h[120:], off[120:], w[120:], lo[120:], hi[120:], "smooth", tx_start_N=first[-1]).tx_N
    np.testing.assert_allclose(np.vstack([first, rest]), whole, atol=1e-8)


def test_infeasible_sample_is_reported_with_conflicting_cables():
    rng = np.random.default_rng(2)
    h, off, w, lo, hi = random_case(rng, 30, 6, 8)
    w[17] += 1e5 * h[17, :, 3]          # needs cable 3 far above its upper limit
    for objective in OBJECTIVES:
        with pytest.raises(InfeasiblePlanError, match="sample 17.*cable 3 upper"):
            distribute(h, off, w, lo, hi, objective)


def test_singular_structure_and_bad_objective():
    rng = np.random.default_rng(4)
    h, off, w, lo, hi = random_case(rng, 5, 6, 8)
    h[2, 5] = 0.0                        # no cable can produce this wrench component
    w[2, 5] = 1.0
    with pytest.raises(InfeasiblePlanError, match="sample 2"):
        distribute(h, off, w, lo, hi)
    with pytest.raises(InputError, match="objective"):
        distribute(h, off, w, lo, hi, "fastest")


def test_polygon_centroid_of_a_unit_square():
    from cdpm_plan.statics.distribution import Polygon
    sq = Polygon(vertices=np.array([[[0, 0], [2, 0], [2, 1], [0, 1.0]]]), count=np.array([4]))
    np.testing.assert_allclose(polygon_centroid(sq), [[1.0, 0.5]])
