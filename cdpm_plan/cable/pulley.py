"""A swivel pulley at the anchor: the cable's exit point E moves on the wheel with the cable's upper-end tangent.

Wheel plane (docs/cable-models.md, "Swivel pulley"): the vertical plane through the anchor's vertical line and the
attachment B, coordinates (h, z) with the origin at the anchor A (the fixed point where the cable first touches the
wheel), h horizontal from the line toward B, z up; B = (span, dz) in today's cable-plane terms. The wheel (radius R
to the cable's centreline) has its centre at C = (R, 0). The cable comes along the vertical line from below
(``sign`` = +1, inlet below: it wraps over the top of the wheel) or from above (``sign`` = -1, under the wheel),
wraps by phi from A to E and leaves E along the tangent of the free cable's upper end. With (Tx, Tz_E) the force the
free cable's upper end exerts on the pulley seen as the anchor force of the cable plane (Tz_E = Tz + w Lf for the
catenary, Lf the free cable's unstrained length) and T_E = |(Tx, Tz_E)|:

    E = (R (1 + sign Tz_E / T_E),  sign R Tx / T_E),      phi = atan2(Tx, -sign Tz_E)  in (0, pi) for Tx > 0
    L = R phi / (1 + T_E / EA) + Lf                       (the unstrained length counted from A)

The tension is T_E along the whole wrap (frictionless, massless wheel). Every function broadcasts numpy arrays of
any shape, e.g. (n_samples, n_cables); radius 0 is the fixed anchor of today's models exactly (E = A, no wrap).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import catenary
from ._common import (BAD_SPAN, BAD_STIFFNESS, BAD_TX, BAD_WEIGHT, EXIT_BEYOND, NAN_INPUT, NO_CONVERGENCE, OK,
                      SLACK, VERTICAL, CableState, as_float, quiet, raise_for_status, sinhc, status_from)

NEWTON_ITER = 8
RTOL = 1e-14


class PulleyState(NamedTuple):
    """A cable over a pulley at a fixed end position, as a function of Tx; arrays of one shape.

    state           CableState of the whole cable: Tz at the platform, L from the anchor A (m), dTz/dTx, dL/dTx
    tz_exit_N       vertical anchor-end force of the free cable at E (N; Tz + w Lf for the catenary)
    dtz_exit_dtx    d tz_exit / dTx
    hanging_m       Lf, unstrained length of the free cable E -> B (m)
    dhanging_dtx    dLf/dTx (m/N)
    wrap_rad        phi
    exit_h_m, exit_z_m  E in the wheel plane, from A (m)
    """

    state: CableState
    tz_exit_N: np.ndarray
    dtz_exit_dtx: np.ndarray
    hanging_m: np.ndarray
    dhanging_dtx: np.ndarray
    wrap_rad: np.ndarray
    exit_h_m: np.ndarray
    exit_z_m: np.ndarray


# ------------------------------------------------------------------------------------------------ geometry
def exit_point(tx_N, tz_exit_N, radius_m, sign) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(exit_h_m, exit_z_m, wrap_rad, tension_exit_N) for the anchor-end force (Tx, Tz_E) of the free cable."""
    tx, tze, r, s = (np.asarray(v, float) for v in (tx_N, tz_exit_N, radius_m, sign))
    t = np.hypot(tx, tze)
    with quiet():
        return r * (1.0 + s * tze / t), s * r * tx / t, np.arctan2(tx, -s * tze), t


