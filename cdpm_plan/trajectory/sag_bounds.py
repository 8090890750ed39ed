"""Bounds of the sag-aware structure's column derivatives along a path cell, for the exact elastic catenary
(docs/trajectories.md, "Column derivative bounds for the catenary").

The planner's structure (``statics.structure.linear_structure``) per cable j, from its span D and height dz in its
vertical plane: the tangent Tz ~ a Tx + b of the catenary at tx* = sqrt(tmin tmax) D / chord, the column
H_j = [u; r x u] with u = h + a z (h the horizontal unit vector from B toward A), offset sum_j b_j [z; r_j x z],
and the Tx interval [lo, hi] where both end tensions keep their limits. Along a cell the certificate needs
G2_j >= max |g_j''| (g_j = H_j (hi - lo)_j / 2) and C2 >= max |c''| (c = offset + sum_j H_j (hi + lo)_j / 2).

Every scalar (a, b, lo, hi) is enclosed with its first two derivatives along the path (``enclosure.Jet``): D and
dz by the chain rule from the path's derivative bounds; the catenary's unstrained length L at tx* and the limits
(Tx, L at which an end tension equals its limit) by the implicit-function theorem over a verified box; a by the
same relations' partial derivatives (``enclosure.Dual``). Groups of cells share one enclosure (fewer evaluations,
a slightly larger box).
"""
from __future__ import annotations

import numpy as np

from ..statics.geometry import cable_geometry
from ..statics.wrench import angular_velocity_acceleration
from ..statics.structure import TX_FLOOR_N, linear_structure, model_for
from .enclosure import Dual, Interval, Jet, cosh, project, sinhc, sqr, sqrt

GROUP = 32           # cells per enclosure (on the benchmark paths its erosion is within 25 % of groups of 8)
SMALL_GROUP = 8      # cells per enclosure where a group fails to close (then one cell)
_Y_REL = 1e-9        # relative uncertainty of the model's values at the grid points (its Newton stops at 1e-13)
_TRIES = 3           # box guesses per enclosure
_LIMIT_REL = 1e-9    # an end's tension within this fraction of its limit at Tx = lo or hi: that end binds


def catenary(tx, L, span, dz, w, inv):
    """R(tx, L) = s sinhc(lam) cosh(mu) - L (zero on the catenary) and Tz, in the cancellation-free reduced form
    of cable/catenary.py: s = span - tx L / EA, lam = w s / (2 tx), sinh(mu) = -dz / (L tx cosh(lam) / EA +
    s sinhc(lam)), Tz = tx sinh(mu - lam) = tx (sinh(mu) cosh(lam) - cosh(mu) sinh(lam)). Generic arithmetic."""
    s = span - tx * L * inv
    lam = s * (0.5 * w) / tx
    S = sinhc(lam)
    C = cosh(lam)
    den = L * tx * C * inv + s * S
    sig = -dz / den
    cmu = sqrt(1.0 + sqr(sig))
    return s * S * cmu - L, tx * (sig * C - cmu * (lam * S))


def _solve(J, P):
    """y with J y = -P for interval matrices (1 x 1, or 2 x 2 by Cramer's rule after preconditioning with the
    inverse M of J's midpoint: M J y = -M P has the same solutions and M J is close to the identity, so that the
    interval products do not lose the rows' correlation): encloses every pointwise solution."""
    if len(P) == 1:
        return [-P[0] / J[0][0]]
    m = [[0.5 * (J[i][k].lo + J[i][k].hi) for k in range(2)] for i in range(2)]
    with np.errstate(divide="ignore", invalid="ignore"):
        det_m = m[0][0] * m[1][1] - m[0][1] * m[1][0]
        M = [[m[1][1] / det_m, -m[0][1] / det_m], [-m[1][0] / det_m, m[0][0] / det_m]]
    M = [[np.where(np.isfinite(x), x, 0.0) for x in row] for row in M]
    A = [[J[0][k] * M[i][0] + J[1][k] * M[i][1] for k in range(2)] for i in range(2)]
    b = [P[0] * M[i][0] + P[1] * M[i][1] for i in range(2)]
    det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
    return [-(A[1][1] * b[0] - A[0][1] * b[1]) / det, -(A[0][0] * b[1] - A[1][0] * b[0]) / det]


def _as_interval(x, shape):
    if isinstance(x, Interval):
        return x
    if isinstance(x, Jet):
        return x.f
    return Interval(np.broadcast_to(np.asarray(x, float), shape))


