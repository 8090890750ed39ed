"""Setpoints and the safety pre-checks: each limit fails at the right cable and sample, with an InputError."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cdpm_plan.errors import InputError
from cdpm_plan.rig.checks import check_setpoints
from cdpm_plan.rig.setpoints import Setpoints, setpoints_from_lengths


def test_counts_per_metre_of_the_prototype(robot, plan_1s):
    """Counts from the YAML numbers: 131072 counts/rev x gear 10 / (2 pi 0.05 m)."""
    cpm = 131072 * 10.0 / (2 * np.pi * 0.05)
    np.testing.assert_array_equal(plan_1s.counts, np.rint(plan_1s.length_m * cpm).astype(np.int64))
    assert not plan_1s.counts.flags.writeable


def test_synthetic_plan_passes_and_is_smooth(robot, plan_1s):
    check_setpoints(robot, plan_1s)
    # starts and ends at rest (the min-jerk profile), lengths are the chords to the platform at (0, 0, 1.5) at t = 0
    p0 = np.array([0.0, 0.0, 1.5]) + robot.attach_platform_m
    np.testing.assert_allclose(plan_1s.length_m[0], np.linalg.norm(robot.anchor_world_m - p0, axis=1))
    v = np.diff(plan_1s.length_m, axis=0) * plan_1s.rate_hz
    assert np.abs(v[0]).max() < 1e-3 and np.abs(v[-1]).max() < 1e-3


def edited(sp: Setpoints, **arrays) -> Setpoints:
    return dataclasses.replace(sp, **arrays)


def test_robot_hash_must_match(robot, plan_1s):
    with pytest.raises(InputError, match="sha256"):
        check_setpoints(robot, edited(plan_1s, robot_sha256="0" * 64))


def test_tension_limit_names_cable_and_sample(robot, plan_1s):
    t = plan_1s.tension_N.copy()
    t[37, 5] = robot.tension_max_N[5] + 1
    with pytest.raises(InputError, match=r"cable c6: planned tension 1501 N at sample 37 \(t = 0.37 s\)"):
        check_setpoints(robot, edited(plan_1s, tension_N=t))
    t = plan_1s.tension_N.copy()
    t[3, 0] = 9.0
    with pytest.raises(InputError, match="cable c1.*sample 3.*outside"):
        check_setpoints(robot, edited(plan_1s, tension_N=t))


def lengths_plan(robot, plan, length):
    return setpoints_from_lengths(robot, plan.t_s, length, plan.tension_N, plan.rate_hz)


def test_speed_limit(robot, static_1s):
    length = static_1s.length_m.copy()
    length[50:, 2] += 0.011          # 11 mm in 10 ms: 1.1 m/s > 1.0 m/s
    with pytest.raises(InputError, match=r"cable c3: speed 1.1 m/s from sample 49 to 50.*max_speed 1 m/s"):
        check_setpoints(robot, lengths_plan(robot, static_1s, length))


def test_acceleration_limit_and_rest_at_both_ends(robot, static_1s):
    length = static_1s.length_m.copy()
    length[50:, 4] += 0.001 * np.arange(length.shape[0] - 50)      # 0.1 m/s from rest within one sample: 10 m/s^2
    with pytest.raises(InputError, match=r"cable c5: acceleration 10 m/s\^2 at sample 50"):
        check_setpoints(robot, lengths_plan(robot, static_1s, length))
    ok = static_1s.length_m.copy()
    ok[50:, 4] += 0.00004 * np.arange(length.shape[0] - 50) ** 2 / 2    # 0.4 m/s^2 from rest to 0.198 m/s ...
    with pytest.raises(InputError, match=r"cable c5: acceleration 19.8 m/s\^2 at sample 100.*at rest"):
        check_setpoints(robot, lengths_plan(robot, static_1s, ok))    # ... and stops within one sample


def test_counts_must_agree_with_lengths(robot, plan_1s):
    counts = plan_1s.counts.copy()
    counts[10, 7] += 5
    with pytest.raises(InputError, match="cable c8: .* counts at sample 10 disagree"):
        check_setpoints(robot, edited(plan_1s, counts=counts))


def test_wiring(robot, plan_1s):
    cables = list(robot.cables)
    cables[1] = dataclasses.replace(cables[1], winch=dataclasses.replace(cables[1].winch, axis=0))
    with pytest.raises(InputError, match="axis 0 of plc1 is invalid or already used by cable c1"):
        check_setpoints(dataclasses.replace(robot, cables=tuple(cables)), plan_1s)
    cables = list(robot.cables)
    cables[2] = dataclasses.replace(cables[2], winch=dataclasses.replace(cables[2].winch, plc="plc9"))
    with pytest.raises(InputError, match=r"cables\[2\].winch.plc = 'plc9'"):
        check_setpoints(dataclasses.replace(robot, cables=tuple(cables)), plan_1s)


@pytest.mark.parametrize("change, message", [
    (dict(t_s=np.r_[np.arange(50) / 100, 0.5005 + np.arange(51) / 100]), "t_s step at sample 50"),
    (dict(rate_hz=0.0), "rate_hz"),
    (dict(length_m=np.zeros((101, 7))), r"length_m has shape \(101, 7\)"),
    (dict(tension_N=np.full((101, 8), np.nan)), "tension_N is not finite at sample 0"),
])
def test_setpoints_validate_themselves(plan_1s, change, message):
    with pytest.raises(InputError, match=message):
        dataclasses.replace(plan_1s, **change)
