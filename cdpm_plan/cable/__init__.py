"""Cable models: the exact elastic catenary and the approximations, behind one interface (docs/cable-models.md).

Every model in ``MODELS`` offers, with arrays broadcasting to any shape (e.g. (n_samples, n_cables)):

- ``tz_and_length(tx_N, span_m, dz_m, w_Npm, ea_N) -> CableState(tz_N, length_m, dtz_dtx, dlength_dtx)``:
  at a fixed end position, Tz and the unstrained length L as functions of Tx (raises CableModelError);
- ``tz_and_length_status(...) -> (CableState, status)``: the same without raising;
- ``tx_from_length(length_m, span_m, dz_m, w_Npm, ea_N) -> (tx_N, tz_N, status)``: the inverse;
- ``sag_m(tx_N, tz_N, length_m, span_m, dz_m, w_Npm, ea_N)``: the vertical sag below the chord (m).

``paper``, ``parabolic`` and ``straight`` also give ``tz_coefficients(span_m, dz_m, w_Npm) -> (a, b)`` of their
affine Tz = a*Tx + b. Conventions: docs/conventions.md, section "Cable plane and force signs".
"""
from __future__ import annotations

from types import ModuleType

from ..errors import InputError
from . import catenary, paper, parabolic, straight
from ._common import NO_SOLUTION, STATUS, CableState

MODELS: dict[str, ModuleType] = {"exact": catenary, "paper": paper, "parabolic": parabolic, "straight": straight}


def get_model(name: str) -> ModuleType:
    """The cable model called ``name`` (one of MODELS); raises InputError for an unknown name."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown cable model {name!r}: choose one of {', '.join(MODELS)}", key="cable_model")\
            from None


__all__ = ["MODELS", "NO_SOLUTION", "STATUS", "CableState", "catenary", "get_model", "paper", "parabolic",
           "straight"]
