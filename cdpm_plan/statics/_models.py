"""The cable models by name, through ``cdpm_plan.cable.get_model`` (the exact catenary alone until it exists)."""
from __future__ import annotations

from ..errors import InputError


def get_model(name: str):
    """The model object/module with ``tz_and_length(tx, span, dz, w, ea) -> CableState``."""
    try:
        from ..cable import get_model as cable_get_model
    except ImportError:
        if name == "exact":
            from ..cable import catenary
            return catenary
        raise InputError(f"cable model {name!r} is not available in this build") from None
    return cable_get_model(name)
