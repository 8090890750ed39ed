"""Jerk-limited, time-optimal state-to-state segments with ruckig (the free, offline part only).

Each segment goes from waypoint i-1 to waypoint i, from one full state (pose, velocity, zero acceleration) to the
next, within the velocity, acceleration and jerk limits of all 6 axes, time-synchronized (every axis arrives
together). Segments are chained: with ``stop_at_waypoints: true`` every waypoint is reached at rest; with ``false``
the platform passes through waypoints without a dwell at a velocity chosen here (below). Ruckig's own intermediate
waypoints go through a cloud service: they are never used (``intermediate_positions`` is always empty and only
``Ruckig.calculate`` is called, which plans offline).

Pass-through velocity at waypoint i, per axis (a Catmull-Rom tangent on the rest-to-rest times T_i):
v_i = (p_{i+1} - p_{i-1}) / (T_i + T_{i+1}), set to zero where the axis reverses or stops on either side, and
capped by v_max and by sqrt(a_max min(|d_in|, |d_out|)) so that the axis can still slow down within either segment.
Ruckig then keeps every limit whatever the boundary velocities.

Sampling is vectorized: ruckig's profiles expose, per axis, the constant-jerk phases (durations t, jerks j and the
state p, v, a at each phase start, and the brake pre-phases); the samples are the cubic polynomials of those phases.
"""
from __future__ import annotations

import numpy as np

from ..conventions import POSE_AXES
from ..description.trajectory import TrajectorySpec
from ..registry import GENERATORS
from ..errors import InfeasiblePlanError, TrajectoryFileError
from .checks import where
from .samples import Samples, build_samples, steps

_MAX_RETIME = 6


def _ruckig():
    import ruckig  # heavy: imported only here
    return ruckig


def _calculate(rk, otg, limits: dict[str, np.ndarray], p0, v0, p1, v1, min_duration: float | None):
    """One offline state-to-state calculation; returns (result, trajectory)."""
    inp = rk.InputParameter(6)
    inp.current_position = list(p0)
    inp.current_velocity = list(v0)
    inp.current_acceleration = [0.0] * 6
    inp.target_position = list(p1)
    inp.target_velocity = list(v1)
    inp.target_acceleration = [0.0] * 6
    inp.max_velocity = list(limits["velocity"])
    inp.max_acceleration = list(limits["acceleration"])
    inp.max_jerk = list(limits["jerk"])
    if min_duration is not None:
        inp.minimum_duration = float(min_duration)
    assert not inp.intermediate_positions  # the cloud path of ruckig is never taken
    traj = rk.Trajectory(6)
    try:
        result = otg.calculate(inp, traj)
    except RuntimeError as err:  # ruckig raises on inputs it refuses
        return err, traj
    return result, traj


def pass_through_velocities(poses: np.ndarray, rest_durations_s: np.ndarray, limits: dict[str, np.ndarray],
                            stops: np.ndarray) -> np.ndarray:
    """Velocities (n_waypoints + 1, 6) at the start and at every waypoint (see the module docstring).

    poses (n_waypoints + 1, 6); rest_durations_s (n_waypoints,) rest-to-rest segment times; stops (n_waypoints + 1,)
    True where the platform must be at rest (start, last waypoint, dwells).
    """
    v = np.zeros_like(poses)
    if poses.shape[0] < 3:
        return v
    d_in = poses[1:-1] - poses[:-2]
    d_out = poses[2:] - poses[1:-1]
    tangent = (poses[2:] - poses[:-2]) / (rest_durations_s[:-1] + rest_durations_s[1:])[:, None]
    same = (np.sign(d_in) == np.sign(d_out)) & (d_in != 0) & (d_out != 0)
    cap = np.minimum(limits["velocity"], np.sqrt(limits["acceleration"] * np.minimum(np.abs(d_in), np.abs(d_out))))
    v[1:-1] = np.where(same, np.clip(tangent, -cap, cap), 0.0)
    v[stops] = 0.0
    return v


