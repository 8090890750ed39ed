"""Verdicts with margins (issue 13 item 4): FEASIBLE, MARGINAL with reasons (tension margin, time at a limit,
stiffness, actuator near-violations), INFEASIBLE as exit 3; plan.json and the CLI summary."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from cdpm_plan.errors import InputError
from cdpm_plan.plan import plan
from cdpm_plan.result import PlanOptions
from cdpm_plan.verdict import (AT_LIMIT_N, FEASIBLE, MARGINAL, assess, default_min_margin_N, fixed,
                               stiffness_threshold_Npm)
from helpers import COGIRO, HOP, PROTO, ROBOTS, TRAJECTORIES, bundled_robot, bundled_trajectory
from helpers.cli import invoke, one_error

RATE_HZ = 50.0


@pytest.fixture(scope="module")
def hop_plan():
    return plan(bundled_robot("paper_prototype"), bundled_trajectory("prototype_hop"), PlanOptions(rate_hz=RATE_HZ))


@pytest.fixture(scope="module")
def ipanema_plan():
    return plan(bundled_robot("ipanema_sim"), bundled_trajectory("paper_sim"))


def _margins(p):
    low = np.minimum(p.tension_platform_N, p.tension_anchor_N) - p.robot.tension_min_N
    high = p.robot.tension_max_N - np.maximum(p.tension_platform_N, p.tension_anchor_N)
    return np.minimum(low, high)


def test_fixed_never_prints_a_negative_zero():
    assert fixed(-8.9e-15) == "0.00" and fixed(-0.004) == "0.00" and fixed(0.0) == "0.00"
    assert fixed(-0.006) == "-0.01" and fixed(12.345) == "12.35" and fixed(-1.5, 1) == "-1.5"


def test_a_plan_far_from_every_limit_is_feasible(hop_plan):
    v = assess(hop_plan)
    assert v["verdict"] == FEASIBLE and v["reasons"] == []
    m = _margins(hop_plan)
    k, i = np.unravel_index(np.argmin(m), m.shape)
    small = v["verdict_details"]["smallest_margin"]
    assert small["value_N"] == pytest.approx(m.min(), abs=1e-9) and small["cable"] == f"c{i + 1}"
    assert small["t_s"] == hop_plan.t_s[k] and small["value_N"] > default_min_margin_N(hop_plan.robot)[i]


def test_min_margin_above_the_smallest_margin_is_marginal(hop_plan):
    m = _margins(hop_plan)
    per_cable = m.min(axis=0)
    levels = np.unique(np.round(per_cable, 6))
    threshold = float(0.5 * (levels[0] + levels[1]))         # the cables of the lowest level are below it
    v = assess(hop_plan, min_margin_N=threshold)
    assert v["verdict"] == MARGINAL
    got = [r for r in v["reasons"] if r["kind"] == "tension_margin"]
    expected = sorted(f"c{j + 1}" for j in np.flatnonzero(per_cable < threshold))
    assert expected and sorted(r["cable"] for r in got) == expected
    for r in got:
        j = int(r["cable"][1:]) - 1
        assert r["value"] == pytest.approx(per_cable[j]) and r["t_s"] == hop_plan.t_s[np.argmin(m[:, j])]
    # the option reaches assess through PlanOptions, and a bad one is refused before planning
    assert assess(replace(hop_plan, options=replace(hop_plan.options, min_margin_N=threshold)))["verdict"] == MARGINAL
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(InputError) as err:
            plan(hop_plan.robot, hop_plan.trajectory, PlanOptions(rate_hz=RATE_HZ, min_margin_N=bad))
        assert err.value.where == {"key": "min_margin_N"}


def test_default_threshold_from_the_robot_limits():
    robot = bundled_robot("ipanema_sim")
    np.testing.assert_allclose(default_min_margin_N(robot), 0.01 * (1000.0 - 10.0))
    assert stiffness_threshold_Npm(robot) == pytest.approx(50.0 * 9.81 / 6.0)


def test_time_at_a_limit_makes_ipanema_marginal(ipanema_plan):
    p = ipanema_plan
    v = assess(p, min_margin_N=0.0)                 # no margin reason: the time at the limit alone
    assert v["verdict"] == MARGINAL
    frac = v["verdict_details"]["time_at_limit"]
    near = _margins(p) <= AT_LIMIT_N
    # on the uniform time base the time share is the share of samples (the two end samples count half)
    w = np.full(p.n_samples, 1.0)
    w[[0, -1]] = 0.5
    for j, name in enumerate(p.robot.cable_names):
        assert frac[name] == pytest.approx((w @ near[:, j]) / w.sum(), abs=1e-12)
    assert frac["c2"] == pytest.approx(0.395, abs=0.005)           # the figure of the issue
    c2 = [r for r in v["reasons"] if r["kind"] == "time_at_limit" and r["cable"] == "c2"]
    assert len(c2) == 1 and "39.5 % of the path" in c2[0]["message"]
    assert {r["kind"] for r in v["reasons"]} == {"time_at_limit"}


def test_low_stiffness_is_marginal(hop_plan):
    p = hop_plan
    limit = stiffness_threshold_Npm(p.robot)
    kmin = np.array(p.kmin_Npm)
    k = int(np.flatnonzero(np.isfinite(kmin))[3])
    kmin[k] = 0.5 * limit                       # one verified equilibrium softer than the pendulum stiffness
    v = assess(replace(p, kmin_Npm=kmin))
    assert v["verdict"] == MARGINAL and [r["kind"] for r in v["reasons"]] == ["stiffness"]
    r = v["reasons"][0]
    assert r["sample"] == k and r["t_s"] == p.t_s[k] and r["value"] == 0.5 * limit and r["cable"] is None
    # the stiffness the planner computed is reported, above the threshold on the hop
    s = assess(p)["verdict_details"]["stiffness"]
    assert s["kmin_Npm"] == pytest.approx(np.nanmin(p.kmin_Npm)) and s["kmin_Npm"] > limit


def test_actuator_near_violation_is_marginal(hop_plan):
    from cdpm_plan.actuators import plan_peaks

    peak = max((q for q in plan_peaks(hop_plan) if q.check == "speed"), key=lambda q: q.value)
    robot = hop_plan.robot
    i = robot.cable_names.index(peak.cable)
    cables = list(robot.cables)
    cables[i] = replace(cables[i], winch=replace(cables[i].winch, max_speed_mps=peak.value / 0.95))
    p = plan(replace(robot, cables=tuple(cables)), hop_plan.trajectory, hop_plan.options)
    v = assess(p)
    assert v["verdict"] == MARGINAL
    assert [(r["kind"], r["check"], r["cable"]) for r in v["reasons"]] == [("actuator", "speed", peak.cable)]
    assert "95.0 % of the winch's max_speed" in v["reasons"][0]["message"]


def test_cli_records_and_prints_the_verdict(tmp_path):
    out = tmp_path / "o"
    res = invoke("plan", ROBOTS / "ipanema_sim.yaml", TRAJECTORIES / "paper_sim.yaml", "--rate", 20, "-o", out)
    assert res.exit_code == 0, res.output
    assert "-0.00" not in res.output
    s = json.loads((out / "plan.json").read_text())
    assert s["verdict"] == MARGINAL and s["reasons"]
    assert all({"kind", "cable", "t_s", "sample", "message"} <= set(r) for r in s["reasons"])
    small = s["verdict_details"]["smallest_margin"]
    assert f"verdict: MARGINAL ({len(s['reasons'])} reasons)" in res.output
    assert f"smallest tension margin: {fixed(small['value_N'])} N to min, cable {small['cable']}, " \
           f"t = {small['t_s']:.6g} s" in res.output
    # the option: no margin threshold and the margin reasons are gone
    res = invoke("plan", ROBOTS / "ipanema_sim.yaml", TRAJECTORIES / "paper_sim.yaml", "--rate", 20, "-o",
                 tmp_path / "o2", "--min-margin", 0)
    s2 = json.loads((tmp_path / "o2" / "plan.json").read_text())
    assert s2["verdict"] == MARGINAL and {r["kind"] for r in s2["reasons"]} == {"time_at_limit"}
    assert set(s2["verdict_details"]["min_margin_N"].values()) == {0.0}


def test_cli_feasible_and_bad_option(tmp_path):
    res = invoke("plan", PROTO, HOP, "--rate", RATE_HZ, "-o", tmp_path / "o")
    assert res.exit_code == 0 and "verdict: FEASIBLE\n" in res.output
    assert json.loads((tmp_path / "o" / "plan.json").read_text())["reasons"] == []
    res = invoke("plan", COGIRO, HOP, "--min-margin", -2, "-o", tmp_path / "o2")
    one_error(res, "--min-margin -2 N", "must be a finite number >= 0", code=2)
    assert not (tmp_path / "o2").exists()


def test_low_natural_frequency_is_marginal(hop_plan):
    """f1 below min_frequency_hz (the option or the keyword) is a reason naming the sample and time of the lowest
    f1; without a threshold f1 is reported, not judged."""
    p = hop_plan
    f1 = p.f1_hz[np.isfinite(p.f1_hz)]
    k = int(np.nanargmin(p.f1_hz))
    plain = assess(p)
    assert plain["verdict"] == FEASIBLE
    assert plain["verdict_details"]["frequency"] == {"f1_hz": float(f1.min()), "sample": k, "t_s": float(p.t_s[k]),
                                                    "threshold_hz": None}
    above = 1.01 * float(f1.min())
    for v in (assess(p, min_frequency_hz=above), assess(replace(p, options=replace(p.options,
                                                                                    min_frequency_hz=above)))):
        assert v["verdict"] == MARGINAL and [r["kind"] for r in v["reasons"]] == ["frequency"]
        r = v["reasons"][0]
        assert (r["sample"], r["t_s"], r["value"], r["limit"], r["cable"]) == (k, p.t_s[k], f1.min(), above, None)
        assert f"f1 {f1.min():.4g} Hz" in r["message"] and f"below {above:g} Hz" in r["message"]
    assert assess(p, min_frequency_hz=0.99 * float(f1.min()))["verdict"] == FEASIBLE
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match="min_frequency_hz"):
            assess(p, min_frequency_hz=bad)


def test_cli_min_frequency(tmp_path):
    res = invoke("plan", PROTO, HOP, "--rate", RATE_HZ, "-o", tmp_path / "o", "--min-frequency", 1000)
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "o" / "plan.json").read_text())
    assert s["verdict"] == MARGINAL and [r["kind"] for r in s["reasons"]] == ["frequency"]
    assert s["verdict_details"]["frequency"]["threshold_hz"] == 1000.0
    assert "below 1000 Hz" in res.output
    res = invoke("plan", PROTO, HOP, "--min-frequency", 0, "-o", tmp_path / "o2")
    one_error(res, "--min-frequency 0 Hz", "must be a finite number > 0", code=2)
    assert not (tmp_path / "o2").exists()


def test_one_tension_margin_definition(ipanema_plan):
    """plan.json's tension_margin_N, the verdict and the report use verdict.tension_margins: both cable ends. On
    ipanema_sim the lower cables are anchored below the platform, so their smaller tension is at the anchor."""
    from cdpm_plan.io.summary import plan_summary
    from cdpm_plan.report.analysis import tension_margins as report_margins
    from cdpm_plan.verdict import tension_margins

    p = ipanema_plan
    assert (p.tension_anchor_N < p.tension_platform_N).any()      # the anchor end matters for some cable
    lo, hi = tension_margins(p)
    np.testing.assert_array_equal(np.minimum(lo, hi), _margins(p))
    s = plan_summary(p)
    assert s["tension_margin_N"]["to_min"] == lo.min() and s["tension_margin_N"]["to_max"] == hi.min()
    # the platform end alone would give another number here
    assert (p.tension_platform_N - p.robot.tension_min_N).min() != lo.min()
    m = report_margins(p)
    np.testing.assert_array_equal(m.to_min_N, lo)
    np.testing.assert_array_equal(m.to_max_N, hi)
