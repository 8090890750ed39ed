"""Tension limits of a sampled toppra motion certified per grid cell, with a bound (docs/trajectories.md).

Cell [s_i, s_{i+1}], length h, t = (s - s_i) / h; the path is one polynomial on the cell (the grid holds its
breaks; the caller passes its derivatives up to that degree). Every sample k of the cell needs its required wrench
w_k (computed exactly, no structure) to lie in Z(s_k) = {c + G tau : |tau|_inf <= 1}; the structure is evaluated at
the grid points only.

1. Z(s) contains the zonotope interpolated linearly between the ends (centre and generators), eroded by
   E = h^2/8 (sum_j G2_j + C2), G2_j >= max |g_j''| and C2 >= max |c''| on the cell (support functions are
   1-Lipschitz in c and every g_j; the linear interpolation's error of a C^2 function is <= h^2/8 max |f''|).
2. At the ends, coefficients tau_l, tau_r of the time law's wrench (G tau = w - c up to a measured residual),
   built on the face the ray from the centre leaves the zonotope through; mu = 1 - max |tau|_inf.
3. Along the cell tau(t) = (1 - t) tau_l + t tau_r gives a point P(t) of the interpolated zonotope with the ball
   of radius mu rho inside it, rho = (rho_l + rho_r - sum_j |Delta g_j|) / 2 (rho_i the smallest facet half-width),
   and w_lin(t) - P(t) = residuals + t (1 - t) Delta G Delta tau exactly.
4. So every sample keeps the tension limits when mu rho - E - max residual - |Delta G|_F |Delta tau| / 4 - delta > 0,
   delta = max_k |w_k - w_lin(t_k)|; the other cells' samples are checked exactly.

G2, C2: from the structure function's ``column_curvature(derivs, s, lo, hi)`` (straight cables: chord_curvature,
the chain rule from the path's derivative bounds and the chord length; the planner's sag-aware structure with the
exact catenary: sag_bounds.py, interval Taylor enclosures). A structure without it (the paper and parabolic
models, pulleys) gets E estimated from the grid (SAFETY x second differences): no proof (cells.proven False).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InfeasiblePlanError
from ..statics.geometry import cable_geometry
from ..statics.wrench import path_wrench_coefficients
from .tension import subset_cables, subset_facets

_ROUND = 1e-9           # relative allowance for rounding in the bound's arithmetic
TIE = 1e-6              # facets whose gauge ratio is within this fraction of the largest share its face
SAFETY = 8.0            # structures without derivative bounds: max |g''| taken as 8 x the grid's second differences


@dataclass(frozen=True)
class CellData:
    """What the certificate needs between grid points (module docstring); N cells, n cables, m facet subsets.

    gen (N + 1, dof, n), centre (N + 1, dof): the zonotope's generators and centre at the grid points; nu
    (N + 1, m, dof), val (N + 1, m, n): subset normals and nu . g_j (tension.subset_facets); half_width (N + 1, m):
    sum_{j not in S} |nu . g_j|; in_s (m, n): the subsets' cables; inradius (N + 1,): the centred zonotope's;
    shift (N,): sum_j |Delta g_j|; shift_f (N,): sqrt(sum_j |Delta g_j|^2); erosion (N,): h^2/8 (sum_j G2_j + C2);
    proven: erosion is a bound (the structure declared column_curvature); val_scale (N + 1,): max |nu . g_j| (a
    facet fixes cable j's coefficient where j is off its subset and |nu . g_j| > 1e-9 val_scale: _facet_fixes);
    """

    gen: np.ndarray
    centre: np.ndarray
    nu: np.ndarray
    val: np.ndarray
    half_width: np.ndarray
    in_s: np.ndarray
    inradius: np.ndarray
    shift: np.ndarray
    shift_f: np.ndarray
    erosion: np.ndarray
    proven: bool
    val_scale: np.ndarray


@dataclass(frozen=True)
class GridTension:
    """Tension data at a piece's grid points s (N + 1,). dof rows of the wrench (N, N m).

    a, b, c (N + 1, dof): the wrench coefficients A, B, C (w = A s_ddot + B s_dot^2 + C); alpha, beta, gamma
    (N + 1, 2 m): facet slack gamma - alpha u - beta x (unit normals, exact box; invalid rows 0, 0, inf); bound
    (N + 1, 2 m): the facet half-widths (0 on invalid rows); cells: the certificate's data (None: the structure
    declares no derivative bounds, no cell is certified).
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    bound: np.ndarray
    valid: np.ndarray
    cells: CellData | None


