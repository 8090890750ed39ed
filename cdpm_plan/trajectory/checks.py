"""Checks of a TrajectorySpec shared by the generators (the loader's, repeated for specs built in code); which limits
a generator needs is declared by the generator (``generators.py``)."""
from __future__ import annotations

import numpy as np

from ..conventions import POSE_AXES
from ..description.trajectory import TrajectorySpec
from ..errors import TrajectoryFileError
from ..registry import GENERATORS

# Two poses closer than this on every axis are the same pose (m or rad).
SAME_POSE = 1e-12


def where(spec: TrajectorySpec) -> str:
    return spec.source or spec.name or "<trajectory>"


def limit_arrays(spec: TrajectorySpec, generator) -> dict[str, np.ndarray]:
    """The limits given in spec, as (6,) arrays; raises TrajectoryFileError if one that the generator (a registered
    name or a generator object) needs is missing, or one is not positive."""
    gen = GENERATORS.get(generator) if isinstance(generator, str) else generator
    kinds = ("velocity", "acceleration", "jerk")
    missing = dict(gen.limit_problems([k for k in kinds if getattr(spec.limits, k) is not None]))
    out: dict[str, np.ndarray] = {}
    for kind in kinds:
        values = getattr(spec.limits, kind)
        if values is None:
            key = f"limits.{kind}"
            if key in missing:
                raise TrajectoryFileError(f"{where(spec)}: {key} {missing[key]}", key=key)
            continue
        arr = np.asarray(values, dtype=float)
        if arr.shape != (6,):
            raise TrajectoryFileError(f"{where(spec)}: limits.{kind} must have 6 numbers, got {arr.size}")
        bad = np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))
        if bad.size:
            i = int(bad[0])
            raise TrajectoryFileError(f"{where(spec)}: limits.{kind}[{i}] = {arr[i]:g} ({POSE_AXES[i]}) must be "
                                      f"positive and finite")
        out[kind] = arr
    return out


def check_poses(spec: TrajectorySpec) -> np.ndarray:
    """Start and waypoint poses (n_waypoints + 1, 6); refuses an empty list, non-finite or repeated poses."""
    if not spec.waypoints:
        raise TrajectoryFileError(f"{where(spec)}: waypoints is empty: a trajectory needs at least one waypoint")
    poses = spec.poses()
    if poses.shape[1] != 6 or not np.isfinite(poses).all():
        raise TrajectoryFileError(f"{where(spec)}: start and waypoint poses must be 6 finite numbers each")
    same = np.all(np.abs(np.diff(poses, axis=0)) <= SAME_POSE, axis=1)
    if same.any():
        i = int(np.flatnonzero(same)[0])
        before = "the start pose" if i == 0 else f"waypoints[{i - 1}]"
        raise TrajectoryFileError(f"{where(spec)}: waypoints[{i}].pose is identical to {before}: a segment needs "
                                  f"distinct poses (use dwell to hold)")
    if not np.isfinite(spec.rate_hz) or spec.rate_hz <= 0:
        raise TrajectoryFileError(f"{where(spec)}: rate = {spec.rate_hz:g} Hz must be positive")
    for i, w in enumerate(spec.waypoints):
        if w.duration_s is not None and not (np.isfinite(w.duration_s) and w.duration_s > 0):
            raise TrajectoryFileError(f"{where(spec)}: waypoints[{i}].duration = {w.duration_s:g} s must be positive")
        if not (np.isfinite(w.dwell_s) and w.dwell_s >= 0):
            raise TrajectoryFileError(f"{where(spec)}: waypoints[{i}].dwell = {w.dwell_s:g} s must not be negative")
        for name, value, unit in (("position", w.tolerance_m, "m"), ("orientation", w.tolerance_rad, "rad")):
            if not (np.isfinite(value) and value >= 0):
                key = f"waypoints[{i}].tolerance.{name}"
                raise TrajectoryFileError(f"{where(spec)}: {key} = {value:g} {unit} must not be negative and finite",
                                          key=key)
    return poses
