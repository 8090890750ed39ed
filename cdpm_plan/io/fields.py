"""A Plan rebuilt from its fields as a reader found them (tables or plan.mcap), the rest derived from the schema."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ..result import Plan
from ..schema import plan_fields, quantize_values


def plan_from_fields(head, arrays: dict[str, np.ndarray]) -> Plan:
    """head: robot, trajectory, options and provenance (a PlanHeader); arrays: Plan attribute -> array for every
    stored field. Fields a format does not store are derived (`Field.derive`, at the stored resolution); optional
    fields not stored are None."""
    values = dict(arrays)
    for f in plan_fields():
        if f.name not in values and f.derive is None and f.optional:
            values[f.name] = None
    ns = SimpleNamespace(robot=head.robot, **values)
    for f in plan_fields():
        if f.name not in values and f.derive is not None:
            values[f.name] = quantize_values(f, f.derive(ns))
    return Plan(robot=head.robot, trajectory=head.trajectory, options=head.options,
                waypoint_times_s=head.waypoint_times_s, inputs=head.inputs, versions=head.versions,
                wall_s=head.wall_s, created_ns=int(getattr(head, "created_ns", 0)), **values)


def check_shapes(path, arrays: dict[str, np.ndarray], n_samples: int, n_cables: int) -> None:
    """InputError naming the file when an array has not the shape its field says."""
    from ..errors import InputError
    from ..schema import by_name

    for name, a in arrays.items():
        if a is not None and a.shape != by_name(name).shape(n_samples, n_cables):
            raise InputError(f"{path}: {name} has shape {a.shape}, expected "
                             f"{by_name(name).shape(n_samples, n_cables)}", file=str(path))
