"""Tension distribution: feasible horizontal cable forces t_x for a required wrench (the paper's Eq. 52-55).

The model-agnostic core. Per sample the cables' wrench is affine in t_x (``structure.py``):

    H t_x + offset = w,        t_lo <= t_x <= t_hi                      (Eq. 49 with the limits of Eq. 54)

With r = n - dof redundant cables, t_x = t0 + N lam (Eq. 53): t0 the minimum-norm solution and N an orthonormal
basis of H's null space (n x r), continuous along a path. The limits become 2n half-spaces C lam <= d in the
null-space coordinates lam (constraint id 2i: cable i's lower limit, 2i + 1: its upper limit). Because N is
orthonormal, distances in lam equal distances in t_x, so every objective is a projection in lam:

* ``smooth``: lam_k = projection of (1 - a_k) q_k + a_k lam_ref,k onto the feasible set of sample k, q_k the
  previous sample's solution (in sample k's frame) and lam_ref,k the min-norm feasible solution: a rate-bounded
  tracker of the min-norm distribution (a_k = 0 is the paper's Eq. 55, the nearest point to the previous
  solution), starting from the min-norm solution or from ``tx_start_N``;
* ``min-norm``: projection of lam = 0 (the minimum-norm solution) onto the feasible set;
* ``centroid``: the centroid of the feasible polygon (r = 2), the interval's midpoint (r = 1), the Chebyshev
  centre (r > 2).

r = 0 is a unique solve, r = 1 an interval, r = 2 the exact polygon built edge by edge (``polygon.py``; the
brute-force enumeration of pairwise intersections remains for sets empty to round-off), r > 2 scipy (SLSQP for
projections, HiGHS linprog for the rest).

The smoother is sequential by nature; it is vectorized by noting that, for a guessed active face (none, one
constraint, or a vertex) at every sample, lam_k = M_k lam_{k-1} + m_k is affine, so a window of samples is a
prefix scan of affine maps (the pull toward the reference keeps q_k affine in lam_{k-1}). The guess is verified
(feasibility and the sign of the KKT multipliers); at the first wrong sample the exact projection is computed, the
new face replaces the old guess over its run and the scan restarts there. The number of rounds is the number of
active-set changes along the path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import InfeasiblePlanError, InputError
from .polygon import edges_centroid, edges_vertices, polygon_edges, project_onto_polygon, strip_edges

OBJECTIVES = ("smooth", "min-norm", "centroid")

_TOL_N = 1e-7          # feasibility tolerance on t_x (N): far above round-off, far below any physical force
_CHUNK = 2048          # samples per chunk in the brute-force polygon code (memory ~ chunk * m^2 * 8 bytes)


@dataclass(frozen=True)
class Distribution:
    """Chosen horizontal forces and the affine parametrization they come from.

    tx_N         (N, n)     horizontal cable forces t_x (N)
    lam          (N, r)     null-space coordinates of t_x
    tx0_N        (N, n)     minimum-norm solution t0 of H t_x = w - offset
    null_basis   (N, n, r)  orthonormal null-space basis N
    faces        (N, 2)     ids of the active limits (2i lower, 2i + 1 upper of cable i), -1 when fewer
    """

    tx_N: np.ndarray
    lam: np.ndarray
    tx0_N: np.ndarray
    null_basis: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True)
class Polygon:
    """Feasible polygon of an r = 2 distribution, in null-space coordinates (counter-clockwise).

    vertices  (N, V, 2) lam of each vertex (rows past ``count`` are repeated last vertices)
    count     (N,)      number of vertices (0: empty)
    """

    vertices: np.ndarray
    count: np.ndarray

    def tx_vertices_N(self, dist: Distribution) -> np.ndarray:
        """Vertices mapped to t_x (N, V, n) through Eq. 53."""
        return dist.tx0_N[:, None, :] + np.einsum("kir,kvr->kvi", dist.null_basis, self.vertices)


# --------------------------------------------------------------------------------------------------- algebra
def bmv(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched a_k x_k: a (N, p, q), x (N, q) -> (N, p) (matmul: einsum is ~10x slower on tiny stacks)."""
    return (a @ x[..., None])[..., 0]


