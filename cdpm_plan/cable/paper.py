"""The seed paper's empirical model (Luan & Thinh 2020, Eqs. 30, 45-48) with the errata applied.

In the project's convention (force on the platform, z up, beta the chord elevation seen from B):

    Tz = tan(beta)*Tx - rho*g*D/2 = a*Tx + b,   a = -dz/span,   b = -w*D/2          (Eq. 30)
    d  = k_p rho^2 cos^4(beta) D^3 / Tx^2 = (k_p/g^2) w^2 cos^4(beta) D^3 / Tx^2      (Eqs. 41-45, k_p = 4.385)
    L  = D + d - T*L/EA,  i.e.  L = (D + d)/(1 + T/EA),   T = sqrt(Tx^2 + Tz^2)       (Eqs. 46-48, errata 6)

The paper's Eq. (30) is written in a cable plane whose vertical axis points down with the force applied to the
cable (errata 1, 3); flipping both signs gives the same expression for the force on the platform with z up.
k_p carries units of g^2 (m^2/s^4): the model needs g, which defaults to the paper's 9.81 m/s^2; the planner binds
the robot's g (``MODEL.for_robot(robot)``).
"""
from __future__ import annotations

from ..conventions import STANDARD_GRAVITY
from ..registry import CABLE_MODELS
from ._affine import AffineModel, module_functions

K_P = 4.385  # the paper's fitted constant, m^2/s^4 (Eq. 45)
NAME = "paper"

MODEL: AffineModel = CABLE_MODELS.register(
    AffineModel(NAME, k_p_m2ps4=K_P, weight=True, mean_tension=False, eq54_margin_N=0.0))


def k_sag(gravity_mps2: float = STANDARD_GRAVITY) -> float:
    """K = k_p/g^2 of d = K w^2 cos^4(beta) D^3 / Tx^2 (the parabolic value is 1/24)."""
    return K_P / gravity_mps2**2


# the model at the paper's g = 9.81 m/s^2 as functions (MODEL.with_gravity(g) for another g)
__getattr__ = module_functions(MODEL)
