"""Immutable robot description: frame, platform, cables, winches and PLCs (SI units).

A ``Robot`` never changes after loading; algorithms read its stacked, read-only arrays
(``anchor_world_m`` (n, 3), ``attach_platform_m`` (n, 3), ``tension_min_N`` (n,), ...).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Winch:
    """Winch of one cable: drum radius (m), encoder counts per drum... motor revolution, gear ratio, PLC wiring."""

    drum_radius_m: float
    counts_per_rev: int          # encoder counts per motor revolution
    gear_ratio: float            # motor revolutions per drum revolution
    plc: str                     # name of the PLC in ``Robot.plcs``
    axis: int                    # axis index on that PLC
    max_speed_mps: float = 1.0   # largest cable pay-out speed, m/s
    max_acceleration_mps2: float = 5.0  # largest cable pay-out acceleration, m/s^2

    def counts_per_metre(self) -> float:
        """Encoder counts per metre of unstrained cable paid out."""
        return self.counts_per_rev * self.gear_ratio / (2.0 * np.pi * self.drum_radius_m)


@dataclass(frozen=True)
class Plc:
    """One winch PLC: the name its winches refer to, and how the PC reaches it.

    ``transport`` is the settings object of a registered rig transport (``cdpm_plan.registry.TRANSPORTS``;
    ``transport.kind`` names it, e.g. ``rig.transports.S7Settings``). The motion never depends on it: the plan's
    physical hash (``rig.fromplan.physical_sha256``) leaves the ``transport`` field out by name.
    """

    name: str
    transport: Any


@dataclass(frozen=True)
class Pulley:
    """A swivel pulley at the cable's anchor (docs/cable-models.md): wheel radius to the cable's centreline (m),
    and where the cable comes from along the anchor's vertical line: ``below`` (wraps over the top) or ``above``."""

    radius_m: float
    inlet: str

    @property
    def sign(self) -> float:
        """+1 for an inlet below, -1 for above."""
        return 1.0 if self.inlet == "below" else -1.0


@dataclass(frozen=True)
class Cable:
    """One cable: anchor A (world frame, m), attachment B (platform frame, m) and its material."""

    name: str
    anchor_m: tuple[float, float, float]
    attachment_m: tuple[float, float, float]
    linear_density_kgpm: float   # rho, kg/m
    youngs_modulus_Pa: float     # E, Pa
    area_m2: float               # unstrained cross-section A, m^2
    tension_min_N: float
    tension_max_N: float
    winch: Winch | None = None
    length_offset_m: float = 0.0  # true unstrained length = commanded length + offset (encoder zero, m)
    pulley: Pulley | None = None

    @property
    def stiffness_N(self) -> float:
        """Axial stiffness EA, N."""
        return self.youngs_modulus_Pa * self.area_m2


@dataclass(frozen=True)
class Platform:
    """The moving platform: ``rigid`` (6 DOF) or ``point`` (3 DOF, position only)."""

    type: str
    mass_kg: float
    size_m: tuple[float, float, float]
    inertia_kgm2: tuple[tuple[float, float, float], ...]   # about the centre of mass, platform frame
    com_m: tuple[float, float, float]                      # centre of mass in the platform frame

    @property
    def dof(self) -> int:
        return 6 if self.type == "rigid" else 3


@dataclass(frozen=True)
class Robot:
    """A cable-driven parallel robot as described by a robot YAML file."""

    name: str
    gravity_mps2: float
    frame_min_m: tuple[float, float, float]
    frame_max_m: tuple[float, float, float]
    platform: Platform
    cables: tuple[Cable, ...]
    plcs: tuple[Plc, ...] = ()
    source: str = ""
    sha256: str = field(default="", compare=False)
    frame_is_workspace: bool = True    # poses must stay inside the frame's box (False: the box is for drawing only)

    @property
    def n_cables(self) -> int:
        return len(self.cables)

    @property
    def dof(self) -> int:
        return self.platform.dof

    @property
    def cable_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cables)

    @cached_property
    def anchor_world_m(self) -> np.ndarray:
        """Anchors A_i in the world frame, (n_cables, 3), m."""
        return _frozen([c.anchor_m for c in self.cables])

    @cached_property
    def attach_platform_m(self) -> np.ndarray:
        """Attachments b_i in the platform frame, (n_cables, 3), m."""
        return _frozen([c.attachment_m for c in self.cables])

    @cached_property
    def weight_per_length_Npm(self) -> np.ndarray:
        """w_i = rho_i g, (n_cables,), N/m."""
        return _frozen([c.linear_density_kgpm * self.gravity_mps2 for c in self.cables])

    @cached_property
    def stiffness_N(self) -> np.ndarray:
        """EA_i, (n_cables,), N."""
        return _frozen([c.stiffness_N for c in self.cables])

    @cached_property
    def length_offset_m(self) -> np.ndarray:
        """Per-cable length offsets (n_cables,), m: L_true = L_cmd + offset."""
        return _frozen([c.length_offset_m for c in self.cables])

    @cached_property
    def tension_min_N(self) -> np.ndarray:
        """Lower tension limits, (n_cables,), N."""
        return _frozen([c.tension_min_N for c in self.cables])

    @cached_property
    def tension_max_N(self) -> np.ndarray:
        """Upper tension limits, (n_cables,), N."""
        return _frozen([c.tension_max_N for c in self.cables])

    @cached_property
    def has_pulleys(self) -> bool:
        """Whether any cable leaves its anchor over a pulley."""
        return any(c.pulley is not None for c in self.cables)

    @cached_property
    def pulley_radius_m(self) -> np.ndarray:
        """Pulley radii, (n_cables,), m; 0 for a cable without a pulley (a fixed anchor)."""
        return _frozen([c.pulley.radius_m if c.pulley else 0.0 for c in self.cables])

    @cached_property
    def pulley_sign(self) -> np.ndarray:
        """+1 where the cable comes from below the pulley (or has none), -1 from above, (n_cables,)."""
        return _frozen([c.pulley.sign if c.pulley else 1.0 for c in self.cables])

    @cached_property
    def inertia_kgm2(self) -> np.ndarray:
        """Platform inertia about its centre of mass, platform frame, (3, 3), kg m^2."""
        return _frozen(self.platform.inertia_kgm2)

    @cached_property
    def com_platform_m(self) -> np.ndarray:
        """Centre of mass in the platform frame, (3,), m."""
        return _frozen(self.platform.com_m)

    def plc(self, name: str) -> Plc:
        for p in self.plcs:
            if p.name == name:
                return p
        raise KeyError(name)
