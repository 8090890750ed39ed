"""Cable models: the exact elastic catenary and the approximations, behind one interface (docs/cable-models.md).

Each model is an object registered in ``cdpm_plan.registry.CABLE_MODELS`` by its own module (``catenary``:
``exact``; ``paper``, ``parabolic``, ``straight``: instances of ``_affine.AffineModel``); importing this package
registers them. The interface (``model.CableModel``), with arrays broadcasting to any shape (e.g.
(n_samples, n_cables)):

- ``tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState(tz_N, length_m, dtz_dtx, dlength_dtx)``:
  at a fixed end position, Tz and the unstrained length L as functions of Tx (raises CableModelError);
- ``tz_and_length_status(...) -> (CableState, status)``: the same without raising;
- ``tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N) -> (tx_N, tz_N, status)``: the inverse;
- ``sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N)``: the vertical sag below the chord (m);
- capabilities ``affine`` (then also ``tz_coefficients(span_m, dz_m, w_Npm) -> (a, b)`` of Tz = a*Tx + b),
  ``eq54_margin_N``, ``elastic_start``; ``for_robot(robot)`` / ``with_gravity(g)`` bind the robot's parameters.

Conventions: docs/conventions.md, section "Cable plane and force signs".
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..registry import CABLE_MODELS
from . import catenary, paper, parabolic, straight  # registration order: the CLI's choices
from ._affine import AffineModel
from ._common import NO_SOLUTION, STATUS, CableState
from .model import CableModel

if TYPE_CHECKING:
    from ..description.robot import Robot


def get_model(name: str) -> CableModel:
    """The registered cable model called ``name``; raises InputError (key ``cable_model``) for an unknown name."""
    return CABLE_MODELS.get(name)


def resolve_model(model: str | CableModel, robot: "Robot | None" = None) -> CableModel:
    """A model given by name or as an object, bound to the robot's parameters when robot is given."""
    obj = get_model(model) if isinstance(model, str) else model
    if not isinstance(obj, CableModel):
        return get_model(model)     # not a name and not a model: the registry's InputError names the choices
    return obj if robot is None else obj.for_robot(robot)


__all__ = ["AffineModel", "CableModel", "CableState", "NO_SOLUTION", "STATUS", "catenary", "get_model", "paper",
           "parabolic", "resolve_model", "straight"]