def implicit_jet(G, xs, y_a, y_b, length, shape):
    """Enclosures (Jets) of y(s) on a group with G(y(s), x(s)) = 0 (k = 1 or 2 unknowns), and a validity mask.

    G(ys, xs) -> k residuals in generic arithmetic, ys: k unknowns, xs: the explicit inputs (Jets, arrays). y_a,
    y_b: the unknowns at the group's ends (k arrays); length: the group's length in s. Range: a box Y around the
    ends; if J = dG/dy over Y (G on Duals of Intervals) is regular and y_a + [0, length] Y1 (Y1 = -J^-1 G_x x' over
    Y, G on first-order Jets) lies inside Y, y cannot leave Y (where it first left, y - y_a would lie in
    [0, length] Y1): the solution in Y is unique and y lies in that set and in y_b - [0, length] Y1. Then
    y' = -J^-1 G_x x' and y'' = -J^-1 (the second-order terms of G with y'' = 0), both over the verified box."""
    k = len(y_a)
    x0, x1 = tuple(project(x, 0) for x in xs), tuple(project(x, 1) for x in xs)
    eps = [_Y_REL * (np.abs(a) + np.abs(b)) + 1e-12 for a, b in zip(y_a, y_b)]
    box = [Interval(np.minimum(a, b) - 0.5 * np.abs(b - a) - 4 * e, np.maximum(a, b) + 0.5 * np.abs(b - a) + 4 * e)
           for a, b, e in zip(y_a, y_b, eps)]

    def first(box):
        out = G([Dual(box[i], tuple(1.0 if m == i else 0.0 for m in range(k))) for i in range(k)], x0)
        J = [[_as_interval(out[i].g[m], shape) for m in range(k)] for i in range(k)]
        p1 = G([Jet(box[i], order=1) for i in range(k)], x1)
        return J, _solve(J, [p1[i].d1 for i in range(k)])

    ok = np.zeros(shape, dtype=bool)
    new = list(box)
    for _ in range(_TRIES):
        J, y1 = first(box)
        good = np.ones(shape, dtype=bool)
        fwds, rngs = [], []
        for i in range(k):
            step = Interval(np.minimum(length * y1[i].lo, 0.0), np.maximum(length * y1[i].hi, 0.0))
            fwd = Interval(y_a[i] - eps[i], y_a[i] + eps[i]) + step
            bwd = Interval(y_b[i] - eps[i], y_b[i] + eps[i]) - step
            rng = Interval(np.maximum(fwd.lo, bwd.lo), np.minimum(fwd.hi, bwd.hi))
            good &= rng.valid() & (fwd.lo > box[i].lo) & (fwd.hi < box[i].hi)
            fwds.append(fwd)
            rngs.append(rng)
        fresh = good & ~ok
        new = [Interval(np.where(fresh, r.lo, n.lo), np.where(fresh, r.hi, n.hi)) for r, n in zip(rngs, new)]
        ok |= good
        if ok.all():
            break
        # A box that failed: the next guess is the forward enclosure found in it, doubled about its centre.
        for i in range(k):
            c, r = 0.5 * (fwds[i].lo + fwds[i].hi), fwds[i].hi - fwds[i].lo + 4 * eps[i]
            grow = ~ok & np.isfinite(c) & np.isfinite(r)
            box[i] = Interval(np.where(grow, c - r, box[i].lo), np.where(grow, c + r, box[i].hi))
    J, y1 = first(new)
    out = G([Jet(new[i], y1[i]) for i in range(k)], xs)
    y2 = _solve(J, [out[i].d2 for i in range(k)])
    jets = [Jet(new[i], y1[i], y2[i]) for i in range(k)]
    for j in jets:
        ok &= j.f.valid() & j.d1.valid() & j.d2.valid()
    return jets, ok


def _reduce(x: np.ndarray, starts: np.ndarray, ends: np.ndarray, how) -> np.ndarray:
    """how.reduce of x (N, ...) over each range [starts_k, ends_k) of rows (ranges need not tile x)."""
    idx = np.empty(2 * starts.size, dtype=np.intp)
    idx[0::2], idx[1::2] = starts, ends
    return how.reduceat(np.concatenate([x, x[:1]]), idx, axis=0)[0::2]


