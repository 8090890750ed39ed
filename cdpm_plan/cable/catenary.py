"""The exact elastic catenary (Irvine 1981), vectorized over arrays of any shape.

Cable plane (docs/conventions.md): the horizontal axis points from the platform attachment B toward the anchor A,
z up. span = horizontal distance A-B (>= 0), dz = z_B - z_A. (tx, tz) is the force the cable exerts ON THE
PLATFORM: tx >= 0 pulls toward the anchor, tz > 0 pulls up. w = rho*g (N/m), EA (N, +inf for an inextensible
cable), L the unstrained length (m). The vertical force at the anchor end is tz_A = tz + w*L.

With these signs Irvine's end point (ERRATA 1, whose force is the one applied to the cable, i.e. minus ours) reads

    span = tx*L/EA + (tx/w) [asinh(tz_A/tx) - asinh(tz/tx)]
    dz   = -(tz*L + w*L^2/2)/EA - (T_A - T_B)/w,       T_A = |(tx, tz_A)|, T_B = |(tx, tz)|.

Both are evaluated in cancellation-free forms (docs/cable-models.md):

    span = tx*L*(1/EA + Q*asinhc(w*L*Q)),   dz = -L*m*(1/EA + 2/(T_A + T_B)),   m = tz + w*L/2,

with Q = (asinh(tz_A/tx) - asinh(tz/tx))/(w*L) written without differences of nearly equal numbers, so that the
near-taut limit (w*L/tx -> 0) and the massless limit (w = 0) are exact.

The inverse problems are reduced to one scalar equation each. With lambda = w*s/(2 tx), s = span - tx*L/EA
(the inextensible part of the span) and mu the mean of the two end angles' asinh,

    sinh(mu) = -dz / (L*tx*cosh(lambda)/EA + s*sinhc(lambda)),   L = s*sinhc(lambda)*cosh(mu),
    tz = tx*sinh(mu - lambda),

so R(tx, L) = s*sinhc(lambda)*cosh(mu) - L = 0 is solved for tx at fixed L (``forces``) or for L at fixed tx
(``tz_and_length``) by a bracketed Newton iteration with its analytic derivative. R decreases in both unknowns,
which makes the root unique and the bracket safe.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from ..registry import CABLE_MODELS

from ._common import (BAD_SPAN, BAD_TX, NAN_INPUT, NO_CONVERGENCE, OK, SLACK, UNREACHABLE, VERTICAL, CableState,
                      as_float, asinhc, dsinhc, newton_bracketed, parameter_conditions, quiet, raise_for_status,
                      run_selected, sinhc, status_from)
from .model import CableModel

__all__ = ["MODEL", "CableState", "CatenaryModel", "Sag", "TOLERANCES", "Tolerances", "anchor_tension", "curve",
           "end_position", "end_position_jacobian", "forces", "forces_status", "platform_tension", "sag", "sag_m",
           "tx_from_length", "tz_and_length", "tz_and_length_status"]


LAMBDA_MAX = 700.0  # cosh/sinh overflow beyond ~710: a cable that slack is out of any robot's range


class Tolerances(NamedTuple):
    """Stopping rules of the Newton iterations: rtol on the step (relative), ftol on |R| relative to L (its rounding
    level), max_iter iterations per element."""

    rtol: float = 1e-13
    ftol: float = 2e-15
    max_iter: int = 60


TOLERANCES = Tolerances()


# --------------------------------------------------------------------------------------------------- forward
def _inv(ea_N: np.ndarray) -> np.ndarray:
    return 1.0 / ea_N  # 0 for EA = +inf


def _position_parts(tx, tz, L, w, inv):
    """Shared intermediates of the end position and its Jacobian (arrays, no checks)."""
    wl = w * L
    tza = tz + wl
    ta = np.hypot(tx, tza)
    tb = np.hypot(tx, tz)
    tsum = ta + tb
    prod = tza * tz
    same = prod > 0
    tx2 = tx * tx
    # same signs: T_A T_B - tz_A tz = tx^2 (tx^2 + tz_A^2 + tz^2) / (T_A T_B + tz_A tz), no cancellation
    q_same = (1.0 + (tx2 + tza * tza + tz * tz) / np.where(same, ta * tb + prod, 1.0)) / tsum
    q_opp = (tx2 + ta * tb - prod) / (np.where(tx2 > 0, tx2, 1.0) * tsum)
    q = np.where(same, q_same, q_opp)
    return wl, tza, ta, tb, tsum, prod, same, q


def _position(tx, tz, L, w, inv):
    wl, tza, ta, tb, tsum, prod, same, q = _position_parts(tx, tz, L, w, inv)
    span = np.where(tx > 0, tx * L * (inv + q * asinhc(wl * q)), 0.0)
    m = tz + 0.5 * wl
    dz = -L * m * (inv + 2.0 / tsum)
    return span, dz


def _forward_status(tx, tz, L, w, ea) -> np.ndarray:
    shape = np.broadcast_shapes(tx.shape, tz.shape, L.shape, w.shape, ea.shape)
    # tx = 0 with the lowest point strictly inside the cable: a folded (slack) vertical cable
    folded = (tx == 0) & ((tz + w * L) * tz <= 0)
    conds = [(NAN_INPUT, ~np.isfinite(tx)), (NAN_INPUT, ~np.isfinite(tz))] + parameter_conditions(L, w, ea)
    return status_from(shape, conds + [(BAD_TX, tx < 0), (SLACK, folded)])


@quiet()
def end_position(tx_N, tz_N, length_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray]:
    """End position of B relative to A from the force on the platform and the unstrained length.

    All inputs broadcast to one shape (...); returns (span_m, dz_m) of that shape (m). Raises CableModelError
    naming the first bad index (Tx < 0, L <= 0, w < 0, EA <= 0, NaN, or Tx = 0 on a folded cable).
    """
    _, (tx, tz, L, w, ea) = as_float(tx_N, tz_N, length_m, w_Npm, ea_N)
    status = _forward_status(tx, tz, L, w, ea)
    raise_for_status(status, "catenary end_position", {"Tx_N": tx, "Tz_N": tz, "L_m": L, "w_Npm": w, "EA_N": ea})
    return _position(tx, tz, L, w, _inv(ea))


@quiet()
def end_position_jacobian(tx_N, tz_N, length_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray]:
    """Analytic derivatives of the end position: J (..., 2, 2) = d(span, dz)/d(tx, tz) and dpos_dL (..., 2).

    Sign convention: J @ diag(1, -1) is the cable's flexibility matrix F = d(x_B, z_B)/d(force applied to the
    cable at B) in a frame with x from A toward B; F is symmetric positive definite. So J[0, 1] = -J[1, 0],
    J[0, 0] > 0 and J[1, 1] < 0. dpos_dL = (1/EA + 1/T_A) * (tx, -tz_A): paying out cable at the anchor moves B
    along the anchor tangent.
    """
    _, (tx, tz, L, w, ea) = as_float(tx_N, tz_N, length_m, w_Npm, ea_N)
    status = _forward_status(tx, tz, L, w, ea)
    raise_for_status(status, "catenary end_position_jacobian",
                     {"Tx_N": tx, "Tz_N": tz, "L_m": L, "w_Npm": w, "EA_N": ea})
    inv = _inv(ea)
    wl, tza, ta, tb, tsum, prod, same, q = _position_parts(tx, tz, L, w, inv)
    m = tz + 0.5 * wl
    tx2 = tx * tx
    # g = (tz_A/T_A - tz/T_B)/(w L): the derivative of tz/T along the cable, without cancellation
    g_same = 2.0 * m * tx2 / (ta * tb * np.where(same, tza * tb + tz * ta, 1.0))
    g_opp = (tza * tb - tz * ta) / (np.where(wl > 0, wl, 1.0) * ta * tb)
    g_lim = tx2 / tb**3
    g = np.where(wl == 0, g_lim, np.where(same, g_same, g_opp))
    h = -2.0 * tx * L * m / (ta * tb * tsum)
    jac = np.empty(status.shape + (2, 2))
    jac[..., 0, 0] = L * (inv + q * asinhc(wl * q)) - L * g
    jac[..., 0, 1] = h
    jac[..., 1, 0] = -h
    jac[..., 1, 1] = -L * (inv + g)
    fa = inv + 1.0 / ta
    dpos = np.stack(np.broadcast_arrays(fa * tx, -fa * tza), axis=-1)
    return jac, dpos


# --------------------------------------------------------------------------------------- reduced equation
# Hot path: written for few numpy passes (no hypot/asinh, which cost ~10x a multiply). lam >= 0 always: the
# brackets keep s > 0, so sinh(lam)/lam is taken at lam + 1e-300 instead of branching on lam == 0.
def _common_terms(tx, L, span, dz, w, inv):
    s = span - tx * L * inv
    lam = w * s / (2.0 * tx)
    lt = lam + 1e-300
    sh = np.sinh(lt)
    S = sh / lt
    C = np.cosh(lam)
    den = L * tx * C * inv + s * S
    sig = -dz / den
    cmu = np.sqrt(1.0 + sig * sig)
    return s, lam, sh, S, C, den, sig, cmu


def _reduced(x_tx, L, span, dz, w, inv, wrt_tx: bool):
    """R = s*sinhc(lam)*cosh(mu) - L and dR/dtx (wrt_tx) or dR/dL at (tx, L)."""
    s, lam, sh, S, C, den, sig, cmu = _common_terms(x_tx, L, span, dz, w, inv)
    sS = s * S
    r = sS * cmu - L
    if wrt_tx:
        ds = -L * inv
        dlam = -(lam + 0.5 * w * L * inv) / x_tx
        dden_c = L * inv
    else:
        ds = -x_tx * inv
        dlam = -0.5 * w * inv
        dden_c = x_tx * inv
    dS = dsinhc(lam, S, C) * dlam
    dden = dden_c * C + (L * x_tx * inv) * sh * dlam + ds * S + s * dS
    # d cosh(mu) = sig/cmu * dsig, dsig = -sig/den * dden
    dcmu = -(sig * sig) / (cmu * den) * dden
    dr = (ds * S + s * dS) * cmu + sS * dcmu
    if not wrt_tx:
        dr -= 1.0
    return r, dr


def _reduced_full(tx, L, span, dz, w, inv):
    """R, tz and the partials of R and tz with respect to tx and L at (tx, L)."""
    s, lam, sh, S, C, den, sig, cmu = _common_terms(tx, L, span, dz, w, inv)
    sS = s * S
    r = sS * cmu - L
    base = sig * C - cmu * sh
    tz = tx * base
    sp = dsinhc(lam, S, C)
    q = sig / den
    p = sig / cmu
    ltinv = L * tx * inv
    # direction tx
    ds = -L * inv
    dlam = -(lam + 0.5 * w * L * inv) / tx
    dS = sp * dlam
    dC = sh * dlam
    dsig = -q * (L * inv * C + ltinv * dC + ds * S + s * dS)
    dcmu = p * dsig
    r_tx = (ds * S + s * dS) * cmu + sS * dcmu
    tz_tx = base + tx * (dsig * C + sig * dC - dcmu * sh - cmu * C * dlam)
    # direction L
    ds = -tx * inv
    dlam = -0.5 * w * inv
    dS = sp * dlam
    dC = sh * dlam
    dsig = -q * (tx * inv * C + ltinv * dC + ds * S + s * dS)
    dcmu = p * dsig
    r_l = (ds * S + s * dS) * cmu + sS * dcmu - 1.0
    tz_l = tx * (dsig * C + sig * dC - dcmu * sh - cmu * C * dlam)
    return r, tz, r_tx, r_l, tz_tx, tz_l


# ------------------------------------------------------------------------------------------------ inverse
def _guess_tx(span, dz, L, w, inv):
    """Horizontal force of the elastic parabolic cable of unstrained length L (the Newton start).

    With T the chord tension: L*(1 + T/EA) = D + w^2 D span^2 / (24 T^2), i.e. the cubic
    (L/EA) T^3 + (L - D) T^2 - c = 0 with a single positive root, found by Newton from an upper bound
    (monotone convergence: the cubic is convex there).
    """
    d = np.hypot(span, dz)
    a = L * inv
    b = L - d
    c = w * w * d * span * span / 24.0
    a_safe = np.where(a > 0, a, 1.0)
    root_el = np.where(a > 0, np.maximum(-b, 0.0) / a_safe, 0.0)
    up_sag = np.where(b > 0, np.sqrt(c / np.where(b > 0, b, 1.0)), np.inf)
    up_cub = np.where(a > 0, np.cbrt(c / a_safe), np.inf)
    t = np.where(b > 0, np.minimum(up_sag, up_cub), root_el + up_cub)
    for _ in range(4):
        f = (a * t + b) * t * t - c
        df = (3.0 * a * t + 2.0 * b) * t
        t = np.where(df > 0, t - f / np.where(df > 0, df, 1.0), t)
    return t * span / d


def _forces_block(span, dz, L, w, inv, tx0, tol: Tolerances = TOLERANCES):
    """Newton on F(u) = log(s*sinhc(lam)*cosh(mu)/L) in u = 1/tx: F is close to linear in u both for deep sag
    (log sinh(lam) ~ lam = w s u/2) and for taut cables, where R(tx) itself would be exponential in 1/tx."""
    span, dz, L, w, inv, tx0 = np.broadcast_arrays(span, dz, L, w, inv, tx0)
    n = span.size
    status = np.zeros(n, dtype=np.int8)
    u_hi = 2.0 * LAMBDA_MAX / (w * span)         # lam <= LAMBDA_MAX
    u_lo = np.maximum(L * inv / span, 1e-300)    # s > 0
    guess = np.where(np.isnan(tx0), _guess_tx(span, dz, L, w, inv), tx0)
    u0 = 1.0 / guess
    u0 = np.where((u0 > u_lo) & (u0 < u_hi), u0, np.sqrt(u_lo * u_hi))

    def fun(u, span_, dz_, L_, w_, inv_):
        x = 1.0 / u
        r, dr = _reduced(x, L_, span_, dz_, w_, inv_, True)
        p = r + L_
        return -np.log(p / L_), x * x * dr / p

    u, ok = newton_bracketed(fun, u0, u_lo, u_hi, (span, dz, L, w, inv), tol.rtol, tol.max_iter, True, n_plain=2,
                             ftol=tol.ftol)
    status[~ok] = NO_CONVERGENCE
    tx = 1.0 / u
    s, lam, sh, S, C, den, sig, cmu = _common_terms(tx, L, span, dz, w, inv)
    tz = tx * (sig * C - cmu * sh)
    status[(status == OK) & ~((tx > 0) & np.isfinite(tz))] = NO_CONVERGENCE
    return tx, tz, status


@quiet()
def forces_status(span_m, dz_m, length_m, w_Npm, ea_N, tx0_N=None, tz0_N=None, *,
                  tol: Tolerances = TOLERANCES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like ``forces`` but never raises: returns (tx_N, tz_N, status) with status an int8 array of codes
    (cdpm_plan.cable.STATUS); tx and tz are NaN where status != 0."""
    shape, (span, dz, L, w, ea) = as_float(span_m, dz_m, length_m, w_Npm, ea_N)
    tx0 = np.asarray(np.nan if tx0_N is None else tx0_N, dtype=float)
    shape = np.broadcast_shapes(shape, tx0.shape)
    tx0 = np.where(np.isfinite(tx0) & (tx0 > 0), tx0, np.nan)
    inv = _inv(ea)
    d = np.hypot(span, dz)
    inext = inv == 0
    conds = [(NAN_INPUT, ~np.isfinite(span)), (NAN_INPUT, ~np.isfinite(dz))] + parameter_conditions(L, w, ea)
    conds += [(BAD_SPAN, span < 0),
              # an inextensible cable must be longer than its chord (exactly as long and massless: indeterminate)
              (UNREACHABLE, inext & ((L < d) | ((L == d) & (w > 0)))),
              (SLACK, inext & (L >= d) & (w == 0)),
              (SLACK, (w == 0) & (L > d))]
    status = status_from(shape, conds)
    ok = status == OK
    gen = ok & (w > 0) & (span > 0)
    tx, tz, st = run_selected(partial(_forces_block, tol=tol), shape, [span, dz, L, w, inv, tx0], gen, 3)
    if gen.all():
        status = st.astype(np.int8)
    else:
        status[gen] = st[gen]
    special = ok & ~gen
    if special.any():
        _special_forces(special, tx, tz, status, *np.broadcast_arrays(span, dz, L, w, inv, d))
    bad = status != OK
    tx[bad] = np.nan
    tz[bad] = np.nan
    return tx, tz, status


