"""The truth-simulator load cells: sensitivities against finite differences, readings against simulate_equilibrium
run directly, and the emulated rig reporting them over S7 on a static hold."""
from __future__ import annotations


import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.rig.clock import SteppedClock
from cdpm_plan.rig import SimOptions, execute, read_execution_log
from cdpm_plan.rig.loadcell import TruthLoadCell, equilibrium_sensitivity
from cdpm_plan.rig.setpoints import setpoints_from_lengths
from cdpm_plan.statics.simulate import simulate_equilibrium

from helpers import ROOT


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    """A short planned hop of the prototype (exact model), through `cdpm plan`."""
    d = tmp_path_factory.mktemp("plan")
    doc = {"name": "hop", "generator": "quintic", "rate": 100, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.03, -0.02, 1.52, 0, 0, 0], "dwell": 0.2}, {"pose": [0, 0, 1.5, 0, 0, 0]}]}
    (d / "hop.yaml").write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(cli, ["plan", str(ROOT / "robots" / "paper_prototype.yaml"), str(d / "hop.yaml"),
                                   "-o", str(d / "out")], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return read_plan_mcap(d / "out" / "plan.mcap")


def direct_anchor_tension(robot, length, start_pose):
    """Anchor tensions |(Tx, Tz + w L)| of the equilibrium found by simulate_equilibrium from ``start_pose``."""
    res = simulate_equilibrium(robot, length[None], start_pose[None])
    assert res.converged[0]
    w = robot.weight_per_length_Npm
    return np.sqrt(res.tx_N[0] ** 2 + (res.tz_N[0] + w * length) ** 2), res


def test_sensitivity_matches_finite_differences(plan):
    robot, k = plan.robot, plan.n_samples // 3        # a sample in motion, off the symmetric home pose
    length, pose = plan.length_m[k], plan.pose[k]
    _, eq = direct_anchor_tension(robot, length, pose)
    dp, dtx, dtz, dta = equilibrium_sensitivity(robot, eq.poses, eq.tx_N, eq.tz_N, length[None])
    h = 1e-6
    for i in range(robot.n_cables):
        e = np.zeros(robot.n_cables)
        e[i] = h
        tp, rp = direct_anchor_tension(robot, length + e, pose)
        tm, rm = direct_anchor_tension(robot, length - e, pose)
        np.testing.assert_allclose(dta[0, :, i], (tp - tm) / (2 * h), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(dtx[0, :, i], (rp.tx_N[0] - rm.tx_N[0]) / (2 * h), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(dtz[0, :, i], (rp.tz_N[0] - rm.tz_N[0]) / (2 * h), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(dp[0, :, i], (rp.poses[0] - rm.poses[0]) / (2 * h), rtol=1e-5, atol=1e-7)


def test_static_hold_reads_the_planned_anchor_tensions_within_noise(plan):
    lc = TruthLoadCell(plan.robot, plan.pose, plan.length_m, noise_N=0.5, seed=3)
    reads = np.array([lc(plan.length_m[0]) for _ in range(400)])
    assert lc.solves == 1                                   # unchanged lengths: no new Newton solve
    # the planner's anchor tensions (tension distribution + inverse kinematics) are what the simulator finds
    np.testing.assert_allclose(reads.mean(axis=0), plan.tension_anchor_N[0], atol=4 * 0.5 / np.sqrt(400))
    assert np.all(np.abs(reads.std(axis=0) - 0.5) < 0.1)


def test_paying_out_one_cable_lowers_its_tension_as_the_simulator_says(plan):
    robot = plan.robot
    lc = TruthLoadCell(robot, plan.pose, plan.length_m, noise_N=0.0)
    lc(plan.length_m[0])
    for i in (0, 5):
        length = plan.length_m[0].copy()
        length[i] += 0.01
        direct, _ = direct_anchor_tension(robot, length, plan.pose[0])
        got = lc(length)
        np.testing.assert_allclose(got, direct, atol=1e-6)
        assert got[i] < plan.tension_anchor_N[0, i] - 5.0   # 1 cm of slack on a redundant robot: a clear drop


@pytest.mark.parametrize("step_m", [1e-3, 2e-3])
def test_between_solves_the_expansion_tracks_the_simulator(plan, step_m):
    robot = plan.robot
    lc = TruthLoadCell(robot, plan.pose, plan.length_m, noise_N=0.0, resolve_m=2.1e-3, min_interval_s=0.0)
    lc(plan.length_m[0])
    dl = step_m * np.random.default_rng(7).uniform(-1, 1, robot.n_cables)
    got = lc(plan.length_m[0] + dl)
    assert lc.solves == 1
    direct, _ = direct_anchor_tension(robot, plan.length_m[0] + dl, plan.pose[0])
    # second order in the change: ~0.01 N per mm^2 on this robot, far below the 0.5 N noise
    assert np.abs(got - direct).max() < 0.02 * (step_m / 1e-3) ** 2


def test_following_the_plan_reproduces_its_tensions(plan):
    lc = TruthLoadCell(plan.robot, plan.pose, plan.length_m, noise_N=0.0, min_interval_s=0.0)
    got = np.array([lc(L) for L in plan.length_m])
    assert 1 < lc.solves < plan.n_samples // 2
    np.testing.assert_allclose(got, plan.tension_anchor_N, atol=0.05)


def hold(plan, offset_m: np.ndarray, seconds: float = 0.6):
    n = int(seconds * 100) + 1
    length = np.repeat(plan.length_m[:1] + offset_m, n, axis=0)
    tension = np.repeat(plan.tension_anchor_N[:1], n, axis=0)
    return setpoints_from_lengths(plan.robot, np.arange(n) / 100.0, length, tension, 100.0)


@pytest.mark.parametrize("offset_cable", [None, 2])
def test_emulated_rig_reports_the_truth_tensions(plan, offset_cable, tmp_path, fast):
    robot = plan.robot
    offset = np.zeros(robot.n_cables)
    if offset_cable is not None:
        offset[offset_cable] = 0.01
    sp = hold(plan, offset)
    lc = TruthLoadCell(robot, plan.pose, plan.length_m, noise_N=0.5, seed=1)
    execute(robot, sp, "sim", tmp_path / "execute.mcap", options=fast, clock=SteppedClock(),   # virtual time: every
            sim=SimOptions(loadcell=lc, processes=False))                          # reading a fresh load-cell call
    log = read_execution_log(tmp_path / "execute.mcap")
    assert log.complete and log.summary["outcome"] == "done"
    expected, _ = direct_anchor_tension(robot, plan.length_m[0] + offset, plan.pose[0])
    meas = log.tension_measured_N
    np.testing.assert_allclose(meas.mean(axis=0), expected, atol=4 * 0.5 / np.sqrt(meas.shape[0]) + 0.05)
    assert np.abs(meas - expected).max() < 6 * 0.5
    if offset_cable is None:
        np.testing.assert_allclose(expected, plan.tension_anchor_N[0], atol=1e-3)
    else:
        assert meas[:, offset_cable].mean() < plan.tension_anchor_N[0, offset_cable] - 5.0


def with_offsets(robot, offset_m):
    from dataclasses import replace

    return replace(robot, cables=tuple(replace(c, length_offset_m=float(o)) for c, o in zip(robot.cables, offset_m)))


def test_a_length_offset_is_added_to_the_commanded_lengths(plan, tmp_path, fast):
    """The axes hold commanded lengths L_cmd = L - length_offset; the load cells read the rig at L = L_cmd + offset
    (the plan's unstrained lengths, whatever the offsets): the planned tensions, not those of L_cmd."""
    offset = np.array([0.02, -0.015, 0.01, 0.0, -0.02, 0.012, 0.005, -0.008])
    robot = with_offsets(plan.robot, offset)
    lc = TruthLoadCell(robot, plan.pose, plan.length_m, noise_N=0.0)
    np.testing.assert_allclose(lc(plan.length_m[0] - offset), plan.tension_anchor_N[0], atol=1e-3)
    wrong, _ = direct_anchor_tension(plan.robot, plan.length_m[0] - offset, plan.pose[0])
    assert np.abs(wrong - plan.tension_anchor_N[0]).max() > 20.0       # what ignoring the offset would read
    n = 61
    sp = setpoints_from_lengths(robot, np.arange(n) / 100.0, np.repeat(plan.length_m[:1] - offset, n, axis=0),
                                np.repeat(plan.tension_anchor_N[:1], n, axis=0), 100.0)
    lc = TruthLoadCell(robot, plan.pose, plan.length_m, noise_N=0.5, seed=2)
    execute(robot, sp, "sim", tmp_path / "execute.mcap", options=fast, clock=SteppedClock(),
            sim=SimOptions(loadcell=lc, processes=False))
    meas = read_execution_log(tmp_path / "execute.mcap").tension_measured_N
    np.testing.assert_allclose(meas.mean(axis=0), plan.tension_anchor_N[0], atol=4 * 0.5 / np.sqrt(meas.shape[0]) + 0.05)
