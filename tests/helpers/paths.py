"""Where the bundled files are, and the bundled robots loaded once per test session."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "robots"
TRAJECTORIES = ROOT / "trajectories"
COGIRO = ROBOTS / "cogiro_sim.yaml"
PROTO = ROBOTS / "paper_prototype.yaml"
HOP = TRAJECTORIES / "prototype_hop.yaml"


@lru_cache(maxsize=None)
def bundled_robot(name: str):
    """The bundled robot ``robots/<name>.yaml`` (immutable, so one object serves every test)."""
    from cdpm_plan.description import load_robot

    return load_robot(ROBOTS / f"{name}.yaml")


@lru_cache(maxsize=None)
def bundled_trajectory(name: str):
    """The bundled trajectory ``trajectories/<name>.yaml``."""
    from cdpm_plan.description import load_trajectory

    return load_trajectory(TRAJECTORIES / f"{name}.yaml")
