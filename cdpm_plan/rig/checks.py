"""Safety checks before anything moves: the plan belongs to this robot and every setpoint is within its limits.

Each check raises InputError at the first offending sample with the cable, sample, time, value and limit. The rig
is taken to be at rest before the first and after the last sample, so a plan that starts or ends in motion fails
the acceleration check.
"""
from __future__ import annotations

import numpy as np

from ..description.robot import Robot
from ..errors import InputError
from .setpoints import DINT_MAX, Setpoints, counts_per_metre

REL_TOL = 1e-6


def check_wiring(robot: Robot) -> None:
    """Every cable has a winch on a declared PLC, and no two cables share a PLC axis."""
    where = robot.source or robot.name
    names = {p.name for p in robot.plcs}
    seen: dict[tuple[str, int], str] = {}
    for i, c in enumerate(robot.cables):
        if c.winch is None:
            raise InputError(f"{where}: cables[{i}] ({c.name}) has no winch: the rig needs one per cable")
        if c.winch.plc not in names:
            raise InputError(f"{where}: cables[{i}].winch.plc = {c.winch.plc!r} is not one of plcs {sorted(names)}")
        key = (c.winch.plc, c.winch.axis)
        if c.winch.axis < 0 or key in seen:
            raise InputError(f"{where}: cables[{i}].winch: axis {c.winch.axis} of {c.winch.plc} is invalid or "
                             f"already used by cable {seen.get(key)}")
        seen[key] = c.name


def _first(mask: np.ndarray) -> tuple[int, int] | None:
    hits = np.argwhere(mask)
    return (int(hits[0][0]), int(hits[0][1])) if hits.size else None


def check_setpoints(robot: Robot, sp: Setpoints) -> None:
    """Raise InputError unless ``sp`` was planned for ``robot`` and respects its tension and winch limits."""
    where = robot.source or robot.name
    if sp.robot_sha256 != robot.sha256:
        raise InputError(f"plan was made for a robot file with sha256 {sp.robot_sha256[:12] or '(none)'}..., "
                         f"{where} has {robot.sha256[:12] or '(none)'}...")
    if tuple(sp.cable_names) != robot.cable_names:
        raise InputError(f"plan cables {list(sp.cable_names)} differ from {where}'s {list(robot.cable_names)}")
    check_wiring(robot)
    names, t = robot.cable_names, sp.t_s
    lo, hi = robot.tension_min_N, robot.tension_max_N
    bad = _first((sp.tension_N < lo) | (sp.tension_N > hi))
    if bad:
        k, i = bad
        raise InputError(f"cable {names[i]}: planned tension {sp.tension_N[k, i]:.6g} N at sample {k} "
                         f"(t = {t[k]:.6g} s) is outside [{lo[i]:g}, {hi[i]:g}] N")
    cpm = counts_per_metre(robot)
    bad = _first(np.abs(sp.counts) > DINT_MAX)
    if bad:
        k, i = bad
        raise InputError(f"cable {names[i]}: {sp.counts[k, i]} counts at sample {k} exceed the PLC's DINT range")
    bad = _first(np.abs(sp.counts - sp.length_m * cpm) > 1.0)
    if bad:
        k, i = bad
        raise InputError(f"cable {names[i]}: {sp.counts[k, i]} counts at sample {k} disagree with "
                         f"{sp.length_m[k, i]:.9g} m x {cpm[i]:.9g} counts/m")
    vmax = np.array([c.winch.max_speed_mps for c in robot.cables])
    amax = np.array([c.winch.max_acceleration_mps2 for c in robot.cables])
    at_rest = np.vstack([sp.length_m[:1], sp.length_m, sp.length_m[-1:]])
    speed = np.diff(sp.length_m, axis=0) * sp.rate_hz
    bad = _first(np.abs(speed) > vmax * (1 + REL_TOL) + 1e-12)
    if bad:
        k, i = bad
        raise InputError(f"cable {names[i]}: speed {abs(speed[k, i]):.6g} m/s from sample {k} to {k + 1} "
                         f"(t = {t[k]:.6g} s) exceeds the winch's max_speed {vmax[i]:g} m/s")
    accel = np.diff(at_rest, 2, axis=0) * sp.rate_hz**2
    bad = _first(np.abs(accel) > amax * (1 + REL_TOL) + 1e-9)
    if bad:
        k, i = bad
        raise InputError(f"cable {names[i]}: acceleration {abs(accel[k, i]):.6g} m/s^2 at sample {k} "
                         f"(t = {t[k]:.6g} s, the rig at rest before and after the plan) exceeds the winch's "
                         f"max_acceleration {amax[i]:g} m/s^2")
