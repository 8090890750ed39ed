"""The models whose Tz is affine in Tx (paper, parabolic, straight): one class, ``AffineModel``, three instances.

In the cable plane of docs/conventions.md, with D = |AB| and beta the chord's elevation seen from B
(cos beta = span/D, tan beta = -dz/span):

    Tz = a*Tx + b,   a = tan(beta) = -dz/span,   b = -kw * w*D/2     (kw = 1 with weight, 0 for straight)
    d  = K * w^2 * cos^4(beta) * D^3 / Tx^2       (sag-adjusting length; K = 1/24 parabolic, k_p/g^2 paper)
    L  = (D + d) / (1 + T/EA)                       (L + T*L/EA = D + d: errata 6)

with T the tension that stretches the cable: the paper takes the platform-end tension sqrt(Tx^2 + Tz^2) (Eq. 37).
The consistent small-sag limit of the elastic catenary (``mean_tension``) instead stretches the cable by its mean
strain e = T_mean/EA, T_mean = sqrt(Tx^2 + (Tz + w*D/2)^2) = Tx/cos(beta), and reduces the sag term by (1 + e)^2
(the load per horizontal length is w*L/span): L = (D + d/(1 + e)^2)/(1 + e). A ``Form`` names the choices.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..conventions import STANDARD_GRAVITY
from ._common import (BAD_SPAN, BAD_TX, NAN_INPUT, NO_CONVERGENCE, OK, SLACK, VERTICAL, CableState, as_float,
                      newton_bracketed, parameter_conditions, quiet, raise_for_status, status_from)
from .model import CableModel, check_gravity


class Form(NamedTuple):
    """k_sag: K of the sag term; kw: 1 to include the weight term b, 0 for none; mean_tension: the consistent
    small-sag elastic terms (mean strain) instead of the paper's platform-end tension."""

    k_sag: float
    kw: float
    mean_tension: bool


