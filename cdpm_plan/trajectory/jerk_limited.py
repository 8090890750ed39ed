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
Ruckig then keeps every limit whatever the boundary velocities. A waypoint with a tolerance is passed at the closest
point of the geometric path's corner blend (``path.py``, within the tolerance) with the blend's tangent as velocity.
No overshoot: each axis's exact range over each segment (``profile_range``) must stay within the two waypoints'
range widened by their tolerances; where it does not, that axis's end velocities are halved (then zeroed) and the
segments planned again.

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
_MAX_BAND_ROUNDS = 40     # halvings of the pass-through velocities of overshooting axes (then zero)
_BAND_TOL = 1e-9          # m or rad: float noise of a profile's extreme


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
                            stops: np.ndarray, blend_tangent: np.ndarray | None = None) -> np.ndarray:
    """Velocities (n_waypoints + 1, 6) at the start and at every waypoint (see the module docstring).

    poses (n_waypoints + 1, 6); rest_durations_s (n_waypoints,) rest-to-rest segment times; stops (n_waypoints + 1,)
    True where the platform must be at rest (start, last waypoint, dwells); tangent (n_waypoints + 1, 6), NaN where
    the waypoint has no tolerance: the blend's tangent (m/s, rad/s) to pass a blended waypoint with.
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
    if blend_tangent is not None:
        v = np.where(np.isnan(blend_tangent), v, np.clip(np.nan_to_num(blend_tangent), -limits["velocity"],
                                                         limits["velocity"]))
    v[stops] = 0.0
    return v


def blended_targets(spec: TrajectorySpec, poses: np.ndarray, stops: np.ndarray, vmax: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The state ruckig passes at each waypoint: its pose, or for a waypoint with a tolerance, the point of the
    corner blend closest to it (``path.build_path``, within the tolerance) and the blend's tangent there (m/s at full
    speed along the path: |d_in + d_out| / 2 per axis, within v_max); NaN tangent for the others."""
    from .path import build_path, chord_knots, waypoint_tolerances

    targets = poses.copy()
    tangent = np.full_like(poses, np.nan)
    idx = np.flatnonzero(stops)
    for first, last in zip(idx[:-1], idx[1:]):
        if last - first < 2:
            continue
        q = poses[first:last + 1]
        tol = waypoint_tolerances(spec, first, last)
        knots = chord_knots(q, vmax)
        path = build_path(q, knots, tol)
        blended = np.zeros(last - first + 1, dtype=bool)
        blended[1:-1] = (path.half_width[1:-1] > 0).any(axis=1)
        at = knots[blended]
        targets[first:last + 1][blended] = path(at)
        tangent[first:last + 1][blended] = path(at, 1)
    return targets, tangent


