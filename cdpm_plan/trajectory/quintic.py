"""Rest-to-rest 5th-order polynomial segments (the paper's generator).

On a segment of duration T from p0 to p1 (every axis, orientation angles included), with tau = t / T:

    p(t) = p0 + (p1 - p0) s(tau),    s = 10 tau^3 - 15 tau^4 + 6 tau^5

so velocity and acceleration are zero at both ends. Per axis, with d = |p1 - p0|, the peaks are
v = 15 d / (8 T) at tau = 1/2, a = 10 d / (sqrt(3) T^2) at tau = (3 -+ sqrt(3)) / 6 and jerk 60 d / T^3 at the ends.
Without a duration in the file, T is the smallest one that keeps every given limit:
T = max over axes of (15 d / (8 v_max), sqrt(10 d / (sqrt(3) a_max)), cbrt(60 d / j_max)).
"""
from __future__ import annotations

import numpy as np

from ..conventions import POSE_AXES
from ..description.trajectory import TrajectorySpec
from ..registry import GENERATORS
from ..errors import TrajectoryFileError
from .checks import where
from .samples import Samples, build_samples, steps

PEAK_VELOCITY = 15.0 / 8.0               # v_peak T / d
PEAK_ACCELERATION = 10.0 / np.sqrt(3.0)  # a_peak T^2 / d
PEAK_JERK = 60.0                         # j_peak T^3 / d


def minimum_durations(delta: np.ndarray, limits: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray,
                                                                                  np.ndarray]:
    """Shortest quintic durations within the limits.

    delta (n_segments, 6) displacements; returns (T_min (n_segments,) s, binding axis (n_segments,),
    binding limit kind index (n_segments,) into ('velocity', 'acceleration', 'jerk')).
    """
    d = np.abs(delta)
    t = np.zeros(d.shape + (3,))
    if "velocity" in limits:
        t[..., 0] = PEAK_VELOCITY * d / limits["velocity"]
    if "acceleration" in limits:
        t[..., 1] = np.sqrt(PEAK_ACCELERATION * d / limits["acceleration"])
    if "jerk" in limits:
        t[..., 2] = np.cbrt(PEAK_JERK * d / limits["jerk"])
    flat = t.reshape(d.shape[0], -1)
    best = np.argmax(flat, axis=1)
    return flat[np.arange(d.shape[0]), best], best // 3, best % 3


def generate_quintic(spec: TrajectorySpec, rate_hz: float) -> Samples:
    """Sample the quintic trajectory of spec at rate_hz (see the module docstring)."""
    poses, limits = GENERATORS.get("quintic").validate(spec)
    delta = np.diff(poses, axis=0)
    t_min, axis, kind = minimum_durations(delta, limits)
    durations = np.empty(len(spec.waypoints))
    for i, w in enumerate(spec.waypoints):
        if w.duration_s is None:            # validate() made sure the limits to derive it are given
            durations[i] = t_min[i]
        else:
            if w.duration_s < t_min[i] * (1.0 - 1e-9):
                k = ("velocity", "acceleration", "jerk")[kind[i]]
                lim = limits[k][axis[i]]
                raise TrajectoryFileError(
                    f"{where(spec)}: waypoints[{i}].duration = {w.duration_s:g} s is too short: {POSE_AXES[axis[i]]} "
                    f"moves {abs(delta[i, axis[i]]):g} and needs at least {t_min[i]:.6g} s within its {k} limit "
                    f"{lim:g}")
            durations[i] = w.duration_s
    move = np.array([steps(T, rate_hz) for T in durations], dtype=np.int64)
    dwell = np.array([steps(w.dwell_s, rate_hz) for w in spec.waypoints], dtype=np.int64)
    # Phases alternate move, dwell: phase 2i moves toward waypoint i, phase 2i+1 holds it.
    lengths = np.column_stack([move, dwell]).ravel()
    ends = np.cumsum(lengths)
    starts = ends - lengths
    n = int(ends[-1]) + 1
    k = np.arange(n)
    phase = np.minimum(np.searchsorted(starts, k, side="right") - 1, len(lengths) - 1)
    # A zero-length dwell phase shares its start with the next move; searchsorted(right) picks the move.
    seg = phase // 2
    moving = (phase % 2 == 0)
    n_steps = np.maximum(lengths[phase], 1)
    tau = np.where(moving, (k - starts[phase]) / n_steps, 1.0)
    tau = np.minimum(tau, 1.0)
    T = n_steps / rate_hz
    s = tau ** 3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * tau ** 2 * (1.0 - tau) ** 2 / T
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T ** 2
    ds = np.where(moving, ds, 0.0)
    dds = np.where(moving, dds, 0.0)
    p0, p1 = poses[seg], poses[seg + 1]
    # (1 - s) p0 + s p1 is exactly p0 at s = 0 and exactly p1 at s = 1.
    pose = (1.0 - s)[:, None] * p0 + s[:, None] * p1
    d = p1 - p0
    vel = ds[:, None] * d
    acc = dds[:, None] * d
    return build_samples("quintic", rate_hz, poses[1:], ends[0::2], ends[1::2], pose, vel, acc)
