"""The parabolic (shallow-cable) model: the exact small-sag limit of the elastic catenary.

    Tz = tan(beta)*Tx - w*D/2,   d = w^2 cos^4(beta) D^3 / (24 Tx^2),   L = (D + d/(1 + e)^2)/(1 + e)

with e = Tx/(cos(beta) EA) the mean strain: the paper's form with k_p = g^2/24 (k_p rho^2 = w^2/24), with the
elastic terms made consistent to first order in the sag: the cable is stretched by its mean tension
T_mean = sqrt(Tx^2 + (Tz + w*D/2)^2) = Tx/cos(beta), not the platform-end tension (the tension grows by about
w*D*sin(beta) from B to A), and the load per horizontal length, w*L/span, is smaller than w/cos(beta) by the strain.
Both matter for the paper's very elastic cables. Tz is affine in Tx: a = tan(beta) = -dz/span, b = -w*D/2.
Valid while the sag is small against the span (docs/cable-models.md gives the error).
"""
from __future__ import annotations

import numpy as np

from . import _affine
from ._common import CableState

K_SAG = 1.0 / 24.0  # d = K w^2 cos^4(beta) D^3 / Tx^2
NAME = "parabolic"
FORM = _affine.Form(K_SAG, 1.0, True)


def tz_coefficients(span_m, dz_m, w_Npm) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) with Tz = a*Tx + b: a = -dz/span, b = -w*D/2 (N). Arrays of the broadcast shape."""
    return _affine.coefficients(span_m, dz_m, w_Npm, 1.0)


def tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState:
    """Tz, L, dTz/dTx, dL/dTx of the parabolic model (arrays of the broadcast shape; N, m, 1, m/N).

    Raises CableModelError naming the first bad index (Tx <= 0, span = 0, bad parameters)."""
    return _affine.tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, FORM, "parabolic tz_and_length")


def tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N) -> tuple[CableState, np.ndarray]:
    """Like tz_and_length but returns (CableState, status) instead of raising."""
    return _affine.tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, FORM)


def tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, status) at which the model's L equals length_m."""
    return _affine.tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, FORM)


def sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
    """Mid-span vertical sag w*D*span/(8*Tx) (m)."""
    return _affine.sag_m(tx_N, span_m, dz_m, w_Npm, 1.0)
