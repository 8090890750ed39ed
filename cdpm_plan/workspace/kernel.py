"""Compiled per-point kernels of the workspace's hot path (numba, compiled on first use and cached on disk).

The workspace's SLP (``evaluate.most_robust``) stays a loop over iterations vectorized over the points of a block;
what each iteration does per point is small (8 cables, a 6 x 8 structure, an LP of 32 rows and 3 unknowns), so in
NumPy its cost was the per-call overhead of many tiny batched operations, not arithmetic. These kernels do the same
arithmetic point by point in compiled loops:

* ``lp_batch``: the margin LP's primal active-set method (``lp.max_last``'s algorithm, step for step: the same
  starting point, pivoting rule, tolerances and closed-form small solves), with the vertex-guess shortcut;
* ``tangent_batch``: the tangent data of one iterate (``evaluate._tangent_data``): the structure H and its
  offset, both ends' tensions and Tx-gradients, the balanced set's basis from a Householder QR of H^T (LAPACK's
  dgeqrf/dorgqr conventions, so the basis is numpy's to rounding), the LP rows, and the exact residual and margin;
* ``catenary_batch``: the exact elastic catenary's Tz(Tx), L(Tx) and their derivatives at fixed end positions
  (``cable.catenary._tz_length_block``'s closed form and two Newton corrections); the rare element that would
  need the bracketed iteration is flagged and computed by the NumPy model.

numba is imported only here, and this module only when a workspace is evaluated (never at ``cdpm --help``).
Compilation happens on the first call in a fresh environment (cached in ``__pycache__``, see docs/performance.md
for its cost); later processes load the cached machine code.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_EPS = 1e-12
_SQRT_EPS = 1e-6
HUGE = 1e150
LAMBDA_MAX = 700.0
_RTOL = 1e-13
_FTOL = 2e-15


# ------------------------------------------------------------------------------------------------ small solves
@njit(cache=True, nogil=True)
def _solve_small(g, rhs, out):
    """Solve g y = rhs (k x k, k small) into out: Cramer's rule written out for k <= 3 (the same expressions as
    ``lp._solve_small``), Gaussian elimination with partial pivoting beyond."""
    k = g.shape[0]
    if k == 1:
        out[0] = rhs[0] / g[0, 0]
        return
    if k == 2:
        a, b, c, d = g[0, 0], g[0, 1], g[1, 0], g[1, 1]
        det = a * d - b * c
        if not abs(det) > 1e-300:
            det = 1e-300
        out[0] = (d * rhs[0] - b * rhs[1]) / det
        out[1] = (a * rhs[1] - c * rhs[0]) / det
        return
    if k == 3:
        a00, a01, a02 = g[0, 0], g[0, 1], g[0, 2]
        a10, a11, a12 = g[1, 0], g[1, 1], g[1, 2]
        a20, a21, a22 = g[2, 0], g[2, 1], g[2, 2]
        c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c01 + a02 * c02
        if not abs(det) > 1e-300:
            det = 1e-300
        r0, r1, r2 = rhs[0], rhs[1], rhs[2]
        x0 = r0 * c00 + r1 * (a02 * a21 - a01 * a22) + r2 * (a01 * a12 - a02 * a11)
        x1 = r0 * c01 + r1 * (a00 * a22 - a02 * a20) + r2 * (a02 * a10 - a00 * a12)
        x2 = r0 * c02 + r1 * (a01 * a20 - a00 * a21) + r2 * (a00 * a11 - a01 * a10)
        out[0] = x0 / det
        out[1] = x1 / det
        out[2] = x2 / det
        return
    m = g.copy()
    v = rhs.copy()
    for c in range(k):
        p = c
        for i in range(c + 1, k):
            if abs(m[i, c]) > abs(m[p, c]):
                p = i
        if p != c:
            for j in range(k):
                m[c, j], m[p, j] = m[p, j], m[c, j]
            v[c], v[p] = v[p], v[c]
        piv = m[c, c]
        for i in range(c + 1, k):
            f = m[i, c] / piv
            for j in range(c, k):
                m[i, j] -= f * m[c, j]
            v[i] -= f * v[c]
    for c in range(k - 1, -1, -1):
        s = v[c]
        for j in range(c + 1, k):
            s -= m[c, j] * out[j]
        out[c] = s / m[c, c]


# -------------------------------------------------------------------------------------------------------- LP
@njit(cache=True, nogil=True)
def _vertex(a, b, rows, viol_tol, x, ag, agt, y, e, bg):
    """x at the vertex of ``rows`` and whether it is primal and dual feasible (``lp._vertex_check``); ag, agt
    (k, k), y, bg (k,) scratch, e the last unit vector."""
    n_rows, k = a.shape
    for s in range(k):
        for j in range(k):
            ag[s, j] = a[rows[s], j]
            agt[j, s] = a[rows[s], j]
        bg[s] = b[rows[s]]
    _solve_small(ag, bg, x)
    _solve_small(agt, e, y)
    for j in range(k):
        if not np.isfinite(x[j]):
            return False
    viol = -np.inf
    scale = 0.0
    for i in range(n_rows):
        s = -b[i]
        for j in range(k):
            s += a[i, j] * x[j]
        if s > viol:
            viol = s
        if abs(b[i]) > scale:
            scale = abs(b[i])
    if not viol <= viol_tol * (1.0 + scale):
        return False
    for j in range(k):
        if not y[j] >= -1e-12:
            return False
    return True


@njit(cache=True, nogil=True)
def _lp_work(k):
    """Scratch arrays of ``_lp_point``: four (k, k) and six (k,) arrays, and the last unit vector."""
    e = np.zeros(k)
    e[k - 1] = 1.0
    return ((np.zeros((k, k)), np.empty((k, k)), np.empty((k, k)), np.empty((k, k))),
            (np.empty(k), np.empty(k), np.empty(k), np.empty(k), np.empty(k), np.empty(k)), e)


@njit(cache=True, nogil=True)
def _lp_point(a, b, lam0, steps, x, act, work):
    """One LP max x[-1] s.t. a x <= b from (lam0, min slack) by the primal active-set method; returns ok.
    work: ``_lp_work(k)``."""
    n_rows, k = a.shape
    (aw, gram, ag, agt), (rhs, y, u, xv, yv, bg), e = work
    for j in range(k - 1):
        x[j] = lam0[j]
    first = 0
    best = np.inf
    for i in range(n_rows):
        if a[i, k - 1] > 0:
            s = b[i]
            for j in range(k - 1):
                s -= a[i, j] * lam0[j]
            if s < best:
                best = s
                first = i
    x[k - 1] = best
    for s in range(k):
        act[s] = -1
    act[0] = first
    optimal = False
    ok = True
    for _ in range(steps):
        any_empty = False
        for s in range(k):
            if act[s] < 0:
                any_empty = True
                for j in range(k):
                    aw[s, j] = 0.0
            else:
                for j in range(k):
                    aw[s, j] = a[act[s], j]
        for s in range(k):
            for t in range(k):
                v = 0.0
                for j in range(k):
                    v += aw[s, j] * aw[t, j]
                gram[s, t] = v
            if act[s] < 0:
                gram[s, s] += 1.0
            rhs[s] = aw[s, k - 1]
        _solve_small(gram, rhs, y)
        umax = 0.0
        usq = 0.0
        for j in range(k):
            v = 0.0
            for s in range(k):
                v -= y[s] * aw[s, j]
            if j == k - 1:
                v += 1.0
            u[j] = v
            au = abs(v)
            if au > umax:
                umax = au
            us = min(au, _SQRT_EPS)
            usq += us * us
        moving = (umax > _SQRT_EPS or usq > _EPS) and any_empty
        if not moving:
            worst = 0
            y_min = np.inf
            for s in range(k):
                if act[s] >= 0 and y[s] < y_min:
                    y_min = y[s]
                    worst = s
            if y_min >= -1e-10:
                optimal = True
                break
            act[worst] = -1
            continue
        tj = np.inf
        jbest = 0
        for i in range(n_rows):
            inw = False
            for s in range(k):
                if act[s] == i:
                    inw = True
            rate = 0.0
            sl = b[i]
            for j in range(k):
                rate += a[i, j] * u[j]
                sl -= a[i, j] * x[j]
            if rate > 1e-12 and not inw:
                t = max(sl, 0.0) / rate
                if t < tj:
                    tj = t
                    jbest = i
        if not np.isfinite(tj):
            ok = False
            optimal = True
            break
        for j in range(k):
            x[j] += tj * u[j]
        for s in range(k):
            if act[s] < 0:
                act[s] = jbest
                break
    if not optimal:
        ok = False
    if ok:
        full = True
        for s in range(k):
            if act[s] < 0:
                full = False
        if full:
            good = _vertex(a, b, act, 1e-9, xv, ag, agt, yv, e, bg)
            if good:
                for j in range(k):
                    x[j] = xv[j]
            ok = good
    return ok


@njit(cache=True, nogil=True)
def _lp_enumerate(a, b, x, rows, work):
    """The LP by enumerating every vertex (k <= 3 rows out of M; ``lp.max_last_enumerate``'s rules: a vertex
    counts when its rows are independent (|det| > 1e-12 times the product of their norms) and it violates no row
    by more than 1e-9 (1 + max|b| + max|a| max|x|)); the fallback where the active-set method fails (degenerate or
    ill-conditioned vertices). Fills x and rows (k,); returns whether a feasible vertex exists."""
    n_rows, k = a.shape
    (ag, _, _, _), (rhs, y, xv, _, _, _), _ = work
    amax = 0.0
    bmax = 0.0
    for i in range(n_rows):
        bmax = max(bmax, abs(b[i]))
        for j in range(k):
            amax = max(amax, abs(a[i, j]))
    best = -np.inf
    idx = np.arange(k)
    n_idx = k
    while True:
        for s in range(k):
            nrm = 0.0
            for j in range(k):
                ag[s, j] = a[idx[s], j]
                nrm += ag[s, j] * ag[s, j]
            rhs[s] = b[idx[s]]
            y[s] = math.sqrt(nrm)
        if k == 1:
            det = ag[0, 0]
        elif k == 2:
            det = ag[0, 0] * ag[1, 1] - ag[0, 1] * ag[1, 0]
        else:
            det = (ag[0, 0] * (ag[1, 1] * ag[2, 2] - ag[1, 2] * ag[2, 1])
                   - ag[0, 1] * (ag[1, 0] * ag[2, 2] - ag[1, 2] * ag[2, 0])
                   + ag[0, 2] * (ag[1, 0] * ag[2, 1] - ag[1, 1] * ag[2, 0]))
        prod = 1.0
        for s in range(k):
            prod *= y[s]
        if abs(det) > 1e-12 * prod:
            _solve_small(ag, rhs, xv)
            if xv[k - 1] > best:
                xmax = 0.0
                for j in range(k):
                    xmax = max(xmax, abs(xv[j]))
                tol = 1e-9 * (1.0 + bmax + amax * xmax)
                feas = True
                for i in range(n_rows):
                    v = -b[i]
                    for j in range(k):
                        v += a[i, j] * xv[j]
                    if not v <= tol:
                        feas = False
                        break
                if feas:
                    best = xv[k - 1]
                    for j in range(k):
                        x[j] = xv[j]
                        rows[j] = idx[j]
        # next combination idx[0] < idx[1] < ... < idx[k - 1] < n_rows
        s = n_idx - 1
        while s >= 0 and idx[s] == n_rows - n_idx + s:
            s -= 1
        if s < 0:
            break
        idx[s] += 1
        for t in range(s + 1, n_idx):
            idx[t] = idx[t - 1] + 1
    return np.isfinite(best)


@njit(cache=True, nogil=True)
def lp_batch(a, b, lam0, guess, use_guess, steps, x, act, ok):
    """``lp.max_last`` over N points: a (N, M, k), b (N, M), lam0 (N, k - 1), guess (N, k) (used when use_guess);
    fills x (N, k), act (N, k) and ok (N,)."""
    n_s, n_rows, k = a.shape
    work = _lp_work(k)
    (_, _, ag, agt), (_, y, _, _, _, bg), e = work
    xp = np.empty(k)
    for p in range(n_s):
        if use_guess:
            full = True
            for s in range(k):
                if guess[p, s] < 0:
                    full = False
            if full and _vertex(a[p], b[p], guess[p], 1e-11, xp, ag, agt, y, e, bg):
                for j in range(k):
                    x[p, j] = xp[j]
                    act[p, j] = guess[p, j]
                ok[p] = True
                continue
        ok[p] = _lp_point(a[p], b[p], lam0[p], steps, x[p], act[p], work)


# ------------------------------------------------------------------------------------------- tangent data
@njit(cache=True, nogil=True)
def _clip(v):
    return min(max(v, -HUGE), HUGE)


@njit(cache=True, nogil=True)
def _nanmax(a, b):
    """max propagating NaN (as numpy's max)."""
    if a != a or b != b:
        return np.nan
    return a if a >= b else b


@njit(cache=True, nogil=True)
def _nanmin(a, b):
    """min propagating NaN (as numpy's min)."""
    if a != a or b != b:
        return np.nan
    return a if a <= b else b


@njit(cache=True, nogil=True)
def _hypot(a, b):
    """|(a, b)|: the plain square root inside its safe range, math.hypot outside (deep-sag forces)."""
    ss = a * a + b * b
    if 1e-290 < ss < 1e290:
        return math.sqrt(ss)
    return math.hypot(a, b)


@njit(cache=True, nogil=True)
def _householder_qr(at, q, rdiag, rtop):
    """Complete QR of at (n x d, n >= d) by Householder reflections as LAPACK's dgeqrf/dorgqr form them:
    q (n x n), rtop (d x d, upper), rdiag its diagonal's absolute values. at is overwritten."""
    n, d = at.shape
    taus = np.zeros(d)
    for j in range(d):
        alpha = at[j, j]
        ss = 0.0
        for i in range(j + 1, n):
            ss += at[i, j] * at[i, j]
        xnorm = math.sqrt(ss)
        if not (xnorm < 1e150 and (xnorm > 1e-150 or ss == 0.0)):
            # outside the plain sum of squares' safe range (a deep-sag cable's slope): the overflow-free norm
            xnorm = 0.0
            for i in range(j + 1, n):
                xnorm = math.hypot(xnorm, at[i, j])
        if xnorm == 0.0:
            taus[j] = 0.0
        else:
            beta = -math.copysign(math.hypot(alpha, xnorm), alpha)
            taus[j] = (beta - alpha) / beta
            sc = 1.0 / (alpha - beta)
            for i in range(j + 1, n):
                at[i, j] *= sc
            at[j, j] = beta
            # apply H_j = I - tau v v^T (v = [1, at[j+1:, j]]) to the remaining columns
            for c in range(j + 1, d):
                s = at[j, c]
                for i in range(j + 1, n):
                    s += at[i, j] * at[i, c]
                s *= taus[j]
                at[j, c] -= s
                for i in range(j + 1, n):
                    at[i, c] -= s * at[i, j]
    for i in range(d):
        for c in range(d):
            rtop[i, c] = at[i, c] if c >= i else 0.0
        rdiag[i] = abs(at[i, i])
    # Q = H_0 H_1 ... H_{d-1} applied to the identity, from the last reflector back
    for i in range(n):
        for c in range(n):
            q[i, c] = 1.0 if i == c else 0.0
    for j in range(d - 1, -1, -1):
        tau = taus[j]
        if tau == 0.0:
            continue
        for c in range(j, n):
            s = q[j, c]
            for i in range(j + 1, n):
                s += at[i, j] * q[i, c]
            s *= tau
            q[j, c] -= s
            for i in range(j + 1, n):
                q[i, c] -= s * at[i, j]


@njit(cache=True, nogil=True)
def _tangent_point(hor, arm, tx, tz, slope, tza, dtza, w_req, tmin, tmax, ht, at, q, rdiag, rtop, rhs, z, tens,
                   grad, off, t0, basis, a, b, lam0):
    """The tangent data of one point (hor, arm (n, 3); tx .. dtza (n,); w_req (dof,)) into t0 (n,), basis (n, r),
    the first 4n rows of a (., r + 1) and b, lam0 (r,); returns (res, m, ok, taut). The other arguments are
    scratch arrays (ht (n, 6), at (n, dof), q (n, n), rdiag (dof,), rtop (dof, dof), rhs, z (dof,), tens, grad
    (2, n), off (6,))."""
    n = tx.shape[0]
    dof = w_req.shape[0]
    r = n - dof
    for j in range(6):
        off[j] = 0.0
    for i in range(n):
        ux = hor[i, 0]
        uy = hor[i, 1]
        uz = hor[i, 2] + slope[i]
        rx, ry, rz = arm[i, 0], arm[i, 1], arm[i, 2]
        ht[i, 0], ht[i, 1], ht[i, 2] = ux, uy, uz
        ht[i, 3] = ry * uz - rz * uy
        ht[i, 4] = rz * ux - rx * uz
        ht[i, 5] = rx * uy - ry * ux
        icpt = tz[i] - slope[i] * tx[i]
        off[2] += icpt
        off[3] += icpt * ry
        off[4] += icpt * (-rx)
    for j in range(dof):
        rhs[j] = w_req[j] - off[j]
        for i in range(n):
            at[i, j] = ht[i, j]
    # exact residual |H tx - rhs| (before the factorization overwrites at)
    res = 0.0
    for j in range(dof):
        s = 0.0
        for i in range(n):
            s += ht[i, j] * tx[i]
        res = _nanmax(res, abs(s - rhs[j]))
    taut = True
    mm = np.inf
    for i in range(n):
        x, zb, za = tx[i], tz[i], tza[i]
        tb = _hypot(x, zb)
        ta = _hypot(x, za)
        gb = (x + _clip(zb) * _clip(slope[i])) / (tb if tb > 0 else 1.0)
        ga = (x + _clip(za) * _clip(dtza[i])) / (ta if ta > 0 else 1.0)
        tens[0, i], tens[1, i], grad[0, i], grad[1, i] = tb, ta, gb, ga
        if not (gb > 0.0 and ga > 0.0):
            taut = False
        mm = _nanmin(mm, _nanmin(tb - tmin[i], tmax[i] - tb))
        mm = _nanmin(mm, _nanmin(ta - tmin[i], tmax[i] - ta))
    _householder_qr(at, q, rdiag, rtop)
    dmax = 0.0
    dmin = np.inf
    fin = True
    for j in range(dof):
        if not np.isfinite(rdiag[j]):
            fin = False
        dmax = max(dmax, rdiag[j])
        dmin = min(dmin, rdiag[j])
    ok = fin and dmin > 1e-10 * max(dmax, 1e-300)
    # R^T z = rhs (forward substitution; the identity where H is rank-deficient)
    for j in range(dof):
        if ok:
            s = rhs[j]
            for c in range(j):
                s -= rtop[c, j] * z[c]
            z[j] = s / rtop[j, j]
        else:
            z[j] = rhs[j]
    for i in range(n):
        s = 0.0
        for j in range(dof):
            s += q[i, j] * z[j]
        t0[i] = s
        for c in range(r):
            basis[i, c] = q[i, dof + c]
    for c in range(r):
        s = 0.0
        for i in range(n):
            s += q[i, dof + c] * (tx[i] - t0[i])
        lam0[c] = s
    for e in range(2):
        for i in range(n):
            g = _clip(grad[e, i])
            dt0 = _clip(t0[i] - tx[i])
            lo = 2 * e * n + i
            hi = (2 * e + 1) * n + i
            for c in range(r):
                gn = g * q[i, dof + c]
                a[lo, c] = -gn
                a[hi, c] = gn
            a[lo, r] = 1.0
            a[hi, r] = 1.0
            b[lo] = tens[e, i] - tmin[i] + g * dt0
            b[hi] = tmax[i] - tens[e, i] - g * dt0
    return res, mm, ok, taut


@njit(cache=True, nogil=True)
def tangent_batch(horizontal, arm, tx, tz, slope, length, tza, dtza, w_req, tmin, tmax,
                  t0_o, basis_o, a_o, b_o, lam0_o, res_o, m_o, ok_o, taut_o):
    """``evaluate._tangent_data`` over N points (geometry (N, n, 3), cable data (N, n), w_req (N, dof), limits
    (n,)); fills t0 (N, n), basis (N, n, r), a (N, 4n, r + 1), b (N, 4n), lam0 (N, r), res, m, ok, taut (N,)."""
    n_s, n = tx.shape
    dof = w_req.shape[1]
    ht, at, q = np.empty((n, 6)), np.empty((n, dof)), np.empty((n, n))
    rdiag, rtop, rhs, z = np.empty(dof), np.empty((dof, dof)), np.empty(dof), np.empty(dof)
    tens, grad, off = np.empty((2, n)), np.empty((2, n)), np.empty(6)
    for p in range(n_s):
        res_o[p], m_o[p], ok_o[p], taut_o[p] = _tangent_point(
            horizontal[p], arm[p], tx[p], tz[p], slope[p], tza[p], dtza[p], w_req[p], tmin, tmax, ht, at, q, rdiag,
            rtop, rhs, z, tens, grad, off, t0_o[p], basis_o[p], a_o[p], b_o[p], lam0_o[p])


# ---------------------------------------------------------------------------------------- exact catenary
@njit(cache=True, nogil=True)
def _dsinhc(x, s, c):
    if abs(x) < 0.1:
        x2 = x * x
        return x * (1.0 / 3.0 + x2 * (1.0 / 30.0 + x2 * (1.0 / 840.0 + x2 / 45360.0)))
    return (c - s) / x


@njit(cache=True, nogil=True)
def _reduced_l(tx, L, span, dz, w, inv):
    """R and dR/dL at (tx, L) (``catenary._reduced`` with wrt_tx False)."""
    s = span - tx * L * inv
    lam = w * s / (2.0 * tx)
    lt = lam + 1e-300
    sh = math.sinh(lt)
    S = sh / lt
    C = math.cosh(lam)
    den = L * tx * C * inv + s * S
    sig = -dz / den
    cmu = math.sqrt(1.0 + sig * sig)
    sS = s * S
    r = sS * cmu - L
    ds = -tx * inv
    dlam = -0.5 * w * inv
    dS = _dsinhc(lam, S, C) * dlam
    dden = (tx * inv) * C + (L * tx * inv) * sh * dlam + ds * S + s * dS
    dcmu = -(sig * sig) / (cmu * den) * dden
    dr = (ds * S + s * dS) * cmu + sS * dcmu - 1.0
    return r, dr


@njit(cache=True, nogil=True)
def _reduced_full(tx, L, span, dz, w, inv):
    """R, tz and the partials of R and tz with respect to tx and L (``catenary._reduced_full``)."""
    s = span - tx * L * inv
    lam = w * s / (2.0 * tx)
    lt = lam + 1e-300
    sh = math.sinh(lt)
    S = sh / lt
    C = math.cosh(lam)
    den = L * tx * C * inv + s * S
    sig = -dz / den
    cmu = math.sqrt(1.0 + sig * sig)
    sS = s * S
    r = sS * cmu - L
    base = sig * C - cmu * sh
    tz = tx * base
    sp = _dsinhc(lam, S, C)
    q = sig / den
    p = sig / cmu
    ltinv = L * tx * inv
    ds = -L * inv
    dlam = -(lam + 0.5 * w * L * inv) / tx
    dS = sp * dlam
    dC = sh * dlam
    dsig = -q * (L * inv * C + ltinv * dC + ds * S + s * dS)
    dcmu = p * dsig
    r_tx = (ds * S + s * dS) * cmu + sS * dcmu
    tz_tx = base + tx * (dsig * C + sig * dC - dcmu * sh - cmu * C * dlam)
    ds = -tx * inv
    dlam = -0.5 * w * inv
    dS = sp * dlam
    dC = sh * dlam
    dsig = -q * (tx * inv * C + ltinv * dC + ds * S + s * dS)
    dcmu = p * dsig
    r_l = (ds * S + s * dS) * cmu + sS * dcmu - 1.0
    tz_l = tx * (dsig * C + sig * dC - dcmu * sh - cmu * C * dlam)
    return r, tz, r_tx, r_l, tz_tx, tz_l


@njit(cache=True, nogil=True)
def _bracketed_l(x, start, hi, sp_, dz_, w_, iv):
    """L with R(x, L) = 0 by the safeguarded Newton iteration of ``cable._common.newton_bracketed`` (bisection
    where a step leaves the bracket [0, hi]), one element; returns (L, converged)."""
    low, high = 0.0, hi * (1 + 1e-15)
    ftol = _FTOL * hi
    L = start
    for _ in range(60):
        r, dr = _reduced_l(x, L, sp_, dz_, w_, iv)
        if r > 0:
            low = max(low, L)
        else:
            high = min(high, L)
        step = r / dr
        ln = L - step
        bad = not (ln > low and ln < high and dr < 0)
        if abs(step) <= _RTOL * abs(L) or abs(r) <= ftol:
            return (L if bad else ln), True
        L = 0.5 * (low + high) if bad else ln
    return L, False


@njit(cache=True, nogil=True)
def _catenary_point(x, sp_, dz_, w_, iv, elastic, bracket=False):
    """(tz, L, dTz/dTx, dL/dTx, status) of one cable (``catenary_batch``); bracket: where the closed form and
    its corrections do not converge, the model's bracketed iteration here (status 2 only if that fails too)."""
    if not (np.isfinite(x) and np.isfinite(sp_) and np.isfinite(dz_)) or sp_ < 0 or x <= 0 \
            or sp_ == 0 or w_ * sp_ > 2.0 * LAMBDA_MAX * x:
        return np.nan, np.nan, np.nan, np.nan, 1
    lam0 = w_ * sp_ / (2.0 * x)
    S0 = 1.0 if lam0 == 0.0 else math.sinh(lam0) / lam0
    sig0 = -dz_ / (sp_ * S0)
    cmu0 = math.sqrt(1.0 + sig0 * sig0)
    l_inext = sp_ * S0 * cmu0
    if not elastic:
        r, tz, r_tx, r_l, tz_tx, tz_l = _reduced_full(x, l_inext, sp_, dz_, w_, iv)
        L = l_inext
        dl = -r_tx / r_l
        dtz = tz_tx - tz_l * r_tx / r_l
    else:
        hi = min(l_inext, sp_ / (x * iv)) if iv > 0 else l_inext
        L = min(l_inext / (1.0 + x * cmu0 * math.cosh(lam0) * iv), hi)
        r, dr = _reduced_l(x, L, sp_, dz_, w_, iv)
        L = L - r / dr
        r, tz, r_tx, r_l, tz_tx, tz_l = _reduced_full(x, L, sp_, dz_, w_, iv)
        step = r / r_l
        L = L - step
        tz = tz - tz_l * step
        if not ((abs(step) <= _RTOL * L or abs(r) <= _FTOL * L) and L > 0 and L <= hi):
            if not bracket:
                return np.nan, np.nan, np.nan, np.nan, 2
            L, conv = _bracketed_l(x, L if (L > 0 and L < hi) else 0.5 * hi, hi, sp_, dz_, w_, iv)
            if not conv:
                return np.nan, np.nan, np.nan, np.nan, 2
            r, tz, r_tx, r_l, tz_tx, tz_l = _reduced_full(x, L, sp_, dz_, w_, iv)
        dl = -r_tx / r_l
        dtz = tz_tx + tz_l * dl
    if not (L > 0 and np.isfinite(tz) and np.isfinite(dtz) and np.isfinite(dl)):
        return np.nan, np.nan, np.nan, np.nan, 2
    return tz, L, dtz, dl, 0


@njit(cache=True, nogil=True)
def catenary_batch(tx, span, dz, w, inv, elastic, tz_o, l_o, dtz_o, dl_o, status_o):
    """Tz, L, dTz/dTx, dL/dTx of the exact elastic catenary (``catenary.tz_and_length_status``) for tx, span, dz
    (N, n) and w, inv = 1/EA (n,). elastic: any cable of the robot has a finite EA (the NumPy model's branch).
    status: 0 solved, 1 an input condition that the NumPy model reports (NaN, Tx <= 0, vertical, slack), 2 the
    closed form and its two Newton corrections did not converge (the NumPy model's bracketed iteration is
    needed). Outputs are NaN where status != 0."""
    n_s, n = tx.shape
    for p in range(n_s):
        for i in range(n):
            tz_o[p, i], l_o[p, i], dtz_o[p, i], dl_o[p, i], status_o[p, i] = _catenary_point(
                tx[p, i], span[p, i], dz[p, i], w[i], inv[i], elastic)


# ------------------------------------------------------------------------------- stiffness and frequencies
@njit(cache=True, nogil=True)
def _asinhc(x):
    return 1.0 if x == 0.0 else math.asinh(x) / x


@njit(cache=True, nogil=True)
def _flexibility(tx, tz, L, w, inv):
    """The catenary's J = d(span, dz)/d(tx, tz) (``catenary.end_position_jacobian``): (j00, j01, j10, j11)."""
    wl = w * L
    tza = tz + wl
    ta = math.hypot(tx, tza)
    tb = math.hypot(tx, tz)
    tsum = ta + tb
    prod = tza * tz
    same = prod > 0
    tx2 = tx * tx
    if same:
        q = (1.0 + (tx2 + tza * tza + tz * tz) / (ta * tb + prod)) / tsum
    else:
        q = (tx2 + ta * tb - prod) / ((tx2 if tx2 > 0 else 1.0) * tsum)
    m = tz + 0.5 * wl
    if wl == 0:
        g = tx2 / tb ** 3
    elif same:
        g = 2.0 * m * tx2 / (ta * tb * (tza * tb + tz * ta))
    else:
        g = (tza * tb - tz * ta) / (wl * ta * tb)
    h = -2.0 * tx * L * m / (ta * tb * tsum)
    return L * (inv + q * _asinhc(wl * q)) - L * g, h, -h, -L * (inv + g)


@njit(cache=True, nogil=True)
def _eig_min(m, a):
    """The smallest eigenvalue of the symmetric matrix m (d x d) by cyclic Jacobi rotations (a: d x d scratch):
    rotations until the off-diagonal part is below 1e-17 of the Frobenius norm (eigenvalues to about 1e-16
    times the norm, LAPACK's level), at most 60 sweeps."""
    d = m.shape[0]
    fro = 0.0
    for i in range(d):
        for j in range(d):
            a[i, j] = m[i, j]
            fro += m[i, j] * m[i, j]
    for _ in range(60):
        off = 0.0
        for i in range(d):
            for j in range(i + 1, d):
                off += a[i, j] * a[i, j]
        if off <= 1e-34 * fro:
            break
        for p in range(d):
            for q in range(p + 1, d):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + math.sqrt(1.0 + theta * theta))
                if theta < 0:
                    t = -t
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = t * c
                for kk in range(d):
                    akp, akq = a[kk, p], a[kk, q]
                    a[kk, p] = c * akp - s * akq
                    a[kk, q] = s * akp + c * akq
                for kk in range(d):
                    apk, aqk = a[p, kk], a[q, kk]
                    a[p, kk] = c * apk - s * aqk
                    a[q, kk] = s * apk + c * aqk
                a[p, q] = 0.0
                a[q, p] = 0.0
    lo = np.inf
    for i in range(d):
        lo = min(lo, a[i, i])
    return lo


