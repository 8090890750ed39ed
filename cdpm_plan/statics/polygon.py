"""Feasible polygons of r = 2 tension distributions, edge by edge, vectorized over samples.

The feasible set {lam: C lam <= d} (m half-planes, C (N, m, 2)) is a convex polygon whose edges lie on the
constraint lines. Line j is lam = p_j + tau u_j (p_j = c_j d_j / |c_j|^2, u_j = (-c_jy, c_jx) / |c_j|: the
feasible side on its left, so edges run counter-clockwise). Every other constraint k bounds tau on it:

    alpha_jk tau <= beta_jk,   alpha_jk = c_k . u_j,   beta_jk = d_k - c_k . p_j

(an upper bound for alpha > 0, a lower one for alpha < 0; a parallel constraint keeps all of line j or none of it).
So edge j is [max lower, min upper] when that interval is not empty: O(m^2) arithmetic per sample in a few array
operations, no sorting, no Python loop over constraints. It gives directly

* the projection of an outside point q: the nearest point over the edges (the foot of q on each line, clamped to
  the edge), with its active faces (j alone, or j and the constraint that ended the edge: a vertex);
* the area centroid: the boundary sums of the shoelace formula over the directed edges (order-free);
* the vertices (the edges' start points, sorted by angle for output).

Unbounded sets (infinite limits) give infinite edge ends; the projection still works, a centroid does not.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_CHUNK = 2048          # samples per chunk: the (chunk, m, m) arrays stay in cache


_FIELDS = ("line", "start", "end", "exists", "lo_id", "hi_id", "length")


@dataclass(frozen=True)
class Edges:
    """Edges of the feasible polygons on selected constraint lines; arrays (N, V).

    line         constraint id of each edge's line
    start, end   (N, V, 2) end points (lam); zeros where ``exists`` is False
    exists       the edge is part of the polygon's boundary (possibly of zero length: a line through a vertex)
    lo_id, hi_id constraint ending the edge at its start / end (-1: unbounded)
    length       edge length (0 for missing edges)
    """

    line: np.ndarray
    start: np.ndarray
    end: np.ndarray
    exists: np.ndarray
    lo_id: np.ndarray
    hi_id: np.ndarray
    length: np.ndarray

    @property
    def nonempty(self) -> np.ndarray:
        """(N,) some selected line carries an edge (all lines: the polygon has a point)."""
        return self.exists.any(axis=1)


def _chunked(fun, c: np.ndarray, d: np.ndarray, lines: np.ndarray | None) -> Edges:
    n_s, m, _ = c.shape
    if lines is None:
        lines = np.broadcast_to(np.arange(m), (n_s, m))
    out = [fun(c[s0:s0 + _CHUNK], d[s0:s0 + _CHUNK], lines[s0:s0 + _CHUNK]) for s0 in range(0, n_s, _CHUNK)]
    if len(out) == 1:
        return out[0]
    return Edges(*(np.concatenate([getattr(e, f) for e in out]) for f in _FIELDS))


def polygon_edges(c: np.ndarray, d: np.ndarray, lines: np.ndarray | None = None) -> Edges:
    """Edges of {lam: C lam <= d}, C (N, m, 2), d (N, m) (infinite d: no constraint), on the constraint lines
    ``lines`` (N, V) (default: all, V = m)."""
    return _chunked(_edges_chunk, c, d, lines)


def _edges_chunk(c: np.ndarray, d: np.ndarray, lines: np.ndarray) -> Edges:
    k_s, m, _ = c.shape
    rows = np.arange(k_s)[:, None]
    norm_all = np.sqrt((c * c).sum(-1))                                    # (K, m)
    fin_all = np.isfinite(d) & (norm_all > 0)
    d_all = np.where(fin_all, d, 0.0)
    cj, dj, nj, fj = c[rows, lines], d_all[rows, lines], norm_all[rows, lines], fin_all[rows, lines]
    safe_n = np.where(fj, nj, 1.0)
    ux, uy = -cj[..., 1] / safe_n, cj[..., 0] / safe_n                     # line directions (K, V)
    px, py = cj[..., 0] * (dj / safe_n ** 2), cj[..., 1] * (dj / safe_n ** 2)
    scale = 1.0 + np.abs(d_all).max(axis=1)
    # alpha[s, j, k] = c_k . u_j ; beta[s, j, k] = d_k - c_k . p_j
    alpha = ux[..., None] * c[:, None, :, 0] + uy[..., None] * c[:, None, :, 1]
    beta = d_all[:, None, :] - (px[..., None] * c[:, None, :, 0] + py[..., None] * c[:, None, :, 1])
    beta = np.where(fin_all[:, None, :], beta, np.inf)
    par_tol = 1e-12 * norm_all[:, None, :]
    up = alpha > par_tol
    down = alpha < -par_tol
    par = ~(up | down)
    tol = 1e-10 * scale[:, None, None]
    # a parallel constraint removes the whole line, or (same line, same side, lower index) makes it a duplicate
    same = par & (np.abs(beta) <= tol) & ((cj[:, :, None, :] * c[:, None, :, :]).sum(-1) > 0)
    dup = same & (np.arange(m)[None, None, :] < lines[..., None])
    dead = (par & (beta < -tol)).any(axis=2) | dup.any(axis=2) | ~fj
    ratio = beta / np.where(par, 1.0, alpha)
    hi = np.where(up, ratio, np.inf)
    lo = np.where(down, ratio, -np.inf)
    hi_id = np.argmin(hi, axis=2)
    lo_id = np.argmax(lo, axis=2)
    t_hi = np.take_along_axis(hi, hi_id[..., None], axis=2)[..., 0]
    t_lo = np.take_along_axis(lo, lo_id[..., None], axis=2)[..., 0]
    hi_id = np.where(np.isfinite(t_hi), hi_id, -1)
    lo_id = np.where(np.isfinite(t_lo), lo_id, -1)
    exists = ~dead & (t_lo <= t_hi + tol[..., 0])
    return _make(lines, px, py, ux, uy, t_lo, t_hi, exists, lo_id, hi_id)


def _make(lines, px, py, ux, uy, t_lo, t_hi, exists, lo_id, hi_id) -> Edges:
    t_hi = np.where(exists, np.maximum(t_hi, t_lo), 0.0)
    t_lo = np.where(exists, t_lo, 0.0)
    start = np.stack([px + t_lo * ux, py + t_lo * uy], axis=-1)
    end = np.stack([px + t_hi * ux, py + t_hi * uy], axis=-1)
    return Edges(line=np.array(lines), start=start, end=end, exists=exists, lo_id=lo_id, hi_id=hi_id,
                 length=t_hi - t_lo)


def strip_edges(c: np.ndarray, d: np.ndarray, lines: np.ndarray | None = None) -> Edges:
    """``polygon_edges`` for paired constraints (rows 2i = -n_i, 2i + 1 = n_i: cable i's strip
    lo_i <= n_i . lam <= hi_i with lo_i = -d_2i <= hi_i = d_2i+1), cheaper: a strip k bounds tau on a line
    (i, side) in one step,

        lo_k <= g + tau alpha <= hi_k,   g = n_k . p (p = n_i lo_i / |n_i|^2 or n_i hi_i / |n_i|^2),
        alpha = n_k . u,  u = +-(n_iy, -n_ix) / |n_i|  (+ lower line, - upper: the feasible side on the left).

    A parallel strip keeps a whole line or none of it (coincident lines: the lower id's edge is kept). Samples
    with a zero null-space row go through ``polygon_edges``."""
    return _chunked(_strip_chunk, c, d, lines)


def _strip_chunk(c: np.ndarray, d: np.ndarray, lines: np.ndarray) -> Edges:
    k_s, m, _ = c.shape
    rows = np.arange(k_s)[:, None]
    nx, ny = c[:, 1::2, 0], c[:, 1::2, 1]                                  # (K, n)
    lo, hi = -d[:, 0::2], d[:, 1::2]
    n2 = nx * nx + ny * ny
    strip, upper = lines // 2, (lines % 2).astype(bool)                    # (K, V)
    nxi, nyi, n2i = nx[rows, strip], ny[rows, strip], n2[rows, strip]
    inv = np.where(upper, -1.0, 1.0) / np.sqrt(np.where(n2i > 0, n2i, 1.0))
    ux, uy = nyi * inv, -nxi * inv
    val = np.where(upper, hi[rows, strip], lo[rows, strip]) / np.where(n2i > 0, n2i, 1.0)
    px, py = nxi * val, nyi * val
    alpha = nx[:, None, :] * ux[..., None] + ny[:, None, :] * uy[..., None]          # (K, V, n)
    gram = nx[:, None, :] * nxi[..., None] + ny[:, None, :] * nyi[..., None]
    g = gram * val[..., None]
    own = strip[..., None] == np.arange(nx.shape[1])[None, None, :]
    par = (np.abs(alpha) <= 1e-12 * np.sqrt(n2)[:, None, :]) & ~own
    bad = ~np.all(np.isfinite(lo), axis=1) | np.any(n2 <= 0, axis=1)
    scale = 1.0 + np.abs(np.where(np.isfinite(d), d, 0.0)).max(axis=1)
    free = own
    dead = np.zeros(lines.shape, dtype=bool)
    n_par = par.sum(axis=2)
    if n_par.any():
        # a parallel strip keeps all of the line or none of it; a line on one of its limit lines with the same
        # feasible side and a higher id is a duplicate of that line. One parallel strip per line is handled on
        # (K, V) arrays, more of them on the full (K, V, n) ones.
        free = own | par
        if n_par.max() == 1:
            k_p = np.argmax(par, axis=2)
            g_p = np.take_along_axis(g, k_p[..., None], axis=2)[..., 0]
            side = np.where(upper, 1.0, -1.0) * np.take_along_axis(gram, k_p[..., None], axis=2)[..., 0]
            dead |= (n_par == 1) & _parallel_hit(g_p, lo[rows, k_p], hi[rows, k_p], 1e-10 * scale[:, None], side,
                                                 k_p, lines)
        else:                 # e.g. the crossed CoGiRo layout: two groups of four parallel strips
            side = np.where(upper, 1.0, -1.0)[..., None] * gram
            hit = _parallel_hit(g, lo[:, None, :], hi[:, None, :], 1e-10 * scale[:, None, None], side,
                                np.arange(nx.shape[1])[None, None, :], lines[..., None])
            dead |= (par & hit).any(axis=2)
    r = 1.0 / np.where(free, 1.0, alpha)
    b1 = (lo[:, None, :] - g) * r
    b2 = (hi[:, None, :] - g) * r
    pos = alpha > 0
    low = np.where(free, -np.inf, np.where(pos, b1, b2))
    upp = np.where(free, np.inf, np.where(pos, b2, b1))
    lo_k = np.argmax(low, axis=2)
    hi_k = np.argmin(upp, axis=2)
    t_lo = np.take_along_axis(low, lo_k[..., None], axis=2)[..., 0]
    t_hi = np.take_along_axis(upp, hi_k[..., None], axis=2)[..., 0]
    pos_lo = np.take_along_axis(pos, lo_k[..., None], axis=2)[..., 0]
    pos_hi = np.take_along_axis(pos, hi_k[..., None], axis=2)[..., 0]
    lo_id = np.where(np.isfinite(t_lo), 2 * lo_k + ~pos_lo, -1)            # alpha > 0: strip k's lower limit
    hi_id = np.where(np.isfinite(t_hi), 2 * hi_k + pos_hi, -1)
    exists = ~dead & (t_lo <= t_hi + 1e-10 * scale[:, None])
    e = _make(lines, px, py, ux, uy, t_lo, t_hi, exists, lo_id, hi_id)
    if bad.any():
        idx = np.flatnonzero(bad)
        sub = _edges_chunk(c[idx], d[idx], lines[idx])
        for f in _FIELDS:
            getattr(e, f)[idx] = getattr(sub, f)
    return e


def _parallel_hit(g, lo, hi, tol, side, k, j):
    """A parallel strip k removes line j: the line lies outside the strip, or on one of its limit lines with the
    same feasible side (``side`` > 0: k's upper line) and that line's id is lower (a duplicate)."""
    out = (g < lo - tol) | (g > hi + tol)
    dup = ((np.abs(g - lo) <= tol) & (side < 0) & (2 * k < j)) | ((np.abs(g - hi) <= tol) & (side > 0) & (2 * k + 1 < j))
    return out | dup


def project_onto_polygon(edges: Edges, q: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest polygon point (N, 2) to q (N, 2) and its faces (N, 2) ((-1, -1) inside, (j, -1) on edge j,
    (j, k) at the vertex of lines j and k). ``inside`` (N,): q is feasible (returned as is)."""
    a, b = edges.start, edges.end
    e = b - a
    ee = (e * e).sum(-1)
    t = ((q[:, None, :] - a) * e).sum(-1) / np.where(ee > 0, ee, 1.0)
    t = np.where(ee > 0, np.clip(t, 0.0, 1.0), 0.0)
    p = a + t[..., None] * e
    dist = np.where(edges.exists, ((q[:, None, :] - p) ** 2).sum(-1), np.inf)
    rows = np.arange(q.shape[0])
    j = np.argmin(dist, axis=1)
    lam = p[rows, j]
    tj = t[rows, j]
    other = np.where(tj <= 0.0, edges.lo_id[rows, j], np.where(tj >= 1.0, edges.hi_id[rows, j], -1))
    faces = np.stack([edges.line[rows, j], other], axis=1)
    keep = inside | ~edges.nonempty
    lam[keep] = q[keep]
    faces[keep] = -1
    return lam, faces


def edges_centroid(edges: Edges) -> tuple[np.ndarray, np.ndarray]:
    """Area centroid (N, 2) and area (N,) from the directed edges (shoelace sums); the mean of the edge ends
    where the polygon degenerates to a segment or a point."""
    use = edges.exists & (edges.length > 0)
    a = np.where(use[..., None], edges.start, 0.0)
    b = np.where(use[..., None], edges.end, 0.0)
    cross = a[..., 0] * b[..., 1] - b[..., 0] * a[..., 1]
    area2 = cross.sum(axis=1)
    cx = ((a[..., 0] + b[..., 0]) * cross).sum(axis=1)
    cy = ((a[..., 1] + b[..., 1]) * cross).sum(axis=1)
    cnt = np.maximum(edges.exists.sum(axis=1), 1)
    ex = edges.exists[..., None]
    mean = (np.where(ex, edges.start, 0.0) + np.where(ex, edges.end, 0.0)).sum(axis=1) / (2 * cnt)[:, None]
    scale = 1.0 + np.where(ex, np.abs(edges.start), 0.0).max(axis=(1, 2))
    degenerate = np.abs(area2) <= 1e-12 * scale ** 2
    safe = np.where(degenerate, 1.0, 3.0 * area2)
    cen = np.stack([cx / safe, cy / safe], axis=1)
    return np.where(degenerate[:, None], mean, cen), np.where(degenerate, 0.0, 0.5 * area2)


def edges_vertices(edges: Edges) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (N, V, 2) counter-clockwise (rows past count repeat the last one) and count (N,): the start
    points of the edges of positive length (a zero-length edge is a line through an existing vertex)."""
    n_s, m, _ = edges.start.shape
    scale = 1.0 + np.where(edges.exists[..., None], np.abs(edges.start), 0.0).max(axis=(1, 2))
    use = edges.exists & (edges.length > 1e-9 * scale[:, None])
    point = edges.exists.any(axis=1) & ~use.any(axis=1)            # a single point (or thinner)
    use[point, np.argmax(edges.exists[point], axis=1)] = True
    cnt = use.sum(axis=1)
    centre = np.where(use[..., None], edges.start, 0.0).sum(axis=1) / np.maximum(cnt, 1)[:, None]
    ang = np.arctan2(edges.start[..., 1] - centre[:, None, 1], edges.start[..., 0] - centre[:, None, 0])
    order = np.argsort(np.where(use, ang, np.inf), axis=1, kind="stable")
    v = np.take_along_axis(edges.start, order[..., None], axis=1)
    vmax = max(int(cnt.max(initial=0)), 1)
    v = v[:, :vmax]
    col = np.arange(vmax)[None, :]
    last = v[np.arange(n_s), np.maximum(cnt - 1, 0)]
    v = np.where((col >= cnt[:, None])[..., None], last[:, None, :], v)
    return v, cnt