@dataclass(frozen=True)
class AffineModel(CableModel):
    """A cable model with Tz = a*Tx + b at a fixed end position (module docstring), registered by name.

    k_sag: K of the sag term (1); k_p_m2ps4: when given, K = k_p / g^2 instead (the paper's fitted constant, in
    units of g^2, so the model depends on g); weight: include b = -w D/2 (False: the massless straight cable, which
    also has no sag); mean_tension: the consistent small-sag elastic terms; eq54_margin_N: the paper's Eq. 54
    margin (None: Eq. 54 does not apply); gravity_mps2: g, used through k_p only.
    """

    name: str
    k_sag: float = 0.0
    weight: bool = True
    mean_tension: bool = True
    k_p_m2ps4: float | None = None
    eq54_margin_N: float | None = None
    gravity_mps2: float = STANDARD_GRAVITY

    affine = True
    elastic_start = False

    def __post_init__(self) -> None:
        g = check_gravity(self.gravity_mps2)
        if self.k_p_m2ps4 is not None:
            object.__setattr__(self, "k_sag", self.k_p_m2ps4 / (g * g))
        object.__setattr__(self, "form", Form(float(self.k_sag), 1.0 if self.weight else 0.0, self.mean_tension))

    def with_gravity(self, gravity_mps2: float) -> "AffineModel":
        g = check_gravity(gravity_mps2)
        if self.k_p_m2ps4 is None or g == self.gravity_mps2:
            return self
        return replace(self, gravity_mps2=g)

    def tz_coefficients(self, span_m, dz_m, w_Npm) -> tuple[np.ndarray, np.ndarray]:
        """(a, b) with Tz = a*Tx + b: a = -dz/span (1), b = -w*D/2 (N; 0 without weight); broadcast arrays."""
        return coefficients(span_m, dz_m, w_Npm, self.form.kw)

    def tz_and_length(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState:
        """Tz, L, dTz/dTx, dL/dTx (arrays of the broadcast shape; N, m, 1, m/N).
        Raises CableModelError naming the first bad index (Tx <= 0, span = 0, bad parameters)."""
        return tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, self.form, f"{self.name} tz_and_length")

    def tz_and_length_status(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> tuple[CableState, np.ndarray]:
        """Like tz_and_length but returns (CableState, status) instead of raising."""
        return tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, self.form)

    def tx_from_length(self, length_m, span_m, dz_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tx_N, tz_N, status) at which the model's L equals length_m (without sag L < D is needed)."""
        return tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, self.form)

    def sag_m(self, tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
        """Mid-span vertical sag of the parabola through both ends, w*D*span/(8*Tx) (m); zeros without weight."""
        if not self.weight:
            return np.zeros(np.broadcast_shapes(*(np.shape(v) for v in (tx_N, span_m, dz_m))))
        return sag_m(tx_N, span_m, dz_m, w_Npm, 1.0)


MODEL_FUNCTIONS = ("tz_coefficients", "tz_and_length", "tz_and_length_status", "tx_from_length", "sag_m")


def module_functions(model: AffineModel):
    """A module ``__getattr__`` (PEP 562) giving ``model``'s methods as the module's functions, so that
    ``straight.tz_and_length(...)`` keeps working without a block of aliases in every model module."""
    def __getattr__(name: str):
        if name in MODEL_FUNCTIONS:
            return getattr(model, name)
        raise AttributeError(f"module has no attribute {name!r}")

    return __getattr__


def coefficients(span_m, dz_m, w_Npm, kw: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) of Tz = a*Tx + b: a = -dz/span (1), b = -kw*w*D/2 (N); arrays of the broadcast shape."""
    span, dz, w = (np.asarray(v, dtype=float) for v in (span_m, dz_m, w_Npm))
    with quiet():
        return -dz / span, -0.5 * kw * w * np.sqrt(span * span + dz * dz)


def _state(tx, span, dz, w, inv, form: Form):
    d_chord = np.sqrt(span * span + dz * dz)
    a = -dz / span
    tz = a * tx + (-0.5 * form.kw) * w * d_chord
    sag = (form.k_sag * w * w) * (span * span) * (span * span) / (d_chord * tx * tx)  # cos^4(b) D^3 = span^4/D
    if form.mean_tension:
        # L (1 + e) = D + d / (1 + e)^2 with the mean strain e = Tx / (cos(beta) EA): the load per horizontal
        # length is w L / span, smaller than w / cos(beta) by the strain
        eps = tx * (d_chord / span) * inv
        k = 1.0 / (1.0 + eps)
        sag_s = sag * k * k
        length = (d_chord + sag_s) * k
        dlength = (-2.0 * sag_s * k / tx) * (1.0 + eps * k) - length * eps * k / tx
    else:
        t = np.sqrt(tx * tx + tz * tz)
        dt = (tx + tz * a) / t
        stretch = 1.0 + t * inv
        length = (d_chord + sag) / stretch
        dlength = (-2.0 * sag / tx - length * dt * inv) / stretch
    return tz, length, a, dlength


def _conditions(tx, span, dz, w, ea):
    conds = [(NAN_INPUT, ~np.isfinite(tx)), (NAN_INPUT, ~np.isfinite(span)), (NAN_INPUT, ~np.isfinite(dz))]
    conds += parameter_conditions(None, w, ea)
    return conds + [(BAD_SPAN, span < 0), (BAD_TX, tx <= 0), (VERTICAL, span == 0)]


@quiet()
def tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, form: Form) -> tuple[CableState, np.ndarray]:
    """CableState of the affine model and an int8 status array (NaN outputs where status != 0)."""
    shape, (tx, span, dz, w, ea) = as_float(tx_N, span_m, dz_m, w_Npm, ea_N)
    status = status_from(shape, _conditions(tx, span, dz, w, ea))
    tz, length, dtz, dlength = (np.broadcast_to(v, shape).astype(float)
                                for v in _state(tx, span, dz, w, 1.0 / ea, form))
    bad = status != OK
    if bad.any():
        for v in (tz, length, dtz, dlength):
            v[bad] = np.nan
    return CableState(tz, length, dtz, dlength), status


def tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, form: Form, what: str) -> CableState:
    state, status = tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, form)
    raise_for_status(status, what, {"Tx_N": tx_N, "span_m": span_m, "dz_m": dz_m, "w_Npm": w_Npm, "EA_N": ea_N})
    return state


@quiet()
def tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, form: Form) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, status): the Tx at which the model's L(Tx) equals length_m (bracketed Newton in log Tx).

    L(Tx) runs from +inf (Tx -> 0, when the model has sag) down to 0, so a root exists for any L > 0; without sag
    (w = 0 or the straight model) L <= D is needed (a longer cable is slack).
    """
    shape, (L, span, dz, w, ea) = as_float(length_m, span_m, dz_m, w_Npm, ea_N)
    conds = [(NAN_INPUT, ~np.isfinite(span)), (NAN_INPUT, ~np.isfinite(dz))] + parameter_conditions(L, w, ea)
    d_chord = np.sqrt(span * span + dz * dz)
    k_sag = form.k_sag
    no_sag = (k_sag * w == 0)
    conds += [(BAD_SPAN, span < 0), (VERTICAL, span == 0), (SLACK, no_sag & (L >= d_chord))]
    status = status_from(shape, conds)
    tx = np.full(shape, np.nan)
    ok = status == OK
    if ok.any():
        sel = [np.broadcast_to(v, shape)[ok] for v in (L, span, dz, w, 1.0 / ea)]
        Ls, sps, dzs, ws, invs = sel
        d_s = np.sqrt(sps * sps + dzs * dzs)
        # start: taut straight cable T = EA (D/L - 1) when L < D, else the sag term alone d = K w^2 ... / Tx^2
        t_el = np.where(Ls < d_s, (d_s / Ls - 1.0) / invs, 0.0) * sps / d_s
        t_sag = np.sqrt(np.maximum(k_sag * ws * ws * sps**4 / d_s, 0.0) / np.maximum(Ls - d_s, 1e-300 * Ls))
        t0 = np.maximum(np.where(Ls < d_s, t_el, t_sag), 1e-300)
        y0 = np.log(t0)

        def fun(y, L_, sp_, dz_, w_, inv_):
            x = np.exp(y)
            _, lm, _, dlm = _state(x, sp_, dz_, w_, inv_, form)
            return np.log(lm / L_), x * dlm / lm

        y, conv = newton_bracketed(fun, y0, y0 - 200.0, y0 + 200.0, tuple(sel), 1e-15, 100, False, ftol=2e-15)
        txs = np.exp(y)
        good = conv & np.isfinite(txs) & (txs > 0)
        tx[ok] = np.where(good, txs, np.nan)
        st = status[ok]
        st[~good] = NO_CONVERGENCE
        status[ok] = st
    a, b = coefficients(span, dz, w, form.kw)
    tz = np.where(status == OK, a * tx + b, np.nan)
    tx[status != OK] = np.nan
    return tx, tz, status


def sag_m(tx_N, span_m, dz_m, w_Npm, kw: float) -> np.ndarray:
    """Mid-span vertical sag of the parabola, w*D*span/(8*Tx) (m); 0 without weight."""
    tx, span, dz, w = (np.asarray(v, dtype=float) for v in (tx_N, span_m, dz_m, w_Npm))
    with quiet():
        return kw * w * np.sqrt(span * span + dz * dz) * span / (8.0 * tx)
