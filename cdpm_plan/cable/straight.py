"""The massless elastic straight cable, the usual CDPR model: L = D/(1 + T/EA), T = Tx/cos(beta).

Tz = tan(beta)*Tx: affine with a = -dz/span, b = 0; the weight w is ignored (it is accepted so that every model
has the same signature).
"""
from __future__ import annotations

import numpy as np

from . import _affine
from ._common import CableState

NAME = "straight"
FORM = _affine.Form(0.0, 0.0, True)


def tz_coefficients(span_m, dz_m, w_Npm) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) with Tz = a*Tx + b: a = -dz/span, b = 0."""
    return _affine.coefficients(span_m, dz_m, w_Npm, 0.0)


def tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState:
    """Tz, L, dTz/dTx, dL/dTx of the straight cable (arrays of the broadcast shape; N, m, 1, m/N)."""
    return _affine.tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N, FORM, "straight tz_and_length")


def tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N) -> tuple[CableState, np.ndarray]:
    """Like tz_and_length but returns (CableState, status) instead of raising."""
    return _affine.tz_and_length_status(tx_N, span_m, dz_m, w_Npm, ea_N, FORM)


def tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(tx_N, tz_N, status) with L = D/(1 + T/EA): needs L < D (a longer straight cable is slack)."""
    return _affine.tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N, FORM)


def sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
    """A straight cable has no sag: zeros of the broadcast shape."""
    return np.zeros(np.broadcast_shapes(*(np.shape(v) for v in (tx_N, span_m, dz_m))))
