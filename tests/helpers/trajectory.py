"""Independent checks of a sampled trajectory, shared by every generator's tests.

Limits are checked on the samples' own vel/acc arrays and, independently of them, by finite differences of the
sampled pose and velocity (mean-value theorem: |p(t + dt) - p(t)| <= v_max dt whenever |v| <= v_max in between).
"""
from __future__ import annotations

import numpy as np

from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.trajectory.samples import steps

REL = 1e-9   # relative slack for float rounding

# Limits loose enough that a robot's tension limits bind before them (toppra tests).
FAST = Limits(velocity=(3.0, 3.0, 3.0, 1.0, 1.0, 1.0), acceleration=(30.0, 30.0, 30.0, 5.0, 5.0, 5.0))


def vertical_toppra_spec(limits, rate=500.0):
    """A toppra path of the cogiro robot: a 2 m vertical drop, then back up with a sideways move and a tilt."""
    return TrajectorySpec(name="v", generator="toppra", rate_hz=rate, start=(0.0, 0.0, 3.0, 0.0, 0.0, 0.0),
                          waypoints=(Waypoint(pose=(0.0, 0.0, 1.0, 0.0, 0.0, 0.0)),
                                     Waypoint(pose=(1.0, 0.5, 3.0, 0.1, 0.0, 0.0))),
                          limits=limits, source="v.yaml")


def waypoint_tolerances(spec) -> np.ndarray:
    """(n_waypoints, 2) position (m) and orientation (rad) tolerance of every waypoint."""
    return np.array([[w.tolerance_m, w.tolerance_rad] for w in spec.waypoints], dtype=float).reshape(-1, 2)


def _within(err, tol, slack) -> bool:
    return bool(np.linalg.norm(err[:3]) <= tol[0] + slack and np.linalg.norm(err[3:]) <= tol[1] + slack)


def assert_no_overshoot(spec, s, slack: float = 1e-9) -> None:
    """Between two consecutive waypoints (by their arrival times) every coordinate stays within the range of the two
    waypoints' values, widened by the larger of their tolerances (position m, orientation rad)."""
    poses = spec.poses()
    tol = np.vstack([[0.0, 0.0], waypoint_tolerances(spec)])
    times = np.concatenate([[0.0], s.waypoint_times_s])
    for j in range(1, poses.shape[0]):
        sel = (s.t_s >= times[j - 1] - 1e-12) & (s.t_s <= times[j] + 1e-12)
        e = np.repeat(np.maximum(tol[j - 1], tol[j]), 3)
        lo = np.minimum(poses[j - 1], poses[j]) - e - slack
        hi = np.maximum(poses[j - 1], poses[j]) + e + slack
        p = s.pose[sel]
        assert ((p >= lo) & (p <= hi)).all(), (f"segment to waypoints[{j - 1}] overshoots by",
                                               np.maximum(lo - p, p - hi).max(axis=0))