@njit(cache=True, nogil=True)
def stiffness_batch(horizontal, arm, span, tx, tz, length, w, inv, e_mat, t_mat, weight_term, linv,
                    k_o, kmin_o, f1_o, stable_o):
    """K (``simulate.energy_hessian``: -T (sum_i B_i J_i^-1 G_i + W_p), symmetrized) and the modal figures
    (``stiffness.modal``: kmin of K's translational block, f1 from K v = lambda M v with M = L L^T, linv = L^-1)
    at N equilibria of one orientation (e_mat its E(theta), t_mat = diag(I, E^T), weight_term the weight's
    moment derivative, both (dof, dof) / (3, 3)). Geometry (N, n, 3), span and forces (N, n), w, inv (n,)."""
    n_s, n = tx.shape
    dof = k_o.shape[1]
    dr = np.empty((3, 3))              # dr[:, j] = e_j x r
    g = np.empty((2, 6))
    bm = np.empty((6, 2))
    red = np.empty((dof, dof))
    wp = np.empty((6, 6))
    a = np.empty((dof, dof))
    tmp = np.empty((dof, dof))
    t3 = np.empty((3, 3))
    for p in range(n_s):
        for i in range(dof):
            for j in range(dof):
                red[i, j] = 0.0
        for i in range(6):
            for j in range(6):
                wp[i, j] = 0.0
        for c in range(n):
            hx, hy = horizontal[p, c, 0], horizontal[p, c, 1]
            rx, ry, rz = arm[p, c, 0], arm[p, c, 1], arm[p, c, 2]
            x, zf = tx[p, c], tz[p, c]
            for j in range(3):
                ex, ey, ez = e_mat[0, j], e_mat[1, j], e_mat[2, j]
                dr[0, j] = ey * rz - ez * ry
                dr[1, j] = ez * rx - ex * rz
                dr[2, j] = ex * ry - ey * rx
            # G: d(span, dz)/dp; B: d balance/d(tx, tz)
            g[0, 0], g[0, 1], g[0, 2] = -hx, -hy, 0.0
            g[1, 0], g[1, 1], g[1, 2] = 0.0, 0.0, 1.0
            for j in range(3):
                g[0, 3 + j] = -(hx * dr[0, j] + hy * dr[1, j])
                g[1, 3 + j] = dr[2, j]
            bm[0, 0], bm[1, 0], bm[2, 0] = hx, hy, 0.0
            bm[3, 0], bm[4, 0], bm[5, 0] = -rz * hy, rz * hx, rx * hy - ry * hx
            bm[0, 1], bm[1, 1], bm[2, 1] = 0.0, 0.0, 1.0
            bm[3, 1], bm[4, 1], bm[5, 1] = ry, -rx, 0.0
            j00, j01, j10, j11 = _flexibility(x, zf, length[p, c], w[c], inv[c])
            det = j00 * j11 - j01 * j10
            if det == 0.0:
                det = np.nan
            k00, k01, k10, k11 = j11 / det, -j01 / det, -j10 / det, j00 / det
            # kg = J^-1 G (2 x dof), then red += B kg
            for j in range(dof):
                kg0 = k00 * g[0, j] + k01 * g[1, j]
                kg1 = k10 * g[0, j] + k11 * g[1, j]
                for i in range(dof):
                    red[i, j] += bm[i, 0] * kg0 + bm[i, 1] * kg1
            # W_p at fixed forces: dh/dp = P db/dp / span (P = -(I - h h^T) in the horizontal plane)
            sp = span[p, c] if span[p, c] > 0 else np.inf
            p00, p01, p11 = -(1.0 - hx * hx), hx * hy, -(1.0 - hy * hy)
            fx, fy, fz = hx * x, hy * x, zf
            for j in range(6):
                if j < 3:
                    d0 = 1.0 if j == 0 else 0.0
                    d1 = 1.0 if j == 1 else 0.0
                    q0, q1, q2 = 0.0, 0.0, 0.0
                else:
                    d0, d1 = dr[0, j - 3], dr[1, j - 3]
                    q0, q1, q2 = dr[0, j - 3], dr[1, j - 3], dr[2, j - 3]
                df0 = (p00 * d0 + p01 * d1) / sp * x
                df1 = (p01 * d0 + p11 * d1) / sp * x
                df2 = 0.0
                wp[0, j] += df0
                wp[1, j] += df1
                wp[2, j] += df2
                # skew(r) df - skew(f) dr_dp
                wp[3, j] += (ry * df2 - rz * df1) - (fy * q2 - fz * q1)
                wp[4, j] += (rz * df0 - rx * df2) - (fz * q0 - fx * q2)
                wp[5, j] += (rx * df1 - ry * df0) - (fx * q1 - fy * q0)
        for i in range(3):
            for j in range(3):
                wp[3 + i, 3 + j] += weight_term[i, j]
        for i in range(dof):
            for j in range(dof):
                red[i, j] += wp[i, j]
        # hess = -T red, symmetrized
        for i in range(dof):
            for j in range(dof):
                s = 0.0
                for m in range(dof):
                    s += t_mat[i, m] * red[m, j]
                tmp[i, j] = -s
        for i in range(dof):
            for j in range(dof):
                k_o[p, i, j] = 0.5 * (tmp[i, j] + tmp[j, i])
        # modal: A = L^-1 K L^-T
        for i in range(dof):
            for j in range(dof):
                s = 0.0
                for m in range(dof):
                    s += linv[i, m] * k_o[p, m, j]
                tmp[i, j] = s
        for i in range(dof):
            for j in range(dof):
                s = 0.0
                for m in range(dof):
                    s += tmp[i, m] * linv[j, m]
                a[i, j] = s
        for i in range(dof):
            for j in range(i + 1, dof):
                v = 0.5 * (a[i, j] + a[j, i])
                a[i, j] = v
                a[j, i] = v
        fin = True
        for i in range(dof):
            for j in range(dof):
                if not np.isfinite(a[i, j]):
                    fin = False
        if not fin:
            kmin_o[p], f1_o[p], stable_o[p] = np.nan, np.nan, False
            continue
        lam = _eig_min(a, tmp)
        kmin_o[p] = _eig_min(k_o[p, :3, :3], t3)
        f1_o[p] = math.sqrt(max(lam, 0.0)) / (2.0 * math.pi)
        stable_o[p] = lam > 0.0


