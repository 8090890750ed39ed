"""A batched active-set solver for the small LPs of the tension margin: maximize x[-1] subject to A x <= b.

Per grid point x = (lam, m) has k = r + 1 entries (r the redundancy, typically 1-2) and there are M = 4 n rows
(both limits at both ends of every cable), plus optionally 2 r rows of a box around the start. A limit row's last
coefficient is 1 (a margin m lowers every slack by m), so any lam inside the box with m = min_j (b_j - A_j lam) is
a feasible start, and the LP is bounded (a cable's lower and upper rows add up to 2 m <= const).

The method is the primal active-set method (gradient projection, as in the simplex method on the dual): with W the
active rows, move along u = e - A_W^T y, the projection of the objective e onto the null space of A_W, to the first
blocking row (ratio test), which joins W; when u = 0, the multipliers y (A_W^T y = e) are optimal if y >= 0, else
the most negative leaves W. m never decreases; each step is a few operations on (points, M) arrays, vectorized
over all points still running. Points that cycle (degenerate vertices) or exceed the step budget are flagged for a
fallback (scipy's HiGHS, one point at a time).
"""
from __future__ import annotations

import numpy as np

_EPS = 1e-12
_SQRT_EPS = 1e-6


def _solve_small(g: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve g y = rhs for g (N, k, k), rhs (N, k), k <= 3 in closed form (LAPACK's per-matrix overhead dominates
    at this size)."""
    k = g.shape[1]
    if k == 1:
        return rhs / g[:, 0, :]
    if k == 2:
        a, b, c, d = g[:, 0, 0], g[:, 0, 1], g[:, 1, 0], g[:, 1, 1]
        det = a * d - b * c
        det = np.where(np.abs(det) > 1e-300, det, 1e-300)
        return np.stack([(d * rhs[:, 0] - b * rhs[:, 1]) / det, (a * rhs[:, 1] - c * rhs[:, 0]) / det], axis=1)
    if k == 3:                                   # Cramer's rule, written out (np.cross is slow on small stacks)
        a00, a01, a02 = g[:, 0, 0], g[:, 0, 1], g[:, 0, 2]
        a10, a11, a12 = g[:, 1, 0], g[:, 1, 1], g[:, 1, 2]
        a20, a21, a22 = g[:, 2, 0], g[:, 2, 1], g[:, 2, 2]
        c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c01 + a02 * c02
        det = np.where(np.abs(det) > 1e-300, det, 1e-300)
        r0, r1, r2 = rhs[:, 0], rhs[:, 1], rhs[:, 2]
        x0 = r0 * c00 + r1 * (a02 * a21 - a01 * a22) + r2 * (a01 * a12 - a02 * a11)
        x1 = r0 * c01 + r1 * (a00 * a22 - a02 * a20) + r2 * (a02 * a10 - a00 * a12)
        x2 = r0 * c02 + r1 * (a01 * a20 - a00 * a21) + r2 * (a00 * a11 - a01 * a10)
        return np.stack([x0, x1, x2], axis=1) / det[:, None]
    return np.linalg.solve(g, rhs[..., None])[..., 0]


def _vertex_check(a: np.ndarray, b: np.ndarray, guess: np.ndarray, viol_tol: float = 1e-11
                  ) -> tuple[np.ndarray, np.ndarray]:
    """x at the vertex of the rows guess (N, k) and whether it is optimal (primal and dual feasible; violations
    up to viol_tol relative to the data)."""
    n_s, n_rows, k = a.shape
    ag = np.take_along_axis(a, guess[..., None], axis=1)                    # (N, k, k)
    bg = np.take_along_axis(b, guess, axis=1)
    x = _solve_small(ag, bg)
    y = _solve_small(np.swapaxes(ag, 1, 2), np.broadcast_to(np.eye(k)[-1], (n_s, k)).copy())
    viol = ((a @ x[..., None])[..., 0] - b).max(axis=1)
    scale = 1.0 + np.abs(b).max(axis=1)
    good = np.all(np.isfinite(x), axis=1) & (viol <= viol_tol * scale) & np.all(y >= -1e-12, axis=1)
    return x, good


def max_last(a: np.ndarray, b: np.ndarray, lam0: np.ndarray, max_steps: int | None = None,
             guess: np.ndarray | None = None, compiled: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximize x[-1] s.t. a x <= b for a (N, M, k), b (N, M), from x = (lam0, min slack). Rows have
    a[..., -1] == 1 (limits) or 0 (a trust region around lam0, which lam0 must satisfy).

    guess (N, k): rows of a likely optimal vertex (the previous active set of a nearby problem); points where it
    is primal and dual feasible are done in one solve.
    Returns x (N, k), active (N, k) row ids (-1: empty slot) and ok (N,) (False: step budget exceeded or a
    degenerate active set; the caller solves those points another way).
    compiled: the same method point by point in compiled code (``kernel.lp_batch``); False: batched NumPy.
    """
    if compiled:
        from .kernel import lp_batch

        n_s, n_rows, k = a.shape
        x = np.empty((n_s, k))
        active = np.empty((n_s, k), dtype=np.int64)
        ok = np.empty(n_s, dtype=bool)
        g = np.zeros((n_s, k), dtype=np.int64) if guess is None else np.ascontiguousarray(guess, dtype=np.int64)
        lp_batch(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
                 np.ascontiguousarray(lam0, dtype=float), g, guess is not None,
                 max_steps if max_steps is not None else 4 * n_rows + 10, x, active, ok)
        return x, active, ok
    return _max_last_numpy(a, b, lam0, max_steps, guess)


def _max_last_numpy(a: np.ndarray, b: np.ndarray, lam0: np.ndarray, max_steps: int | None = None,
                    guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n_s, n_rows, k = a.shape
    if guess is not None and n_s:
        full = np.all(guess >= 0, axis=1)
        xg = np.zeros((n_s, k))
        hit = np.zeros(n_s, dtype=bool)
        f = np.flatnonzero(full)
        if f.size:
            xg[f], hit[f] = _vertex_check(a[f], b[f], guess[f])
        miss = np.flatnonzero(~hit)
        x = xg
        active = np.where(hit[:, None], guess, -1)
        ok = np.ones(n_s, dtype=bool)
        if miss.size:
            x[miss], active[miss], ok[miss] = _max_last_numpy(a[miss], b[miss], lam0[miss], max_steps)
        return x, active, ok
    steps = max_steps if max_steps is not None else 4 * n_rows + 10
    x = np.zeros((n_s, k))
    x[:, :-1] = lam0
    slack = b - (a[..., :-1] @ lam0[..., None])[..., 0]
    slack = np.where(a[..., -1] > 0, slack, np.inf)          # rows without m (a trust region) hold at lam0
    first = np.argmin(slack, axis=1)
    x[:, -1] = slack[np.arange(n_s), first]
    active = np.full((n_s, k), -1, dtype=np.int64)
    active[:, 0] = first
    ok = np.ones(n_s, dtype=bool)
    run = np.arange(n_s)                     # points still iterating
    eye = np.eye(k)
    for _ in range(steps):
        if run.size == 0:
            break
        ar, br, xr, wr = a[run], b[run], x[run], active[run]
        n_r = run.size
        empty = wr < 0
        aw = np.take_along_axis(ar, np.where(empty, 0, wr)[..., None], axis=1)
        aw[empty] = 0.0
        gram = aw @ np.swapaxes(aw, 1, 2) + eye[None] * empty[:, None, :]
        y = _solve_small(gram, aw[..., -1])
        u = -(y[..., None] * aw).sum(axis=1)
        u[:, -1] += 1.0
        # k independent active rows leave no direction: a nonzero u there is round-off of an ill-conditioned set
        # |u|^2 > _EPS, without squaring a huge u (an ill-conditioned active set): any entry above sqrt(_EPS)
        # decides it
        u_small = np.minimum(np.abs(u), _SQRT_EPS)
        moving = ((np.abs(u).max(axis=1) > _SQRT_EPS) | ((u_small * u_small).sum(axis=1) > _EPS)) & empty.any(axis=1)
        # optimal or drop (not moving)
        y_occ = np.where(empty, np.inf, y)
        worst = np.argmin(y_occ, axis=1)
        y_min = y_occ[np.arange(n_r), worst]
        optimal = ~moving & (y_min >= -1e-10)
        drop = ~moving & ~optimal
        wr[drop, worst[drop]] = -1
        # ratio test (moving)
        mv = np.flatnonzero(moving)
        if mv.size:
            rate = (ar[mv] @ u[mv, :, None])[..., 0]
            sl = br[mv] - (ar[mv] @ xr[mv, :, None])[..., 0]
            wm = wr[mv]
            inw = (np.arange(n_rows)[None, :, None] == wm[:, None, :]).any(axis=2)   # rows already active
            t = np.where((rate > 1e-12) & ~inw, np.maximum(sl, 0.0) / np.where(rate > 1e-12, rate, 1.0), np.inf)
            j = np.argmin(t, axis=1)
            tj = t[np.arange(mv.size), j]
            slot = np.argmax(wm < 0, axis=1)
            has_slot = (wm < 0).any(axis=1)
            good = np.isfinite(tj) & has_slot
            xr[mv[good]] += tj[good, None] * u[mv[good]]
            wm[good, slot[good]] = j[good]
            wr[mv] = wm
            bad_mv = mv[~good]
            ok[run[bad_mv]] = False
            optimal[bad_mv] = True            # stop them: the caller falls back
        x[run] = xr
        active[run] = wr
        run = run[~optimal]
    ok[run] = False
    # at a full active set the answer is its vertex, solved directly (the steps' round-off can drift from it on
    # ill-conditioned rows), then checked against every row
    full = np.flatnonzero(ok & np.all(active >= 0, axis=1))
    if full.size:
        xv, good = _vertex_check(a[full], b[full], active[full], viol_tol=1e-9)
        x[full] = np.where(good[:, None], xv, x[full])
        ok[full] = good
    return x, active, ok


def max_last_scipy(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """The same LP for one point with scipy's HiGHS (the fallback and the tests' reference)."""
    from scipy.optimize import linprog

    k = a.shape[1]
    c = np.zeros(k)
    c[-1] = -1.0
    res = linprog(c, A_ub=a, b_ub=b, bounds=[(None, None)] * k, method="highs")
    if res.status != 0:
        return np.full(k, np.nan), False
    return np.asarray(res.x, float), True


def _combinations(m: int, k: int) -> np.ndarray:
    from itertools import combinations

    return np.array(list(combinations(range(m), k)), dtype=np.int64).reshape(-1, k)


def max_last_enumerate(a: np.ndarray, b: np.ndarray, chunk_points: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """The same LP by enumerating every vertex (k rows out of M), for k <= 3: the fallback of the active-set
    method where it meets a degenerate vertex (exact up to the conditioning of the rows; no pivoting rule to fail).
    Returns x (N, k) and ok (N,) (False: no feasible vertex)."""
    n_s, n_rows, k = a.shape
    combos = _combinations(n_rows, k)
    x_out = np.full((n_s, k), np.nan)
    ok = np.zeros(n_s, dtype=bool)
    for s in range(0, n_s, chunk_points):
        ac, bc = a[s:s + chunk_points], b[s:s + chunk_points]
        p = ac.shape[0]
        sub_a = ac[:, combos]                                   # (p, C, k, k)
        sub_b = bc[:, combos]                                   # (p, C, k)
        flat_a = sub_a.reshape(-1, k, k)
        flat_b = sub_b.reshape(-1, k)
        if k <= 3:
            det = np.linalg.det(flat_a)
            good = np.abs(det) > 1e-12 * np.prod(np.linalg.norm(flat_a, axis=2), axis=1)
            x = _solve_small(np.where(good[:, None, None], flat_a, np.eye(k)[None]), flat_b)
        else:
            x = np.linalg.lstsq(flat_a, flat_b)[0]
            good = np.ones(flat_a.shape[0], dtype=bool)
        x = x.reshape(p, -1, k)
        good = good.reshape(p, -1)
        viol = (ac[:, None, :, :] @ x[..., None])[..., 0] - bc[:, None, :]        # (p, C, M)
        scale = 1e-9 * (1.0 + np.abs(bc).max(axis=1) + np.abs(ac).max(axis=(1, 2)) * np.abs(x).max(axis=2).T).T
        feas = good & np.all(viol <= scale[..., None], axis=2)
        val = np.where(feas, x[..., -1], -np.inf)
        best = np.argmax(val, axis=1)
        x_out[s:s + p] = x[np.arange(p), best]
        ok[s:s + p] = np.isfinite(val[np.arange(p), best])
    return x_out, ok
