"""Calibration on synthetic rigs: exact recovery without noise, the issue's accuracy goals with noise, statistical
consistency of the standard errors, identifiability, and the calibrated file's plans on the true rig."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.calibrate import Sigmas, calibrate
from cdpm_plan.calibrate import synthetic as S
from cdpm_plan.calibrate.parameters import RigValues
from cdpm_plan.calibrate.sensitivity import equilibria
from cdpm_plan.errors import InputError
from cdpm_plan.result import commanded_length
from cdpm_plan.statics import solve_statics
from cdpm_plan.statics.wrench import required_wrench

ALL = ("anchors", "offsets", "density", "modulus")


def truth_theta_error(cal, truth):
    """Fitted minus true physical value of every parameter (k,)."""
    return cal.value - cal.params.physical(cal.params.theta_of(truth))


def _split(cal):
    lengths = [j for j, p in enumerate(cal.params.params) if p.group in ("anchors", "offsets")]
    material = [j for j, p in enumerate(cal.params.params) if p.group in ("density", "modulus")]
    return np.array(lengths), np.array(material)


def test_noise_free_measurements_give_back_the_true_rig(proto):
    truth = S.true_values(proto, seed=4)
    poses, labels = S.rig_poses(proto, 19, seed=5, angle_rad=0.1)
    meas, _ = S.measure(proto, truth, poses, sigma_pos_m=0.0, sigma_rot_rad=0.0, sigma_force_N=0.0, labels=labels)
    cal = calibrate(proto, meas, ALL)
    assert cal.free.all()
    err = truth_theta_error(cal, truth)
    lengths, material = _split(cal)
    assert np.abs(err[lengths]).max() < 1e-6                            # m (inputs rounded to 1e-9 m, 1e-4 N)
    assert np.abs(err[material] / cal.nominal[material]).max() < 1e-5
    assert cal.after.stats()["position_mm"]["max"] < 1e-4


def test_noisy_rig_meets_the_goals(proto, rig):
    """Tracker 0.05 mm (and 0.1 mrad orientation), load cells 1 N, 30 fitted poses, 10 held out."""
    truth, meas, true_poses, planned = rig
    cal = calibrate(proto, meas, ALL, holdout=10)
    assert cal.fit_rows.size == 30 and cal.free.all()
    err = truth_theta_error(cal, truth)
    lengths, material = _split(cal)
    assert np.abs(err[lengths]).max() <= 1e-3                            # anchors and offsets within 1 mm
    assert np.abs(err[material] / cal.nominal[material]).max() <= 0.02  # density and EA within 2 %
    assert np.all(np.abs(err) <= 4.0 * cal.se)                           # the standard errors are honest
    assert 0.7 < cal.chi2_reduced < 1.3
    before, after = cal.holdout_before.stats()["position_mm"], cal.holdout_after.stats()["position_mm"]
    assert before["max"] > 10.0 and after["max"] <= 0.3
    # the nominal file's residuals are the rig's real error: |true - planned| at the held-out poses
    real = np.linalg.norm(true_poses[cal.holdout_rows, :3] - planned[cal.holdout_rows, :3], axis=1) * 1e3
    assert np.abs(cal.holdout_before.position_mm - real).max() < 0.3


def test_positions_and_load_cells_without_orientation(proto, rig):
    """The issue's instruments: a tracker measuring positions only and the load cells."""
    truth, meas, _, _ = rig
    no_rot = type(meas)(meas.labels, meas.position_m, None, meas.length_cmd_m, meas.tension_N, meas.lines)
    cal = calibrate(proto, no_rot, ALL, holdout=10)
    assert cal.free.all()
    err = truth_theta_error(cal, truth)
    assert np.all(np.abs(err) <= 4.0 * cal.se)
    _, material = _split(cal)
    assert np.abs(err[material] / cal.nominal[material]).max() <= 0.02
    assert cal.holdout_after.stats()["position_mm"]["max"] <= 0.3
    assert cal.holdout_after.stats()["angle_mrad"] is None


def test_positions_only(proto, rig):
    """No load cells, no orientation: weaker, but still a 20-fold better prediction of the held-out poses."""
    _, meas, _, _ = rig
    pos_only = type(meas)(meas.labels, meas.position_m, None, meas.length_cmd_m, None, meas.lines)
    cal = calibrate(proto, pos_only, ALL, holdout=10)
    assert np.all(cal.value[~cal.free] == cal.nominal[~cal.free])
    before, after = cal.holdout_before.stats()["position_mm"], cal.holdout_after.stats()["position_mm"]
    assert after["max"] < before["max"] / 20
    assert cal.holdout_after.stats()["tension_N"] is None


def test_calibrated_plans_put_the_true_rig_where_planned(proto, rig):
    """Plan new poses with the calibrated parameters, command L - offset on the true rig: sub-0.3 mm."""
    truth, meas, _, _ = rig
    cal = calibrate(proto, meas, ALL)
    poses = S.random_poses(proto, 8, seed=11)
    robot = cal.robot
    lengths = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid").length_m
    eq = equilibria(proto, truth, commanded_length(robot, lengths), poses, derivatives=False)
    assert eq.converged.all()
    assert np.linalg.norm(eq.poses[:, :3] - poses[:, :3], axis=1).max() * 1e3 <= 0.3
    nominal = solve_statics(proto, poses, required_wrench(proto, poses), "exact", "centroid").length_m
    eq0 = equilibria(proto, truth, commanded_length(proto, nominal), poses, derivatives=False)
    assert np.linalg.norm(eq0.poses[:, :3] - poses[:, :3], axis=1).max() * 1e3 > 10.0


