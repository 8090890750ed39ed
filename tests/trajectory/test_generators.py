"""One test body for every generator: bundled files and random waypoint sets (hypothesis)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cdpm_plan.description import load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.trajectory import generate

from .checks import assert_trajectory_ok

GENERATORS = ["quintic", "ruckig"]


@pytest.mark.parametrize("generator", GENERATORS)
@pytest.mark.parametrize("name", ["paper_sim.yaml", "paper_static_poses.yaml"])
def test_bundled(root, generator, name):
    spec = load_trajectory(root / "trajectories" / name)
    if generator != "quintic":
        spec = dataclasses.replace(spec, generator=generator,
                                   waypoints=tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints))
    for stop in (True, False):
        sp = dataclasses.replace(spec, stop_at_waypoints=stop)
        assert_trajectory_ok(sp, generate(sp))


_axis = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def specs(draw, generator):
    n = draw(st.integers(1, 4))
    start = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0]) + np.array(draw(st.lists(_axis, min_size=6, max_size=6))) * \
        np.array([1, 1, 0.5, 0.2, 0.2, 0.2])
    scale = np.array([2.0, 2.0, 1.0, 0.3, 0.3, 0.3])
    poses = [start]
    for _ in range(n):
        delta = np.array(draw(st.lists(_axis, min_size=6, max_size=6))) * scale
        # Some axes stay put, as in real paths; at least one moves.
        keep = np.array(draw(st.lists(st.booleans(), min_size=6, max_size=6)))
        delta = np.where(keep, 0.0, delta)
        if np.abs(delta).max() < 1e-3:
            delta[0] = 0.5
        poses.append(poses[-1] + delta)
    vmax = draw(st.floats(0.2, 1.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    amax = draw(st.floats(0.2, 1.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    jmax = draw(st.floats(1.0, 4.0)) * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    dwells = draw(st.lists(st.sampled_from([0.0, 0.0, 0.3]), min_size=n, max_size=n))
    wps = tuple(Waypoint(pose=tuple(p), dwell_s=d) for p, d in zip(poses[1:], dwells))
    return TrajectorySpec(name="h", generator=generator, rate_hz=draw(st.sampled_from([50.0, 100.0, 200.0])),
                          start=tuple(start), waypoints=wps,
                          limits=Limits(velocity=tuple(vmax), acceleration=tuple(amax), jerk=tuple(jmax)),
                          stop_at_waypoints=draw(st.booleans()), source="h.yaml")


@pytest.mark.parametrize("generator", GENERATORS)
def test_random_waypoints(generator):
    @settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(specs(generator))
    def check(spec):
        assert_trajectory_ok(spec, generate(spec))

    check()