# ------------------------------------------------------------------------------------- the whole SLP per point
@njit(cache=True, nogil=True)
def _copy_state(src, dst):
    for j in range(src.shape[0]):
        dst[j] = src[j]


@njit(cache=True, nogil=True)
def most_robust_batch(horizontal, arm, span, dz, chord, elevation, w_req, w, ea, inv, tmin, tmax, elastic,
                      params, margin_o, resolved_o, gap_o, tx_o, tz_o, len_o, fallback_o, iters_o):
    """``evaluate.most_robust`` (its SLP with trust region, restoring steps, stop rules and best-seen answer) for
    N points, one point at a time in compiled code, for the exact catenary without pulleys. Geometry (N, n, 3) and
    (N, n); w_req (N, dof); w, ea, inv, tmin, tmax (n,); params: the rules' constants (see evaluate). Fills margin
    (NaN where unresolved), resolved, gap, the distribution (N, n) and iterations (N,). fallback_o[p]: an LP failed
    at p on sane data (the batched path's HiGHS fallback): the caller recomputes p by the NumPy path.
    The iteration-0 LP starts from the previous point's vertex (grid neighbours share it), later ones from the
    point's own previous active set."""
    (wrench_tol, margin_tol, merit, radius_min, damp_min, stall, taut_by, max_it, tx_floor, sane_factor,
     floor, scale) = params
    n_s, n = span.shape
    dof = w_req.shape[1]
    r = n - dof
    k = r + 1
    m4 = 4 * n
    steps = 4 * m4 + 10
    steps_box = 4 * (m4 + 2 * r) + 10
    ht, at, q = np.empty((n, 6)), np.empty((n, dof)), np.empty((n, n))
    rdiag, rtop, rhs, z = np.empty(dof), np.empty((dof, dof)), np.empty(dof), np.empty(dof)
    tens, grad, off = np.empty((2, n)), np.empty((2, n)), np.empty(6)
    # accepted (acc) and candidate (cand) tangent data: tx, tz, length | t0 | basis | a | b | lam0
    a_tx, a_tz, a_len, a_t0 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    a_basis, a_a, a_b, a_lam0 = np.empty((n, r)), np.empty((m4 + 2 * r, k)), np.empty(m4 + 2 * r), np.empty(r)
    c_tx, c_tz, c_len, c_t0 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    c_basis, c_a, c_b, c_lam0 = np.empty((n, r)), np.empty((m4 + 2 * r, k)), np.empty(m4 + 2 * r), np.empty(r)
    slope, tza, dtza = np.empty(n), np.empty(n), np.empty(n)
    x, xb, act, act_b = np.empty(k), np.empty(k), np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    work = _lp_work(k)
    (_, _, ag, agt), (_, yv, _, _, _, bg), e = work
    xg = np.empty(k)
    prev_act = np.full(k, -1, dtype=np.int64)
    best_tx, best_tz, best_len = np.empty(n), np.empty(n), np.empty(n)
    tx_c, tx_new, lam = np.empty(n), np.empty(n), np.empty(r)
    for p in range(n_s):
        margin_o[p] = np.nan
        resolved_o[p] = False
        gap_o[p] = 0.0
        fallback_o[p] = False
        iters_o[p] = 0
        for i in range(n):
            tx_o[p, i] = np.nan
            tz_o[p, i] = np.nan
            len_o[p, i] = np.nan
        runs = True
        for i in range(n):
            if not (span[p, i] > 1e-9 and chord[p, i] > 1e-9):
                runs = False
        if not runs:
            continue
        hor, arm_p, wr = horizontal[p], arm[p], w_req[p]
        # the first tangent: the elastic first-order relation (no model call)
        for i in range(n):
            sp = span[p, i] if span[p, i] > 0 else 1e-12
            dl = -chord[p, i] * chord[p, i] / (ea[i] * sp)
            sl = -dz[p, i] / sp - 0.5 * w[i] * dl
            b0 = -0.5 * w[i] * chord[p, i]
            tx_c[i] = math.sqrt(tmin[i] * tmax[i]) * math.cos(elevation[p, i])
            a_tx[i] = tx_c[i]
            a_tz[i] = sl * tx_c[i] + b0
            a_len[i] = chord[p, i] + dl * tx_c[i]
            slope[i] = sl
            tza[i] = a_tz[i] + w[i] * a_len[i]
            dtza[i] = sl + w[i] * dl
        acc_res, acc_m, acc_ok, acc_taut = _tangent_point(hor, arm_p, a_tx, a_tz, slope, tza, dtza, wr, tmin, tmax,
                                                          ht, at, q, rdiag, rtop, rhs, z, tens, grad, off, a_t0,
                                                          a_basis, a_a, a_b, a_lam0)
        phi = -np.inf
        radius = np.inf
        step = 0.0
        damp = 1.0
        restore = False
        m_ref = -np.inf
        since = 0
        best_m = -np.inf
        best_gap = 0.0
        have_act = False
        for it in range(max_it):
            iters_o[p] = it + 1
            keep = True
            if it:
                evaluated = True
                for i in range(n):
                    c_tx[i] = tx_c[i]
                    tz_i, l_i, s_i, dl_i, st = _catenary_point(tx_c[i], span[p, i], dz[p, i], w[i], inv[i],
                                                               elastic, True)
                    if st != 0:
                        evaluated = False
                    c_tz[i], c_len[i], slope[i] = tz_i, l_i, s_i
                    tza[i] = tz_i + w[i] * l_i
                    dtza[i] = s_i + w[i] * dl_i
                c_res, c_m, c_ok, c_taut = _tangent_point(hor, arm_p, c_tx, c_tz, slope, tza, dtza, wr, tmin, tmax,
                                                          ht, at, q, rdiag, rtop, rhs, z, tens, grad, off, c_t0,
                                                          c_basis, c_a, c_b, c_lam0)
                good = evaluated and c_ok and np.isfinite(c_m) and np.isfinite(c_res)
                phi_c = c_m - merit * c_res
                accept = good and (phi_c >= phi - 1e-12 * (1.0 + abs(phi)) or c_res <= 0.5 * acc_res
                                   or (restore and c_res <= (1.0 - 0.5 * damp) * acc_res))
                if accept:
                    _copy_state(c_tx, a_tx)
                    _copy_state(c_tz, a_tz)
                    _copy_state(c_len, a_len)
                    _copy_state(c_t0, a_t0)
                    for i in range(n):
                        for j in range(r):
                            a_basis[i, j] = c_basis[i, j]
                    for i in range(m4):
                        a_b[i] = c_b[i]
                        for j in range(k):
                            a_a[i, j] = c_a[i, j]
                    _copy_state(c_lam0, a_lam0)
                    acc_res, acc_m, acc_ok, acc_taut = c_res, c_m, c_ok, c_taut
                    phi = phi_c
                    radius = 2.0 * radius
                    damp = 1.0
                else:
                    radius = 0.25 * step
                    damp = 0.5 * damp if restore else 1.0
                restore = (not accept) and acc_res > wrench_tol
                keep = np.isfinite(phi)
            else:
                restore = False
            # the LP on the accepted tangents (rows 0 .. 4n - 1 of a_a)
            la, lb = a_a[:m4], a_b[:m4]
            guess = act if have_act else prev_act
            solved = False
            hit = False
            if it or have_act or prev_act[0] >= 0:
                full = True
                for j in range(k):
                    if guess[j] < 0:
                        full = False
                if full:
                    hit = _vertex(la, lb, guess, 1e-11, xg, ag, agt, yv, e, bg)
            if hit:
                for j in range(k):
                    x[j] = xg[j]
                    act[j] = guess[j]
                solved = True
            else:
                solved = _lp_point(la, lb, a_lam0, steps, x, act, work)
            if not solved and acc_ok:
                bmax = 0.0
                for i in range(m4):
                    bmax = max(bmax, abs(lb[i]))
                if bmax <= sane_factor * scale:
                    if k > 3:
                        fallback_o[p] = True
                        break
                    solved = _lp_enumerate(la, lb, x, act, work)
            if it == 0:
                for j in range(k):
                    prev_act[j] = act[j] if solved else -1
            have_act = True
            keep = keep and solved
            if it:
                g = x[k - 1] - acc_m
                balanced = acc_res <= wrench_tol and acc_taut
                rose = acc_m > m_ref + margin_tol
                if rose:
                    m_ref = acc_m
                    since = 0
                else:
                    since += 1
                done = keep and balanced and (g <= margin_tol or radius <= radius_min or since >= stall
                                              or it == max_it - 1)
                if keep and balanced and acc_m > best_m:
                    best_m, best_gap = acc_m, max(g, 0.0)
                    _copy_state(a_tx, best_tx)
                    _copy_state(a_tz, best_tz)
                    _copy_state(a_len, best_len)
                if done:
                    margin_o[p] = acc_m
                    resolved_o[p] = True
                    gap_o[p] = max(g, 0.0)
                    for i in range(n):
                        tx_o[p, i], tz_o[p, i], len_o[p, i] = a_tx[i], a_tz[i], a_len[i]
                    break
                keep = keep and radius > radius_min and damp >= damp_min and (acc_taut or it < taut_by)
            if np.isfinite(radius) and keep:
                # the trust region: |lam - lam0|_inf <= radius (rows without m)
                for c in range(r):
                    for j in range(k):
                        a_a[m4 + c, j] = 1.0 if j == c else 0.0
                        a_a[m4 + r + c, j] = -1.0 if j == c else 0.0
                    a_b[m4 + c] = a_lam0[c] + radius
                    a_b[m4 + r + c] = radius - a_lam0[c]
                ok_b = _lp_point(a_a, a_b, a_lam0, steps_box, xb, act_b, work)
                if not ok_b and acc_ok:
                    bmax = 0.0
                    for i in range(m4 + 2 * r):
                        bmax = max(bmax, abs(a_b[i]))
                    if bmax <= sane_factor * scale:
                        if k > 3:
                            fallback_o[p] = True
                            break
                        ok_b = _lp_enumerate(a_a, a_b, xb, act_b, work)
                for j in range(k):
                    x[j] = xb[j]
                keep = keep and ok_b
            step = 0.0
            for c in range(r):
                lam[c] = x[c]
                step = max(step, abs(x[c] - a_lam0[c]))
            if restore:
                for c in range(r):
                    lam[c] = a_lam0[c]
                step = radius / 0.25
            fin = True
            above = True
            for i in range(n):
                s = a_t0[i]
                for c in range(r):
                    s += a_basis[i, c] * lam[c]
                if restore:
                    s = a_tx[i] + damp * (s - a_tx[i])
                tx_new[i] = s
                if not np.isfinite(s):
                    fin = False
                if not s > tx_floor:
                    above = False
            keep = keep and acc_ok and fin and above and x[k - 1] > floor
            if not keep:
                break
            for i in range(n):
                tx_c[i] = tx_new[i]
        if not resolved_o[p] and not fallback_o[p] and np.isfinite(best_m):
            margin_o[p] = best_m
            gap_o[p] = best_gap
            resolved_o[p] = True
            for i in range(n):
                tx_o[p, i], tz_o[p, i], len_o[p, i] = best_tx[i], best_tz[i], best_len[i]
