"""Edge-by-edge feasible polygons (strip and generic forms), their projections and centroids, checked against
Qhull (scipy.spatial), SLSQP, the brute-force face enumeration and the KKT conditions."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull, HalfspaceIntersection

from cdpm_plan.statics.distribution import (_feasible_polygon_enumerate, _project_enumerate, _verify,
                                            feasible_polygon, project)
from cdpm_plan.statics.polygon import edges_centroid, polygon_edges, strip_edges
from helpers.distribution import slsqp_project


def strips(rng, n_s, n=8, parallel=False, coincide=False):
    """Paired constraints lo_i <= n_i . lam <= hi_i around a feasible point; parallel: rows i + n/2 are
    multiples of rows i (as on the crossed CoGiRo layout); coincide: their limit lines coincide too."""
    rows = rng.normal(size=(n_s, n, 2)) * 0.4
    if parallel:
        scale = rng.uniform(0.3, 2.0, (n_s, n // 2, 1)) * rng.choice([-1.0, 1.0], (n_s, n // 2, 1))
        rows[:, n // 2:] = rows[:, :n // 2] * scale
    x = rng.normal(size=(n_s, 2)) * 20
    val = np.einsum("kir,kr->ki", rows, x)
    lo = val - rng.uniform(1, 40, (n_s, n))
    hi = val + rng.uniform(1, 40, (n_s, n))
    if coincide:
        s = scale[..., 0]
        lo_i, hi_i = lo[:, :n // 2], hi[:, :n // 2]
        lo[:, n // 2:] = np.where(s > 0, s * lo_i, s * hi_i)          # the same limit lines (ordered)
        hi[:, n // 2:] = np.where(s > 0, s * hi_i, s * lo_i) + np.where(rng.uniform(size=s.shape) < 0.5, 0, 5)
    c = np.empty((n_s, 2 * n, 2))
    c[:, 0::2], c[:, 1::2] = -rows, rows
    d = np.empty((n_s, 2 * n))
    d[:, 0::2], d[:, 1::2] = -lo, hi
    return c, d


def qhull_polygon(c, d):
    # a strictly interior point: the mean of the brute-force vertices
    poly = _feasible_polygon_enumerate(c[None], d[None])
    interior = poly.vertices[0, :poly.count[0]].mean(axis=0)
    hs = HalfspaceIntersection(np.column_stack([c, -d]), interior)
    hull = ConvexHull(hs.intersections)
    return hs.intersections[hull.vertices], hull


@pytest.mark.parametrize("parallel,coincide", [(False, False), (True, False), (True, True)])
def test_vertices_and_centroid_agree_with_qhull(parallel, coincide):
    rng = np.random.default_rng(3 + 2 * parallel + coincide)
    c, d = strips(rng, 60, parallel=parallel, coincide=coincide)
    poly = feasible_polygon(c, d)
    for edges in (strip_edges(c, d), polygon_edges(c, d)):
        cen, area = edges_centroid(edges)
        for k in range(60):
            ref, hull = qhull_polygon(c[k], d[k])
            got = poly.vertices[k, :poly.count[k]]
            assert poly.count[k] == len(ref)
            assert np.linalg.norm(ref[:, None] - got[None], axis=2).min(axis=1).max() < 1e-7
            x, y = got[:, 0], got[:, 1]
            assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(hull.volume, rel=1e-9)
            assert area[k] == pytest.approx(hull.volume, rel=1e-9)
            o = ref[0]
            tri = [((o + a + b) / 3, 0.5 * abs((a - o)[0] * (b - o)[1] - (a - o)[1] * (b - o)[0]))
                   for a, b in zip(ref[1:-1], ref[2:])]
            np.testing.assert_allclose(cen[k], np.average([t[0] for t in tri], axis=0,
                                                          weights=[t[1] for t in tri]), atol=1e-8)


@pytest.mark.parametrize("parallel,coincide", [(False, False), (True, False), (True, True)])
def test_projection_agrees_with_slsqp_and_enumeration_and_kkt(parallel, coincide):
    rng = np.random.default_rng(11 + 2 * parallel + coincide)
    n_s = 400
    c, d = strips(rng, n_s, parallel=parallel, coincide=coincide)
    q = rng.normal(size=(n_s, 2)) * 60                                 # inside and outside
    lam, faces, feas = project(c, d, q)
    assert feas.all()
    ref, ref_faces, _ = _project_enumerate(c, d, q)
    np.testing.assert_allclose(lam, ref, atol=1e-8)
    assert _verify(c, d, faces, q, lam).all()                          # KKT with the reported faces
    outside = np.any(np.einsum("kjr,kr->kj", c, q) > d + 1e-9, axis=1)
    assert 0.3 < outside.mean() < 1.0
    for k in range(0, n_s, 40):
        x = slsqp_project(c[k], d[k], q[k], ref[k])
        assert np.linalg.norm(lam[k] - q[k]) <= np.linalg.norm(x - q[k]) + 1e-7
        np.testing.assert_allclose(lam[k], x, atol=1e-5)


def test_degenerate_polygons():
    """A segment (one cable's limits equal), a point (two), an empty set and a set with infinite upper limits."""
    rng = np.random.default_rng(5)
    c, d = strips(rng, 4)
    x = np.array([3.0, -2.0])
    rows = c[:, 1::2]
    seg = d.copy()
    v0 = rows[0, 0] @ x
    seg[0, 0], seg[0, 1] = -v0, v0                                     # lo_0 = hi_0 through x
    seg[1, 0], seg[1, 1] = -(rows[1, 0] @ x), rows[1, 0] @ x
    seg[1, 2], seg[1, 3] = -(rows[1, 1] @ x), rows[1, 1] @ x           # two: the single point x
    seg[1, 4:] = np.abs(seg[1, 4:]) + np.abs(np.einsum("ir,r->i", rows[1], x)).repeat(2)[4:] + 1.0
    seg[2, 0], seg[2, 1] = -50.0, -60.0                                # lo_0 > hi_0: empty
    seg[3, 1::2] = np.inf                                              # unbounded above
    q = np.array([[40.0, 40.0], [10.0, -7.0], [0.0, 0.0], [-90.0, 5.0]])
    lam, faces, feas = project(c, seg, q)
    with np.errstate(invalid="ignore"):                               # the reference meets inf - inf
        ref, _, ref_feas = _project_enumerate(c[[0, 1, 3]], seg[[0, 1, 3]], q[[0, 1, 3]])
    np.testing.assert_array_equal(feas, [True, True, False, True])
    np.testing.assert_allclose(lam[[0, 1, 3]], ref, atol=1e-8)
    np.testing.assert_allclose(lam[1], x, atol=1e-9)
    assert abs(rows[0, 0] @ lam[0] - v0) < 1e-9                         # on the segment's line
    cen, area = edges_centroid(polygon_edges(c[:2], seg[:2]))
    assert area[0] == 0.0 and area[1] == 0.0
    np.testing.assert_allclose(cen[1], x, atol=1e-9)
    assert abs(rows[0, 0] @ cen[0] - v0) < 1e-9