def _special_forces(sel, tx, tz, status, span, dz, L, w, inv, d) -> None:
    """Closed forms, in place at sel: the massless elastic cable and the vertical heavy cable (tx = 0)."""
    # massless elastic cable: straight, T = EA (D/L - 1)
    mm = sel & (w == 0)
    t_str = (d[mm] / L[mm] - 1.0) / inv[mm]
    d_safe = np.where(d[mm] > 0, d[mm], 1.0)
    tx[mm] = t_str * span[mm] / d_safe
    tz[mm] = -t_str * dz[mm] / d_safe
    # vertical heavy cable (span = 0): straight up or down, unless it would fold
    vert = sel & (w > 0)
    if not vert.any():
        return
    Lv, dzv, wv, iv = L[vert], dz[vert], w[vert], inv[vert]
    iv_safe = np.where(iv > 0, iv, 1.0)
    m_below = (-dzv - Lv) / (Lv * iv_safe)  # platform below the anchor: tension > 0 all along
    m_above = (Lv - dzv) / (Lv * iv_safe)   # platform above the anchor: the cable hangs from the platform
    below = (iv > 0) & (dzv < 0) & (m_below >= 0.5 * wv * Lv)
    above = (iv > 0) & (dzv > 0) & (m_above <= -0.5 * wv * Lv)
    good = below | above
    tx[vert] = np.where(good, 0.0, np.nan)
    tz[vert] = np.where(good, np.where(below, m_below, m_above) - 0.5 * wv * Lv, np.nan)
    status[vert] = np.where(good, OK, np.where((iv == 0) & (np.abs(dzv) > Lv), UNREACHABLE, SLACK))


