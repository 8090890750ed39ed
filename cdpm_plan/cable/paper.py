"""The seed paper's empirical model (Luan & Thinh 2020, Eqs. 30, 45-48) with the errata applied.

In the project's convention (force on the platform, z up, beta the chord elevation seen from B):

    Tz = tan(beta)*Tx - rho*g*D/2 = a*Tx + b,   a = -dz/span,   b = -w*D/2          (Eq. 30)
    d  = k_p rho^2 cos^4(beta) D^3 / Tx^2 = (k_p/g^2) w^2 cos^4(beta) D^3 / Tx^2      (Eqs. 41-45, k_p = 4.385)
    L  = D + d - T*L/EA,  i.e.  L = (D + d)/(1 + T/EA),   T = sqrt(Tx^2 + Tz^2)       (Eqs. 46-48, errata 6)

The paper's Eq. (30) is written in a cable plane whose vertical axis points down with the force applied to the
cable (errata 1, 3); flipping both signs gives the same expression for the force on the platform with z up.
k_p carries units of g^2 (m^2/s^4): the model needs g, which defaults to the paper's 9.81 m/s^2.
"""
from __future__ import annotations

import numpy as np

from . import _affine
from ._common import CableState
from ..conventions import STANDARD_GRAVITY

K_P = 4.385  # the paper's fitted constant, m^2/s^4 (Eq. 45)
NAME = "paper"


def k_sag(gravity_mps2: float = STANDARD_GRAVITY) -> float:
    """K = k_p/g^2 of d = K w^2 cos^4(beta) D^3 / Tx^2 (the parabolic value is 1/24)."""
    return K_P / gravity_mps2**2


def _form(gravity_mps2: float) -> _affine.Form:
    return _affine.Form(k_sag(gravity_mps2), 1.0, False)


def tz_coefficients(span_m, dz_m, w_Npm) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) with Tz = a*Tx + b: a = -dz/span, b = -w*D/2 (N). Arrays of the broadcast shape."""
    return _affine.coefficients(span_m, dz_m, w_Npm, 1.0)


def tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, gravity_mps2: float = STANDARD_GRAVITY) -> CableState:
    """Tz, L, dTz/dTx, dL/dTx of the paper's model (arrays of the broadcast shape; N, m, 1, m/N).

    Raises CableModelError naming the first bad index (Tx <= 0, span = 0, bad parameters)."""
    return _affine.tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, _form(gravity_mps2), "paper tz_and_length")


def tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N,
                         gravity_mps2: float = STANDARD_GRAVITY) -> tuple[CableState, np.ndarray]:
    """Like tz_and_length but returns (CableState, status) instead of raising."""
    return _affine.tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, _form(gravity_mps2))


def tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N,
                   gravity_mps2: float = STANDARD_GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, status) at which the model's L equals length_m."""
    return _affine.tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, _form(gravity_mps2))


def sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
    """Mid-span vertical sag of the parabola through both ends, w*D*span/(8*Tx) (m)."""
    return _affine.sag_m(tx_N, span_m, dz_m, w_Npm, 1.0)
