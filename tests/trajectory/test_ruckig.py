"""ruckig segments: vectorized sampling against ruckig's own at_time, closed-form durations, no network."""
from __future__ import annotations

import dataclasses
import socket

import numpy as np
import pytest

from cdpm_plan.description import load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.errors import TrajectoryFileError
from cdpm_plan.trajectory import generate
from cdpm_plan.trajectory import jerk_limited
from cdpm_plan.trajectory.checks import limit_arrays

from helpers.trajectory import assert_trajectory_ok

LIMITS = Limits(velocity=(0.5, 0.4, 0.3, 0.2, 0.2, 0.2), acceleration=(0.5, 0.4, 0.3, 0.2, 0.2, 0.2),
                jerk=(2.0, 2.0, 1.5, 1.0, 1.0, 1.0))


def _spec(waypoints, stop=True, rate=200.0, limits=LIMITS):
    return TrajectorySpec(name="r", generator="ruckig", rate_hz=rate, start=(0.0, 0.0, 1.5, 0.0, 0.0, 0.0),
                          waypoints=tuple(waypoints), limits=limits, stop_at_waypoints=stop, source="r.yaml")


WAYPOINTS = [Waypoint(pose=(1.0, 0.5, 1.7, 0.1, 0.0, -0.05)),
             Waypoint(pose=(2.0, 1.2, 1.9, 0.2, 0.05, -0.1)),
             Waypoint(pose=(2.5, 0.3, 1.6, 0.0, 0.1, 0.0), dwell_s=0.5),
             Waypoint(pose=(1.0, -0.5, 1.5, -0.1, 0.0, 0.05))]


def test_closed_form_rest_to_rest_duration():
    # One axis, long move: jerk ramps of a/j, then a cruise: T = d/v + v/a + a/j (v >= a^2/j here).
    d, v, a, j = 3.0, 0.5, 0.5, 2.0
    spec = _spec([Waypoint(pose=(d, 0, 1.5, 0, 0, 0))], rate=1000.0)
    s = generate(spec)
    expect = d / v + v / a + a / j
    assert expect <= s.duration_s < expect + 1e-3 + 1e-9
    assert np.abs(s.vel[:, 0]).max() == pytest.approx(v, rel=1e-9)
    assert np.abs(s.acc[:, 0]).max() == pytest.approx(a, rel=1e-9)
    assert_trajectory_ok(spec, s)


def test_sampling_matches_ruckig_at_time():
    import ruckig
    for stop in (True, False):
        spec = _spec(WAYPOINTS, stop=stop)
        s = generate(spec)
        assert_trajectory_ok(spec, s)
        # Re-plan every segment with ruckig and evaluate it with at_time (ruckig's own evaluation).
        poses = spec.poses()
        otg = ruckig.Ruckig(6)
        v_wp = s.vel[s.waypoint_index]
        starts = np.concatenate([[0], s.waypoint_index[:-1] + [round(w.dwell_s * s.rate_hz)
                                                              for w in spec.waypoints[:-1]]])
        rng = np.random.default_rng(1)
        for i in range(len(spec.waypoints)):
            v0 = np.zeros(6) if i == 0 else v_wp[i - 1]
            T = (s.waypoint_index[i] - starts[i]) / s.rate_hz
            res, tr = jerk_limited._calculate(ruckig, otg, limit_arrays(spec, "ruckig"),
                                              poses[i], v0, poses[i + 1], v_wp[i], T)
            assert res == ruckig.Result.Working and tr.duration == pytest.approx(T, abs=1e-9)
            for k in rng.integers(starts[i], s.waypoint_index[i] + 1, 40):
                p, v, a = tr.at_time(s.t_s[k] - s.t_s[starts[i]])
                np.testing.assert_allclose(s.pose[k], p, atol=1e-9)
                np.testing.assert_allclose(s.vel[k], v, atol=1e-9)
                np.testing.assert_allclose(s.acc[k], a, atol=1e-9)


def test_time_optimal_beats_quintic_within_the_same_limits(root):
    for name in ("paper_sim.yaml", "paper_static_poses.yaml"):
        spec = load_trajectory(root / "trajectories" / name)
        free = tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints)
        q = generate(dataclasses.replace(spec, waypoints=free))
        r = generate(dataclasses.replace(spec, waypoints=free, generator="ruckig"))
        assert_trajectory_ok(dataclasses.replace(spec, waypoints=free, generator="ruckig"), r)
        # Per segment, up to one sample of rounding.
        dq = np.diff(np.concatenate([[0.0], q.waypoint_times_s]))
        dr = np.diff(np.concatenate([[0.0], r.waypoint_times_s]))
        assert (dr <= dq + 1.0 / spec.rate_hz + 1e-9).all()
        assert r.duration_s < q.duration_s