def forces(span_m, dz_m, length_m, w_Npm, ea_N, tx0_N=None, tz0_N=None, *,
           tol: Tolerances = TOLERANCES) -> tuple[np.ndarray, np.ndarray]:
    """Force (tx_N, tz_N) on the platform of a cable of unstrained length L whose ends are at (span, dz).

    Inputs broadcast to one shape (...), outputs have that shape (N). tx0_N optionally warm-starts the Newton
    iteration (tz0_N is accepted for symmetry and not needed: tz follows from tx in closed form). Raises
    CableModelError naming the first failing flat index (sample and cable for 2-D input): bad parameters,
    an inextensible cable not longer than its chord, a slack massless or folded vertical cable.
    """
    tx, tz, status = forces_status(span_m, dz_m, length_m, w_Npm, ea_N, tx0_N, tz0_N, tol=tol)
    raise_for_status(status, "catenary forces",
                     {"span_m": span_m, "dz_m": dz_m, "L_m": length_m, "w_Npm": w_Npm, "EA_N": ea_N})
    return tx, tz


def tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, *,
                   tol: Tolerances = TOLERANCES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model interface: (tx_N, tz_N, status) for a given unstrained length (see ``forces_status``)."""
    return forces_status(span_m, dz_m, length_m, w_Npm, ea_N, tol=tol)


# ------------------------------------------------------------------------------------ Tz(Tx) and L(Tx)
def _tz_length_block(tx, span, dz, w, inv, tol: Tolerances = TOLERANCES):
    tx, span, dz, w, inv = np.broadcast_arrays(tx, span, dz, w, inv)
    n = tx.size
    status = np.zeros(n, dtype=np.int8)
    # inextensible catenary through both points with horizontal force tx: closed form
    lam0 = w * span / (2.0 * tx)
    S0 = sinhc(lam0)
    sig0 = -dz / (span * S0)
    cmu0 = np.sqrt(1.0 + sig0 * sig0)
    l_inext = span * S0 * cmu0
    if not np.any(inv > 0):
        tz, r_tx, r_l, tz_tx, tz_l = _reduced_full(tx, l_inext, span, dz, w, inv)[1:]
        return tz, l_inext, tz_tx - tz_l * r_tx / r_l, -r_tx / r_l, status
    hi = np.where(inv > 0, np.minimum(l_inext, span / (tx * np.where(inv > 0, inv, 1.0))), l_inext)
    # elastic correction with the tension at mid-length of the inextensible cable: relative error ~1e-6
    L = np.minimum(l_inext / (1.0 + tx * cmu0 * np.cosh(lam0) * inv), hi)
    r, dr = _reduced(tx, L, span, dz, w, inv, False)
    L = L - r / dr
    r, tz, r_tx, r_l, tz_tx, tz_l = _reduced_full(tx, L, span, dz, w, inv)
    step = r / r_l
    L = L - step
    tz = tz - tz_l * step
    conv = ((np.abs(step) <= tol.rtol * L) | (np.abs(r) <= tol.ftol * L)) & (L > 0) & (L <= hi)
    if not conv.all():
        e = np.flatnonzero(~conv)

        def fun(x, tx_, span_, dz_, w_, inv_):
            return _reduced(tx_, x, span_, dz_, w_, inv_, False)

        start = np.where((L[e] > 0) & (L[e] < hi[e]), L[e], 0.5 * hi[e])
        le, ok = newton_bracketed(fun, start, np.zeros(e.size), hi[e] * (1 + 1e-15),
                                  (tx[e], span[e], dz[e], w[e], inv[e]), tol.rtol, tol.max_iter, False,
                                  ftol=tol.ftol * hi[e])
        status[e[~ok]] = NO_CONVERGENCE
        _, tze, rtx, rl, tztx, tzl = _reduced_full(tx[e], le, span[e], dz[e], w[e], inv[e])
        L[e], tz[e], r_tx[e], r_l[e], tz_tx[e], tz_l[e] = le, tze, rtx, rl, tztx, tzl
    dl = -r_tx / r_l
    dtz = tz_tx + tz_l * dl
    status[(status == OK) & ~((L > 0) & np.isfinite(tz) & np.isfinite(dtz) & np.isfinite(dl))] = NO_CONVERGENCE
    return tz, L, dtz, dl, status


@quiet()
def tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, *,
                         tol: Tolerances = TOLERANCES) -> tuple[CableState, np.ndarray]:
    """Like ``tz_and_length`` but never raises: returns (CableState, status); NaN where status != 0."""
    shape, (tx, span, dz, w, ea) = as_float(tx_N, span_m, dz_m, w_Npm, ea_N)
    conds = [(NAN_INPUT, ~np.isfinite(tx)), (NAN_INPUT, ~np.isfinite(span)), (NAN_INPUT, ~np.isfinite(dz))]
    conds += parameter_conditions(None, w, ea)
    conds += [(BAD_SPAN, span < 0), (BAD_TX, tx <= 0), (VERTICAL, span == 0),
              (SLACK, w * span > 2.0 * LAMBDA_MAX * tx)]
    status = status_from(shape, conds)
    ok = status == OK
    *out, st = run_selected(partial(_tz_length_block, tol=tol), shape, [tx, span, dz, w, _inv(ea)], ok, 5)
    if ok.all():
        return CableState(*out), st.astype(np.int8)
    status[ok] = st[ok]
    bad = status != OK
    if bad.any():
        for o in out:
            o[bad] = np.nan
    return CableState(*out), status


def tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, *, tol: Tolerances = TOLERANCES) -> CableState:
    """At a fixed end position, Tz and L of the exact elastic catenary as functions of Tx, with dTz/dTx, dL/dTx.

    Inputs broadcast to one shape (...); every field of the returned CableState has that shape (N, m, 1, m/N).
    Raises CableModelError naming the first failing index (Tx <= 0, span = 0, bad parameters).
    """
    state, status = tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, tol=tol)
    tx, span, dz, w, ea = tx_N, span_m, dz_m, w_Npm, ea_N
    raise_for_status(status, "catenary tz_and_length",
                     {"Tx_N": tx, "span_m": span, "dz_m": dz, "w_Npm": w, "EA_N": ea})
    return state


# ---------------------------------------------------------------------------------- tensions, sag, curve
def platform_tension(tx_N, tz_N) -> np.ndarray:
    """Tension magnitude at the platform end, sqrt(tx^2 + tz^2) (N), shape of the broadcast inputs."""
    return np.hypot(np.asarray(tx_N, float), np.asarray(tz_N, float))


def anchor_tension(tx_N, tz_N, length_m, w_Npm) -> np.ndarray:
    """Tension magnitude at the anchor end, sqrt(tx^2 + (tz + w L)^2) (N): the anchor also carries the weight."""
    tz_a = np.asarray(tz_N, float) + np.asarray(w_Npm, float) * np.asarray(length_m, float)
    return np.hypot(np.asarray(tx_N, float), tz_a)


class Sag(NamedTuple):
    """Sag of a cable, in its plane with the origin at B (h toward A, z up); arrays of the input shape.

    sag_m: largest vertical distance of the cable below the chord (>= 0); sag_h_m: where (horizontal, from B);
    lowest_h_m, lowest_z_m: the cable's lowest point (may be an end).
    """

    sag_m: np.ndarray
    sag_h_m: np.ndarray
    lowest_h_m: np.ndarray
    lowest_z_m: np.ndarray


def _point(tx, tz, s, w, inv):
    """Position (h, z) of the material point at unstrained distance s from B (origin at B)."""
    s_safe = np.where(s > 0, s, 1.0)
    span, dz = _position(tx, tz, s_safe, w, inv)
    return np.where(s > 0, span, 0.0), np.where(s > 0, -dz, 0.0)


@quiet()
def sag(tx_N, tz_N, length_m, w_Npm, ea_N) -> Sag:
    """Sag and lowest point of the cable with force (tx, tz) on the platform and unstrained length L.

    The vertical force along the cable grows from tz at B to tz + w L at A; the largest vertical distance from the
    chord is where the tangent is parallel to the chord, the lowest point where it is horizontal.
    """
    _, (tx, tz, L, w, ea) = as_float(tx_N, tz_N, length_m, w_Npm, ea_N)
    status = _forward_status(tx, tz, L, w, ea)
    raise_for_status(status, "catenary sag", {"Tx_N": tx, "Tz_N": tz, "L_m": L, "w_Npm": w, "EA_N": ea})
    inv = _inv(ea)
    span, dz = _position(tx, tz, L, w, inv)
    sag_m, h_star = _below_chord(tx, tz, L, w, inv, span, dz)
    w_safe = np.where(w > 0, w, 1.0)
    s_low = np.where(w > 0, np.clip(-tz / w_safe, 0.0, L), np.where(tz >= 0, 0.0, L))
    h_low, z_low = _point(tx, tz, s_low, w, inv)
    return Sag(sag_m, h_star, h_low, z_low)


def _below_chord(tx, tz, L, w, inv, span, dz):
    """(sag_m, where from B) of the cable whose end B lies at (span, dz) from A: the point whose tangent is
    parallel to the chord."""
    w_safe = np.where(w > 0, w, 1.0)
    span_safe = np.where(span > 0, span, 1.0)
    slope = -dz / span_safe  # chord slope dz/dh from B to A
    s_star = np.where((w > 0) & (span > 0), np.clip((slope * tx - tz) / w_safe, 0.0, L), 0.0)
    h_star, z_star = _point(tx, tz, s_star, w, inv)
    return np.where(span > 0, np.maximum(slope * h_star - z_star, 0.0), 0.0), h_star


@quiet()
def curve(tx_N, tz_N, length_m, w_Npm, ea_N, n_points: int = 50) -> np.ndarray:
    """Points of the cable for drawing: array (..., n_points, 2) of (h, z) in its plane, origin at B, h toward A,
    z up, equally spaced in unstrained length from B (first point) to A (last point)."""
    _, (tx, tz, L, w, ea) = as_float(tx_N, tz_N, length_m, w_Npm, ea_N)
    status = _forward_status(tx, tz, L, w, ea)
    raise_for_status(status, "catenary curve", {"Tx_N": tx, "Tz_N": tz, "L_m": L, "w_Npm": w, "EA_N": ea})
    frac = np.linspace(0.0, 1.0, int(n_points))
    s = L[..., None] * frac
    h, z = _point(tx[..., None], tz[..., None], s, w[..., None], _inv(ea)[..., None])
    return np.stack([h, z], axis=-1)


@quiet()
def sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
    """Model interface: the largest vertical distance below the chord (m) of a solved cable (its span and dz
    given, so that only the one point parallel to the chord is computed)."""
    _, (tx, tz, L, span, dz, w, ea) = as_float(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N)
    status = _forward_status(tx, tz, L, w, ea)
    raise_for_status(status, "catenary sag", {"Tx_N": tx, "Tz_N": tz, "L_m": L, "w_Npm": w, "EA_N": ea})
    return _below_chord(tx, tz, L, w, _inv(ea), span, dz)[0]


# ------------------------------------------------------------------------------------------- the model object
@dataclass(frozen=True)
class CatenaryModel(CableModel):
    """The exact elastic catenary as a registered cable model, carrying its Newton tolerances.

    Not affine (Tz(Tx) is only nearly affine: the statics iterates the tangent), no Eq. 54, and the iteration
    starts from the elastic first-order tangent. Gravity enters only through w = rho g.
    """

    name: str = "exact"
    tolerances: Tolerances = TOLERANCES

    affine = False
    eq54_margin_N = None
    elastic_start = True

    def tz_and_length(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState:
        """Tz, L, dTz/dTx, dL/dTx of the exact catenary (N, m, 1, m/N); raises CableModelError."""
        return tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, tol=self.tolerances)

    def tz_and_length_status(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> tuple[CableState, np.ndarray]:
        return tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, tol=self.tolerances)

    def tx_from_length(self, length_m, span_m, dz_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return forces_status(span_m, dz_m, length_m, w_Npm, ea_N, tol=self.tolerances)

    def sag_m(self, tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
        return sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N)


MODEL: CatenaryModel = CABLE_MODELS.register(CatenaryModel())
