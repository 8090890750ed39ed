"""D-optimal pose selection (calibrate/design.py): the greedy gain is the log-det increase computed directly, the
per-pose rows are the fit's Jacobian, and 30 chosen poses meet the issue's 1 mm goal with positions and load cells
only, where Table 2's poses and random ones do not (issue 17)."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.calibrate import calibrate
from cdpm_plan.calibrate import synthetic as S
from cdpm_plan.calibrate.design import candidate_poses, d_optimal, log_det_information, pose_jacobians
from cdpm_plan.calibrate.fit import holdout_rows
from cdpm_plan.calibrate.identify import standard_errors
from cdpm_plan.calibrate.parameters import GROUPS, ParameterSet, RigValues
from cdpm_plan.calibrate.residuals import Residuals, Sigmas
from cdpm_plan.errors import InputError


@pytest.fixture(scope="module")
def candidates(proto):
    """300 poses in the frame shrunk by 0.3 m, orientations up to 0.1 rad, every cable 40 N above tension_min, and
    their Jacobian rows."""
    cand = candidate_poses(proto, 300, seed=11)
    from cdpm_plan.statics import solve_statics
    from cdpm_plan.statics.wrench import required_wrench

    plan = solve_statics(proto, cand, required_wrench(proto, cand), "exact", "centroid")
    assert plan.tension_anchor_N.min() >= proto.tension_min_N.min() + 40.0
    return cand, pose_jacobians(proto, cand)


def test_pose_rows_are_those_of_the_fit_jacobian(proto, candidates):
    cand, jac = candidates
    poses = cand[:4]
    meas, _ = S.measure(proto, RigValues.of(proto), poses, sigma_pos_m=0.0, sigma_force_N=0.0)
    res = Residuals(proto, meas, ParameterSet(proto, GROUPS), Sigmas())
    res._start = (poses, None, None)          # start Newton at the poses (their orientations are not measured)
    _, j, _ = res.evaluate(np.zeros(jac.shape[-1]))
    np.testing.assert_allclose(jac[:4].reshape(-1, jac.shape[-1]), j, rtol=1e-6, atol=1e-6 * np.abs(j).max())
    assert jac.shape[1] == 3 + proto.n_cables
    assert pose_jacobians(proto, poses, orientation=True, load_cells=False).shape[1] == 6


def test_greedy_gain_is_the_log_det_increase(candidates):
    _, jac = candidates
    chosen = d_optimal(jac, 12)
    assert len(set(chosen.tolist())) == 12
    for m in range(9, 12):
        # the m-th pick maximises log det over every candidate added to the first m (checked without the lemma)
        base = jac[chosen[:m]].reshape(-1, jac.shape[-1])
        info = base.T @ base + 1e-6 * np.eye(jac.shape[-1])
        direct = np.array([np.linalg.slogdet(info + jac[c].T @ jac[c])[1] for c in range(jac.shape[0])])
        direct[chosen[:m]] = -np.inf
        assert int(np.argmax(direct)) == chosen[m]
    with pytest.raises(InputError):
        d_optimal(jac, 0)
    np.testing.assert_array_equal(d_optimal(jac, 3, start=(5, 7))[:2], [5, 7])


def test_thirty_d_optimal_poses_halve_the_anchor_and_offset_errors(proto, candidates):
    """Positions (0.05 mm) and load cells (1 N) only. Table 2 + home + 19 random poses: standard errors up to 2 mm
    (the 3.2 mm of docs/calibration.md); 30 D-optimal poses of 300 candidates: below 0.65 mm, as the fit of a noisy
    synthetic rig confirms (its standard errors, and its errors within 4 of them). Whether the largest of the 32
    errors is below 1 mm is then a matter of chance (about 2 sigma): benchmarks/calibration_goals.py counts it."""
    cand, jac = candidates
    base, _ = S.rig_poses(proto, 29, seed=2, angle_rad=0.1)
    base = base[np.setdiff1d(np.arange(40), holdout_rows(40, 10))]
    se_base = standard_errors(pose_jacobians(proto, base).reshape(-1, jac.shape[-1]))[:32] * 10.0   # mm
    chosen = d_optimal(jac, 30)
    se = standard_errors(jac[chosen].reshape(-1, jac.shape[-1]))[:32] * 10.0
    assert se_base.max() > 1.5 and se.max() < 0.65
    assert log_det_information(jac[chosen]) > log_det_information(jac[:30]) + 20.0       # random 30: far less
    truth = S.true_values(proto, seed=1)
    meas, _ = S.measure(proto, truth, cand[chosen], sigma_force_N=1.0, seed=3)
    cal = calibrate(proto, meas)
    assert cal.free.all()
    err = cal.value - cal.params.physical(cal.params.theta_of(truth))
    # as the design predicted at the nominal values; the fit's are at the rig's (15 mm, 20 mm, 8 %, 15 % away)
    np.testing.assert_allclose(cal.se[:32] * 1e3, se, rtol=0.25)
    assert np.all(np.abs(err) <= 4.0 * cal.se)
    assert np.abs(err[:32]).max() < 4.0 * se.max() * 1e-3 < 2.6e-3


def test_calibration_poses_writes_the_chosen_poses_as_a_trajectory_that_plans(proto, tmp_path):
    from cdpm_plan.calibrate.design import tour
    from cdpm_plan.description import load_trajectory

    from helpers import PROTO
    from helpers.cli import invoke, one_error

    out = tmp_path / "poses.yaml"
    res = invoke("calibration-poses", PROTO, "-n", "8", "--candidates", "60", "--dwell", "1.5", "-o", out)
    assert res.exit_code == 0, res.output
    assert "predicted largest standard errors: anchors" in res.output and f"wrote {out}" in res.output
    cand = candidate_poses(proto, 60, seed=11)
    chosen = d_optimal(pose_jacobians(proto, cand), 8)
    centre = 0.5 * (np.array(proto.frame_min_m) + np.array(proto.frame_max_m))
    expected = cand[chosen[tour(cand[chosen], centre)]]
    traj = load_trajectory(out)
    got = np.array([w.pose for w in traj.waypoints])
    np.testing.assert_allclose(got, expected, atol=5e-5)                  # written to 0.1 mm / 0.1 mrad
    assert all(w.dwell_s == 1.5 for w in traj.waypoints)
    steps = np.linalg.norm(np.diff(np.vstack([centre, got[:, :3]]), axis=0), axis=1)
    assert steps[0] == pytest.approx(np.linalg.norm(cand[chosen][:, :3] - centre, axis=1).min(), abs=1e-4)
    res = invoke("plan", PROTO, out, "-o", tmp_path / "plan", "--objective", "centroid")
    assert res.exit_code == 0 and "FEASIBLE" in res.output, res.output
    one_error(invoke("calibration-poses", PROTO, "-o", out), str(out), "exists")
    one_error(invoke("calibration-poses", PROTO, "-n", "70", "--candidates", "60", "-o", tmp_path / "x.yaml"),
              "more poses than --candidates")
    one_error(invoke("calibration-poses", PROTO, "--dwell", "0", "-o", tmp_path / "x.yaml"), "--dwell")
    one_error(invoke("calibration-poses", PROTO, "--margin", "1.6", "-o", tmp_path / "x.yaml"), "empty")
    one_error(invoke("calibration-poses", PROTO, "--tension-margin", "1000", "--candidates", "5", "-n", "2", "-o",
                     tmp_path / "x.yaml"), "fewer than 5 poses", code=3)
    assert not (tmp_path / "x.yaml").exists()
