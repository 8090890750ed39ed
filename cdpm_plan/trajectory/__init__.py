"""Trajectory generators: from a TrajectorySpec to a platform trajectory sampled at a fixed rate.

``generate(spec, robot, structure_fn, rate_hz) -> Samples`` runs the generator registered under the spec's name
(``cdpm_plan.registry.GENERATORS``, filled by ``generators.py``). ruckig and toppra are imported only by the
generator that needs them.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..description.robot import Robot
from ..description.trajectory import TrajectorySpec
from ..errors import InputError, TrajectoryFileError
from ..registry import GENERATORS
from .samples import Samples

StructureFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]

__all__ = ["Samples", "StructureFn", "generate"]


def generate(spec: TrajectorySpec, robot: Robot | None = None, structure_fn: StructureFn | None = None,
             rate_hz: float | None = None) -> Samples:
    """Sample the trajectory of spec with its generator at rate_hz (default: the file's rate).

    robot and structure_fn are used by toppra only: structure_fn(poses (N, 6)) -> (H (N, 6, n), offset (N, 6),
    tx_lo (N, n), tx_hi (N, n)) gives the wrenches the cables can produce, H tx + offset with tx_lo <= tx <= tx_hi;
    with both, the time law also keeps the required wrench (inertia included) producible. Without structure_fn
    but with a robot, toppra uses straight cables within [tension_min, tension_max].
    Raises TrajectoryFileError (bad input, exit 2) or InfeasiblePlanError (exit 3).
    """
    rate = spec.rate_hz if rate_hz is None else float(rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"rate = {rate:g} Hz must be positive")
    if spec.generator not in GENERATORS:
        raise TrajectoryFileError(f"{spec.source or spec.name}: generator = '{spec.generator}' is not one of "
                                  f"{', '.join(GENERATORS.names())}", key="generator")
    try:
        return GENERATORS.get(spec.generator).generate(spec, rate, robot=robot, structure_fn=structure_fn)
    except InputError as err:
        if rate_hz is not None or err.where.get("key") != "rate_hz":
            raise
        # the file's own rate: name its key (the parameter rate_hz is the CLI's --rate)
        raise type(err)(err.message.replace("rate_hz", "rate"), **{**err.where, "key": "rate"}) from err
