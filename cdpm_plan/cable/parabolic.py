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

from ..registry import CABLE_MODELS
from ._affine import AffineModel, module_functions

K_SAG = 1.0 / 24.0  # d = K w^2 cos^4(beta) D^3 / Tx^2
NAME = "parabolic"

MODEL: AffineModel = CABLE_MODELS.register(AffineModel(NAME, k_sag=K_SAG, weight=True, mean_tension=True))
FORM = MODEL.form

__getattr__ = module_functions(MODEL)
