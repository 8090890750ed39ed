"""The truth load cells of a robot with swivel pulleys: they read the tension at each pulley's exit point (the
planned Tanchor_N), and their sensitivities to the lengths match finite differences of the pulley simulator."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import bundled_robot

from cdpm_plan.cable.pulley import hanging_length
from cdpm_plan.description import trajectory_from_document
from cdpm_plan.plan import plan as make_plan
from cdpm_plan.result import PlanOptions
from cdpm_plan.rig.loadcell import TruthLoadCell, equilibrium_sensitivity
from cdpm_plan.statics.simulate import simulate_equilibrium


@pytest.fixture(scope="module")
def plan():
    doc = {"name": "hop", "generator": "quintic", "rate": 50, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.03, -0.02, 1.52, 0, 0, 0], "dwell": 0.2}, {"pose": [0, 0, 1.5, 0, 0, 0]}]}
    return make_plan(bundled_robot("paper_prototype_pulleys"), trajectory_from_document(doc, "hop.yaml"),
                     PlanOptions(cable_model="exact"))


def _exit_tension(robot, length, pose):
    res = simulate_equilibrium(robot, length[None], pose[None])
    assert res.converged[0]
    w = robot.weight_per_length_Npm
    lf = hanging_length(res.tx_N[0], res.tz_N[0], length, w, robot.stiffness_N, robot.pulley_radius_m,
                        robot.pulley_sign)
    return np.hypot(res.tx_N[0], res.tz_N[0] + w * lf), res


def test_sensitivity_with_pulleys_matches_finite_differences(plan):
    robot, k = plan.robot, plan.n_samples // 3
    length, pose = plan.length_m[k], plan.pose[k]
    _, eq = _exit_tension(robot, length, pose)
    dp, dtx, dtz, dta = equilibrium_sensitivity(robot, eq.poses, eq.tx_N, eq.tz_N, length[None])
    h = 1e-6
    for i in range(robot.n_cables):
        e = np.zeros(robot.n_cables)
        e[i] = h
        tp, rp = _exit_tension(robot, length + e, pose)
        tm, rm = _exit_tension(robot, length - e, pose)
        np.testing.assert_allclose(dta[0, :, i], (tp - tm) / (2 * h), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(dtx[0, :, i], (rp.tx_N[0] - rm.tx_N[0]) / (2 * h), rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(dp[0, :, i], (rp.poses[0] - rm.poses[0]) / (2 * h), rtol=1e-5, atol=1e-7)


def test_static_hold_reads_the_planned_exit_tensions(plan):
    lc = TruthLoadCell(plan.robot, plan.pose, plan.length_m, noise_N=0.5, seed=3)
    reads = np.array([lc(plan.length_m[0]) for _ in range(400)])
    np.testing.assert_allclose(reads.mean(axis=0), plan.tension_anchor_N[0], atol=4 * 0.5 / np.sqrt(400))
