"""Wrenches the cables can produce, as half-spaces (the H-representation of a zonotope), and a straight-cable
structure for it.

A cable structure at a pose gives the wrenches w = H tx + offset, with tx_lo <= tx <= tx_hi per cable (H is
(dof, n)). That set is a zonotope: centre c = offset + H (tx_lo + tx_hi) / 2 and generators g_j = H_j (tx_hi - tx_lo)_j / 2.
Its facets are normal to every (dof - 1)-subset S of the generators: w is producible iff for every such S with
normal nu (nu . g_j = 0 for j in S), |nu . (w - c)| <= sum_j |nu . g_j|.

Normals without a determinant per subset: with B a basis of dof generators and G^ = B^-1 G = [I | R], a normal
nu = B^-T z satisfies nu . g_j = z_j on the basis and z . r on the other columns. For a subset made of dof-1-c basis
columns and c columns C of R, z is zero on the chosen basis indices and, on the c+1 others M, the generalized cross
product of the columns R[M, C] (c x c minors). With n cables that is C(n, dof-1) facet pairs; with 8 cables and 6 DOF,
56 pairs, each found with 2 x 2 determinants at most after one 6 x 6 inverse per pose.
Degenerate subsets (parallel generators) give no facet; the representation assumes H has full rank dof.
"""
from __future__ import annotations

from functools import lru_cache
from itertools import combinations

import numpy as np

from ..description.robot import Robot
from ..errors import InfeasiblePlanError
from ..statics.geometry import cable_geometry

# A basis whose |det| relative to the product of its column norms is below this is not used.
_BASIS_TOL = 1e-6


