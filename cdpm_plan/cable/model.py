"""What a cable model is: the interface every model registered in ``cdpm_plan.registry.CABLE_MODELS`` offers.

A model is an object carrying its parameters (the paper model its k_p and g, the exact catenary its solver
tolerances) and declaring what the statics may rely on:

- ``affine``: at a fixed end position Tz(Tx) is affine, so one tangent line is exact (no tangent iteration);
  such a model also gives ``tz_coefficients(span_m, dz_m, w_Npm) -> (a, b)`` of Tz = a*Tx + b;
- ``eq54_margin_N``: not None when the paper's Eq. 54 (Tx >= -b/|a| + margin, N) keeps the model where it holds;
- ``elastic_start``: the tangent iteration starts from the elastic first-order tangent (closer for stiff cables).

Arrays broadcast to any shape (e.g. (n_samples, n_cables)); units SI; signs as in docs/conventions.md, section
"Cable plane and force signs". ``for_robot(robot)`` gives the model with the robot's parameters bound (g): the
planner always calls a model through it. docs/extending.md shows how to add one.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ._common import CableState

if TYPE_CHECKING:
    from ..description.robot import Robot


class CableModel(ABC):
    """Base class of the cable models (subclasses are frozen dataclasses holding the parameters)."""

    name: str
    affine: bool = False
    eq54_margin_N: float | None = None
    elastic_start: bool = False

    @abstractmethod
    def tz_and_length(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState:
        """At a fixed end position, Tz and the unstrained length L as functions of Tx, with dTz/dTx and dL/dTx
        (N, m, 1, m/N). Raises CableModelError naming the first bad index."""

    @abstractmethod
    def tz_and_length_status(self, tx_N, span_m, dz_m, w_Npm, ea_N) -> tuple[CableState, np.ndarray]:
        """Like tz_and_length, without raising: (CableState, int8 status), NaN where status != 0."""

    @abstractmethod
    def tx_from_length(self, length_m, span_m, dz_m, w_Npm, ea_N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The inverse: (tx_N, tz_N, status) at which the model's unstrained length equals length_m."""

    @abstractmethod
    def sag_m(self, tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N) -> np.ndarray:
        """Vertical sag of the cable below its chord (m)."""

    def with_gravity(self, gravity_mps2: float) -> "CableModel":
        """The model for gravity g (m/s^2). Gravity enters most models only through w = rho g: they return
        themselves; a model with a parameter in units of g (the paper's k_p) returns a copy."""
        check_gravity(gravity_mps2)
        return self

    def for_robot(self, robot: "Robot") -> "CableModel":
        """The model with the robot's parameters bound (its gravity)."""
        return self.with_gravity(robot.gravity_mps2)


def check_gravity(gravity_mps2: float) -> float:
    """g as a float; raises InputError (key ``gravity``) unless it is positive and finite."""
    try:
        g = float(gravity_mps2)
    except (TypeError, ValueError):
        g = math.nan
    if not (math.isfinite(g) and g > 0):
        raise InputError(f"gravity = {gravity_mps2!r} m/s^2 must be positive and finite", key="gravity")
    return g
