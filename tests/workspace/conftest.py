"""Small robots for the workspace tests."""
from __future__ import annotations

import pytest

from cdpm_plan.description.load import robot_from_document


def _point_mass_doc(density: float = 0.0, mass: float = 20.0, tmin: float = 5.0, tmax: float = 400.0) -> dict:
    """A point mass on 4 cables from the top corners of a 4 x 3 x 3 m frame (straight weightless cables when
    density is 0)."""
    return {
        "name": "point4", "gravity": 9.81,
        "frame": {"min": [-2.0, -1.5, 0.0], "max": [2.0, 1.5, 3.0]},
        "platform": {"type": "point", "mass": mass},
        "cable": {"linear_density": density, "youngs_modulus": 2.0e9, "area": 2.0e-6, "tension_min": tmin,
                  "tension_max": tmax},
        "cables": [{"name": f"c{i + 1}", "anchor": a, "attachment": [0.0, 0.0, 0.0]}
                   for i, a in enumerate([[2.0, 1.5, 3.0], [-2.0, 1.5, 3.0], [-2.0, -1.5, 3.0], [2.0, -1.5, 3.0]])],
    }


@pytest.fixture
def point_mass_doc():
    """The builder of a point-mass robot document (keyword arguments density, mass, tmin, tmax)."""
    return _point_mass_doc


@pytest.fixture
def point4():
    return robot_from_document(_point_mass_doc(), "point4.yaml")