def bmtv(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched a_k^T x_k: a (N, p, q), x (N, p) -> (N, q)."""
    return (x[:, None, :] @ a)[:, 0, :]


def particular_and_null(h: np.ndarray, rhs: np.ndarray, ref_basis: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-norm solution t0 (N, n) of H t = rhs and an orthonormal null basis (N, n, r), r = n - rank.

    h (N, dof, n), rhs (N, dof). The basis is the orthonormalized projection of a reference basis (n, r) onto
    each null space, so it varies continuously with H; samples where that projection degenerates use an SVD.
    Returns (t0, basis, ok) with ok (N,) False where H is rank-deficient.
    """
    n_s, dof, n = h.shape
    r = n - dof
    s = h @ np.swapaxes(h, 1, 2)                                            # (N, dof, dof)
    scale = np.trace(s, axis1=1, axis2=2) / dof
    ok = np.isfinite(scale) & (scale > 0)
    if r <= 0:
        t0 = np.zeros((n_s, n))
        basis = np.zeros((n_s, n, 0))
        cond = np.linalg.cond(np.where(ok[:, None, None], h, np.eye(dof)[None])) if n == dof else None
        ok &= cond < 1e12
        hs = np.where(ok[:, None, None], h, np.eye(dof)[None])
        t0 = np.linalg.solve(hs, rhs[..., None])[..., 0]
        return t0, basis, ok
    # Reference basis: a previous basis per sample, or the exact null space of every 256th sample (any basis is
    # correct: the smoother maps lam between consecutive samples' frames).
    if ref_basis is None:
        picks = np.arange(0, n_s, 256)
        ref_basis = np.repeat(np.swapaxes(np.linalg.svd(h[picks])[2][:, dof:, :], 1, 2), 256, axis=0)[:n_s]
    ref = np.broadcast_to(ref_basis, (n_s, n, r))
    he = h @ ref                                                            # (N, dof, r)
    rhs_all = np.concatenate([he, rhs[..., None]], axis=2)
    try:
        sol = spd_solve(np.where(ok[:, None, None], s, np.eye(dof)[None]), rhs_all)
    except np.linalg.LinAlgError:
        ok &= np.linalg.cond(np.where(ok[:, None, None], s, np.eye(dof)[None])) < 1e14
        sol = np.linalg.solve(np.where(ok[:, None, None], s, np.eye(dof)[None]), rhs_all)
    pe = ref - np.swapaxes(h, 1, 2) @ sol[..., :r]                          # (N, n, r)
    t0 = bmtv(h, sol[..., r])
    if r == 2:     # Gram-Schmidt in closed form
        g11 = (pe[..., 0] ** 2).sum(-1)
        g12 = (pe[..., 0] * pe[..., 1]).sum(-1)
        g22 = (pe[..., 1] ** 2).sum(-1)
        half = 0.5 * (g11 + g22)
        eig_min = half - np.sqrt(np.maximum(half * half - (g11 * g22 - g12 * g12), 0.0))
        good = ok & (eig_min > 0.05)
        e1 = pe[..., 0] / np.sqrt(np.where(good, g11, 1.0))[:, None]
        v2 = pe[..., 1] - e1 * (e1 * pe[..., 1]).sum(-1)[:, None]
        e2 = v2 / np.sqrt(np.maximum((v2 * v2).sum(-1), 1e-300))[:, None]
        basis = np.stack([e1, e2], axis=2)
    else:
        gram = np.swapaxes(pe, 1, 2) @ pe
        eig = np.linalg.eigvalsh(gram)
        good = ok & (eig[:, 0] > 0.05)
        chol = np.linalg.cholesky(np.where(good[:, None, None], gram, np.eye(r)[None]))
        basis = np.swapaxes(np.linalg.solve(chol, np.swapaxes(pe, 1, 2)), 1, 2)   # pe L^-T
    bad = np.flatnonzero(~good & ok)
    if bad.size:
        vt = np.linalg.svd(h[bad])[2]
        basis[bad] = np.swapaxes(vt[:, dof:, :], 1, 2)
    # rank check: t0 solves the system, and H H^T is not numerically singular
    res = np.abs(bmv(h, t0) - rhs).max(axis=1)
    ok &= res <= 1e-8 * (1.0 + np.abs(rhs).max(axis=1))
    if bad.size:
        sv = np.linalg.svd(h[bad], compute_uv=False)
        ok[bad] &= sv[:, -1] > 1e-10 * sv[:, 0]
    return t0, basis, ok


def spd_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a x = b for symmetric positive definite a (N, m, m), b (N, m, p) by a Cholesky factorization written
    out over the m x m entries and vectorized over N (LAPACK's batched solve spends ~1 us per small matrix in
    overhead). Rows whose pivots are not positive (not SPD to round-off) go to ``numpy.linalg.solve``."""
    n_s, m, _ = a.shape
    col = [[None] * m for _ in range(m)]            # lower factor L[i][j] (N,)
    good = np.ones(n_s, dtype=bool)
    for j in range(m):
        diag = a[:, j, j] - sum(col[j][k] * col[j][k] for k in range(j)) if j else a[:, j, j].copy()
        good &= diag > 1e-14 * np.abs(a[:, j, j]).clip(1e-300)
        ljj = np.sqrt(np.where(good, diag, 1.0))
        col[j][j] = ljj
        for i in range(j + 1, m):
            v = a[:, i, j] - sum(col[i][k] * col[j][k] for k in range(j)) if j else a[:, i, j]
            col[i][j] = v / ljj
    y = [None] * m
    for i in range(m):                               # L y = b
        v = b[:, i] - sum(col[i][k][:, None] * y[k] for k in range(i)) if i else b[:, i]
        y[i] = v / col[i][i][:, None]
    x = [None] * m
    for i in reversed(range(m)):                     # L^T x = y
        v = y[i] - sum(col[k][i][:, None] * x[k] for k in range(i + 1, m)) if i < m - 1 else y[i]
        x[i] = v / col[i][i][:, None]
    out = np.stack(x, axis=1)
    if not good.all():
        bad = np.flatnonzero(~good)
        out[bad] = np.linalg.solve(a[bad], b[bad])
    return out


def constraints(tx0: np.ndarray, basis: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The limits as C lam <= d: C (N, 2n, r), d (N, 2n); rows 2i (lower limit of cable i) and 2i + 1 (upper)."""
    n_s, n, r = basis.shape
    c = np.empty((n_s, n, 2, r))
    c[:, :, 0] = -basis
    c[:, :, 1] = basis
    d = np.stack([tx0 - tx_lo, tx_hi - tx0], axis=2)
    return c.reshape(n_s, 2 * n, r), d.reshape(n_s, 2 * n)


# ------------------------------------------------------------------------------ exact projection, polygons
def _candidates_2d(c: np.ndarray, d: np.ndarray, q: np.ndarray | None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Candidate points (M, K, 2) and their two constraint ids (K, 2): q, projections on lines, intersections."""
    m = c.shape[1]
    i1, i2 = np.triu_indices(m, 1)
    a1, a2 = c[:, i1], c[:, i2]                                             # (M, P, 2)
    det = a1[..., 0] * a2[..., 1] - a1[..., 1] * a2[..., 0]
    norm = np.sqrt((a1 * a1).sum(-1) * (a2 * a2).sum(-1))
    par = np.abs(det) <= 1e-12 * norm
    det_s = np.where(par, 1.0, det)
    b1, b2 = d[:, i1], d[:, i2]
    x = (b1 * a2[..., 1] - b2 * a1[..., 1]) / det_s
    y = (a1[..., 0] * b2 - a2[..., 0] * b1) / det_s
    pts = np.stack([x, y], axis=-1)
    pts[par] = np.nan
    ids = np.stack([i1, i2], axis=1)
    if q is None:
        return pts, ids
    aa = np.maximum((c * c).sum(-1), 1e-300)
    lines = q[:, None, :] - c * (((c * q[:, None, :]).sum(-1) - d) / aa)[..., None]
    pts = np.concatenate([q[:, None, :], lines, pts], axis=1)
    ids = np.concatenate([np.full((1, 2), -1), np.column_stack([np.arange(m), np.full(m, -1)]), ids])
    return pts, ids


def _feasible(c: np.ndarray, d: np.ndarray, pts: np.ndarray, tol: float = _TOL_N) -> np.ndarray:
    """(M, K) True where candidate points satisfy every constraint (NaN points are infeasible)."""
    viol = c[:, None, :, 0] * pts[:, :, None, 0] - d[:, None, :]
    for j in range(1, c.shape[2]):
        viol += c[:, None, :, j] * pts[:, :, None, j]
    return (viol.max(axis=2) <= tol) & np.isfinite(pts).all(axis=2)


def _edges(c: np.ndarray, d: np.ndarray, lines: np.ndarray | None = None):
    """The polygon's edges (on ``lines``); the cheaper strip form when the rows come in cable pairs
    (``constraints``)."""
    m = c.shape[1]
    paired = m % 2 == 0 and np.array_equal(c[:, 0::2], -c[:, 1::2]) and bool(np.all(-d[:, 0::2] <= d[:, 1::2]))
    return strip_edges(c, d, lines) if paired else polygon_edges(c, d, lines)


def project(c: np.ndarray, d: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact projection of q (M, r) onto {lam: C lam <= d} for r in {1, 2} (C, d from ``constraints``).

    Returns (lam (M, r), faces (M, 2), feasible (M,)). r = 2: the polygon's edges (``polygon.py``) and the nearest
    point on them; polygons empty to round-off and r = 1: enumeration of the faces (the feasible candidate point
    nearest to q, feasibility to _TOL_N).
    """
    if c.shape[2] == 2:
        # The projection of an outside q lies on an edge of a line that q violates (at a vertex
        # q - lam = mu_j c_j + mu_k c_k, mu >= 0, and |q - lam|^2 = sum mu_j (c_j q - d_j) > 0): only those lines.
        viol = c[..., 0] * q[:, None, 0] + c[..., 1] * q[:, None, 1] - d
        bad = viol > _TOL_N
        lam = q.copy()
        faces = np.full((q.shape[0], 2), -1)
        feas = np.ones(q.shape[0], dtype=bool)
        out = np.flatnonzero(bad.any(axis=1))
        if out.size == 0:
            return lam, faces, feas
        # A feasible foot of q on a violated line is the projection (the polygon lies in that half-plane, so no
        # point of it is nearer): the most violated line first, in closed form.
        cv, dv, qv, vv = c[out], d[out], q[out], viol[out]
        j = np.argmax(vv / np.sqrt(np.maximum((cv * cv).sum(-1), 1e-300)), axis=1)
        cj = cv[np.arange(out.size), j]
        foot = qv - cj * (vv[np.arange(out.size), j] / np.maximum((cj * cj).sum(-1), 1e-300))[:, None]
        ok = np.all(cv[..., 0] * foot[:, None, 0] + cv[..., 1] * foot[:, None, 1] - dv <= _TOL_N, axis=1)
        lam[out[ok]] = foot[ok]
        faces[out[ok], 0] = j[ok]
        rest = out[~ok]
        if rest.size == 0:
            return lam, faces, feas
        # Otherwise it lies on an edge of a line that q violates (at a vertex q - lam = mu_j c_j + mu_k c_k,
        # mu >= 0, and |q - lam|^2 = sum mu_j (c_j q - d_j) > 0): only those lines' edges are built.
        cr, dr, qr, br = c[rest], d[rest], q[rest], bad[rest]
        n_lines = max(int(br.sum(axis=1).max(initial=0)), 1)
        lines = np.argsort(-viol[rest], axis=1, kind="stable")[:, :n_lines]
        edges = _edges(cr, dr, lines)
        edges.exists[:] &= np.take_along_axis(br, lines, axis=1)
        lam[rest], faces[rest] = project_onto_polygon(edges, qr, np.zeros(rest.size, dtype=bool))
        feas[rest] = edges.nonempty
        if not feas.all():          # empty, or thinner than round-off: the enumeration's tolerance decides
            idx = np.flatnonzero(~feas)
            lam[idx], faces[idx], feas[idx] = _project_enumerate(c[idx], d[idx], q[idx])
        return lam, faces, feas
    return _project_enumerate(c, d, q)


def _project_enumerate(c: np.ndarray, d: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``project`` by enumerating the faces: the feasible candidate nearest to q (O(m^2) candidates)."""
    m_s, m, r = c.shape
    lam = np.zeros((m_s, r))
    faces = np.full((m_s, 2), -1)
    feas = np.zeros(m_s, dtype=bool)
    for s0 in range(0, m_s, _CHUNK):
        sl = slice(s0, min(m_s, s0 + _CHUNK))
        cc, dd, qq = c[sl], d[sl], q[sl]
        if r == 1:
            a = cc[..., 0]
            safe = np.where(np.abs(a) > 1e-300, a, 1.0)
            pts = np.concatenate([qq, np.where(np.abs(a) > 1e-300, dd / safe, np.nan)], axis=1)[..., None]
            ids = np.concatenate([np.full((1, 2), -1), np.column_stack([np.arange(m), np.full(m, -1)])])
        else:
            pts, ids = _candidates_2d(cc, dd, qq)
        ok = _feasible(cc, dd, pts)
        dist = np.where(ok, ((pts - qq[:, None, :]) ** 2).sum(-1), np.inf)
        best = np.argmin(dist, axis=1)
        rows = np.arange(best.size)
        lam[sl] = pts[rows, best]
        faces[sl] = ids[best]
        feas[sl] = ok[rows, best]
    lam[~feas] = 0.0
    return lam, faces, feas


def feasible_polygon(c: np.ndarray, d: np.ndarray) -> Polygon:
    """Vertices of the 2-D feasible polygons {lam: C lam <= d}, C (N, m, 2), counter-clockwise (from the edges,
    ``polygon.py``; lines through an existing vertex add none)."""
    verts, cnt = edges_vertices(_edges(c, d))
    return Polygon(vertices=verts, count=cnt)


def _feasible_polygon_enumerate(c: np.ndarray, d: np.ndarray) -> Polygon:
    """``feasible_polygon`` from the feasible pairwise intersections of the constraint lines (O(m^2))."""
    n_s, m, _ = c.shape
    out_v, out_c = [], []
    for s0 in range(0, n_s, _CHUNK):
        sl = slice(s0, min(n_s, s0 + _CHUNK))
        cc, dd = c[sl], d[sl]
        pts, _ = _candidates_2d(cc, dd, None)
        ok = _feasible(cc, dd, pts)
        pts = np.where(ok[..., None], pts, np.nan)
        # merge coincident vertices (three or more lines through one point): keep the first of each cluster
        centre = (np.where(ok[..., None], pts, 0.0).sum(axis=1, keepdims=True)
                  / np.maximum(ok.sum(axis=1), 1)[:, None, None])
        ang = np.arctan2(pts[..., 1] - centre[..., 1], pts[..., 0] - centre[..., 0])
        ang = np.where(ok, ang, np.inf)
        order = np.argsort(ang, axis=1, kind="stable")
        srt = np.take_along_axis(pts, order[..., None], axis=1)
        oks = np.take_along_axis(ok, order, axis=1)
        prev = np.roll(srt, 1, axis=1)
        scale = 1.0 + np.nanmax(np.abs(np.where(oks[..., None], srt, np.nan)), axis=(1, 2), initial=0.0)
        dup = np.all(np.abs(srt - prev) <= 1e-9 * scale[:, None, None], axis=2)
        dup[:, 0] = False
        keep = oks & ~dup
        # the wrap-around duplicate: last kept equal to the first
        cnt = keep.sum(axis=1)
        dest = np.cumsum(keep, axis=1) - 1
        vmax = max(int(cnt.max(initial=0)), 1)
        verts = np.zeros((srt.shape[0], vmax, 2))
        r_idx = np.nonzero(keep)
        verts[r_idx[0], dest[keep]] = srt[keep]
        if vmax > 1:
            first = verts[:, 0]
            last = verts[np.arange(verts.shape[0]), np.maximum(cnt - 1, 0)]
            wrap = (cnt > 1) & np.all(np.abs(first - last) <= 1e-9 * scale[:, None], axis=1)
            cnt = cnt - wrap
        fill = verts[np.arange(verts.shape[0]), np.maximum(cnt - 1, 0)]
        col = np.arange(vmax)[None, :]
        verts = np.where((col >= cnt[:, None])[..., None], fill[:, None, :], verts)
        out_v.append(verts)
        out_c.append(cnt)
    vmax = max(v.shape[1] for v in out_v)
    verts = np.concatenate([np.concatenate([v, np.repeat(v[:, -1:], vmax - v.shape[1], axis=1)], axis=1)
                            for v in out_v])
    return Polygon(vertices=verts, count=np.concatenate(out_c))


def _enumerated_centroids(c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids of polygons too thin for the edge construction (feasible only to _TOL_N)."""
    poly = _feasible_polygon_enumerate(c, d)
    if np.any(poly.count == 0):
        raise InfeasiblePlanError(f"sample {int(np.argmin(poly.count))}: the feasible tension set is empty")
    return polygon_centroid(poly), poly.count


def polygon_centroid(poly: Polygon) -> np.ndarray:
    """Area centroid (N, 2) of each polygon (the mean of the vertices when it degenerates to a segment/point)."""
    v = poly.vertices
    nxt = np.roll(v, -1, axis=1)
    col = np.arange(v.shape[1])[None, :]
    last = col == (poly.count[:, None] - 1)
    nxt = np.where(last[..., None], v[:, :1], nxt)
    valid = col < poly.count[:, None]
    cross = np.where(valid, v[..., 0] * nxt[..., 1] - nxt[..., 0] * v[..., 1], 0.0)
    area2 = cross.sum(axis=1)
    cx = ((v[..., 0] + nxt[..., 0]) * cross).sum(axis=1)
    cy = ((v[..., 1] + nxt[..., 1]) * cross).sum(axis=1)
    mean = (v * valid[..., None]).sum(axis=1) / np.maximum(poly.count, 1)[:, None]
    scale = (np.abs(v) * valid[..., None]).max(axis=(1, 2)) + 1.0
    degenerate = np.abs(area2) <= 1e-12 * scale ** 2
    safe = np.where(degenerate, 1.0, 3.0 * area2)
    cen = np.stack([cx / safe, cy / safe], axis=1)
    return np.where(degenerate[:, None], mean, cen)


# ------------------------------------------------------------------------------------------- the smoother
def _face_maps(c: np.ndarray, d: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Affine maps lam = A q + b (A (M, r, r), b (M, r)) projecting onto each guessed face."""
    m_s, _, r = c.shape
    rows = np.arange(m_s)
    a = np.broadcast_to(np.eye(r), (m_s, r, r)).copy()
    b = np.zeros((m_s, r))
    one = (faces[:, 0] >= 0) & (faces[:, 1] < 0)
    two = faces[:, 1] >= 0
    if one.any():
        k = rows[one]
        cj = c[k, faces[one, 0]]
        dj = d[k, faces[one, 0]]
        aa = (cj * cj).sum(-1)
        a[one] -= cj[:, :, None] * cj[:, None, :] / aa[:, None, None]
        b[one] = cj * (dj / aa)[:, None]
    if two.any():
        k = rows[two]
        mat = np.stack([c[k, faces[two, 0]], c[k, faces[two, 1]]], axis=1)
        rhs = np.stack([d[k, faces[two, 0]], d[k, faces[two, 1]]], axis=1)
        a[two] = 0.0
        b[two] = np.linalg.solve(mat, rhs[..., None])[..., 0]
    return a, b


def _scan_affine(a: np.ndarray, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """x_k = a_k x_{k-1} + b_k for k = 0..M-1 from x_{-1} = x0 (r,), as a Hillis-Steele prefix scan."""
    if a.shape[1] == 2:
        return _scan_affine_2(a, b, x0)
    a = a.copy()
    b = b.copy()
    m = a.shape[0]
    step = 1
    while step < m:
        a_prev, b_prev = a[:-step].copy(), b[:-step].copy()
        b[step:] = bmv(a[step:], b_prev) + b[step:]
        a[step:] = a[step:] @ a_prev
        step *= 2
    return np.einsum("kij,j->ki", a, x0) + b


def _scan_affine_2(a: np.ndarray, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """``_scan_affine`` for 2 x 2 maps, written out by components (numpy's stacked tiny matmuls are slow)."""
    a00, a01, a10, a11 = (a[:, i, j].copy() for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    b0, b1 = b[:, 0].copy(), b[:, 1].copy()
    m = a.shape[0]
    step = 1
    while step < m:
        p00, p01, p10, p11, q0, q1 = (x[:-step].copy() for x in (a00, a01, a10, a11, b0, b1))
        c00, c01, c10, c11 = a00[step:], a01[step:], a10[step:], a11[step:]
        b0[step:] += c00 * q0 + c01 * q1
        b1[step:] += c10 * q0 + c11 * q1
        n00 = c00 * p00 + c01 * p10
        n01 = c00 * p01 + c01 * p11
        n10 = c10 * p00 + c11 * p10
        n11 = c10 * p01 + c11 * p11
        a00[step:], a01[step:], a10[step:], a11[step:] = n00, n01, n10, n11
        step *= 2
    return np.stack([a00 * x0[0] + a01 * x0[1] + b0, a10 * x0[0] + a11 * x0[1] + b1], axis=1)


def _verify(c, d, faces, q, lam, tol=_TOL_N) -> np.ndarray:
    """True where lam is the projection of q onto {C lam <= d} with the given active faces (KKT)."""
    m_s = c.shape[0]
    rows = np.arange(m_s)
    ok = np.all(bmv(c, lam) - d <= tol, axis=1)
    resid = q - lam
    one = (faces[:, 0] >= 0) & (faces[:, 1] < 0)
    two = faces[:, 1] >= 0
    none = faces[:, 0] < 0
    ok[none] &= np.all(np.abs(resid[none]) <= tol, axis=1)
    if one.any():
        cj = c[rows[one], faces[one, 0]]
        ok[one] &= (cj * resid[one]).sum(-1) >= -tol * np.sqrt((cj * cj).sum(-1))
    if two.any():
        k = rows[two]
        a1, a2, r = c[k, faces[two, 0]], c[k, faces[two, 1]], resid[two]
        # mu1 a1 + mu2 a2 = resid by Cramer's rule: a guessed vertex of two parallel faces is singular (not one)
        det = a1[:, 0] * a2[:, 1] - a2[:, 0] * a1[:, 1]
        safe = np.where(det != 0, det, 1.0)
        mu1 = (r[:, 0] * a2[:, 1] - a2[:, 0] * r[:, 1]) / safe
        mu2 = (a1[:, 0] * r[:, 1] - r[:, 0] * a1[:, 1]) / safe
        ok[two] &= (det != 0) & (mu1 >= -tol) & (mu2 >= -tol)
    return ok


def smooth_chain(c: np.ndarray, d: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray, q0: np.ndarray,
                 faces_guess: np.ndarray | None = None,
                 on_infeasible: Callable[[int], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """lam_k = proj_k(G_k lam_{k-1} + g_k), lam_{-1} mapped by q_0 = q0 directly (G_0 = 0, g_0 = q0).

    c (N, m, r), d (N, m): constraints; g_mat (N, r, r), g_vec (N, r): change of null-space frame between
    consecutive samples (entry 0 unused). Returns (lam (N, r), faces (N, 2)). Calls on_infeasible(k) (which must
    raise) at the first sample with an empty feasible set.
    """
    n_s, _, r = c.shape
    faces = np.full((n_s, 2), -1) if faces_guess is None else faces_guess.copy()
    g_mat = g_mat.copy()
    g_vec = g_vec.copy()
    g_mat[0] = 0.0
    g_vec[0] = q0
    lam = np.zeros((n_s, r))
    start, window = 0, 1024
    x_prev = np.zeros(r)
    rounds = 0
    while start < n_s:
        rounds += 1
        if rounds > 4 * n_s + 10:        # each round fixes at least one sample: cannot happen
            raise RuntimeError("smoother did not converge")
        end = min(n_s, start + window)
        sl = slice(start, end)
        fa, fb = _face_maps(c[sl], d[sl], faces[sl])
        m_a = fa @ g_mat[sl]
        m_b = bmv(fa, g_vec[sl]) + fb
        lw = _scan_affine(m_a, m_b, x_prev)
        prev = np.concatenate([x_prev[None], lw[:-1]])
        q = bmv(g_mat[sl], prev) + g_vec[sl]
        good = _verify(c[sl], d[sl], faces[sl], q, lw)
        if good.all():
            lam[sl] = lw
            x_prev = lw[-1]
            start = end
            window *= 2
            continue
        bad = int(np.argmin(good))
        lam[start:start + bad] = lw[:bad]
        k = start + bad
        pk, fk, feas = project(c[k:k + 1], d[k:k + 1], q[bad:bad + 1])
        if not feas[0]:
            if on_infeasible is not None:
                on_infeasible(k)
            raise InfeasiblePlanError(f"sample {k}: no feasible tension distribution")
        lam[k] = pk[0]
        # the new face replaces the rest of the wrong guess's run
        old = faces[k].copy()
        stop, block = k, 1024                            # the whole run, also past this window
        while stop < n_s:
            run = np.all(faces[stop:stop + block] == old, axis=1)
            if not run.all():
                stop += int(np.argmin(run))
                break
            stop, block = stop + run.size, 2 * block
        faces[k:stop] = fk[0]
        x_prev = pk[0]
        start = k + 1
        window = max(64, window // 2)
    return lam, faces


# ---------------------------------------------------------------------------------------------- r > 2
def _project_nd(c: np.ndarray, d: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, bool]:
    """Projection of q onto {C lam <= d} for one sample (any r) with SLSQP, feasibility from HiGHS."""
    from scipy.optimize import linprog, minimize

    if np.all(c @ q - d <= _TOL_N):
        return q.copy(), True
    lp = linprog(np.zeros(q.size), A_ub=c, b_ub=d, bounds=[(None, None)] * q.size, method="highs")
    if lp.status != 0:
        return q.copy(), False
    res = minimize(lambda x: 0.5 * ((x - q) ** 2).sum(), lp.x, jac=lambda x: x - q, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda x: d - c @ x, "jac": lambda x: -c}],
                   options={"ftol": 1e-14, "maxiter": 200})
    x = res.x if np.all(c @ res.x - d <= 1e-6) else lp.x
    return x, True


def _chebyshev_centre(c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, bool]:
    from scipy.optimize import linprog

    r = c.shape[1]
    norm = np.linalg.norm(c, axis=1)
    lp = linprog(np.r_[np.zeros(r), -1.0], A_ub=np.column_stack([c, norm]), b_ub=d,
                 bounds=[(None, None)] * r + [(0, None)], method="highs")
    return (lp.x[:r], True) if lp.status == 0 else (np.zeros(r), False)


# ------------------------------------------------------------------------------------------------ driver
def _check_gain(gain: np.ndarray | float, n_s: int) -> np.ndarray:
    g = np.broadcast_to(np.asarray(gain, float), (n_s,))
    if not np.all((g >= 0.0) & (g <= 1.0)):
        raise InputError(f"smooth gain must lie in [0, 1], got {g[~((g >= 0.0) & (g <= 1.0))][0]:.6g}")
    return g


def _project_where_needed(c: np.ndarray, d: np.ndarray, q: np.ndarray, fail: Callable[[int, str], None]
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Projection (N, r) of q onto each sample's feasible set (q itself where feasible) and the active faces."""
    lam = q.copy()
    faces = np.full((q.shape[0], 2), -1)
    out = np.any(bmv(c, lam) - d > _TOL_N, axis=1)
    if out.any():
        idx = np.flatnonzero(out)
        pl, pf, feas = project(c[idx], d[idx], lam[idx])
        if not feas.all():
            fail(int(idx[np.argmin(feas)]), "the feasible tension set is empty")
        lam[idx], faces[idx] = pl, pf
    return lam, faces


def _min_norm_lam(c: np.ndarray, d: np.ndarray, fail: Callable[[int, str], None]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """lam of the least-norm feasible t_x: the projection of lam = 0."""
    return _project_where_needed(c, d, np.zeros((c.shape[0], c.shape[2])), fail)


def conflicting_cables(h: np.ndarray, rhs: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                       ) -> list[tuple[int, str, float]]:
    """For one infeasible sample: the cables whose limits must be relaxed the least in total (HiGHS LP).

    Returns [(cable index, 'lower'|'upper', shortfall in N)], from min sum(s) s.t. H t = rhs,
    t_lo - s <= t <= t_hi + s, s >= 0.
    """
    from scipy.optimize import linprog

    dof, n = h.shape
    out = [(i, "lower/upper", float(tx_lo[i] - tx_hi[i])) for i in range(n) if tx_lo[i] > tx_hi[i]]
    if out:
        return out
    # variables [t (n), s (n)]
    a_ub = np.block([[-np.eye(n), -np.eye(n)], [np.eye(n), -np.eye(n)]])
    b_ub = np.r_[-tx_lo, tx_hi]
    lp = linprog(np.r_[np.zeros(n), np.ones(n)], A_ub=a_ub, b_ub=b_ub, A_eq=np.hstack([h, np.zeros((dof, n))]),
                 b_eq=rhs, bounds=[(None, None)] * n + [(0, None)] * n, method="highs")
    if lp.status != 0:
        return []
    t, s = lp.x[:n], lp.x[n:]
    return [(i, "lower" if t[i] < tx_lo[i] else "upper", float(s[i])) for i in range(n) if s[i] > 1e-6]


def distribute(h: np.ndarray, offset: np.ndarray, wrench: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray,
               objective: str = "smooth", tx_start_N: np.ndarray | None = None,
               faces_guess: np.ndarray | None = None, ref_basis: np.ndarray | None = None,
               on_infeasible: Callable[[int, str], None] | None = None,
               target_N: np.ndarray | None = None, smooth_gain: np.ndarray | float = 0.0) -> Distribution:
    """Feasible t_x (N, n) with H t_x + offset = wrench and tx_lo <= t_x <= tx_hi, chosen by ``objective``.

    h (N, dof, n), offset and wrench (N, dof), tx_lo and tx_hi (N, n) in N. ``tx_start_N`` (n,) is the solution
    before the first sample (smooth); ``faces_guess`` (N, 2) a previous call's faces (speeds the smoother up).
    ``smooth_gain`` (N,) or scalar in [0, 1]: the smoother's pull a_k toward the min-norm reference,
    t_k = Proj_k(t_{k-1} + a_k (t_ref,k - t_{k-1})); 0 is the paper's pure Eq. 55.
    An empty feasible set calls on_infeasible(sample, reason), which must raise; without it
    InfeasiblePlanError is raised naming the sample and the conflicting cables.
    objective ``nearest`` (internal) takes the feasible point nearest to target_N (N, n) at every sample.
    """
    if objective not in OBJECTIVES and not (objective == "nearest" and target_N is not None):
        raise InputError(f"objective {objective!r} is not one of {', '.join(OBJECTIVES)}")
    n_s, dof, n = h.shape
    r = n - dof

    def fail(k: int, reason: str) -> None:
        if on_infeasible is not None:
            on_infeasible(k, reason)
        conflicts = conflicting_cables(h[k], wrench[k] - offset[k], tx_lo[k], tx_hi[k])
        which = ", ".join(f"cable {i} {side} limit (short by {s:.3g} N)" for i, side, s in conflicts)
        raise InfeasiblePlanError(f"sample {k}: {reason}" + (f"; conflicting: {which}" if which else ""),
                                  sample=k, cables=[i for i, _, _ in conflicts])

    rhs = wrench - offset
    tx0, basis, ok = particular_and_null(h, rhs, ref_basis)
    if not ok.all():
        fail(int(np.argmin(ok)), "the structure matrix is singular (the cables cannot balance the wrench)")
    bad_box = np.any(tx_lo > tx_hi + _TOL_N, axis=1)
    if bad_box.any():
        fail(int(np.argmax(bad_box)), "a cable's tension limits at its two ends cannot both hold")
    faces = np.full((n_s, 2), -1)
    if r == 0:
        viol = (tx0 < tx_lo - _TOL_N) | (tx0 > tx_hi + _TOL_N)
        if viol.any():
            fail(int(np.argmax(viol.any(axis=1))), "the unique tension solution violates the limits")
        return Distribution(tx_N=tx0, lam=np.zeros((n_s, 0)), tx0_N=tx0, null_basis=basis, faces=faces)
    c, d = constraints(tx0, basis, tx_lo, tx_hi)
    if r <= 2:
        if objective == "smooth":
            gain = _check_gain(smooth_gain, n_s)
            lam_ref = None
            if tx_start_N is None or np.any(gain > 0):
                lam_ref, _ = _min_norm_lam(c, d, fail)
            g_mat = np.zeros((n_s, r, r))
            g_vec = np.zeros((n_s, r))
            g_mat[1:] = np.swapaxes(basis[1:], 1, 2) @ basis[:-1]
            g_vec[1:] = bmtv(basis[1:], tx0[:-1] - tx0[1:])
            if tx_start_N is None:
                q0 = lam_ref[0]
            else:
                q0 = basis[0].T @ (np.asarray(tx_start_N, float) - tx0[0])
                if lam_ref is not None:
                    q0 = (1.0 - gain[0]) * q0 + gain[0] * lam_ref[0]
            if lam_ref is not None:
                # the tracker: q_k = (1 - a_k) (G_k lam_{k-1} + g_k) + a_k lam_ref,k, still affine in lam_{k-1}
                keep = 1.0 - gain[1:]
                g_mat[1:] *= keep[:, None, None]
                g_vec[1:] = keep[:, None] * g_vec[1:] + gain[1:, None] * lam_ref[1:]
            lam, faces = smooth_chain(c, d, g_mat, g_vec, q0, faces_guess,
                                      lambda k: fail(k, "the feasible tension set is empty"))
        elif objective in ("min-norm", "nearest"):
            q = (bmtv(basis, np.asarray(target_N, float) - tx0) if objective == "nearest"
                 else np.zeros((n_s, r)))
            lam, faces = _project_where_needed(c, d, q, fail)
        else:
            if r == 1:
                a = c[..., 0]
                lo = np.where(a < 0, d / np.where(a < 0, a, -1.0), -np.inf).max(axis=1)
                hi = np.where(a > 0, d / np.where(a > 0, a, 1.0), np.inf).min(axis=1)
                if np.any(lo > hi + _TOL_N):
                    fail(int(np.argmax(lo > hi + _TOL_N)), "the feasible tension set is empty")
                lam = (0.5 * (lo + hi))[:, None]
            else:
                edges = _edges(c, d)
                empty = ~edges.nonempty
                if empty.any():
                    k = int(np.argmax(empty))
                    if not _project_enumerate(c[k:k + 1], d[k:k + 1], np.zeros((1, 2)))[2][0]:
                        fail(k, "the feasible tension set is empty")
                    lam_e, _ = _enumerated_centroids(c[empty], d[empty])
                lam, _ = edges_centroid(edges)
                if empty.any():
                    lam[empty] = lam_e
    else:
        lam = np.zeros((n_s, r))
        prev = None if tx_start_N is None else np.asarray(tx_start_N, float)
        gain = _check_gain(smooth_gain, n_s)
        for k in range(n_s):
            if objective == "centroid":
                x, feas = _chebyshev_centre(c[k], d[k])
            else:
                if objective == "nearest":
                    prev = np.asarray(target_N[k], float)
                q = np.zeros(r) if (objective == "min-norm" or prev is None) else basis[k].T @ (prev - tx0[k])
                if objective == "smooth" and prev is not None and gain[k] > 0:
                    ref, feas = _project_nd(c[k], d[k], np.zeros(r))
                    q = (1.0 - gain[k]) * q + gain[k] * ref
                x, feas = _project_nd(c[k], d[k], q)
            if not feas:
                fail(k, "the feasible tension set is empty")
            lam[k] = x
            prev = tx0[k] + basis[k] @ x
    tx = tx0 + bmv(basis, lam)
    return Distribution(tx_N=tx, lam=lam, tx0_N=tx0, null_basis=basis, faces=faces)