def structure_at(structure_fn, q: np.ndarray, dof: int):
    """structure_fn at poses q (N, 6), cut to dof rows; InfeasiblePlanError where a cable's Tx interval is empty.

    Returns H (N, dof, n), offset (N, dof), tx_lo, tx_hi (N, n)."""
    H, offset, lo, hi = structure_fn(q)
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & (hi >= lo))
    if bad.any():
        k, j = (int(x[0]) for x in np.nonzero(bad))
        raise InfeasiblePlanError(f"no tension of cable {j} keeps its limits at pose "
                                  f"[{', '.join(f'{x:.4g}' for x in q[k])}] on the path")
    return np.asarray(H, float)[:, :dof], np.asarray(offset, float)[:, :dof], lo, hi


def path_derivative_bounds(derivs: list[np.ndarray], s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell and axis, bounds (N, 6) of max |q'| and max |q''| over the cell.

    derivs: q and its derivatives at the grid points s (N + 1,), [q, q', q'', ..., q^(d)] each (N + 1, 6), for a
    path that is one polynomial of degree d on each cell, evaluated at a cell's left end on that cell's polynomial
    (scipy's PPoly does: a break belongs to the piece on its right): the Taylor expansion from the left end is
    exact, so |q^(m)(s)| <= sum_{k >= m} |q^(k)(s_i)| h^(k - m) / (k - m)!. (The right end's higher derivatives
    may belong to the next piece: not used.)"""
    h = np.diff(s)[:, None]
    d = len(derivs) - 1
    if d < 2:
        raise ValueError("path_derivative_bounds needs q, q' and q'' at least")
    return tuple(sum(np.abs(derivs[k][:-1]) * h ** (k - m) / math.factorial(k - m) for k in range(m, d + 1))
                 for m in (1, 2))


def chord_column_bounds(robot, q: np.ndarray, m1: np.ndarray, m2: np.ndarray, s: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bounds (N, n) of |H_j|, |H_j'|, |H_j''| over each cell for straight-cable columns H_j = [u_j; r_j x u_j].

    q (N + 1, 6) grid poses; m1, m2 (N, 6) path_derivative_bounds. Chain rule (docs/trajectories.md): Euler-angle
    rates map to omega through unit axis vectors, so |omega_s| <= W1 = |theta'|_1 and |omega_s'| <= W2 =
    |theta''|_1 + W1^2; r = R b: |r'| <= W1 |b|, |r''| <= (W2 + W1^2) |b|; the attachment B = p + r; u = (A - B) / L:
    |u'| <= |B'| / L, |u''| <= |B''| / L + 3 |B'|^2 / L^2 with L the chord's lower bound on the cell. inf where that
    bound is not positive."""
    h = np.diff(s)[:, None]
    P1 = np.linalg.norm(m1[:, :3], axis=1)[:, None]
    P2 = np.linalg.norm(m2[:, :3], axis=1)[:, None]
    W1 = m1[:, 3:].sum(axis=1)[:, None]
    W2 = m2[:, 3:].sum(axis=1)[:, None] + W1 * W1
    b = np.linalg.norm(robot.attach_platform_m, axis=1)[None, :]
    r1, r2 = W1 * b, (W2 + W1 * W1) * b
    d1, d2 = P1 + r1, P2 + r2
    chord = cable_geometry(robot, q).chord_m
    L = 0.5 * (chord[:-1] + chord[1:] - h * d1)
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = np.where(L > 0, d1 / L, np.inf)
        u2 = np.where(L > 0, d2 / L + 3.0 * d1 * d1 / (L * L), np.inf)
    H0 = np.broadcast_to(np.sqrt(1.0 + b * b), u1.shape)
    H1 = np.hypot(u1, r1 + b * u1)
    H2 = np.hypot(u2, r2 + 2.0 * r1 * u1 + b * u2)
    return H0, H1, H2


def chord_curvature(robot, derivs: list[np.ndarray], s: np.ndarray, lo: np.ndarray, hi: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, bounds of max |g_j''| (N, n) and max |c''| (N,) for straight cables (columns [u; r x u], offset 0):
    g_j = (hi - lo)_j / 2 H_j and c = sum_j (hi + lo)_j / 2 H_j with constant limits (inf where they change).
    derivs: the path's derivatives at the grid points (path_derivative_bounds). Cell by cell: the cells between
    two pieces of a batch (grid_tensions) give values that are not used."""
    m1, m2 = path_derivative_bounds(derivs, s)
    _, _, H2 = chord_column_bounds(robot, derivs[0], m1, m2, s)
    const = ((np.diff(lo, axis=0) == 0.0) & (np.diff(hi, axis=0) == 0.0)).all(axis=1)
    g2 = np.where(const[:, None], 0.5 * (hi - lo)[:-1] * H2, np.inf)
    c2 = np.where(const, (np.abs(0.5 * (hi + lo))[:-1] * H2).sum(axis=1), np.inf)
    return g2, c2


def grid_tension(robot, structure_fn, derivs: list[np.ndarray], s: np.ndarray, structure=None, columns=None
                 ) -> GridTension:
    """Tension data along a path at grid points s (N + 1,). derivs: [q, dq/ds, d2q/ds2, ..., q^(d)] at the grid
    points, each (N + 1, 6), with d the degree of the path's polynomial on each cell (the grid holds its breaks):
    the certificate's derivative bounds rest on it (path_derivative_bounds). structure: (H, offset, lo, hi) at
    the grid points and columns: (G2, C2) per cell when already computed (grid_tensions)."""
    q, q1, q2 = derivs[:3]
    dof = robot.dof
    a, b, c = (x[:, :dof] for x in path_wrench_coefficients(robot, q, q1, q2))
    H, offset, lo, hi = structure_at(structure_fn, q, dof) if structure is None else structure
    normal, bound, centre, ok, nu, val = subset_facets(H, offset, lo, hi)
    F = np.concatenate([normal, -normal], axis=1)
    valid = np.concatenate([ok, ok], axis=1)
    nc = np.einsum("prd,pd->pr", normal, centre)
    g = np.concatenate([bound + nc, bound - nc], axis=1)
    alpha = np.where(valid, np.einsum("prd,pd->pr", F, a), 0.0)
    beta = np.where(valid, np.einsum("prd,pd->pr", F, b), 0.0)
    gamma = np.where(valid, g - np.einsum("prd,pd->pr", F, c), np.inf)
    cells = None
    if s.size > 1:
        curvature = getattr(structure_fn, "column_curvature", None)
        if columns is not None:
            curvature = lambda *args: columns                                    # noqa: E731
        cells = _cell_data(robot, derivs, s, centre, nu, val, lo, hi, H * (0.5 * (hi - lo))[:, None, :], bound, ok,
                           curvature)
    return GridTension(s=s, a=a, b=b, c=c, alpha=alpha, beta=beta, gamma=gamma,
                       bound=np.where(valid, np.concatenate([bound, bound], axis=1), 0.0), valid=valid, cells=cells)


def grid_tensions(robot, structure_fn, derivs_list: list[list[np.ndarray]], s_list: list[np.ndarray]
                  ) -> list[GridTension]:
    """grid_tension of several pieces (one path each, grids s_list), with the structure and the column bounds
    evaluated once over all their grid points (numpy's cost per call, not per point, dominates them on ~100-point
    pieces); the facets and the rest piece by piece (their large intermediate arrays stay in cache). The same
    results as piece by piece; a structure whose column_curvature does not take ``breaks`` (or none: the grid
    estimate looks across cells) is done piece by piece."""
    curvature = getattr(structure_fn, "column_curvature", None)
    if len(s_list) < 2 or curvature is None or not getattr(curvature, "accepts_breaks", False):
        return [grid_tension(robot, structure_fn, d, s) for d, s in zip(derivs_list, s_list)]
    sizes = np.array([s.size for s in s_list])
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    order = max(len(d) for d in derivs_list)
    # A polynomial of lower degree has zero higher derivatives.
    derivs = [np.concatenate([d[k] if k < len(d) else np.zeros_like(d[0]) for d in derivs_list]) for k in range(order)]
    s = np.concatenate(s_list)
    H, offset, lo, hi = structure_at(structure_fn, derivs[0], robot.dof)
    g2, c2 = curvature(derivs, s, lo, hi, breaks=first[1:] - 1)       # the cells joining two pieces: not used
    out = []
    for d, sp, o, n in zip(derivs_list, s_list, first, sizes):
        pt, cl = slice(o, o + n), slice(o, o + n - 1)
        out.append(grid_tension(robot, structure_fn, d, sp, structure=(H[pt], offset[pt], lo[pt], hi[pt]),
                                columns=(g2[cl], c2[cl])))
    return out


def _cell_data(robot, derivs, s, centre, nu, val, lo, hi, gen, bound, ok, curvature) -> CellData:
    """The certificate's data (CellData). curvature: the structure's column_curvature (a bound), or None: the
    columns' second derivatives are then estimated (the larger of the straight chords' bound scaled to the
    column and SAFETY times the grid's second differences), an assumption, not a bound (proven False)."""
    h = np.diff(s)
    if curvature is not None:
        g2, c2 = curvature(derivs, s, lo, hi)
        erosion = h * h / 8.0 * (np.asarray(g2, float).sum(axis=1) + np.asarray(c2, float))
    else:
        m1, m2 = path_derivative_bounds(derivs, s)
        _, _, H2 = chord_column_bounds(robot, derivs[0], m1, m2, s)
        size = np.linalg.norm(gen, axis=1)                                       # (N + 1, n): |g_j|
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(hi > lo, np.abs(hi + lo) / (hi - lo), 0.0)          # |mid_j| / half_j
        geo = ((1.0 + np.maximum(ratio[:-1], ratio[1:])) * np.maximum(size[:-1], size[1:]) * H2).sum(axis=1)
        cols = np.concatenate([centre[:, :, None], gen], axis=2)
        erosion = h * h / 8.0 * np.maximum(geo, SAFETY * _second_differences(cols, s))
    n = val.shape[2]
    in_s = np.zeros((val.shape[1], n), dtype=bool)
    np.put_along_axis(in_s, subset_cables(n, robot.dof), True, axis=1)
    step = np.linalg.norm(np.diff(gen, axis=0), axis=1)                       # (N, n)
    inradius = np.where(ok.any(axis=1), np.where(ok, bound, np.inf).min(axis=1), 0.0)      # no facet: nothing
    aval = np.abs(val)
    return CellData(gen=gen, centre=centre, nu=nu, val=val, half_width=(aval * ~in_s[None]).sum(axis=2),
                    in_s=in_s, inradius=inradius, shift=step.sum(axis=1),
                    shift_f=np.sqrt((step * step).sum(axis=1)), erosion=erosion, proven=curvature is not None,
                    val_scale=aval.max(axis=(1, 2)))


def _facet_fixes(cd: CellData, g: np.ndarray) -> np.ndarray:
    """(K, m, n): sign(nu . g_j) where the facet fixes cable j's coefficient (j off its subset, |nu . g_j| not
    zero), else 0; at grid points g only (the near-boundary cells need it)."""
    val = cd.val[g]
    clear = (np.abs(val) > 1e-9 * cd.val_scale[g][:, None, None]) & ~cd.in_s[None]
    return np.where(clear, np.sign(val), 0.0)


def _second_differences(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Per cell (N,), the larger second divided difference norm of f (N + 1, dof, k) over the two three-point
    spans containing the cell, summed over the k columns; inf for a one-cell piece (no span)."""
    n_cell = s.size - 1
    if n_cell < 2:
        return np.full(n_cell, np.inf)
    h = np.diff(s)
    d1 = np.diff(f, axis=0) / h[:, None, None]
    d2 = np.linalg.norm(2.0 * np.diff(d1, axis=0) / (h[:-1] + h[1:])[:, None, None], axis=1).sum(axis=1)
    return np.maximum(np.concatenate([[0.0], d2]), np.concatenate([d2, [0.0]]))


def _law_wrench(gt: GridTension, u: np.ndarray, x_a: np.ndarray, x_b: np.ndarray):
    """The law's wrench A u + B x + C at every cell's left and right end (N, dof) each."""
    return (gt.a[:-1] * u[:, None] + gt.b[:-1] * x_a[:, None] + gt.c[:-1],
            gt.a[1:] * u[:, None] + gt.b[1:] * x_b[:, None] + gt.c[1:])


def wrench_deviation(gt: GridTension, u: np.ndarray, x_a: np.ndarray, x_b: np.ndarray, cell: np.ndarray,
                     s_path: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Per cell (N,), the largest |w - w_lin| over its samples (N, N m): w (K, dof) the samples' exact wrench at
    path points s_path (K,) in cells cell (K,); w_lin the affine interpolation of A u + B x + C between the ends."""
    w_l, w_r = _law_wrench(gt, u, x_a, x_b)
    h = np.diff(gt.s)
    t = ((s_path - gt.s[cell]) / h[cell])[:, None]
    dev = np.linalg.norm(w - (w_l[cell] + t * (w_r - w_l)[cell]), axis=1)
    out = np.zeros(h.size)
    if cell.size and (np.diff(cell) >= 0).all():                  # samples in time order: one run per cell
        starts = np.concatenate([[0], np.flatnonzero(np.diff(cell)) + 1])
        out[cell[starts]] = np.maximum.reduceat(dev, starts)
    else:
        np.maximum.at(out, cell, dev)
    return out


def _gauge_ratio(cd: CellData, g: np.ndarray, y: np.ndarray):
    """|nu_S . y| / half_width_S per facet (K, m), nu_S . y, and the gauge lambda (K,) (y is in lambda Z)."""
    e = np.einsum("prd,pd->pr", cd.nu[g], y)
    hw = cd.half_width[g]
    ratio = np.where(hw > 0.0, np.abs(e) / np.where(hw > 0.0, hw, 1.0), np.where(e != 0.0, np.inf, 0.0))
    return ratio, e, ratio.max(axis=1)


def _gauge(cd: CellData, g: np.ndarray, y: np.ndarray):
    """At grid points g (K,) and wrenches y (K, dof) about the centre: the gauge lambda = max_S |nu_S . y| /
    half_width_S (y is in lambda Z) and the face it lies on: the cables a facet of (nearly) largest ratio fixes at
    +-lambda (off the facet's subset, nu . g_j not zero), fixed (K, n) bool, and their signs (K, n)."""
    ratio, e, lam = _gauge_ratio(cd, g, y)
    tied = (ratio >= lam[:, None] * (1.0 - TIE)).astype(float)                    # (K, m)
    fixes = _facet_fixes(cd, g)
    vote = np.einsum("pr,prn->pn", tied * np.sign(e), fixes)
    count = np.einsum("pr,prn->pn", tied, np.abs(fixes))
    fixed = (count > 0) & (np.abs(vote) == count)                                 # agreeing facets only
    return lam, fixed, np.sign(vote)


def _tensions_on_face(cd: CellData, g: np.ndarray, y: np.ndarray, lam: np.ndarray, fixed: np.ndarray,
                      signs: np.ndarray):
    """Generator coefficients tau (K, n): lambda * signs on the fixed cables, least squares (minimum norm) on the
    others so that G tau = y; and the residual |y - G tau| (K,) (any tau serves: its bound and residual count)."""
    G = cd.gen[g]                                                                 # (K, dof, n)
    gram_all = np.einsum("kdi,kdj->kij", G, G)                                    # (K, n, n)
    n = G.shape[2]
    tau = np.where(fixed, lam[:, None] * signs, 0.0)
    free = (~fixed).astype(float)
    with np.errstate(invalid="ignore", over="ignore"):
        rhs = free * (np.einsum("kdi,kd->ki", G, y) - np.einsum("kij,kj->ki", gram_all, tau))
        gram = gram_all * free[:, :, None] * free[:, None, :]
        scale = np.trace(gram, axis1=1, axis2=2) + 1e-300
        # Fixed columns: identity rows (t = 0); a tiny ridge on the free ones selects the minimum-norm solution.
        gram += (1e-12 * scale)[:, None, None] * np.eye(n) + (1.0 - free)[:, :, None] * np.eye(n)
        good = np.isfinite(lam) & np.isfinite(gram).all(axis=(1, 2)) & np.isfinite(rhs).all(axis=1)
        gram[~good] = np.eye(n)
        rhs[~good] = 0.0
        tau = tau + free * np.linalg.solve(gram, rhs[..., None])[..., 0]
        res = np.linalg.norm(y - np.einsum("kdn,kn->kd", G, tau), axis=1)
    tau[~good] = np.inf
    return tau, np.where(good, res, np.inf)


def cell_margins(gt: GridTension, u: np.ndarray, x_a: np.ndarray, x_b: np.ndarray, delta: np.ndarray
                 ) -> np.ndarray:
    """Certified lower bound (N,) of every sample's distance inside its zonotope (N, N m) per cell, for the law
    s_ddot = u (N,) with s_dot^2 from x_a to x_b across the cell and the samples' wrench within delta (N,) of its
    affine interpolation (wrench_deviation). > 0: every sample of the cell keeps the tension limits; -inf where
    the structure gives no bound.

    Bound (module docstring): mu rho - E - r, with tau_l, tau_r coefficients of the end wrenches, mu = 1 -
    max |tau|_inf, rho = (rho_l + rho_r - sum_j |Delta g_j|) / 2 the inradius's lower bound on the interpolated
    zonotope, E the interpolation erosion and r = residuals + |Delta G|_F |Delta tau| / 4 + delta; the best of
    the coefficients built on each end's own face, both on the left end's, both on the right end's. Cells deep
    inside need no coefficients: the first-order bound from the ends' gauges suffices there."""
    cd = gt.cells
    if cd is None:
        return np.full(u.size, -np.inf)
    n_cell = u.size
    w_l, w_r = _law_wrench(gt, u, x_a, x_b)
    y_l, y_r = w_l - cd.centre[:-1], w_r - cd.centre[1:]
    left, right = np.arange(n_cell), np.arange(1, n_cell + 1)
    lam_l = _gauge_ratio(cd, left, y_l)[2]
    lam_r = _gauge_ratio(cd, right, y_r)[2]
    rho = 0.5 * (cd.inradius[:-1] + cd.inradius[1:] - cd.shift)

    def margin(tl, tr, k):
        (tau_l, res_l), (tau_r, res_r) = tl, tr
        with np.errstate(invalid="ignore"):
            mu = 1.0 - np.maximum(np.abs(tau_l).max(axis=1), np.abs(tau_r).max(axis=1))
            dtau = np.linalg.norm(tau_r - tau_l, axis=1)
            m = (mu * rho[k] - cd.erosion[k] - np.maximum(res_l, res_r) - 0.25 * cd.shift_f[k] * dtau - delta[k]) \
                * (1.0 - _ROUND) - _ROUND * rho[k]
        return np.where((mu > 0.0) & (rho[k] > 0.0) & np.isfinite(m), m, -np.inf)

    # Deep inside: the ball of radius (1 - lambda) rho_i around each end's wrench lies in Z_i, and the interpolated
    # zonotope contains Z_i eroded by t (|Delta c| + sum_j |Delta g_j|) (support functions), w_lin moving by
    # t |Delta w|: no coefficients needed.
    a_l, a_r = (1.0 - lam_l) * cd.inradius[:-1], (1.0 - lam_r) * cd.inradius[1:]
    slope = cd.shift + np.linalg.norm(np.diff(cd.centre, axis=0), axis=1) + np.linalg.norm(w_r - w_l, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.where(slope > 0.0, (a_l - a_r + slope) / (2.0 * slope), 0.0), 0.0, 1.0)
        deep = np.maximum(a_l - t * slope, a_r - (1.0 - t) * slope) - cd.erosion - delta
    best = np.where(np.isfinite(deep), deep * (1.0 - _ROUND) - _ROUND * (a_l + a_r), -np.inf)
    # Near the boundary, each end on its own face; where the faces differ and that fails, both ends on the left
    # face, then both on the right.
    k = np.flatnonzero(~(best > 0.0))
    if not k.size:
        return best
    _, fix_l, sgn_l = _gauge(cd, left[k], y_l[k])                    # the faces, near the boundary only
    _, fix_r, sgn_r = _gauge(cd, right[k], y_r[k])
    own_l = _tensions_on_face(cd, left[k], y_l[k], lam_l[k], fix_l, sgn_l)
    own_r = _tensions_on_face(cd, right[k], y_r[k], lam_r[k], fix_r, sgn_r)
    best[k] = np.maximum(best[k], margin(own_l, own_r, k))
    sub = ~(best[k] > 0.0) & ((fix_l != fix_r) | (sgn_l != sgn_r)).any(axis=1)
    if sub.any():
        kk = k[sub]
        pick = lambda t: (t[0][sub], t[1][sub])                                      # noqa: E731
        right_on_left_face = _tensions_on_face(cd, right[kk], y_r[kk], lam_r[kk], fix_l[sub], sgn_l[sub])
        left_on_right_face = _tensions_on_face(cd, left[kk], y_l[kk], lam_l[kk], fix_r[sub], sgn_r[sub])
        best[kk] = np.maximum(best[kk], np.maximum(margin(pick(own_l), right_on_left_face, kk),
                                                   margin(left_on_right_face, pick(own_r), kk)))
    return best


def toppra_rows(gt: GridTension, q1: np.ndarray, q2: np.ndarray, v_max: np.ndarray, a_max: np.ndarray,
                shrink: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """toppra's tension rows a u + b x + c <= 0 (N + 1, K) with the box half-widths times shrink, without the
    rows the (shrunk) velocity and acceleration limits already imply at that grid point; None if no row is left.

    Implied: on the box 0 <= x <= X = min_j (shrink v_j / |q1_j|)^2, |u| <= U = min_j (shrink a_j + |q2_j| X) / |q1_j|
    (which contains the kinematic feasible set), the row's maximum |a| U + max(b X, 0) + c is <= 0. Dropping such
    rows leaves toppra's feasible sets unchanged."""
    c = np.where(gt.valid, -(gt.gamma - (1.0 - shrink) * gt.bound), -1.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # an unbounded axis gives inf: no bound
        aq1 = np.abs(q1)
        X = np.min(np.where(aq1 > 0, (shrink * v_max / aq1) ** 2, np.inf), axis=1)
        U = np.min(np.where(aq1 > 0, (shrink * a_max + np.abs(q2) * X[:, None]) / aq1, np.inf), axis=1)
        score = np.abs(gt.alpha) * U[:, None] + np.maximum(gt.beta * X[:, None], 0.0) + c
    keep = ~(score <= 0.0)                      # NaN (unbounded box) keeps the row
    K = int(keep.sum(axis=1).max())
    if K == 0:
        return None
    score = np.where(keep, np.where(np.isnan(score), np.inf, score), -np.inf)
    idx = np.argsort(-score, axis=1, kind="stable")[:, :K]
    return tuple(np.take_along_axis(x, idx, axis=1) for x in (gt.alpha, gt.beta, c))