def assert_trajectory_ok(spec, s, check_jerk=True, acc_continuous=True):
    poses = spec.poses()
    dt = 1.0 / s.rate_hz
    n = s.n_samples
    assert s.t_s.shape == (n,) and s.pose.shape == s.vel.shape == s.acc.shape == (n, 6)
    for a in (s.t_s, s.pose, s.vel, s.acc):
        assert np.isfinite(a).all()
    np.testing.assert_allclose(np.diff(s.t_s), dt, rtol=1e-9)
    # Start, waypoints and end exact (bitwise), at rest at the start and at the end.
    assert np.array_equal(s.pose[0], poses[0])
    assert np.array_equal(s.pose[-1], poses[-1])
    tol = waypoint_tolerances(spec)
    exact = (tol == 0).all(axis=1)
    on = np.abs(s.t_s[s.waypoint_index] - s.waypoint_times_s) <= 1e-9
    assert np.array_equal(s.pose[s.waypoint_index[on & exact]], poses[1:][on & exact])
    # A waypoint with a tolerance is passed within it (position: Euclidean, m; orientation: Euclidean norm of the
    # Euler angles, rad).
    for i in np.flatnonzero(on & ~exact):
        assert _within(s.pose[s.waypoint_index[i]] - poses[i + 1], tol[i], 1e-9), (i, s.pose[s.waypoint_index[i]])
    # Waypoints passed between two samples (toppra, stop_at_waypoints false): cubic Hermite interpolation of the
    # bracketing samples at the arrival time, error <= a_max dt^2 for a bounded acceleration.
    for i in np.flatnonzero(~on):
        assert spec.generator == "toppra" and not spec.stop_at_waypoints
        assert abs(s.t_s[s.waypoint_index[i]] - s.waypoint_times_s[i]) <= 0.5 * dt + 1e-9
        k = int(np.searchsorted(s.t_s, s.waypoint_times_s[i])) - 1
        h = (s.waypoint_times_s[i] - s.t_s[k]) / dt
        h00, h10, h01, h11 = 2 * h**3 - 3 * h**2 + 1, h**3 - 2 * h**2 + h, -2 * h**3 + 3 * h**2, h**3 - h**2
        interp = h00 * s.pose[k] + h10 * dt * s.vel[k] + h01 * s.pose[k + 1] + h11 * dt * s.vel[k + 1]
        a_lim = float(np.max(spec.limits.acceleration))
        assert _within(interp - poses[i + 1], tol[i], 2 * a_lim * dt * dt + 1e-9), (interp - poses[i + 1])
    assert_no_overshoot(spec, s)
    assert s.waypoint_index[-1] == n - 1 - steps(spec.waypoints[-1].dwell_s, s.rate_hz)
    np.testing.assert_allclose(s.vel[[0, -1]], 0.0, atol=1e-9)
    # Every dwell holds its waypoint, at rest.
    for i, w in enumerate(spec.waypoints):
        k0 = s.waypoint_index[i]
        m = steps(w.dwell_s, s.rate_hz)
        if m:
            np.testing.assert_allclose(s.pose[k0:k0 + m + 1], np.broadcast_to(poses[i + 1], (m + 1, 6)),
                                       rtol=0, atol=1e-12)
            np.testing.assert_allclose(s.vel[k0:k0 + m + 1], 0.0, atol=1e-9)
    lim = spec.limits
    amax_seen = np.abs(s.acc).max(axis=0)
    if lim.velocity is not None:
        v = np.asarray(lim.velocity)
        assert (np.abs(s.vel) <= v * (1 + REL) + 1e-12).all(), np.abs(s.vel).max(axis=0) / v
        assert (np.abs(np.diff(s.pose, axis=0)) <= v * dt * (1 + REL) + 1e-12).all()
    if lim.acceleration is not None:
        a = np.asarray(lim.acceleration)
        assert (np.abs(s.acc) <= a * (1 + REL) + 1e-12).all(), amax_seen / a
        # Velocity continuity and the acceleration limit between samples, from the velocities alone.
        assert (np.abs(np.diff(s.vel, axis=0)) <= a * dt * (1 + 1e-6) + 1e-12).all()
    if check_jerk and lim.jerk is not None:
        j = np.asarray(lim.jerk)
        assert (np.abs(np.diff(s.acc, axis=0)) <= j * dt * (1 + 1e-6) + 1e-12).all()
    # Consistency of pose, vel, acc: trapezoid rule, error <= L dt^2 / 4 for an L-Lipschitz integrand.
    # The samples may miss the peaks between them: bound with the limits where given.
    a_bound = np.maximum(amax_seen, lim.acceleration or 0.0)
    err_p = np.abs(np.diff(s.pose, axis=0) - 0.5 * dt * (s.vel[1:] + s.vel[:-1]))
    assert (err_p <= a_bound * dt * dt / 4 * (1 + 1e-6) + 1e-11).all(), err_p.max()
    if acc_continuous:
        jmax_seen = np.maximum(np.abs(np.diff(s.acc, axis=0)).max(axis=0) / dt, lim.jerk or 0.0)
        err_v = np.abs(np.diff(s.vel, axis=0) - 0.5 * dt * (s.acc[1:] + s.acc[:-1]))
        assert (err_v <= jmax_seen * dt * dt / 4 * (1 + 1e-6) + 1e-11).all(), err_v.max()