def test_clustered_poses_hold_what_they_cannot_identify(proto):
    """12 poses within 1 cm of home, positions only: most anchors cannot be told from the length offsets; those
    are held at nominal and named, and every fitted parameter's standard error is within the bound."""
    truth = S.true_values(proto, seed=1)
    rng = np.random.default_rng(5)
    poses = np.zeros((12, 6))
    poses[:, :3] = np.array([0.0, 0.0, 1.5]) + rng.uniform(-0.01, 0.01, (12, 3))
    meas, _ = S.measure(proto, truth, poses, sigma_force_N=None)
    cal = calibrate(proto, meas, ("anchors", "offsets"))
    held = {name for name, _ in cal.ident.held}
    assert len(held) >= 20
    assert held == {n for n, f in zip(cal.params.names, cal.free) if not f}
    assert np.all(cal.value[~cal.free] == cal.nominal[~cal.free])
    scales = np.array([p.scale for p in cal.params.params])
    assert np.all(cal.se[cal.free] <= cal.max_relative_se * scales[cal.free] * 1.5)
    assert cal.ident.combinations and all(sv < 1 / cal.max_relative_se for sv, _ in cal.ident.combinations)
    # the fit with what is identifiable still explains the data
    assert cal.after.stats()["position_mm"]["rms"] < 0.15


def test_anchor_along_its_cable_and_offset_are_one_combination_at_one_place(proto):
    """At poses that hardly move, moving an anchor along its cable and lengthening the cable look alike: the
    weakest direction of (c1 anchor, c1 offset) alone is that combination (d = unit chord direction from B to A,
    dL = d.dA to first order for a taut cable: an anchor moved away needs a longer cable)."""
    from cdpm_plan.calibrate.parameters import ParameterSet
    from cdpm_plan.calibrate.residuals import Residuals

    truth = RigValues.of(proto)
    rng = np.random.default_rng(7)
    poses = np.zeros((10, 6))
    poses[:, :3] = np.array([0.0, 0.0, 1.5]) + rng.uniform(-0.002, 0.002, (10, 3))
    meas, _ = S.measure(proto, truth, poses, sigma_force_N=None)
    params = ParameterSet(proto, ("anchors", "offsets"))
    res = Residuals(proto, meas, params, Sigmas())
    _, jac, _ = res.evaluate(np.zeros(len(params)))
    cols = [params.names.index(n) for n in ("c1.anchor_x", "c1.anchor_y", "c1.anchor_z", "c1.length_offset")]
    _, s, vt = np.linalg.svd(jac[:, cols], full_matrices=False)
    weak = vt[-1] / np.linalg.norm(vt[-1, :3])
    chord = proto.anchor_world_m[0] - (np.array([0.0, 0.0, 1.5]) + proto.attach_platform_m[0])
    d = chord / np.linalg.norm(chord)
    assert abs(abs(weak[:3] @ d) - 1.0) < 0.02        # the anchor moves along the cable
    assert abs(weak[3] - weak[:3] @ d) < 0.05          # and the offset takes up the length
    assert s[-1] < 1e-2 * s[0]


def test_too_few_rows_and_bad_holdout_are_input_errors(proto, rig):
    _, meas, _, _ = rig
    few = meas.subset(np.arange(2))
    with pytest.raises(InputError, match="rows for the fit") as info:
        calibrate(proto, few, ALL)
    assert info.value.where["line"] == few.lines[-1]
    with pytest.raises(InputError, match="holdout"):
        calibrate(proto, meas, ALL, holdout=meas.n_poses)
    with pytest.raises(InputError, match="sigma_pos_m"):
        calibrate(proto, meas, ALL, sigmas=Sigmas(pos_m=0.0))


def test_rig_with_pulleys_meets_the_goals():
    """The prototype with 40 mm swivel pulleys: the truth simulator and the sensitivities with pulleys (radii not
    fitted), load cells reading the tension at the exit point."""
    from helpers import bundled_robot

    robot = bundled_robot("paper_prototype_pulleys")
    truth = S.true_values(robot, seed=1)
    poses, labels = S.rig_poses(robot, 29, seed=2, angle_rad=0.1)
    meas, _ = S.measure(robot, truth, poses, sigma_rot_rad=1e-4, labels=labels, seed=3)
    cal = calibrate(robot, meas, ALL, holdout=10)
    assert cal.free.all()
    err = truth_theta_error(cal, truth)
    lengths, material = _split(cal)
    assert np.abs(err[lengths]).max() <= 1e-3
    assert np.abs(err[material] / cal.nominal[material]).max() <= 0.02
    assert np.all(np.abs(err) <= 4.0 * cal.se)
    assert cal.holdout_before.stats()["position_mm"]["max"] > 10.0
    assert cal.holdout_after.stats()["position_mm"]["max"] <= 0.3
    assert cal.robot.has_pulleys
