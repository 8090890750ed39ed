"""The sampled platform trajectory every generator returns, and the timing helpers they share.

Time base: t_s = k / rate_hz, k = 0 .. n_samples - 1. Every segment duration and dwell is rounded *up* to a whole
number of sample periods, so that every waypoint arrival falls on a sample and that sample holds the waypoint's pose
exactly (stretching a segment in time only lowers its velocities and accelerations).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

# Durations within this many sample periods of a whole number are not rounded up (float noise of T * rate).
_STEP_TOL = 1e-6
# A plan takes about 2 kB per sample (docs/performance.md): a segment beyond this is a typo in a rate or duration,
# refused before anything is allocated.
MAX_SAMPLES = 50_000_000


@dataclass(frozen=True)
class Samples:
    """A platform trajectory sampled at a fixed rate.

    t_s               (n_samples,)        time from the start, s
    pose              (n_samples, 6)      [x, y, z, alpha, beta, gamma], m and rad
    vel               (n_samples, 6)      pose rates, m/s and rad/s
    acc               (n_samples, 6)      pose accelerations, m/s^2 and rad/s^2
    waypoint_times_s  (n_waypoints,)      arrival time at each waypoint (before its dwell), s
    waypoint_index    (n_waypoints,)      sample index of each arrival: t_s[waypoint_index] == waypoint_times_s,
                                          except for toppra's pass-through waypoints (nearest sample, see
                                          docs/trajectories.md)
    segment           (n_samples,)        index of the waypoint the platform moves toward or dwells at
    generator         name of the generator that produced the samples
    rate_hz           sample rate, Hz
    """

    t_s: np.ndarray
    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    waypoint_times_s: np.ndarray
    waypoint_index: np.ndarray
    segment: np.ndarray
    generator: str
    rate_hz: float

    def __post_init__(self) -> None:
        for name in ("t_s", "pose", "vel", "acc", "waypoint_times_s", "waypoint_index", "segment"):
            getattr(self, name).setflags(write=False)

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Time of the last sample, s."""
        return float(self.t_s[-1])


def steps(duration_s: float, rate_hz: float) -> int:
    """Whole sample periods covering duration_s (rounded up, at least 1 for a positive duration).

    InputError when that is more than MAX_SAMPLES.
    """
    x = duration_s * rate_hz
    if not x <= MAX_SAMPLES:
        raise InputError(f"rate_hz = {rate_hz:g} Hz makes {duration_s:g} s of path {x:.3g} samples, more than the "
                         f"{MAX_SAMPLES:,} a plan can hold", key="rate_hz")
    n = math.floor(x + _STEP_TOL)
    if x - n > _STEP_TOL:
        n += 1
    return max(int(n), 1 if duration_s > 0 else 0)


def build_samples(generator: str, rate_hz: float, waypoint_poses: np.ndarray, arrival_steps: np.ndarray,
                  end_steps: np.ndarray, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                  waypoint_times_s: np.ndarray | None = None, on_grid: np.ndarray | None = None) -> Samples:
    """Assemble Samples; snaps the arrival samples to the exact waypoint poses.

    waypoint_poses (n_waypoints, 6); arrival_steps, end_steps (n_waypoints,) sample index of each arrival and of
    the end of its dwell; pose, vel, acc (n_samples, 6), modified in place. waypoint_times_s, on_grid
    (n_waypoints,): exact arrival times when some fall between samples (those with on_grid False are not snapped;
    arrival_steps then holds the nearest sample).
    """
    n = pose.shape[0]
    k = np.arange(n)
    t = k / rate_hz
    arrival_steps = np.asarray(arrival_steps, dtype=np.int64)
    snap = np.ones(arrival_steps.shape, dtype=bool) if on_grid is None else np.asarray(on_grid, dtype=bool)
    pose[arrival_steps[snap]] = waypoint_poses[snap]
    times = arrival_steps / rate_hz if waypoint_times_s is None else np.asarray(waypoint_times_s, dtype=float)
    segment = np.minimum(np.searchsorted(np.asarray(end_steps), k, side="left"), len(arrival_steps) - 1)
    return Samples(t_s=t, pose=pose, vel=vel, acc=acc, waypoint_times_s=times,
                   waypoint_index=arrival_steps, segment=segment.astype(np.int64), generator=generator,
                   rate_hz=float(rate_hz))