def _bands(spec: TrajectorySpec, poses: np.ndarray, stops: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per segment and axis (n_waypoints, 6) the range its motion must stay in: the range of its two waypoints'
    values, widened by the larger tolerance of the two where they are passed without stopping."""
    tol = np.array([[0.0, 0.0]] + [[w.tolerance_m, w.tolerance_rad] for w in spec.waypoints])
    tol[stops] = 0.0
    e = np.repeat(np.maximum(tol[:-1], tol[1:]), 3, axis=1)
    return np.minimum(poses[:-1], poses[1:]) - e, np.maximum(poses[:-1], poses[1:]) + e


def _phases(prof):
    """A profile's constant-jerk phases (brake pre-phases, then the 7 of the profile): durations, p, v, a, j."""
    return (np.concatenate([np.asarray(prof.brake.t), np.asarray(prof.t)]),
            np.concatenate([prof.brake.p, prof.p[:7]]), np.concatenate([prof.brake.v, prof.v[:7]]),
            np.concatenate([prof.brake.a, prof.a[:7]]), np.concatenate([prof.brake.j, prof.j]))


def profile_range(trajs: list, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact smallest and largest value (n_segments, 6) of every axis over the segments ``which`` (others NaN):
    each phase is a cubic in time, its extremes are at the phase ends or where its velocity (a quadratic) is zero."""
    n = len(trajs)
    lo = np.full((n, 6), np.nan)
    hi = np.full((n, 6), np.nan)
    rows = [(i, k) for i in np.flatnonzero(which) for k in range(6)]
    if not rows:
        return lo, hi
    ph = np.array([np.stack(_phases(trajs[i].profiles[0][k])) for i, k in rows])    # (R, 5, 9)
    t, p, v, a, j = (ph[:, m] for m in range(5))
    disc = a * a - 2.0 * j * v
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(j != 0, (-a + sq) / j, np.where(a != 0, -v / a, 0.0))
        r2 = np.where(j != 0, (-a - sq) / j, 0.0)
    cands = np.stack([np.zeros_like(t), t, np.where(disc >= 0, r1, 0.0), np.where(disc >= 0, r2, 0.0)])
    cands = np.clip(np.nan_to_num(cands), 0.0, t)
    val = p + cands * (v + cands * (0.5 * a + cands * j / 6.0))
    val = np.where(t > 0, val, np.nan)                  # unused phases (zero duration) hold no state
    rlo, rhi = np.nanmin(val, axis=(0, 2)), np.nanmax(val, axis=(0, 2))
    ii = np.array([r[0] for r in rows])
    kk = np.array([r[1] for r in rows])
    lo[ii, kk] = rlo
    hi[ii, kk] = rhi
    return lo, hi


def _segment(rk, otg, spec: TrajectorySpec, i: int, limits, targets, vel_wp, rate_hz: float):
    """ruckig's motion to waypoints[i] (from targets[i] at vel_wp[i] to targets[i + 1] at vel_wp[i + 1]), stretched
    to whole sample periods: (trajectory, number of sample periods)."""
    src = where(spec)
    given = spec.waypoints[i].duration_s
    res, tr = _calculate(rk, otg, limits, targets[i], vel_wp[i], targets[i + 1], vel_wp[i + 1], given)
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
            return tr, n
        res, tr = _calculate(rk, otg, limits, targets[i], vel_wp[i], targets[i + 1], vel_wp[i + 1], n / rate_hz)
        if res != rk.Result.Working:
            raise InfeasiblePlanError(f"{src}: ruckig could not stretch the motion to waypoints[{i}] to "
                                      f"{n / rate_hz:g} s: {res}")
    raise InfeasiblePlanError(f"{src}: ruckig could not time the motion to waypoints[{i}] on the "
                              f"{rate_hz:g} Hz sample grid")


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
    targets, vel_wp, band = poses.copy(), np.zeros_like(poses), _bands(spec, poses, stops)
    if not stops.all():
        targets, tangent = blended_targets(spec, poses, stops, limits["velocity"])
        rest = np.empty(n_wp)
        for i in range(n_wp):
            res, tr = _calculate(rk, otg, limits, targets[i], zero, targets[i + 1], zero, None)
            if res != rk.Result.Working:
                raise InfeasiblePlanError(f"{src}: ruckig found no motion to waypoints[{i}]: {res}")
            rest[i] = tr.duration
        vel_wp = pass_through_velocities(targets, rest, limits, stops, tangent)

    trajs = [None] * n_wp
    move = np.empty(n_wp, dtype=np.int64)
    todo = np.ones(n_wp, dtype=bool)
    for _ in range(_MAX_BAND_ROUNDS):
        for i in np.flatnonzero(todo):
            trajs[i], move[i] = _segment(rk, otg, spec, i, limits, targets, vel_wp, rate_hz)
        lo, hi = profile_range(trajs, todo)
        over = (lo < band[0] - _BAND_TOL) | (hi > band[1] + _BAND_TOL)     # (n_wp, 6)
        over[~todo] = False
        if not over.any():
            break
        # Slow the overshooting axes at both ends of the segment (halving, then zero).
        todo[:] = False
        for i, k in zip(*np.nonzero(over)):
            for j in (i, i + 1):
                if vel_wp[j, k] != 0.0:
                    vel_wp[j, k] = 0.0 if abs(vel_wp[j, k]) < 1e-3 * limits["velocity"][k] else 0.5 * vel_wp[j, k]
                    todo[max(j - 1, 0):min(j + 1, n_wp)] = True
        if not todo.any():
            i = int(np.flatnonzero(over.any(axis=1))[0])
            raise InfeasiblePlanError(f"{src}: ruckig's motion to waypoints[{i}] leaves the range of its end poses "
                                      f"even from rest to rest")
    else:
        raise InfeasiblePlanError(f"{src}: ruckig's pass-through motion keeps overshooting its waypoints")

    dwell = np.array([steps(w.dwell_s, rate_hz) for w in spec.waypoints], dtype=np.int64)
    lengths = np.column_stack([move, dwell]).ravel()
    ends = np.cumsum(lengths)
    n_samples = int(ends[-1]) + 1
    t = np.arange(n_samples) / rate_hz
    pose, vel, acc = _sample_profiles(trajs, targets, (ends - lengths)[0::2] / rate_hz, ends[0::2] / rate_hz, t)
    vel[ends[0::2]] = vel_wp[1:]
    acc[ends[0::2]] = 0.0
    # A blended waypoint's arrival holds its target (within the tolerance), the others the waypoint exactly.
    return build_samples("ruckig", rate_hz, targets[1:], ends[0::2], ends[1::2], pose, vel, acc)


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
            dur, p_, v_, a_, j_ = _phases(prof)
            starts = seg_start_s[i] + np.concatenate([[0.0], np.cumsum(dur)[:-1]])
            t0s.append(starts)
            ps.append(p_)
            vs.append(v_)
            as_.append(a_)
            js.append(j_)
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