def _cell_geometry(robot, derivs, s) -> dict:
    """Per cell and cable (N, n): ranges of D and dz and of their first derivatives, bounds of |D''|, |dz''|, of
    the horizontal unit vector's |h'|, |h''| and of |r'|, |r''| (chain rule, docs/trajectories.md)."""
    from .certify import path_derivative_bounds

    q = derivs[0]
    h = np.diff(s)
    m1, m2 = path_derivative_bounds(derivs, s)
    geo = cable_geometry(robot, q)
    b = np.linalg.norm(robot.attach_platform_m, axis=1)[None, :]
    W1 = m1[:, 3:].sum(axis=1)[:, None]
    W2 = m2[:, 3:].sum(axis=1)[:, None] + W1 * W1
    r1, r2 = W1 * b, (W2 + W1 * W1) * b
    dxy1 = np.hypot(m1[:, 0], m1[:, 1])[:, None] + r1
    dz1 = m1[:, 2:3] + r1
    dxy2 = np.hypot(m2[:, 0], m2[:, 1])[:, None] + r2
    dz2 = m2[:, 2:3] + r2
    D, Z = geo.span_m, geo.dz_m
    D_lo = 0.5 * (D[:-1] + D[1:] - h[:, None] * dxy1)
    with np.errstate(divide="ignore", invalid="ignore"):
        Dm = np.where(D_lo > 0, D_lo, np.nan)
        D2 = dxy2 + dxy1 * dxy1 / Dm
        h2 = dxy2 / Dm + 3.0 * dxy1 * dxy1 / (Dm * Dm)
    # First derivatives: exact at the grid points (B' = p' + omega x r), then within h/2 of a second-derivative
    # bound between them: f' lies in [(f'_i + f'_i+1 - h M2) / 2, (f'_i + f'_i+1 + h M2) / 2] (and |f'| <= M1).
    omega, _ = angular_velocity_acceleration(q[:, 3:], derivs[1][:, 3:], derivs[2][:, 3:])
    vb = derivs[1][:, None, :3] + np.cross(omega[:, None, :], geo.arm_world_m)          # (N + 1, n, 3): B'
    hor = geo.horizontal
    dD = -(hor[..., 0] * vb[..., 0] + hor[..., 1] * vb[..., 1])                          # D' = -h . B'_xy
    with np.errstate(divide="ignore", invalid="ignore"):
        dh_n = np.hypot(vb[..., 0] + dD * hor[..., 0], vb[..., 1] + dD * hor[..., 1]) / D   # |h'| = |P B'_xy| / D

    def between(f1, m2_, m1_):
        return (np.maximum(0.5 * (f1[:-1] + f1[1:] - h[:, None] * m2_), -m1_),
                np.minimum(0.5 * (f1[:-1] + f1[1:] + h[:, None] * m2_), m1_))

    D1_lo, D1_hi = between(dD, D2, dxy1)
    Z1_lo, Z1_hi = between(vb[..., 2], dz2, dz1)
    return dict(D_lo=D_lo, D_hi=0.5 * (D[:-1] + D[1:] + h[:, None] * dxy1), D1_lo=D1_lo, D1_hi=D1_hi, D2=D2,
                Z_lo=0.5 * (Z[:-1] + Z[1:] - h[:, None] * dz1), Z_hi=0.5 * (Z[:-1] + Z[1:] + h[:, None] * dz1),
                Z1_lo=Z1_lo, Z1_hi=Z1_hi, Z2=dz2, h1=np.minimum(between(dh_n, h2, np.inf)[1], dxy1 / Dm), h2=h2,
                r1=r1, r2=r2, b=b, geo=geo, s=s)


def _group_geometry(cg: dict, starts: np.ndarray, ends: np.ndarray) -> dict:
    """The cells' geometry bounds over groups of cells [starts_k, ends_k): hulls and maxima (Jets of D, dz)."""
    mx, mn = np.maximum, np.minimum
    red = lambda key, how=mx: _reduce(cg[key], starts, ends, how)                   # noqa: E731
    sym = lambda key: Interval.sym(red(key))                                        # noqa: E731
    return dict(D=Jet(Interval(red("D_lo", mn), red("D_hi")), Interval(red("D1_lo", mn), red("D1_hi")), sym("D2")),
                Z=Jet(Interval(red("Z_lo", mn), red("Z_hi")), Interval(red("Z1_lo", mn), red("Z1_hi")), sym("Z2")),
                h1=red("h1"), h2=red("h2"), r1=red("r1"), r2=red("r2"), b=cg["b"], starts=starts, ends=ends,
                length=(cg["s"][ends] - cg["s"][starts])[:, None])


def _grid_model(robot, model, geo, lo, hi) -> dict:
    """The model at the grid points: L at the tangent point tx*, and Tz, L at the structure's limits lo, hi."""
    k_t = np.sqrt(robot.tension_min_N * robot.tension_max_N)[None, :] * np.cos(geo.elevation_rad)
    cat = model.for_robot(robot)
    wl, eal = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]
    out = dict(L_t=np.asarray(cat.tz_and_length(k_t, geo.span_m, geo.dz_m, wl, eal).length_m, float))
    for key, vals in (("lo", lo), ("hi", hi)):
        st = cat.tz_and_length(np.maximum(vals, TX_FLOOR_N), geo.span_m, geo.dz_m, wl, eal)
        out[key] = (np.asarray(vals, float), np.asarray(st.tz_N, float), np.asarray(st.length_m, float))
    return out


