"""Actuator checks (issue 13 item 5): cable speed and acceleration of the commanded length, drum turns, encoder
counts and strain, on robots made to violate each limit."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from cdpm_plan.actuators import (DINT_MAX, ELASTIC_STRAIN_LIMIT, NEAR_FRACTION, cable_rates, check_actuators,
                                 plan_peaks)
from cdpm_plan.errors import InfeasiblePlanError
from cdpm_plan.plan import plan
from cdpm_plan.result import PlanOptions, commanded_length
from helpers import HOP, PROTO, bundled_robot, bundled_trajectory
from helpers.cli import invoke, one_error

RATE_HZ = 50.0


@pytest.fixture(scope="module")
def hop_plan():
    return plan(bundled_robot("paper_prototype"), bundled_trajectory("prototype_hop"), PlanOptions(rate_hz=RATE_HZ))


def test_rates_match_closed_form_on_a_nonuniform_time_base():
    # L = a t^2 / 2 + v0 t: speed over [t_k, t_k+1] is exactly a (t_k + t_k+1) / 2 + v0, the interior second
    # difference exactly a, on any grid
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.01, 0.03, 200))
    a, v0 = 0.7, -0.2
    length = (0.5 * a * t**2 + v0 * t)[:, None] * np.array([1.0, -2.0])
    speed, accel = cable_rates(t, length)
    np.testing.assert_allclose(speed[:, 0], a * 0.5 * (t[1:] + t[:-1]) + v0, rtol=1e-9)
    np.testing.assert_allclose(accel[1:-1, 0], a, rtol=1e-6)
    np.testing.assert_allclose(accel[1:-1, 1], -2.0 * a, rtol=1e-6)
    # at rest before and after: the first acceleration is the first speed over the spacing
    h = t[1] - t[0]
    np.testing.assert_allclose(accel[0, 0], speed[0, 0] / h, rtol=1e-12)


def test_peaks_of_a_plan_against_an_independent_gradient(hop_plan):
    p = hop_plan
    lcmd = commanded_length(p.robot, p.length_m)
    v_ref = np.gradient(lcmd, p.t_s, axis=0)          # central differences: another estimate of dL/dt
    peaks = {(q.check, q.cable): q for q in plan_peaks(p)}
    for i, name in enumerate(p.robot.cable_names):
        speed = peaks[("speed", name)]
        assert speed.value == pytest.approx(np.abs(v_ref[:, i]).max(), rel=0.02)
        assert speed.limit == p.robot.cables[i].winch.max_speed_mps
        turns = peaks[("turns", name)]
        r = p.robot.cables[i].winch.drum_radius_m
        assert turns.value == pytest.approx(np.abs(lcmd[:, i]).max() / (2 * np.pi * r), rel=1e-12)
        assert turns.limit is None                      # the bundled robots give no max_turns
        strain = peaks[("strain", name)]
        ea = p.robot.cables[i].stiffness_N
        t_max = np.maximum(p.tension_anchor_N[:, i], p.tension_platform_N[:, i]).max()
        assert strain.value == pytest.approx(t_max / ea, rel=1e-12) and strain.limit == ELASTIC_STRAIN_LIMIT
        assert peaks[("counts", name)].value == np.abs(p.winch_counts[:, i]).max()


def _with_winch(robot, i, **changes):
    cables = list(robot.cables)
    cables[i] = replace(cables[i], winch=replace(cables[i].winch, **changes))
    return replace(robot, cables=tuple(cables))


def _with_cable(robot, i, **changes):
    cables = list(robot.cables)
    cables[i] = replace(cables[i], **changes)
    return replace(robot, cables=tuple(cables))


def _check(p, robot):
    return check_actuators(robot, p.t_s, commanded_length(robot, p.length_m), p.winch_counts,
                           np.maximum(p.tension_anchor_N, p.tension_platform_N))


@pytest.mark.parametrize("check, make", [
    ("speed", lambda r, limit: _with_winch(r, 2, max_speed_mps=limit)),
    ("acceleration", lambda r, limit: _with_winch(r, 2, max_acceleration_mps2=limit)),
    ("turns", lambda r, limit: _with_winch(r, 2, max_turns=limit)),
    ("strain", lambda r, limit: _with_cable(r, 2, max_strain=limit)),
])
def test_each_violated_limit_is_infeasible_and_a_near_one_marginal(hop_plan, check, make):
    p = hop_plan
    peak = {(q.check, q.cable): q for q in plan_peaks(p)}[(check, "c3")]
    with pytest.raises(InfeasiblePlanError) as err:
        _check(p, make(p.robot, 0.5 * peak.value))
    e = err.value
    assert e.exit_code == 3 and "\n" not in str(e)
    assert e.where == {"cable": "c3", "sample": peak.sample, "t_s": peak.t_s}
    assert f"{peak.value:.6g}" in str(e) and "exceeds" in str(e)
    # just within the limit: feasible, but a near-violation naming the cable
    near = _check(p, make(p.robot, 2.0 * peak.value / (1.0 + NEAR_FRACTION)))     # at 95 % of the limit
    assert [(q.check, q.cable) for q in near] == [(check, "c3")]
    assert _check(p, make(p.robot, peak.value / (0.99 * NEAR_FRACTION))) == []


def test_encoder_counts_beyond_32_bits(hop_plan):
    p = hop_plan
    robot = p.robot
    i = 4
    lcmd = commanded_length(robot, p.length_m)
    counts = p.winch_counts.copy()
    counts[:, i] = np.rint(lcmd[:, i] * (2.0 * DINT_MAX / np.abs(lcmd[:, i]).max()))   # twice the range
    with pytest.raises(InfeasiblePlanError) as err:
        check_actuators(robot, p.t_s, lcmd, counts, p.tension_anchor_N)
    assert err.value.where["cable"] == "c5" and "signed 32-bit" in str(err.value)
    assert err.value.where["sample"] == int(np.argmax(np.abs(counts[:, i])))


def test_plan_with_a_fine_encoder_is_infeasible():
    # 2^20 counts per motor revolution, gear 1000: about 3.3e9 counts per metre, past 2^31 within a metre
    robot = bundled_robot("paper_prototype")
    for i in range(robot.n_cables):
        robot = _with_winch(robot, i, counts_per_rev=2**20, gear_ratio=1000.0)
    with pytest.raises(InfeasiblePlanError) as err:
        plan(robot, bundled_trajectory("prototype_hop"), PlanOptions(rate_hz=RATE_HZ))
    assert "encoder counts" in str(err.value) and err.value.where["cable"] in robot.cable_names


def _robot_file(tmp_path, winch=None, cable=None):
    doc = yaml.safe_load(PROTO.read_text())
    doc["cables"][1]["winch"].update(winch or {})
    doc["cables"][1].update(cable or {})
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("winch, cable, words", [
    ({"max_speed": 0.05}, None, ("cable c2", "cable speed", "max_speed 0.05 m/s")),
    ({"max_acceleration": 0.05}, None, ("cable c2", "cable acceleration", "max_acceleration 0.05 m/s^2")),
    ({"max_turns": 2.0}, None, ("cable c2", "drum turns", "max_turns 2")),
    (None, {"max_strain": 1e-3}, ("cable c2", "strain T/EA", "linear-elastic limit 0.001")),
])
def test_cli_exit_3_one_line_nothing_written(tmp_path, winch, cable, words):
    robot = _robot_file(tmp_path, winch, cable)
    out = tmp_path / "o"
    res = invoke("plan", robot, HOP, "--rate", RATE_HZ, "-o", out)
    line = one_error(res, *words, "t = ", "sample ", code=3)
    assert "exceeds" in line
    assert not out.exists()


def test_robot_file_limits_are_validated(tmp_path):
    res = invoke("plan", _robot_file(tmp_path, {"max_turns": -1}), HOP, "-o", tmp_path / "o")
    one_error(res, "cables[1].winch.max_turns", "must be positive", code=2)
    res = invoke("plan", _robot_file(tmp_path, None, {"max_strain": 0}), HOP, "-o", tmp_path / "o")
    one_error(res, "cables[1].max_strain", "must be positive", code=2)
