"""Exact feasible sets of r <= 2 distributions in null-space coordinates: projections, polygons and centroids.

r = 2: the polygon built edge by edge (``polygon.py``); polygons empty to round-off and r = 1 use the enumeration
of the faces (the feasible candidate nearest to q: q itself, its feet on the lines, the pairwise intersections;
feasibility to TOL_N).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .nullspace import TOL_N as _TOL_N
from .polygon import Edges, edges_vertices, polygon_edges, project_onto_polygon, strip_edges

if TYPE_CHECKING:
    from .distribution import Distribution

_CHUNK = 2048          # samples per chunk in the brute-force polygon code (memory ~ chunk * m^2 * 8 bytes)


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


def feasible_edges(c: np.ndarray, d: np.ndarray, lines: np.ndarray | None = None) -> Edges:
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
        edges = feasible_edges(cr, dr, lines)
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
    verts, cnt = edges_vertices(feasible_edges(c, d))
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


def enumerated_centroids(c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (M, 2) of polygons too thin for the edge construction (feasible only to TOL_N) and their vertex
    counts (M,) (0: empty)."""
    poly = _feasible_polygon_enumerate(c, d)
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