def _groups(select: np.ndarray, group: int) -> tuple[np.ndarray, np.ndarray]:
    """Ranges [start, end) of at most ``group`` consecutive selected cells covering every selected cell."""
    edge = np.diff(np.concatenate([[0], select.astype(np.int8), [0]]))
    starts, ends = [], []
    for a, b in zip(np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)):
        st = np.arange(a, b, group)
        starts.append(st)
        ends.append(np.minimum(st + group, b))
    if not starts:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    return np.concatenate(starts).astype(np.intp), np.concatenate(ends).astype(np.intp)


def catenary_column_curvature(robot, model, derivs, s, lo, hi, group: int = GROUP, breaks=None, select=None):
    """Per cell, G2 (N, n) >= max |g_j''| and C2 (N,) >= max |c''| for the exact catenary's structure (module
    docstring); inf where an enclosure could not be verified (the cell is then checked exactly). Groups of
    ``group`` cells first; the cells of a group that fails (its box too large for the enclosure to close) in
    groups of at most SMALL_GROUP, then alone. breaks: cells joining two pieces of a batch
    (certify.grid_tensions); select (N,) bool: the cells to bound (default all); the others (and breaks) get inf."""
    n_cell = s.size - 1
    with np.errstate(all="ignore"):                     # cells at breaks: garbage geometry, never used
        cg = _cell_geometry(robot, derivs, s)
    grid = _grid_model(robot, model, cg["geo"], lo, hi)
    todo = np.ones(n_cell, dtype=bool) if select is None else np.asarray(select, bool).copy()
    if breaks is not None:
        todo[np.asarray(breaks, dtype=np.intp)] = False
    g2 = np.full((n_cell, robot.n_cables), np.inf)
    c2 = np.full(n_cell, np.inf)
    for size in dict.fromkeys((group, min(group, SMALL_GROUP), 1)):
        starts, ends = _groups(todo, size)
        if not starts.size:
            break
        e = catenary_jets(robot, model, derivs, s, lo, hi, starts=starts, ends=ends, cells=cg, grid=grid)
        g2k, c2k = _assemble(e)
        which = np.repeat(np.arange(starts.size), ends - starts)
        cells = np.concatenate([np.arange(a, b) for a, b in zip(starts, ends)])
        g2[cells], c2[cells] = g2k[which], c2k[which]
        todo[:] = False
        todo[cells[~np.isfinite(c2[cells])]] = True
    return g2, c2


