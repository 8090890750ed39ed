"""Trajectory generators as registered strategies (``cdpm_plan.registry.GENERATORS``; this module is the provider).

A generator declares the limits it cannot work without (``needs``) and those it keeps when they are given
(``respects``), checks a spec once (``validate``: the same rules serve the trajectory loader, which reports every
problem of a file, and specs built in code), and samples it (``generate``). The libraries behind the generators
(ruckig, toppra) and their implementation modules are imported inside ``generate`` only, so that registering
costs nothing. docs/extending.md shows how to add one.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Collection
from typing import TYPE_CHECKING

import numpy as np

from ..description.trajectory import TrajectorySpec
from ..errors import TrajectoryFileError
from ..registry import GENERATORS
from .checks import check_poses, limit_arrays, where

if TYPE_CHECKING:
    from ..description.robot import Robot
    from . import StructureFn
    from .samples import Samples

LIMIT_KINDS = ("velocity", "acceleration", "jerk")


class Generator(ABC):
    """A trajectory generator: name, the limits it needs and respects, its spec checks and its sampler."""

    name: str
    needs: tuple[str, ...] = ()
    respects: tuple[str, ...] = ()

    def limit_problems(self, given: Collection[str]) -> list[tuple[str, str]]:
        """(key, what) for every needed limit that is not among ``given`` (limit kinds present in the spec)."""
        return [(f"limits.{k}", f"is missing: generator '{self.name}' needs {', '.join(self.needs)} limits")
                for k in self.needs if k not in given]

    def waypoint_problems(self, index: int, duration_s: float | None, given: Collection[str]
                          ) -> list[tuple[str, str]]:
        """(key, what) for what this generator cannot do with waypoint ``index`` (default: nothing)."""
        return []

    def validate(self, spec: TrajectorySpec) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The spec's poses (n_waypoints + 1, 6) and the limits as (6,) arrays, checked; raises
        TrajectoryFileError naming the key (``limits.jerk``, ``waypoints[2].duration`` ...)."""
        poses = check_poses(spec)
        limits = limit_arrays(spec, self)
        for i, w in enumerate(spec.waypoints):
            for key, what in self.waypoint_problems(i, w.duration_s, limits.keys()):
                raise TrajectoryFileError(f"{where(spec)}: {key} {what}", key=key)
        return poses, limits

    @abstractmethod
    def generate(self, spec: TrajectorySpec, rate_hz: float, robot: "Robot | None" = None,
                 structure_fn: "StructureFn | None" = None) -> "Samples":
        """Sample spec at rate_hz (Hz). robot and structure_fn serve the generators that keep the cables' tensions
        feasible (see ``cdpm_plan.trajectory.generate``); the others ignore them."""


class Quintic(Generator):
    """Rest-to-rest 5th-order polynomial segments (the paper's generator, ``quintic.py``)."""

    name = "quintic"
    needs = ()
    respects = LIMIT_KINDS

    def waypoint_problems(self, index, duration_s, given):
        if duration_s is None and not {"velocity", "acceleration"} <= set(given):
            return [(f"waypoints[{index}].duration",
                     "is missing and there are no velocity and acceleration limits to derive it")]
        return []

    def generate(self, spec, rate_hz, robot=None, structure_fn=None):
        from .quintic import generate_quintic
        return generate_quintic(spec, rate_hz)


class Ruckig(Generator):
    """Jerk-limited time-optimal segments with ruckig (``jerk_limited.py``)."""

    name = "ruckig"
    needs = ("velocity", "acceleration", "jerk")
    respects = LIMIT_KINDS

    def generate(self, spec, rate_hz, robot=None, structure_fn=None):
        from .jerk_limited import generate_ruckig
        return generate_ruckig(spec, rate_hz)


class Toppra(Generator):
    """Time-optimal path parameterization with toppra, tension-feasible with a robot (``time_optimal.py``)."""

    name = "toppra"
    needs = ("velocity", "acceleration")
    respects = LIMIT_KINDS

    def generate(self, spec, rate_hz, robot=None, structure_fn=None):
        from .time_optimal import generate_toppra
        return generate_toppra(spec, rate_hz, robot=robot, structure_fn=structure_fn)


for _generator in (Quintic(), Ruckig(), Toppra()):
    GENERATORS.register(_generator)
