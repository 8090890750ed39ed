"""Quintic segments: closed-form peaks against numerical maxima, shortest durations, errors."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from cdpm_plan.description import load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.errors import TrajectoryFileError
from cdpm_plan.trajectory import generate
from cdpm_plan.trajectory.quintic import PEAK_ACCELERATION, PEAK_JERK, PEAK_VELOCITY

from helpers.trajectory import assert_trajectory_ok

S = Polynomial([0, 0, 0, 10, -15, 6])


def _peak(poly):
    tau = np.linspace(0, 1, 200001)
    return np.abs(poly(tau)).max()


def test_peak_constants_against_dense_maximum():
    assert _peak(S.deriv(1)) == pytest.approx(PEAK_VELOCITY, rel=1e-9)
    assert _peak(S.deriv(2)) == pytest.approx(PEAK_ACCELERATION, rel=1e-9)
    assert _peak(S.deriv(3)) == pytest.approx(PEAK_JERK, rel=1e-12)
    assert S(0) == 0 and S(1) == 1 and S.deriv(1)(0) == S.deriv(1)(1) == 0 and S.deriv(2)(1) == 0


def test_bundled_files(root):
    for name in ("paper_sim.yaml", "paper_static_poses.yaml"):
        spec = load_trajectory(root / "trajectories" / name)
        s = generate(spec)
        assert_trajectory_ok(spec, s)
    # paper_sim gives every duration: the arrival times are their running sum.
    spec = load_trajectory(root / "trajectories" / "paper_sim.yaml")
    s = generate(spec)
    np.testing.assert_allclose(s.waypoint_times_s, np.cumsum([w.duration_s for w in spec.waypoints]), atol=1e-12)


def _spec(waypoints, limits=Limits(velocity=(0.5,) * 6, acceleration=(0.4,) * 6), rate=1000.0):
    return TrajectorySpec(name="t", generator="quintic", rate_hz=rate, start=(0.0,) * 6,
                          waypoints=tuple(waypoints), limits=limits, source="t.yaml")


def test_shortest_duration_reaches_the_binding_limit():
    # x moves 2 m: T_v = 15*2/(8*0.5) = 7.5 s, T_a = sqrt(10*2/(sqrt(3)*0.4)) = 5.37 s -> velocity binds.
    spec = _spec([Waypoint(pose=(2.0, 0.1, 0, 0.05, 0, 0))])
    s = generate(spec)
    assert s.duration_s == pytest.approx(7.5, abs=1e-3)
    assert np.abs(s.vel[:, 0]).max() == pytest.approx(0.5, rel=1e-6)
    # A short move is acceleration bound: T = sqrt(10 d / (sqrt(3) a)).
    spec = _spec([Waypoint(pose=(0.0, 0.0, 0.0, 0.0, 0.0, 0.01))], rate=10000.0)
    s = generate(spec)
    assert s.duration_s == pytest.approx(np.sqrt(10 * 0.01 / (np.sqrt(3) * 0.4)), abs=1e-4)
    assert np.abs(s.acc[:, 5]).max() == pytest.approx(0.4, rel=1e-3)
    assert_trajectory_ok(spec, s)


def test_pose_is_the_integral_of_velocity():
    from scipy.integrate import cumulative_trapezoid
    spec = _spec([Waypoint(pose=(1.0, -0.5, 0.3, 0.2, -0.1, 0.05), dwell_s=0.5),
                  Waypoint(pose=(0.0, 0.5, 0.0, 0.0, 0.1, 0.0))], rate=2000.0)
    s = generate(spec)
    pos = spec.poses()[0] + cumulative_trapezoid(s.vel, s.t_s, axis=0, initial=0)
    np.testing.assert_allclose(s.pose, pos, atol=1e-7)
    vel = cumulative_trapezoid(s.acc, s.t_s, axis=0, initial=0)
    np.testing.assert_allclose(s.vel, vel, atol=1e-7)


def test_durations_and_dwells_round_up_to_whole_samples():
    spec = _spec([Waypoint(pose=(1.0, 0, 0, 0, 0, 0), duration_s=5.3333, dwell_s=0.25),
                  Waypoint(pose=(0.0, 0, 0, 0, 0, 0), duration_s=4.0)], rate=100.0)
    s = generate(spec)
    np.testing.assert_allclose(s.waypoint_times_s, [5.34, 5.34 + 0.25 + 4.0], atol=1e-12)
    assert s.segment[0] == 0 and s.segment[-1] == 1
    assert_trajectory_ok(spec, s)


def test_duration_too_short_names_the_waypoint():
    spec = _spec([Waypoint(pose=(1.0, 0, 0, 0, 0, 0), duration_s=10.0),
                  Waypoint(pose=(3.0, 0, 0, 0, 0, 0), duration_s=1.0)])
    with pytest.raises(TrajectoryFileError) as err:
        generate(spec)
    msg = str(err.value)
    assert "waypoints[1].duration = 1 s is too short" in msg and "x_m" in msg and "\n" not in msg


def test_bad_specs_are_refused_in_one_line():
    good = Waypoint(pose=(1.0, 0, 0, 0, 0, 0))
    cases = [
        (_spec([good, good]), "waypoints[1].pose is identical to waypoints[0]"),
        (_spec([Waypoint(pose=(0.0,) * 6)]), "waypoints[0].pose is identical to the start pose"),
        (_spec([good], limits=Limits(velocity=(0.5, 0.5, 0.0, 0.5, 0.5, 0.5), acceleration=(1.0,) * 6)),
         "limits.velocity[2] = 0"),
        (_spec([good], limits=Limits(velocity=(0.5,) * 6, acceleration=(-1.0,) * 6)), "limits.acceleration[0]"),
        (_spec([good], limits=Limits()), "waypoints[0].duration is missing"),
    ]
    for spec, expect in cases:
        with pytest.raises(TrajectoryFileError) as err:
            generate(spec)
        assert expect in str(err.value) and "\n" not in str(err.value)


def test_rate_override(root):
    spec = load_trajectory(root / "trajectories" / "paper_sim.yaml")
    s = generate(spec, rate_hz=250.0)
    assert s.rate_hz == 250.0 and s.n_samples == 97 * 250 + 1
    assert_trajectory_ok(dataclasses.replace(spec, rate_hz=250.0), s)
