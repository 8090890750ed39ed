"""The massless elastic straight cable, the usual CDPR model: L = D/(1 + T/EA), T = Tx/cos(beta).

Tz = tan(beta)*Tx: affine with a = -dz/span, b = 0; the weight w is ignored (it is accepted so that every model
has the same signature).
"""
from __future__ import annotations

from ..registry import CABLE_MODELS
from ._affine import AffineModel, module_functions

NAME = "straight"

MODEL: AffineModel = CABLE_MODELS.register(AffineModel(NAME, k_sag=0.0, weight=False, mean_tension=True))
FORM = MODEL.form

__getattr__ = module_functions(MODEL)