def straight_exit(span_m, dz_m, radius_m, sign) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exit point and wrap of a straight cable from A's wheel to B = (span, dz): the tangent from B to the wheel
    (Pott 2018's pulley kinematics). Returns (exit_h_m, exit_z_m, wrap_rad); NaN where B is inside the wheel."""
    span, dz, r, s = (np.asarray(v, float) for v in (span_m, dz_m, radius_m, sign))
    cx = span - r                                     # B - C
    d = np.hypot(cx, dz)
    with quiet():
        gamma = np.arctan2(dz, cx)                    # direction of CB
        theta = np.arccos(r / d)                      # angle at C between CB and CE
        ang = gamma + s * theta                       # direction of CE
        wrap = np.where(s > 0, np.pi - ang, np.pi + ang)
        wrap = np.mod(wrap + np.pi, 2 * np.pi) - np.pi    # the same angle, in (-pi, pi]
    return r + r * np.cos(ang), r * np.sin(ang), wrap


def wrap_length(tx_N, tz_exit_N, radius_m, sign, ea_N):
    """Unstrained length on the wheel R phi / (1 + T_E/EA) (m) and its partials with respect to (Tx, Tz_E)."""
    tx, tze, r, s, ea = (np.asarray(v, float) for v in (tx_N, tz_exit_N, radius_m, sign, ea_N))
    inv = 1.0 / ea
    t2 = tx * tx + tze * tze
    t = np.sqrt(t2)
    phi = np.arctan2(tx, -s * tze)
    k = 1.0 / (1.0 + t * inv)
    length = r * phi * k
    with quiet():
        # dphi = s (Tx dTz_E - Tz_E dTx) / T^2,  dT = (Tx dTx + Tz_E dTz_E) / T
        d_tx = r * k * (-s * tze / t2) - length * k * inv * tx / t
        d_tze = r * k * (s * tx / t2) - length * k * inv * tze / t
    return length, d_tx, d_tze


# ------------------------------------------------------------------------ the exact catenary over a pulley
def closure_and_jacobian(tx, tz, hanging, span, dz, length, w, ea, radius, sign):
    """The exact cable over its pulley as three equations in (Tx, Tz, Lf) for B = (span, dz) from A:

        c = [span_free(Tx, Tz, Lf) + E_h - span,  dz_free + E_z - dz,  R phi/(1 + T_E/EA) + Lf - L]

    Returns c (..., 3) and dc/d(Tx, Tz, Lf) (..., 3, 3). ``length`` may be None (third row then without -L)."""
    jac2, dpos = catenary.end_position_jacobian(tx, tz, hanging, w, ea)
    sp, dzf = catenary.end_position(tx, tz, hanging, w, ea)
    w = np.asarray(w, float)
    tze = tz + w * hanging
    eh, ez, _, te = exit_point(tx, tze, radius, sign)
    lw, lw_tx, lw_tze = wrap_length(tx, tze, radius, sign, ea)
    te3 = te * te * te
    k = sign * radius * tx / te3                 # dE/dTz_E = k (Tx, -Tz_E): along the exit tangent
    q = sign * radius * tze / te3                # dE/dTx = q (-Tx, Tz_E)
    shape = np.broadcast_shapes(np.shape(sp), np.shape(eh), np.shape(lw))
    c = np.empty(shape + (3,))
    c[..., 0] = sp + eh - span
    c[..., 1] = dzf + ez - dz
    c[..., 2] = lw + hanging - (0.0 if length is None else length)
    j = np.empty(shape + (3, 3))
    j[..., 0, 0] = jac2[..., 0, 0] - q * tx
    j[..., 1, 0] = jac2[..., 1, 0] + q * tze
    j[..., 0, 1] = jac2[..., 0, 1] + k * tx
    j[..., 1, 1] = jac2[..., 1, 1] - k * tze
    j[..., 0, 2] = dpos[..., 0] + w * k * tx
    j[..., 1, 2] = dpos[..., 1] - w * k * tze
    j[..., 2, 0] = lw_tx
    j[..., 2, 1] = lw_tze
    j[..., 2, 2] = 1.0 + w * lw_tze
    return c, j


def _solve2(a, b):
    """Solve the 2 x 2 systems a (..., 2, 2) x = b (..., 2) in closed form."""
    det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
    x0 = (a[..., 1, 1] * b[..., 0] - a[..., 0, 1] * b[..., 1]) / det
    x1 = (a[..., 0, 0] * b[..., 1] - a[..., 1, 0] * b[..., 0]) / det
    return x0, x1


def _exact_block(tx, span, dz, w, ea, radius, sign):
    """Tz and Lf at fixed Tx (1-D arrays of one size): the fixed-anchor catenary (R = 0) as the start, then Newton
    on the two closure equations in (Tz, Lf). Returns (tz, hanging, converged, status of the start)."""
    st, status = catenary.tz_and_length_status(tx, span, dz, w, ea)
    tz, lf = st.tz_N.copy(), st.length_m.copy()
    ok = status == OK
    conv = ok & (radius == 0)
    scale = np.abs(span) + np.abs(dz)
    for _ in range(NEWTON_ITER):
        todo = ok & ~conv & np.isfinite(tz) & np.isfinite(lf) & (lf > 0)
        if not todo.any():
            break
        i = np.flatnonzero(todo)
        txi, spi, dzi, wi, eai, ri, si = (v[i] for v in (tx, span, dz, w, ea, radius, sign))
        c, j = closure_and_jacobian(txi, tz[i], lf[i], spi, dzi, None, wi, eai, ri, si)
        d_tz, d_lf = _solve2(j[..., :2, 1:], c[..., :2])
        # keep the free cable's length positive (shorten a step that would not)
        step = np.where(lf[i] - d_lf > 0.1 * lf[i], 1.0, 0.9 * lf[i] / np.maximum(d_lf, 1e-300))
        tz[i] -= step * d_tz
        lf[i] -= step * d_lf
        conv[i] = ((np.abs(c[..., :2]).max(axis=-1) <= RTOL * scale[i]) & (step == 1.0)
                   & (np.abs(d_lf) <= 1e-13 * lf[i]))
    return tz, lf, conv, status


def is_exact(model) -> bool:
    """Whether ``model`` is the exact catenary (module or strategy object)."""
    return model is catenary or "exact" in (getattr(model, "name", None), getattr(model, "NAME", None))


@quiet()
def tz_and_length_status(model, tx_N, span_m, dz_m, w_Npm, ea_N, radius_m, sign,
                         gravity_mps2: float | None = None) -> tuple[PulleyState, np.ndarray]:
    """A cable over its pulley at a fixed end position B = (span, dz) from the anchor A, as a function of Tx.

    model: a cable model of ``cdpm_plan.cable`` (the exact catenary, or an affine one: its own shape E -> B);
    sign: +1 inlet below, -1 inlet above; gravity_mps2: the paper model's g (default: the model's own).
    Returns (PulleyState, status int8); NaN where status != 0 (the model's statuses, NO_CONVERGENCE, or
    EXIT_BEYOND when E would lie beyond B)."""
    shape, (tx, span, dz, w, ea, r, s) = as_float(tx_N, span_m, dz_m, w_Npm, ea_N, radius_m, sign)
    flat = [np.broadcast_to(v, shape).ravel() for v in (tx, span, dz, w, ea, r, s)]
    if is_exact(model):
        out, status = _exact(*flat)
    else:
        out, status = _affine_pulley(_affine_form(model, gravity_mps2), *flat)
    status = status.reshape(shape)
    fields = [np.asarray(v, float).reshape(shape) for v in out]
    bad = status != OK
    if bad.any():
        for f in fields:
            f[bad] = np.nan
    st = CableState(*fields[:4])
    return PulleyState(st, *fields[4:]), status


def _angles_residual(u, lam, tx, span, dz, p, ie, r, sg):
    """F(u, lam) of the catenary over the pulley at fixed Tx and its Jacobian (docs/cable-models.md):

        F1 = p lam + ie L - span_free(u),   F2 = sinh(mu) (ie L cosh(lam) + p sinh(lam)) + dz_free(u)
        L = p sinh(lam) cosh(mu),   mu = u - lam,   p = 2 Tx / w,   ie = Tx / EA

    u = asinh(Tz_E / Tx) is the upper end's angle, lam = w s / (2 Tx), s = span_free - Tx L / EA."""
    mu = u - lam
    # three exponentials instead of six hyperbolic functions: sinh(lam) must keep its relative precision (expm1);
    # sinh(mu) and tanh(u) enter only with absolute weight (F2 and the exit point), where exp's is enough
    em = np.expm1(lam)
    iel = 1.0 / (1.0 + em)
    sl = 0.5 * em * (1.0 + iel)
    cl = 1.0 + 0.5 * em * em * iel
    e_mu = np.exp(mu)
    ie_mu = 1.0 / e_mu
    sm, cm = 0.5 * (e_mu - ie_mu), 0.5 * (e_mu + ie_mu)
    e_u = np.exp(u)
    ie_u = 1.0 / e_u
    icu = 2.0 / (e_u + ie_u)
    tu = 0.5 * (e_u - ie_u) * icu
    length = p * sl * cm
    l_u = p * sl * sm
    l_l = p * (cl * cm - sl * sm)
    q = ie * length * cl + p * sl
    f1 = p * lam + ie * length - (span - r * (1.0 + sg * tu))
    f2 = sm * q + dz - sg * r * icu
    a11 = ie * l_u + r * sg * icu * icu
    a12 = p + ie * l_l
    a21 = cm * q + sm * ie * cl * l_u + sg * r * tu * icu
    a22 = -cm * q + sm * (ie * (l_l * cl + length * sl) + p * cl)
    return f1, f2, a11, a12, a21, a22, length, sm, cm, sl, cl, q


def _fixed_exit_angles(tx, span, dz, w, inv):
    """(u, lam) of the catenary from a fixed upper end to B = (span, dz): the inextensible closed form with the
    elastic stretch of its mid-length tension (catenary.tz_and_length's start, relative error ~1e-6)."""
    # w > 0 and span > 0 here, so lam > 0: sinh(lam)/lam needs no guard
    lam0 = 0.5 * w * span / tx
    s0 = span * np.sinh(lam0) / lam0
    sig0 = -dz / s0
    cmu0 = np.sqrt(1.0 + sig0 * sig0)
    length = s0 * cmu0 / (1.0 + tx * cmu0 * np.cosh(lam0) * inv)
    sp = span - tx * length * inv
    lam = 0.5 * w * sp / tx
    mu = np.arcsinh(-dz / (length * tx * np.cosh(lam) * inv + sp * np.sinh(lam) / lam))
    return mu + lam, lam


def _exact(tx, span, dz, w, ea, r, s):
    """The exact catenary over its pulley at fixed Tx: Newton on (u, lam), started from the fixed-exit closed form
    at the exit point of the fixed-anchor closed form. Cables with R = 0 are today's catenary exactly; weightless
    ones take Newton on the closure equations."""
    inv = 1.0 / ea
    base = r == 0
    shape = tx.shape
    if base.all():
        st, status = catenary.tz_and_length_status(tx, span, dz, w, ea)
        status = status.copy()
        tz, lf, d_tz, d_lf = (v.copy() for v in st)
        conv = status == OK
    else:
        conds = [(NAN_INPUT, ~np.isfinite(tx + span + dz + r + s)), (NAN_INPUT, np.isnan(ea) | (ea == -np.inf)),
                 (NAN_INPUT, ~np.isfinite(w)), (BAD_SPAN, span < 0), (BAD_TX, ~(tx > 0)),
                 (BAD_STIFFNESS, ea <= 0), (BAD_WEIGHT, w < 0), (VERTICAL, span == 0),
                 (SLACK, w * span > 2.0 * catenary.LAMBDA_MAX * tx)]
        status = status_from(shape, conds)
        tz, lf, d_tz, d_lf = (np.full(shape, np.nan) for _ in range(4))
        conv = np.zeros(shape, bool)
        sub = np.flatnonzero(base & (status == OK))
        if sub.size:
            st, st_status = catenary.tz_and_length_status(tx[sub], span[sub], dz[sub], w[sub], ea[sub])
            tz[sub], lf[sub], d_tz[sub], d_lf[sub] = st
            status[sub] = st_status
            conv[sub] = st_status == OK
    fast = (status == OK) & ~base & (w > 0)
    general = (status == OK) & ~base & ~fast
    if general.any():
        i = np.flatnonzero(general)
        sel = [v[i] for v in (tx, span, dz, w, ea, r, s)]
        tzg, lfg, cg, st_g = _exact_block(*sel)
        tz[i], lf[i], conv[i] = tzg, lfg, cg
        status[i] = st_g
        good = cg & (st_g == OK)
        _, j = closure_and_jacobian(sel[0], np.where(good, tzg, 1.0), np.where(good, lfg, 1.0), sel[1], sel[2],
                                    None, sel[3], sel[4], sel[5], sel[6])
        d_tz[i], d_lf[i] = _solve2(j[..., :2, 1:], -j[..., :2, 0])
    if fast.any():
        i = slice(None) if fast.all() else np.flatnonzero(fast)
        txi, spi, dzi, wi, invi, ri, si = (v[i] for v in (tx, span, dz, w, inv, r, s))
        p, ie = 2.0 * txi / wi, txi * invi
        u0, _ = _fixed_exit_angles(txi, spi, dzi, wi, invi)
        eh, ez, _, _ = exit_point(1.0, np.sinh(u0), ri, si)
        ok_start = spi - eh > 0
        ui, lam = _fixed_exit_angles(txi, np.where(ok_start, spi - eh, spi), dzi - ez, wi, invi)
        # Newton: quadratic from a start ~R^2/D off, so a step below 2e-7 leaves an error ~1e-14; the derivatives
        # are taken at the last evaluation (2e-7 relative: only the tangent slopes use them), L and Tz at the end
        for _ in range(NEWTON_ITER):
            f1, f2, a11, a12, a21, a22, length, sm, cm, sl, cl, q = _angles_residual(ui, lam, txi, spi, dzi, p, ie,
                                                                                     ri, si)
            det = a11 * a22 - a12 * a21
            du = (a22 * f1 - a12 * f2) / det
            dl = (a11 * f2 - a21 * f1) / det
            ui = ui - du
            lam = np.maximum(lam - dl, 0.5 * lam)
            ci = (np.abs(du) <= 2e-7 * (1.0 + np.abs(ui))) & (np.abs(dl) <= 2e-7 * lam)
            if ci.all():
                break
        # derivatives along Tx: dF/dTx at fixed (u, lam), then the implicit function theorem
        f1_t = (p * lam + 2.0 * ie * length) / txi
        f2_t = sm * (2.0 * ie * length * cl + p * sl) / txi
        du_t = -(a22 * f1_t - a12 * f2_t) / det
        dl_t = -(a11 * f2_t - a21 * f1_t) / det
        bottom = ui - 2.0 * lam                      # asinh(Tz / Tx)
        sb = np.sinh(bottom)
        tz[i] = txi * sb
        lf[i] = p * np.sinh(lam) * np.cosh(ui - lam)
        d_tz[i] = sb + txi * np.sqrt(1.0 + sb * sb) * (du_t - 2.0 * dl_t)
        d_lf[i] = length / txi + p * sl * sm * du_t + p * (cl * cm - sl * sm) * dl_t
        conv[i] = ci & (lam > 0) & np.isfinite(tz[i]) & np.isfinite(d_tz[i])
    tze = tz + w * lf
    eh, ez, wrap, _ = exit_point(tx, tze, r, s)
    inside = np.hypot(span - r, dz) <= r
    status[(status == OK) & (inside | ~(span - eh > 0))] = EXIT_BEYOND
    status[(status == OK) & ~conv] = NO_CONVERGENCE
    lw, lw_tx, lw_tze = wrap_length(tx, tze, r, s, ea)
    d_tze = d_tz + w * d_lf
    d_len = lw_tx + lw_tze * d_tze + d_lf
    wrap = np.where(r > 0, wrap, 0.0)              # no wheel, no wrap
    return (tz, lw + lf, d_tz, d_len, tze, d_tze, lf, d_lf, wrap, eh, ez), status


# ------------------------------------------------------------------- affine models: their own straight chord E-B
def _affine_form(model, gravity_mps2: float | None):
    """The ``_affine.Form`` of an affine model (object or module), with gravity_mps2 bound when given (the paper
    model's k_p/g^2)."""
    obj = getattr(model, "MODEL", model)          # a model module: its registered object
    if gravity_mps2 is not None and hasattr(obj, "with_gravity"):
        obj = obj.with_gravity(gravity_mps2)
    form = getattr(obj, "form", None)
    if form is None:
        raise TypeError(f"no pulley form for cable model {model!r}")
    return form


def _affine_pulley(form, tx, span, dz, w, ea, r, s):
    """Affine models over a pulley: the model's Tz = a Tx + b on the free chord E -> B, whose upper-end vertical
    force is a Tx - b (the chord slope plus half the model's weight term: the parabola's own end tangent; the
    straight cable leaves along its chord). Newton on the upper-end slope t = (a Tx - b)/Tx."""
    from ._affine import _state

    kw = form.kw
    inv = 1.0 / ea
    status = status_from(tx.shape, [(NAN_INPUT, ~np.isfinite(tx + span + dz + w + r + s)),
                                    (BAD_SPAN, ~(span > 0)), (NAN_INPUT, ~(tx > 0))])

    def free(t):
        c = 1.0 / np.sqrt(1.0 + t * t)
        eh, ez = r * (1.0 + s * t * c), s * r * c
        return span - eh, dz - ez, c

    def slope_terms(spf, dzf):
        d = np.hypot(spf, dzf)
        a = -dzf / spf
        b = -0.5 * kw * w * d
        # partials of a and b with respect to the free span and dz
        return a, b, dzf / (spf * spf), -1.0 / spf, -0.5 * kw * w * spf / d, -0.5 * kw * w * dzf / d

    t = -dz / span + 0.5 * kw * w * np.hypot(span, dz) / tx     # the fixed-anchor value
    conv = np.zeros(tx.shape, bool)
    for _ in range(NEWTON_ITER):
        spf, dzf, c = free(t)
        a, b, a_s, a_d, b_s, b_d = slope_terms(spf, dzf)
        res = a - b / tx - t
        c3 = c * c * c
        dres = (a_s - b_s / tx) * (-s * r * c3) + (a_d - b_d / tx) * (s * r * t * c3) - 1.0
        dt = res / dres
        t = t - dt
        conv = np.abs(dt) <= RTOL * (1.0 + np.abs(t))
        if conv.all():
            break
    spf, dzf, c = free(t)
    a, b, a_s, a_d, b_s, b_d = slope_terms(spf, dzf)
    c3 = c * c * c
    dres = (a_s - b_s / tx) * (-s * r * c3) + (a_d - b_d / tx) * (s * r * t * c3) - 1.0
    dt_dtx = -(b / (tx * tx)) / dres
    dspf, ddzf = -s * r * c3 * dt_dtx, s * r * t * c3 * dt_dtx
    tz = a * tx + b
    d_tz = a + tx * (a_s * dspf + a_d * ddzf) + b_s * dspf + b_d * ddzf
    # the model's free length and its partials (complex step in span and dz: exact to round-off)
    _, lf, _, lf_tx = _state(tx, spf, dzf, w, inv, form)
    h = 1e-30
    lf_s = np.imag(_state(tx.astype(complex), spf + 1j * h, dzf.astype(complex), w, inv, form)[1]) / h
    lf_d = np.imag(_state(tx.astype(complex), spf.astype(complex), dzf + 1j * h, w, inv, form)[1]) / h
    d_lf = lf_tx + lf_s * dspf + lf_d * ddzf
    # tension at the exit as the fixed-anchor code defines it at the anchor: |(Tx, Tz + w Lf)|
    tze = tz + w * lf
    d_tze = d_tz + w * d_lf
    wrap = np.where(r > 0, np.arctan2(1.0, -s * t), 0.0)
    te = tx / c
    k = 1.0 / (1.0 + te * inv)
    lw = r * wrap * k
    d_te = 1.0 / c + tx * t * c * dt_dtx
    d_lw = r * k * (s * dt_dtx * c * c) - lw * k * inv * d_te
    eh, ez = span - spf, dz - dzf
    status[(status == OK) & ((np.hypot(span - r, dz) <= r) | ~(spf > 0))] = EXIT_BEYOND
    status[(status == OK) & ~(conv & np.isfinite(t) & np.isfinite(lf))] = NO_CONVERGENCE
    return (tz, lw + lf, d_tz, d_lw + d_lf, tze, d_tze, lf, d_lf, wrap, eh, ez), status


def tz_and_length(model, tx_N, span_m, dz_m, w_Npm, ea_N, radius_m, sign,
                  gravity_mps2: float | None = None) -> PulleyState:
    """Like ``tz_and_length_status`` but raises CableModelError naming the first failing sample and cable."""
    state, status = tz_and_length_status(model, tx_N, span_m, dz_m, w_Npm, ea_N, radius_m, sign, gravity_mps2)
    raise_for_status(status, "pulley tz_and_length", {"Tx_N": tx_N, "span_m": span_m, "dz_m": dz_m,
                                                       "R_m": radius_m})
    return state


# ------------------------------------------------------------------------ the inverse: given the unstrained length
def hanging_length(tx_N, tz_N, length_m, w_Npm, ea_N, radius_m, sign) -> np.ndarray:
    """Lf with L = R phi(Tx, Tz + w Lf)/(1 + T_E/EA) + Lf for given platform forces (m): a fixed point whose
    contraction is w dW/dTz_E ~ w R / T_E (<< 1), iterated to round-off."""
    tx, tz, length, w = (np.asarray(v, float) for v in (tx_N, tz_N, length_m, w_Npm))
    lf = length
    for _ in range(6):
        lf = length - wrap_length(tx, tz + w * lf, radius_m, sign, ea_N)[0]
    return lf


@quiet()
def forces_status(span_m, dz_m, length_m, w_Npm, ea_N, radius_m, sign,
                  max_iter: int = 30) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, hanging_m, status) of the exact catenary over its pulley with unstrained length L counted from
    the anchor A and B = (span, dz) from A: the straight cable's exit point and wrap as the start, the fixed-anchor
    catenary's forces on that free chord, then damped Newton on the three closure equations."""
    shape, arrs = as_float(span_m, dz_m, length_m, w_Npm, ea_N, radius_m, sign)
    span, dz, length, w, ea, r, s = (np.broadcast_to(v, shape).ravel() for v in arrs)
    eh, ez, wrap0 = straight_exit(span, dz, r, s)
    bad_geo = ~np.isfinite(eh) | ~(span - eh > 0)
    eh, ez, wrap0 = (np.where(bad_geo, 0.0, v) for v in (eh, ez, wrap0))
    lf = np.maximum(length - r * wrap0, 0.5 * length)
    tx, tz, status = catenary.forces_status(span - eh, dz - ez, lf, w, ea)
    status = status.copy()
    status[(status == OK) & bad_geo & (r > 0)] = EXIT_BEYOND
    act = np.flatnonzero((status == OK) & (r > 0))
    conv = status == OK
    conv[act] = False
    scale = span + np.abs(dz) + length
    for _ in range(max_iter):
        if act.size == 0:
            break
        sel = [v[act] for v in (span, dz, length, w, ea, r, s)]
        c, j = closure_and_jacobian(tx[act], tz[act], lf[act], sel[0], sel[1], sel[2], sel[3], sel[4], sel[5],
                                    sel[6])
        done = np.abs(c).max(axis=-1) <= 1e-14 * scale[act]
        conv[act[done]] = True
        keep = ~done
        act, c, j = act[keep], c[keep], j[keep]
        if act.size == 0:
            break
        d = np.linalg.solve(j, c[..., None])[..., 0]
        # damping: Tx and Lf stay positive
        alpha = np.minimum(1.0, np.minimum(np.where(d[:, 0] > 0.5 * tx[act], 0.5 * tx[act] / d[:, 0], 1.0),
                                           np.where(d[:, 2] > 0.5 * lf[act], 0.5 * lf[act] / d[:, 2], 1.0)))
        tx[act] -= alpha * d[:, 0]
        tz[act] -= alpha * d[:, 1]
        lf[act] -= alpha * d[:, 2]
    status[(status == OK) & ~conv] = NO_CONVERGENCE
    eh, _, _, _ = exit_point(tx, tz + w * lf, r, s)
    status[(status == OK) & ~(span - eh > 0)] = EXIT_BEYOND
    out = []
    for v in (tx, tz, lf):
        v = np.where(status == OK, v, np.nan)
        out.append(v.reshape(shape))
    return out[0], out[1], out[2], status.reshape(shape)


