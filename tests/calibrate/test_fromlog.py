"""`cdpm calibrate --log execute.mcap --tracker TRACKER.csv` end to end: a static-pose plan of the nominal prototype
executed on the emulated rig (virtual time) whose truth is another robot file (offsets, density, EA off), a tracker
made from the truth simulator with 0.05 mm noise, the measurements built from the log's dwells, the calibration;
and the rule that finds the dwells, and the bad inputs."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from cdpm_plan.calibrate import synthetic as S
from cdpm_plan.calibrate.fromlog import find_dwells, measurements_from_log, read_tracker
from cdpm_plan.calibrate.parameters import RigValues
from cdpm_plan.calibrate.sensitivity import equilibria
from cdpm_plan.description import load_robot
from cdpm_plan.errors import InputError
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.result import commanded_length
from cdpm_plan.rig.log import read_execution_log

from helpers import PROTO
from helpers.cli import invoke, one_error

# six static poses about home, reached by quintic moves; centroid tensions keep the lengths constant in a dwell
POSES = [[0.25, 0.30, 1.35], [-0.25, 0.35, 1.70], [-0.30, -0.30, 1.30], [0.30, -0.35, 1.75], [0.0, 0.5, 1.55],
         [0.05, -0.1, 1.2]]
DWELL_S = 1.2
TRACKER_HZ = 20.0
SIGMA_TRACKER_M = 5e-5


def truth_file(robot, truth: RigValues, path) -> None:
    """A robot file of the synthetic rig: the prototype's text with the truth's offsets, density and modulus."""
    doc = yaml.safe_load(open(PROTO))
    for i, c in enumerate(doc["cables"]):
        c["anchor"] = [float(v) for v in truth.anchor_m[i]]
        c["length_offset"] = float(truth.offset_m[i])
        c["linear_density"] = float(truth.rho_kgpm[i])
        c["youngs_modulus"] = float(truth.ea_N[i] / robot.cables[i].area_m2)
    path.write_text(yaml.safe_dump(doc))


@pytest.fixture(scope="module")
def executed(tmp_path_factory, proto):
    d = tmp_path_factory.mktemp("fromlog")
    truth = S.true_values(proto, S.Perturbation(anchor_m=0.0), seed=1)      # offsets up to 20 mm, rho +8 %, EA -15 %
    truth_file(proto, truth, d / "truth.yaml")
    doc = {"name": "dwells", "generator": "quintic", "rate": 50, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.8] * 3 + [0.1] * 3, "acceleration": [1.0] * 3 + [0.1] * 3},
           "waypoints": [{"pose": p + [0, 0, 0], "dwell": DWELL_S} for p in POSES]}
    (d / "dwells.yaml").write_text(yaml.safe_dump(doc))
    res = invoke("plan", PROTO, d / "dwells.yaml", "-o", d / "out", "--objective", "centroid")
    assert res.exit_code == 0, res.output
    res = invoke("execute", d / "out" / "plan.mcap", "--virtual-time", "--sim-truth", d / "truth.yaml",
                 "-o", d / "execute.mcap")
    assert res.exit_code == 0, res.output
    plan = read_plan_mcap(d / "out" / "plan.mcap")
    # the tracker, on the plan's time base: the truth rig's static equilibrium for the commanded lengths, + noise
    t = np.arange(0.0, plan.t_s[-1], 1.0 / TRACKER_HZ)
    lcmd = commanded_length(proto, plan.length_m)
    length = np.column_stack([np.interp(t, plan.t_s, lcmd[:, j]) for j in range(proto.n_cables)])
    start = np.column_stack([np.interp(t, plan.t_s, plan.pose[:, j]) for j in range(6)])
    eq = equilibria(proto, truth, length, start, derivatives=False)
    assert eq.converged.all()
    pos = eq.poses[:, :3] + np.random.default_rng(5).normal(0.0, SIGMA_TRACKER_M, (t.size, 3))
    rows = "".join(f"{a:.4f},{x:.9f},{y:.9f},{z:.9f}\n" for a, (x, y, z) in zip(t, pos))
    (d / "tracker.csv").write_text("t_s,x_m,y_m,z_m\n" + rows)
    return d, plan, truth


def test_one_row_per_dwell_with_the_encoders_load_cells_and_tracker(executed, proto):
    d, plan, truth = executed
    meas = measurements_from_log(proto, d / "execute.mcap", d / "tracker.csv")
    assert meas.n_poses == len(POSES)
    lcmd = commanded_length(proto, plan.length_m)
    eq = equilibria(proto, truth, lcmd[[int(np.argmin(np.linalg.norm(plan.pose[:, :3] - p, axis=1))) for p in POSES]],
                    np.array([p + [0, 0, 0] for p in POSES]), derivatives=False)
    for k, p in enumerate(POSES):
        s = int(np.argmin(np.linalg.norm(plan.pose[:, :3] - p, axis=1)))     # a sample of the k-th dwell
        np.testing.assert_allclose(meas.length_cmd_m[k], lcmd[s], atol=1e-6)   # encoders (0.24 um per count)
        # the tracker's ~12 rows of the dwell's second half, 0.05 mm noise each
        np.testing.assert_allclose(meas.position_m[k], eq.poses[k, :3], atol=4 * SIGMA_TRACKER_M / np.sqrt(10))
        # the emulated load cells read the truth rig (its offsets included), not the plan: 0.5 N noise, ~30 cycles
        np.testing.assert_allclose(meas.tension_N[k], eq.tension_anchor_N[k], atol=4 * 0.5 / np.sqrt(25) + 0.05)
        assert np.abs(meas.tension_N[k] - plan.tension_anchor_N[s]).max() > 10.0
    assert meas.lines[0] > 2 and all(b > a for a, b in zip(meas.lines, meas.lines[1:]))
    assert meas.name.startswith("execute.mcap sha256 ") and meas.name.endswith(" + tracker.csv")


def test_calibrate_from_the_log_brings_the_held_out_error_down(executed, tmp_path):
    d, _, truth = executed
    out = tmp_path / "cal.yaml"
    res = invoke("calibrate", PROTO, "--log", d / "execute.mcap", "--tracker", d / "tracker.csv", "-o", out,
                 "--fit", "offsets,density,modulus", "--holdout", "2")
    assert res.exit_code == 0, res.output
    assert f"{len(POSES)} dwells found in execute.mcap" in res.output
    line = next(ln for ln in res.output.splitlines() if ln.startswith("held-out poses"))
    before, after = (float(v) for v in line.split("max ")[1].split(" mm")[0].split(" -> "))
    assert before > 10.0 and after < 0.2
    text = out.read_text()
    assert "execute.mcap sha256 " in text and "+ tracker.csv sha256 " in text
    cal = RigValues.of(load_robot(out))
    assert np.abs(cal.offset_m - truth.offset_m).max() < 1e-3
    assert abs(cal.rho_kgpm[0] / truth.rho_kgpm[0] - 1) < 0.02 and abs(cal.ea_N[0] / truth.ea_N[0] - 1) < 0.02


def test_dwells_are_runs_of_slow_planned_lengths():
    t = np.repeat(np.arange(0.0, 6.0, 0.02), 2)             # two PC cycles per plan sample (dt = 0 between them)
    length = np.zeros((t.size, 2))
    move = (t >= 1.0) & (t < 2.0)
    length[:, 0] = np.where(t < 1.0, 0.0, np.where(move, 0.3 * (t - 1.0), 0.3))
    length[:, 1] = np.where(t >= 2.0, 2e-3 * np.exp(-(t - 2.0) / 0.5), 0.0)       # relaxing, as `smooth` does
    dwells = find_dwells(t, length, 0.9)
    assert len(dwells) == 2 and (dwells[0].t_start_s, dwells[0].t_end_s, dwells[1].t_end_s) == (0.0, 1.0, 5.98)
    # cable 2 creeps faster than 1 mm/s (4 mm/s at 2 s) until t = 2 + 0.5 ln 4 = 2.69 s (within two 20 ms steps:
    # a step of up to 1 um more is still)
    assert dwells[1].t_start_s == pytest.approx(2.0 + 0.5 * np.log(4e-3 / 1e-3), abs=0.041)
    assert dwells[1].t_settled_s == pytest.approx(0.5 * (dwells[1].t_start_s + 5.98), abs=0.021)
    assert find_dwells(t, length, 4.0) == []


def test_bad_logs_and_trackers(executed, tmp_path):
    d, _, _ = executed
    log, tracker = d / "execute.mcap", d / "tracker.csv"
    out = tmp_path / "o.yaml"
    one_error(invoke("calibrate", PROTO, "--log", log, "--tracker", tracker, "-o", out, "--min-dwell", "60"),
              str(log), "no dwell of at least 60 s")
    text = tracker.read_text().splitlines()
    cut = tmp_path / "cut.csv"          # the tracker stops before the last dwell's second half
    t_last = read_execution_log(log).t_s[-1].mean()
    keep = [ln for ln in text[1:] if float(ln.split(",")[0]) < t_last - 0.8 * DWELL_S]
    cut.write_text("\n".join([text[0]] + keep) + "\n")
    one_error(invoke("calibrate", PROTO, "--log", log, "--tracker", cut, "-o", out),
              str(cut), f"line {len(keep) + 1}", "column t_s", f"dwell {len(POSES)}", "no tracker row")
    bad = tmp_path / "bad.csv"
    fields = text[5].split(",")
    bad.write_text("\n".join(text[:5] + [",".join(fields[:2] + ["nan"] + fields[3:])] + text[6:]) + "\n")
    with pytest.raises(InputError) as info:
        read_tracker(bad)
    assert info.value.where == {"file": str(bad), "line": 6, "column": "y_m"}
    back = tmp_path / "back.csv"
    back.write_text("\n".join([text[0], text[3], text[2]]) + "\n")
    one_error(invoke("calibrate", PROTO, "--log", log, "--tracker", back, "-o", out), str(back), "line 3",
              "column t_s", "time goes back")
    for header, word in (("t_s,x_m,y_m", "missing column 'z_m'"), ("t_s,x_m,y_m,z_m,w_m", "unknown column 'w_m'"),
                         ("t_s,x_m,y_m,z_m,alpha_rad", "missing column 'beta_rad'")):
        f = tmp_path / "h.csv"
        f.write_text(header + "\n")
        one_error(invoke("calibrate", PROTO, "--log", log, "--tracker", f, "-o", out), str(f), "line 1", word)
    one_error(invoke("calibrate", PROTO, "--log", tracker, "--tracker", tracker, "-o", out), str(tracker),
              "not a cdpm execution log")
    one_error(invoke("calibrate", PROTO, "--log", log, "-o", out), "--tracker")
    one_error(invoke("calibrate", PROTO, tracker, "--log", log, "--tracker", tracker, "-o", out), "not both")
    one_error(invoke("execute", d / "out" / "plan.mcap", "--target", "plc", "--sim-truth", d / "truth.yaml"),
              "--sim-truth")