@lru_cache(maxsize=16)
def _subsets(n: int, dof: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Facet subsets grouped by c, the number of non-basis columns: (c, support (S_c, c + 1), cols (S_c, c)).

    support: basis indices where z may be non-zero; cols: columns of R in the subset."""
    r = n - dof
    out = []
    for c in range(0, min(r, dof - 1) + 1):
        sup, cls = [], []
        for cols in combinations(range(r), c):
            for ident in combinations(range(dof), dof - 1 - c):
                sup.append([i for i in range(dof) if i not in ident])
                cls.append(list(cols))
        out.append((c, np.array(sup, dtype=np.intp).reshape(len(sup), c + 1),
                    np.array(cls, dtype=np.intp).reshape(len(cls), c)))
    return out


def _sparse_dot(zs: np.ndarray, support: np.ndarray, x: np.ndarray) -> np.ndarray:
    """sum_i zs[p, s, i] x[p, support[s, i], :]: rows of z (sparse) times x (N, dof, k) -> (N, m, k)."""
    n_pose, m, width = zs.shape
    dense = np.zeros((n_pose, m, x.shape[1]))
    rows = np.arange(m)
    for i in range(width):                  # (row, support[row, i]) pairs are distinct for one i; padding adds 0
        dense[:, rows, support[:, i]] += zs[:, :, i]
    return dense @ x


def _det(m: np.ndarray) -> np.ndarray:
    """Determinants of (..., c, c) arrays, explicit for c <= 2."""
    c = m.shape[-1]
    if c == 1:
        return m[..., 0, 0]
    if c == 2:
        return m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
    return np.linalg.det(m)


def _basis(gen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pose, a column order putting a well-conditioned basis first. gen (N, dof, n) -> order (N, n), B^-1."""
    n_pose, dof, n = gen.shape
    norms = np.linalg.norm(gen, axis=1) + 1e-300                       # (N, n)
    order = np.tile(np.arange(n), (n_pose, 1))
    quality = np.full(n_pose, -1.0)
    for cand in combinations(range(n), dof):
        todo = quality < _BASIS_TOL
        if not todo.any():
            break
        idx = np.flatnonzero(todo)
        cand = list(cand)
        q = np.abs(np.linalg.det(gen[idx][:, :, cand])) / np.prod(norms[idx][:, cand], axis=1)
        better = q > quality[idx]
        rest = [j for j in range(n) if j not in cand]
        order[idx[better]] = cand + rest
        quality[idx[better]] = q[better]
    if (quality < 1e-12).any():
        k = int(np.flatnonzero(quality < 1e-12)[0])
        raise InfeasiblePlanError(f"the cable structure has rank below {dof} at path point {k}: the cables cannot "
                                  f"control every axis there")
    basis = np.take_along_axis(gen, order[:, None, :dof], axis=2)
    return order, np.linalg.inv(basis)


def _facets(H: np.ndarray, offset: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray, full: bool = False):
    """Facets in basis coordinates: z values (N, m, width) at basis indices support (m, width), bound (N, m),
    B^-1 (N, dof, dof), centre (N, dof), generator scale (N,); with full, also the column order (N, n) (basis
    first) and z . r on the non-basis columns (N, m, n - dof).

    w is producible iff |z . B^-1 (w - centre)| <= bound for every facet row."""
    H = np.asarray(H, dtype=float)
    n_pose, dof, n = H.shape
    half = 0.5 * (np.asarray(tx_hi, float) - np.asarray(tx_lo, float))
    centre = np.asarray(offset, float) + np.einsum("pdn,pn->pd", H, 0.5 * (np.asarray(tx_hi, float) +
                                                                           np.asarray(tx_lo, float)))
    gen = H * half[:, None, :]
    order, binv = _basis(gen)
    gen_sorted = np.take_along_axis(gen, order[:, None, :], axis=2)
    R = binv @ gen_sorted[:, :, dof:]                                      # (N, dof, n - dof)
    groups = _subsets(n, dof)
    width = groups[-1][0] + 1                                              # largest support
    m = sum(g[1].shape[0] for g in groups)
    # z is sparse: at most `width` non-zeros per row, at basis indices `support` (padding: index 0, value 0).
    zs = np.zeros((n_pose, m, width))
    support = np.zeros((m, width), dtype=np.intp)
    first = 0
    for c, sup, cols in groups:
        rows = slice(first, first + sup.shape[0])
        first += sup.shape[0]
        support[rows, :c + 1] = sup
        if c == 0:
            zs[:, rows, 0] = 1.0
            continue
        sub = R[:, sup[:, :, None], cols[:, None, :]]                      # (N, S_c, c + 1, c)
        for i in range(c + 1):
            keep = [a for a in range(c + 1) if a != i]
            zs[:, rows, i] = (-1) ** i * _det(sub[:, :, keep, :])
    zR = _sparse_dot(zs, support, R)                                       # z . r for every non-basis column
    bound = np.abs(zs).sum(axis=2) + np.abs(zR).sum(axis=2)
    if full:
        return zs, support, bound, binv, centre, np.abs(gen).max(axis=(1, 2)), order, zR
    return zs, support, bound, binv, centre, np.abs(gen).max(axis=(1, 2))


@lru_cache(maxsize=16)
def subset_cables(n: int, dof: int) -> np.ndarray:
    """The (dof - 1)-subsets of n cables in lexicographic order (the canonical facet order), (C(n, dof - 1), dof - 1)."""
    return np.array(list(combinations(range(n), dof - 1)), dtype=np.intp).reshape(-1, dof - 1)


@lru_cache(maxsize=16)
def _row_positions(n: int, dof: int) -> np.ndarray:
    """Per facet row of _facets, the column positions (in the per-pose order, basis first) of its subset."""
    out = []
    for c, sup, cols in _subsets(n, dof):
        for k in range(sup.shape[0]):
            out.append([i for i in range(dof) if i not in sup[k]] + [dof + j for j in cols[k]])
    return np.array(out, dtype=np.intp).reshape(-1, dof - 1)


def subset_facets(H: np.ndarray, offset: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray):
    """The facets of the producible wrenches in the canonical subset order (subset_cables), unnormalized.

    For the (dof - 1)-subset S of generators, nu_S is their generalized cross product (its norm is the volume they
    span; the sign per pose is arbitrary). w is producible iff |nu_S . (w - centre)| <= sum_j |nu_S . g_j| for every
    S. Returns unit_facets' four arrays (its row order) and nu (N, m, dof), nu . g_j (N, m, n) per cable j."""
    zs, support, bound, binv, centre, gen_scale, order, _ = _facets(H, offset, tx_lo, tx_hi, full=True)
    normal = _sparse_dot(zs, support, binv)                                   # rows z^T B^-1, (N, m, dof)
    n_pose, dof, n = np.shape(H)
    m = zs.shape[1]
    orders, which = np.unique(order, axis=0, return_inverse=True)            # few distinct column orders
    cables = orders[:, _row_positions(n, dof)]                                # (U, m, dof - 1)
    key = (np.int64(1) << cables.astype(np.int64)).sum(axis=2)
    canon_key = (np.int64(1) << subset_cables(n, dof).astype(np.int64)).sum(axis=1)
    sorter = np.argsort(canon_key)
    idx = sorter[np.searchsorted(canon_key, key, sorter=sorter)]              # canonical index of every row
    perm = np.empty_like(idx)
    np.put_along_axis(perm, idx, np.broadcast_to(np.arange(m), idx.shape), axis=1)
    perm = perm[np.ravel(which)]
    det_b = 1.0 / np.linalg.det(binv)                                         # nu_S = det(B) B^-T z
    nu = np.take_along_axis(normal, perm[:, :, None], axis=1) * det_b[:, None, None]
    gen = np.asarray(H, float) * (0.5 * (np.asarray(tx_hi, float) - np.asarray(tx_lo, float)))[:, None, :]
    val = nu @ gen
    unit, scaled, ok = _unit(normal, bound, gen_scale)
    return unit, scaled, centre, ok, nu, val


def _unit(normal: np.ndarray, bound: np.ndarray, gen_scale: np.ndarray):
    """Unit normals, bounds scaled alike, and the valid rows (False: a degenerate subset, its row is zero)."""
    length = np.linalg.norm(normal, axis=2)
    ok = length > 1e-12 * np.maximum(bound, 1e-300) / np.maximum(gen_scale, 1e-300)[:, None]
    scale = np.where(ok, 1.0 / np.where(ok, length, 1.0), 0.0)
    return normal * scale[..., None], bound * scale, ok


def unit_facets(H: np.ndarray, offset: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Facet pairs of the producible wrenches {H tx + offset : tx_lo <= tx <= tx_hi}: w is producible iff
    |normal . (w - centre)| <= bound on every valid row.

    H (N, dof, n), offset (N, dof), tx_lo, tx_hi (N, n). Returns unit normals (N, m, dof), bound (N, m),
    centre (N, dof) and valid (N, m) bool (False: a degenerate subset, its row is zero), m = C(n, dof - 1).
    """
    zs, support, bound, binv, centre, gen_scale = _facets(H, offset, tx_lo, tx_hi)
    normal = _sparse_dot(zs, support, binv)                                                     # rows z^T B^-1, (N, m, dof)
    unit, scaled, ok = _unit(normal, bound, gen_scale)
    return unit, scaled, centre, ok


def zonotope_halfspaces(H: np.ndarray, offset: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Half-spaces F w <= g of the producible wrenches {H tx + offset : tx_lo <= tx <= tx_hi}.

    H (N, dof, n), offset (N, dof), tx_lo, tx_hi (N, n). Returns F (N, 2 m, dof) with unit rows and g (N, 2 m),
    m = C(n, dof - 1); rows of degenerate subsets are zero with g = 1.
    """
    normal, bound, centre, ok = unit_facets(H, offset, tx_lo, tx_hi)
    nc = np.einsum("psd,pd->ps", normal, centre)
    F = np.concatenate([normal, -normal], axis=1)
    g = np.concatenate([bound + nc, bound - nc], axis=1)
    g = np.where(np.concatenate([ok, ok], axis=1), g, 1.0)
    return F, g


def time_scale_needed(H: np.ndarray, offset: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray,
                      w_static: np.ndarray, w_motion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest k^2 >= 0 per pose such that w_static + w_motion / k^2 is producible (0 when k = 1 is not needed
    below 1), and a mask of poses where even w_static is not producible.

    Slowing a motion uniformly by k divides the motion part of the required wrench (A s_ddot + B s_dot^2) by k^2.
    H (N, dof, n), offset (N, dof), tx_lo, tx_hi (N, n), w_static, w_motion (N, dof). Returns (N,), (N,) bool.
    """
    zs, support, bound, binv, centre, _ = _facets(H, offset, tx_lo, tx_hi)
    xs = np.einsum("pij,pj->pi", binv, np.asarray(w_static, float) - centre)
    xm = np.einsum("pij,pj->pi", binv, np.asarray(w_motion, float))
    ps = _sparse_dot(zs, support, xs[:, :, None])[..., 0]
    pm = _sparse_dot(zs, support, xm[:, :, None])[..., 0]
    k2 = np.zeros(zs.shape[0])
    bad = np.zeros(zs.shape[0], dtype=bool)
    for sign in (1.0, -1.0):
        slack = bound - sign * ps
        push = sign * pm
        bad |= (slack < -1e-9 * (bound + np.abs(ps))).any(axis=1)
        ratio = np.where(push > 0, push / np.where(slack > 0, slack, 1e-300), 0.0)
        k2 = np.maximum(k2, ratio.max(axis=1))
    return k2, bad


def straight_structure(robot: Robot):
    """structure_fn for straight, massless cables: columns [u; r x u] (dof rows), tensions in
    [tension_min, tension_max], offset 0. u: unit vector from the attachment toward the anchor, r = R b."""
    dof = robot.dof

    def structure(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        geo = cable_geometry(robot, poses)
        to_anchor = robot.anchor_world_m[None] - geo.attach_world_m
        u = to_anchor / np.linalg.norm(to_anchor, axis=2, keepdims=True)          # (N, n, 3)
        cols = np.concatenate([u, np.cross(geo.arm_world_m, u)], axis=2)          # (N, n, 6)
        H = np.swapaxes(cols, 1, 2)[:, :dof, :]
        n_pose = H.shape[0]
        lo = np.broadcast_to(robot.tension_min_N, (n_pose, robot.n_cables)).copy()
        hi = np.broadcast_to(robot.tension_max_N, (n_pose, robot.n_cables)).copy()
        return H, np.zeros((n_pose, dof)), lo, hi

    def column_curvature(derivs, s, lo, hi, breaks=None):
        from .certify import chord_curvature  # certify imports this module
        with np.errstate(all="ignore"):       # the cells at breaks join two pieces of a batch: not used
            return chord_curvature(robot, derivs, s, lo, hi)

    column_curvature.accepts_breaks = True            # certify.grid_tensions may batch pieces
    structure.column_curvature = column_curvature     # bounds of the columns' second derivatives (certify.py)
    return structure