def generate_ruckig(spec: TrajectorySpec, rate_hz: float) -> Samples:
    """Sample the ruckig trajectory of spec at rate_hz (see the module docstring)."""
    rk = _ruckig()
    poses, limits = GENERATORS.get("ruckig").validate(spec)
    n_wp = len(spec.waypoints)
    otg = rk.Ruckig(6)
    zero = np.zeros(6)
    src = where(spec)

    stops = np.ones(n_wp + 1, dtype=bool)
    if not spec.stop_at_waypoints:
        stops[1:-1] = [w.dwell_s > 0 for w in spec.waypoints[:-1]]
    vel_wp = np.zeros_like(poses)
    if not stops.all():
        rest = np.empty(n_wp)
        for i in range(n_wp):
            res, tr = _calculate(rk, otg, limits, poses[i], zero, poses[i + 1], zero, None)
            if res != rk.Result.Working:
                raise InfeasiblePlanError(f"{src}: ruckig found no motion to waypoints[{i}]: {res}")
            rest[i] = tr.duration
        vel_wp = pass_through_velocities(poses, rest, limits, stops)

    trajs = []
    move = np.empty(n_wp, dtype=np.int64)
    for i, w in enumerate(spec.waypoints):
        given = w.duration_s
        res, tr = _calculate(rk, otg, limits, poses[i], vel_wp[i], poses[i + 1], vel_wp[i + 1], given)
        if res != rk.Result.Working:
            raise InfeasiblePlanError(f"{src}: ruckig found no motion to waypoints[{i}] "
                                      f"({', '.join(POSE_AXES)} velocity {vel_wp[i + 1].round(6).tolist()}): {res}")
        if given is not None and tr.duration > given * (1 + 1e-9) + 1e-12:
            raise TrajectoryFileError(f"{src}: waypoints[{i}].duration = {given:g} s is too short: the velocity, "
                                      f"acceleration and jerk limits need at least {tr.duration:.6g} s")
        # Stretch to a whole number of sample periods; a blocked interval may push it further, so repeat.
        for _ in range(_MAX_RETIME):
            n = steps(tr.duration, rate_hz)
            if abs(n / rate_hz - tr.duration) <= 1e-9 * max(1.0, tr.duration):
                break
            res, tr = _calculate(rk, otg, limits, poses[i], vel_wp[i], poses[i + 1], vel_wp[i + 1], n / rate_hz)
            if res != rk.Result.Working:
                raise InfeasiblePlanError(f"{src}: ruckig could not stretch the motion to waypoints[{i}] to "
                                          f"{n / rate_hz:g} s: {res}")
        else:
            raise InfeasiblePlanError(f"{src}: ruckig could not time the motion to waypoints[{i}] on the "
                                      f"{rate_hz:g} Hz sample grid")
        move[i] = n
        trajs.append(tr)

    dwell = np.array([steps(w.dwell_s, rate_hz) for w in spec.waypoints], dtype=np.int64)
    lengths = np.column_stack([move, dwell]).ravel()
    ends = np.cumsum(lengths)
    n_samples = int(ends[-1]) + 1
    t = np.arange(n_samples) / rate_hz
    pose, vel, acc = _sample_profiles(trajs, poses, (ends - lengths)[0::2] / rate_hz, ends[0::2] / rate_hz, t)
    vel[ends[0::2]] = vel_wp[1:]
    acc[ends[0::2]] = 0.0
    return build_samples("ruckig", rate_hz, poses[1:], ends[0::2], ends[1::2], pose, vel, acc)


def _sample_profiles(trajs: list, poses: np.ndarray, seg_start_s: np.ndarray, arrive_s: np.ndarray,
                     t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evaluate the chained constant-jerk phases of every segment and axis at times t (n_samples,).

    Between a segment's arrival and the next segment's start (a dwell) the waypoint is held at rest.
    Returns pose, vel, acc (n_samples, 6).
    """
    n = t.shape[0]
    pose = np.empty((n, 6))
    vel = np.empty((n, 6))
    acc = np.empty((n, 6))
    for k in range(6):
        t0s, ps, vs, as_, js = [], [], [], [], []
        for i, tr in enumerate(trajs):
            prof = tr.profiles[0][k]
            if prof.accel.duration > 0:
                # Not reached with targets inside the limits; refuse rather than sample it wrongly.
                raise InfeasiblePlanError(f"ruckig returned an acceleration pre-phase for waypoints[{i}], axis "
                                          f"{POSE_AXES[k]}")
            dur = np.concatenate([np.asarray(prof.brake.t), np.asarray(prof.t)])
            starts = seg_start_s[i] + np.concatenate([[0.0], np.cumsum(dur)[:-1]])
            t0s.append(starts)
            ps.append(np.concatenate([prof.brake.p, prof.p[:7]]))
            vs.append(np.concatenate([prof.brake.v, prof.v[:7]]))
            as_.append(np.concatenate([prof.brake.a, prof.a[:7]]))
            js.append(np.concatenate([prof.brake.j, prof.j]))
            # Hold phase from the arrival (a dwell, or nothing when the next segment starts right away).
            t0s.append([arrive_s[i]])
            ps.append([poses[i + 1, k]])
            vs.append([prof.v[7]])
            as_.append([0.0])
            js.append([0.0])
        t0 = np.concatenate(t0s)
        p0 = np.concatenate(ps)
        v0 = np.concatenate(vs)
        a0 = np.concatenate(as_)
        j0 = np.concatenate(js)
        # The hold phase carries the arrival velocity only at its first instant: a dwell is at rest.
        idx = np.searchsorted(t0, t, side="right") - 1
        dt = t - t0[idx]
        hold = np.zeros(t0.shape[0], dtype=bool)
        hold[9::10] = True  # each segment: 2 brake phases, 7 profile phases, then its hold
        hh = hold[idx]
        dt = np.where(hh, 0.0, dt)
        pose[:, k] = p0[idx] + dt * (v0[idx] + dt * (0.5 * a0[idx] + dt * j0[idx] / 6.0))
        vel[:, k] = np.where(hh, 0.0, v0[idx] + dt * (a0[idx] + 0.5 * dt * j0[idx]))
        acc[:, k] = a0[idx] + dt * j0[idx]
    return pose, vel, acc