def test_pass_through_is_continuous_faster_and_within_limits():
    stop = generate(_spec(WAYPOINTS, stop=True))
    spec = _spec(WAYPOINTS, stop=False)
    go = generate(spec)
    assert_trajectory_ok(spec, go)
    assert go.duration_s < stop.duration_s
    # Moving through waypoints[0] and [1] (x, y increase on both sides), at rest at the dwell of [2].
    assert np.abs(go.vel[go.waypoint_index[0], :2]).min() > 0.01
    np.testing.assert_allclose(go.vel[go.waypoint_index[2]], 0.0, atol=1e-12)


def test_never_touches_the_network(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("network use")

    monkeypatch.setattr(socket, "socket", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    for stop in (True, False):
        s = generate(_spec(WAYPOINTS, stop=stop))
        assert s.n_samples > 0


def test_bad_input():
    with pytest.raises(TrajectoryFileError, match=r"limits.jerk is missing: generator 'ruckig'"):
        generate(_spec(WAYPOINTS, limits=dataclasses.replace(LIMITS, jerk=None)))
    with pytest.raises(TrajectoryFileError, match=r"limits.jerk\[4\] = 0 \(beta_rad\)"):
        generate(_spec(WAYPOINTS, limits=dataclasses.replace(LIMITS, jerk=(1.0, 1, 1, 1, 0, 1))))
    short = [WAYPOINTS[0], dataclasses.replace(WAYPOINTS[1], duration_s=0.5)]
    with pytest.raises(TrajectoryFileError, match=r"waypoints\[1\].duration = 0.5 s is too short"):
        generate(_spec(short))
    # A longer duration than needed is honoured exactly.
    slow = [WAYPOINTS[0], dataclasses.replace(WAYPOINTS[1], duration_s=20.0)]
    s = generate(_spec(slow))
    assert s.waypoint_times_s[1] - s.waypoint_times_s[0] == pytest.approx(20.0, abs=1e-9)


def test_pass_through_never_overshoots_and_tolerance_rounds_the_rectangle(root):
    spec = load_trajectory(root / "trajectories" / "paper_sim_ruckig.yaml")
    stop = generate(spec)
    go_spec = dataclasses.replace(spec, stop_at_waypoints=False)
    go = generate(go_spec)
    assert_trajectory_ok(go_spec, go)          # includes the range check of every segment (assert_no_overshoot)
    # Every corner of the rectangle turns both moving axes: without a tolerance, passing it means stopping there.
    assert go.duration_s == pytest.approx(stop.duration_s, abs=1e-9)
    tol = dataclasses.replace(go_spec, waypoints=tuple(dataclasses.replace(w, tolerance_m=0.25)
                                                       for w in go_spec.waypoints))
    rounded = generate(tol)
    assert_trajectory_ok(tol, rounded)
    assert rounded.duration_s < 0.9 * stop.duration_s
    corners = rounded.waypoint_index[:-1]
    assert np.linalg.norm(rounded.vel[corners, :2], axis=1).min() > 0.05      # it keeps moving at the corners
    d = np.linalg.norm(rounded.pose[corners, :3] - spec.poses()[1:-1, :3], axis=1)
    assert (d > 0.0).all() and (d <= 0.25 + 1e-12).all()


def test_overshoot_is_measured_exactly_on_the_profiles():
    import ruckig
    # From rest at 0 to 1 arriving at 1 m/s, with a short distance: ruckig goes beyond 1 and comes back.
    lim = {"velocity": np.full(6, 2.0), "acceleration": np.full(6, 1.0), "jerk": np.full(6, 5.0)}
    v1 = np.zeros(6)
    v1[0] = -1.0
    res, tr = jerk_limited._calculate(ruckig, ruckig.Ruckig(6), lim, np.zeros(6), np.zeros(6),
                                      np.r_[0.2, np.zeros(5)], v1, None)
    lo, hi = jerk_limited.profile_range([tr], np.array([True]))
    x = np.array([tr.at_time(t)[0][0] for t in np.linspace(0.0, tr.duration, 20001)])
    assert hi[0, 0] > 0.2 + 0.05                   # it overshoots the target ...
    assert x.max() <= hi[0, 0] + 1e-12 and hi[0, 0] - x.max() < 1e-7    # ... by what the profile reaches
    assert lo[0, 0] == pytest.approx(min(0.0, x.min()), abs=1e-12)