def catenary_jets(robot, model, derivs, s, lo, hi, group: int = GROUP, starts=None, ends=None, cells=None,
                  grid=None) -> dict:
    """Per group of cells [starts_k, ends_k) (default: ``group`` cells each) and cable (K, n): Jets of the
    structure's slope a, intercept b and Tx limits lo, hi, the mask ok of verified enclosures, and the group's
    geometry bounds (``geometry``)."""
    n = robot.n_cables
    if starts is None:
        starts = np.arange(0, s.size - 1, group)
        ends = np.minimum(starts + group, s.size - 1)
    cells = _cell_geometry(robot, derivs, s) if cells is None else cells
    grid = _grid_model(robot, model, cells["geo"], lo, hi) if grid is None else grid
    g = _group_geometry(cells, starts, ends)
    ia, ib = starts, ends
    shape = (ia.size, n)
    w = np.broadcast_to(robot.weight_per_length_Npm[None, :], shape)
    inv = np.broadcast_to(1.0 / robot.stiffness_N[None, :], shape)
    wl = robot.weight_per_length_Npm[None, :]
    tmin, tmax = robot.tension_min_N[None, :], robot.tension_max_N[None, :]
    D, Z = g["D"], g["Z"]
    tx_star = D * (np.sqrt(tmin * tmax) * np.ones(shape)) / sqrt(sqr(D) + sqr(Z))
    L_t = grid["L_t"]
    (Lj,), ok = implicit_jet(lambda ys, xs: [catenary(xs[0], ys[0], xs[1], xs[2], w, inv)[0]], (tx_star, D, Z),
                             [L_t[ia]], [L_t[ib]], g["length"], shape)
    # a = dTz/dTx at fixed D, dz: Tz_tx - Tz_L R_tx / R_L (implicit L(tx)); b = Tz - a tx*.
    R, Tz = catenary(Dual(tx_star, (1.0, 0.0)), Dual(Lj, (0.0, 1.0)), D, Z, w, inv)
    a = Tz.g[0] - Tz.g[1] * R.g[0] / R.g[1]
    b = Tz.v - a * tx_star

    def limit_jet(key, T, smaller: bool):
        """Jet of the Tx limit at tension T on the end that binds (the larger tension for tmax, smaller for tmin):
        which end is known from m = Tz + w L / 2 (T_A^2 - T_B^2 = 2 w L m), verified over the box."""
        vals, tzv, Lv = grid[key]
        m = tzv + 0.5 * wl * Lv
        anchor = (m > 0) != smaller                     # the anchor binds
        t_end = np.hypot(vals, np.where(anchor, tzv + wl * Lv, tzv))
        good = (np.abs(t_end - T) <= _LIMIT_REL * T) & (vals > TX_FLOOR_N)
        an = anchor[ia]
        valid = good[ia] & good[ib] & (anchor[ib] == an) & (m[ia] != 0) & ((m[ia] > 0) == (m[ib] > 0))

        def G(ys, xs):
            tx_j, L_j = ys
            R_, Tz_ = catenary(tx_j, L_j, xs[0], xs[1], w, inv)
            tze = Tz_ + L_j * np.where(an, w, 0.0)
            return [R_, sqr(tx_j) + sqr(tze) - T * T]

        (txj, Lj_), v_ = implicit_jet(G, (D, Z), [vals[ia], Lv[ia]], [vals[ib], Lv[ib]], g["length"], shape)
        _, tz_box = catenary(txj, Lj_, D, Z, w, inv)
        m_box = (tz_box + Lj_ * (0.5 * w)).f
        sign_ok = np.where(m[ia] > 0, m_box.lo > 0, m_box.hi < 0)
        return txj, valid & v_ & sign_ok & (txj.f.lo > TX_FLOOR_N)

    lo_j, v_lo = limit_jet("lo", tmin, True)
    hi_j, v_hi = limit_jet("hi", tmax, False)
    return dict(a=a, b=b, lo=lo_j, hi=hi_j, ok=ok & v_lo & v_hi, geometry=g)


def _mags(j: Jet):
    return j.f.mag(), j.d1.mag(), j.d2.mag()


def _assemble(e: dict):
    """Norm bounds of the columns and their products (docs/trajectories.md), per group: G2 (K, n), C2 (K,)."""
    g, a, b, ok = e["geometry"], e["a"], e["b"], e["ok"]
    half, mid = (e["hi"] - e["lo"]) * 0.5, (e["hi"] + e["lo"]) * 0.5
    a0, a1, a2 = _mags(a)
    b0, b1, b2 = _mags(b)
    bb, r1, r2 = g["b"], g["r1"], g["r2"]
    u0 = np.sqrt(1.0 + a0 * a0)
    u1 = np.hypot(g["h1"], a1)            # h', h'' are horizontal, a' z, a'' z vertical
    u2 = np.hypot(g["h2"], a2)
    H0 = np.hypot(u0, bb * u0)
    H1 = np.hypot(u1, r1 * u0 + bb * u1)
    H2 = np.hypot(u2, r2 * u0 + 2.0 * r1 * u1 + bb * u2)
    f0, f1, f2 = _mags(half)
    m0, m1, m2 = _mags(mid)
    g2 = H2 * f0 + 2.0 * H1 * f1 + H0 * f2
    z0 = np.sqrt(1.0 + bb * bb)
    c2 = (H2 * m0 + 2.0 * H1 * m1 + H0 * m2 + b2 * z0 + 2.0 * b1 * r1 + b0 * r2).sum(axis=1)
    g2 = np.where(ok & np.isfinite(g2), g2, np.inf)
    c2 = np.where(ok.all(axis=1) & np.isfinite(c2), c2, np.inf)
    return g2, c2


def sag_structure(robot, model_name):
    """The planner's structure function (linear_structure with this model), declaring its column derivative bounds
    (``column_curvature``, used by certify.py) where they are derived: the exact catenary without pulleys."""
    model = model_for(robot, model_name)

    def structure(poses):
        return linear_structure(robot, poses, model)

    if getattr(model, "name", None) == "exact" and not robot.has_pulleys:
        def column_curvature(derivs, s, lo, hi, breaks=None, group=GROUP, select=None):
            return catenary_column_curvature(robot, model, derivs, s, lo, hi, group, breaks, select)

        column_curvature.accepts_breaks = True        # certify.grid_tensions may batch pieces
        structure.column_curvature = column_curvature
    return structure
