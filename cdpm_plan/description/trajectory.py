"""Immutable trajectory specification: start pose, waypoints, limits, generator and rate (SI units)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np



@dataclass(frozen=True)
class Limits:
    """Per pose axis limits (6 values each: m/s.. for x, y, z; rad/s.. for alpha, beta, gamma), or None."""

    velocity: tuple[float, ...] | None = None
    acceleration: tuple[float, ...] | None = None
    jerk: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Waypoint:
    """A pose to reach, the time to get there (None: shortest within limits), a hold after it (s), and how far a path
    that passes it without stopping may stay from it: tolerance_m (position, m, Euclidean) and tolerance_rad
    (orientation, rad, Euclidean norm of the Euler-angle difference); 0 passes exactly through it."""

    pose: tuple[float, ...]
    duration_s: float | None = None
    dwell_s: float = 0.0
    tolerance_m: float = 0.0
    tolerance_rad: float = 0.0


@dataclass(frozen=True)
class TrajectorySpec:
    """A trajectory YAML file, validated."""

    name: str
    generator: str
    rate_hz: float
    start: tuple[float, ...]
    waypoints: tuple[Waypoint, ...]
    limits: Limits = Limits()
    stop_at_waypoints: bool = True
    source: str = ""
    sha256: str = field(default="", compare=False)

    def poses(self) -> np.ndarray:
        """Start then every waypoint pose, (n_waypoints + 1, 6)."""
        return np.array([self.start] + [w.pose for w in self.waypoints], dtype=float)