def tx_from_length(model, length_m, span_m, dz_m, w_Npm, ea_N, radius_m, sign,
                   gravity_mps2: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, status) of a cable over its pulley with unstrained length L counted from the anchor: the exact
    catenary by ``forces_status``, an affine model by Newton on log Tx of log(L(Tx)/L) with the pulley's dL/dTx,
    started from the fixed-anchor model at L minus a quarter turn of the wheel."""
    if is_exact(model):
        tx, tz, _, status = forces_status(span_m, dz_m, length_m, w_Npm, ea_N, radius_m, sign)
        return tx, tz, status
    shape, arrs = as_float(length_m, span_m, dz_m, w_Npm, ea_N, radius_m, sign)
    length, span, dz, w, ea, r, s = (np.broadcast_to(v, shape).ravel() for v in arrs)
    obj = getattr(model, "MODEL", model)
    if gravity_mps2 is not None and hasattr(obj, "with_gravity"):
        obj = obj.with_gravity(gravity_mps2)
    tx0, _, status = obj.tx_from_length(np.maximum(length - 0.5 * np.pi * r, 0.5 * length), span, dz, w, ea)
    status = status.copy()
    y = np.log(np.where(status == OK, tx0, 1.0))
    conv = np.zeros(y.shape, bool)
    for _ in range(40):
        ps, st = tz_and_length_status(obj, np.exp(y), span, dz, w, ea, r, s)
        f = np.log(ps.state.length_m / length)
        df = np.exp(y) * ps.state.dlength_dtx / ps.state.length_m
        step = np.where(np.isfinite(f) & (df < 0), f / np.where(df < 0, df, -1.0), -1.0)
        conv = (np.abs(f) <= 4e-16) | (np.abs(step) <= 1e-14)
        if np.all(conv | (status != OK)):
            break
        y = y - np.clip(step, -2.0, 2.0)
    ps, st = tz_and_length_status(obj, np.exp(y), span, dz, w, ea, r, s)
    status[(status == OK) & (st != OK)] = st[(status == OK) & (st != OK)]
    status[(status == OK) & ~conv] = NO_CONVERGENCE
    tx = np.where(status == OK, np.exp(y), np.nan)
    tz = np.where(status == OK, ps.state.tz_N, np.nan)
    return tx.reshape(shape), tz.reshape(shape), status.reshape(shape)
