"""Whether two plans can be compared, and their per-cable differences.

Two plans are comparable when they were made from the same robot and trajectory files (same sha256; the options,
e.g. the cable model or the rate, may differ), or from files that differ but describe the same robot geometry
(cable names, anchor and attachment points within GEOMETRY_TOL_M) and the same path (start and waypoint poses
within GEOMETRY_TOL_M, same generator): e.g. a copy of the robot file with other cable parameters. Anything else
(another robot, another path) is not comparable: lengths and tensions of different machines or motions differ by
metres and kilonewtons for reasons no comparison explains.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..result import Plan
from .analysis import resample

GEOMETRY_TOL_M = 1e-9


class NotComparableError(InputError):
    """Two plans asked to be compared are not comparable (exit 2)."""


@dataclass(frozen=True)
class Comparability:
    """ok: the plans can be compared; how: why (same files, or same geometry and path); problems: what differs
    when not ok (one short phrase each)."""

    ok: bool
    how: str
    problems: tuple[str, ...] = ()


def _max_offset_m(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), axis=-1)))


def _geometry_problems(a: Plan, b: Plan) -> list[str]:
    ra, rb = a.robot, b.robot
    if ra.cable_names != rb.cable_names:
        return [f"different cables ({', '.join(ra.cable_names)} vs {', '.join(rb.cable_names)})"]
    out = []
    for what, pa, pb in (("anchor", ra.anchor_world_m, rb.anchor_world_m),
                         ("attachment", ra.attach_platform_m, rb.attach_platform_m)):
        d = np.linalg.norm(np.asarray(pa) - np.asarray(pb), axis=-1)
        if np.max(d) > GEOMETRY_TOL_M:
            i = int(np.argmax(d))
            out.append(f"{what} of {ra.cable_names[i]} {d[i] * 1e3:.4g} mm apart")
    return out


def _path_problems(a: Plan, b: Plan) -> list[str]:
    ta, tb = a.trajectory, b.trajectory
    pa, pb = ta.poses(), tb.poses()
    if pa.shape != pb.shape:
        return [f"different paths ({len(ta.waypoints)} vs {len(tb.waypoints)} waypoints)"]
    out = []
    if ta.generator != tb.generator:
        out.append(f"different generators ({ta.generator} vs {tb.generator})")
    d = np.max(np.abs(pa - pb), axis=1)
    if np.max(d) > GEOMETRY_TOL_M:
        k = int(np.argmax(d))
        out.append(f"different paths ({'the start' if k == 0 else f'waypoint P{k}'} differs by {d[k]:.4g})")
    return out


def comparability(a: Plan, b: Plan) -> Comparability:
    """Whether plans a and b can be compared (module docstring)."""
    same_robot = bool(a.robot.sha256) and a.robot.sha256 == b.robot.sha256
    same_path = bool(a.trajectory.sha256) and a.trajectory.sha256 == b.trajectory.sha256
    if same_robot and same_path:
        return Comparability(True, "same robot and trajectory files")
    problems = ([] if same_robot else _geometry_problems(a, b)) + ([] if same_path else _path_problems(a, b))
    if problems:
        return Comparability(False, "", tuple(problems))
    files = [w for w, same in (("robot", same_robot), ("trajectory", same_path)) if not same]
    return Comparability(True, f"same robot geometry and path, different {' and '.join(files)} files")


def require_comparable(a: Plan, b: Plan, label_a: str, label_b: str, force: bool = False) -> Comparability:
    """The plans' Comparability; NotComparableError (one line naming both and what differs) when they are not
    comparable, unless force."""
    c = comparability(a, b)
    if not c.ok and not force:
        raise NotComparableError(
            f"{label_a} ({a.robot.name}, {a.trajectory.name}) and {label_b} ({b.robot.name}, {b.trajectory.name}) "
            f"are not comparable: {'; '.join(c.problems)}", key="compare")
    return c


def time_base(a: Plan, b: Plan) -> np.ndarray:
    """The times at which two plans are differenced: the samples of the coarser plan within the other's span."""
    fine, coarse = (a, b) if a.n_samples >= b.n_samples else (b, a)
    t = coarse.t_s
    return t[(t >= fine.t_s[0] - 1e-9) & (t <= fine.t_s[-1] + 1e-9)]


@dataclass(frozen=True)
class CableDifference:
    """Per cable: the largest |L(B) - L(A)| (mm) and |T(B) - T(A)| at the anchor (N), and when (s)."""

    cable: str
    max_dL_mm: float
    t_dL_s: float
    max_dT_N: float
    t_dT_s: float


def cable_differences(a: Plan, b: Plan) -> list[CableDifference]:
    """The largest length and anchor-tension differences of every cable, B - A, at `time_base` (the finer plan
    interpolated linearly onto the coarser plan's samples). Empty when the cables differ or the times do not
    overlap."""
    if a.robot.cable_names != b.robot.cable_names:
        return []
    tc = time_base(a, b)
    if tc.size == 0:
        return []
    dl = np.abs(resample(b.t_s, b.length_m, tc) - resample(a.t_s, a.length_m, tc)) * 1e3
    dt = np.abs(resample(b.t_s, b.tension_anchor_N, tc) - resample(a.t_s, a.tension_anchor_N, tc))
    kl, kt = np.argmax(dl, axis=0), np.argmax(dt, axis=0)
    return [CableDifference(name, float(dl[kl[i], i]), float(tc[kl[i]]), float(dt[kt[i], i]), float(tc[kt[i]]))
            for i, name in enumerate(a.robot.cable_names)]
