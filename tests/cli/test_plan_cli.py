"""`cdpm plan`: options, outputs, consistency of the tables, balance recomputed from them, exit codes."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_robot
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.io.tables import read_table
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.wrench import required_wrench

from helpers import ROOT
from helpers.cli import invoke

COGIRO = str(ROOT / "robots" / "cogiro_sim.yaml")
PROTO = str(ROOT / "robots" / "paper_prototype.yaml")


@pytest.fixture
def short_path(tmp_path) -> str:
    doc = {"name": "short", "generator": "quintic", "rate": 20, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.5] * 3 + [0.2] * 3, "acceleration": [0.5] * 3 + [0.2] * 3},
           "waypoints": [{"pose": [1.0, 0.5, 1.8, 0.0, 0.0, 0.05], "dwell": 0.5},
                         {"pose": [0.0, 0.0, 1.5, 0, 0, 0]}]}
    p = tmp_path / "short.yaml"
    p.write_text(yaml.safe_dump(doc))
    return str(p)


def test_plan_writes_consistent_tables(tmp_path, short_path):
    out = tmp_path / "out"
    res = invoke("plan", COGIRO, short_path, "-o", str(out))
    assert res.exit_code == 0, res.output
    assert "positioning error" in res.output
    robot = load_robot(COGIRO)
    plat = read_table(out / "platform.csv")
    poses = np.column_stack([plat[k] for k in ("x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad")])
    tx = np.column_stack([read_table(out / f"cable_{c}.csv")["Tx_N"] for c in robot.cable_names])
    tz = np.column_stack([read_table(out / f"cable_{c}.csv")["Tz_N"] for c in robot.cable_names])
    for c in robot.cable_names:
        t = read_table(out / f"cable_{c}.csv")
        np.testing.assert_array_equal(t["t_s"], plat["t_s"])
        np.testing.assert_allclose(t["d_m"], t["L_m"] - t["D_m"], atol=3e-9)
        np.testing.assert_allclose(t["Tplat_N"], np.hypot(t["Tx_N"], t["Tz_N"]), atol=3e-6)
        assert np.all(t["Tx_N"] >= 0) and np.all(t["Tz_N"] > 0)      # all cables from above pull up
        assert np.all(t["Tanchor_N"] > t["Tplat_N"])                  # the anchor carries the weight
        assert np.all(t["Tplat_N"] >= robot.tension_min_N[0] - 1e-4)
        assert np.all(t["Tanchor_N"] <= robot.tension_max_N[0] + 1e-4)
    # the balance, recomputed from the written tables alone (6-digit rounding of the CSV)
    geo = cable_geometry(robot, poses)
    resid = cable_wrench(geo, tx, tz) - required_wrench(robot, poses)
    assert np.abs(resid).max() < 1e-3
    # chord recomputed from the geometry
    chord = np.column_stack([read_table(out / f"cable_{c}.csv")["D_m"] for c in robot.cable_names])
    np.testing.assert_allclose(chord, geo.chord_m, atol=2e-9)
    # verified samples: the exact model brings the error to numerical precision
    err = plat["err_mm"]
    assert np.isfinite(err).sum() == len(err)       # a short plan is verified everywhere
    assert np.nanmax(err) < 1e-6
    js = json.loads((out / "plan.json").read_text())
    assert js["model"] == "exact" and js["objective"] == "smooth" and js["samples"] == len(err)
    assert js["infeasible_samples"] == []
    back = read_plan_mcap(out / "plan.mcap")
    np.testing.assert_allclose(back.tx_N, tx, atol=1e-6)


@pytest.mark.parametrize("args", [
    ["--model", "paper"], ["--model", "parabolic"], ["--model", "straight"],
    ["--objective", "min-norm"], ["--objective", "centroid"], ["--dynamic"], ["--rate", "10"],
    ["--verify-every", "3"], ["--smooth-tau", "inf"], ["--smooth-tau", "2.0"],
])
def test_plan_options(tmp_path, short_path, args):
    out = tmp_path / "o"
    res = invoke("plan", COGIRO, short_path, "-o", str(out), *args)
    assert res.exit_code == 0, res.output
    js = json.loads((out / "plan.json").read_text())
    if "--model" in args:
        assert js["model"] == args[1]
        if args[1] != "exact":  # an approximate model leaves a real, measurable positioning error
            assert js["positioning_error_mm"]["max"] > 1e-3
    if "--objective" in args:
        assert js["objective"] == args[1]
    if "--dynamic" in args:
        assert js["wrench"] == "dynamic"
        assert js["positioning_error_mm"]["max"] < 1e-6
    if "--rate" in args:
        assert js["rate_hz"] == pytest.approx(10.0)
    if "--smooth-tau" in args:
        assert str(js["smooth_tau_s"]) == ("inf" if args[1] == "inf" else "2.0")
    if "--verify-every" in args:
        n = js["samples"]
        assert js["positioning_error_mm"]["verified_samples"] <= n // 3 + 4


def test_plan_refuses_to_overwrite_without_force(tmp_path, short_path):
    out = tmp_path / "o"
    assert invoke("plan", COGIRO, short_path, "-o", str(out)).exit_code == 0
    res = invoke("plan", COGIRO, short_path, "-o", str(out))
    assert res.exit_code == 2 and "already exists; use --force" in res.output
    assert invoke("plan", COGIRO, short_path, "-o", str(out), "--force").exit_code == 0


def test_plan_with_winches_writes_counts(tmp_path, short_path):
    out = tmp_path / "o"
    assert invoke("plan", PROTO, short_path, "-o", str(out)).exit_code == 0
    t = read_table(out / "cable_c1.csv")
    w = load_robot(PROTO).cables[0].winch
    np.testing.assert_allclose(t["winch_rad"], t["L_m"] / w.drum_radius_m, rtol=1e-9)
    np.testing.assert_allclose(t["winch_counts"], np.rint(t["L_m"] * w.counts_per_metre()), atol=1.0)


def test_infeasible_plan_exits_3_and_writes_nothing(tmp_path):
    doc = {"name": "too-far", "generator": "quintic", "rate": 10, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [7.4, 5.4, 1.5, 0, 0, 0], "duration": 10.0}]}
    p = tmp_path / "far.yaml"
    p.write_text(yaml.safe_dump(doc))
    out = tmp_path / "o"
    res = invoke("plan", COGIRO, str(p), "-o", str(out))
    assert res.exit_code == 3, res.output
    line = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert len(line) == 1 and "t = " in line[0] and "pose [" in line[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [p]


def test_invalid_files_exit_2(tmp_path, short_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nframe: 3\n")
    res = invoke("plan", str(bad), short_path, "-o", str(tmp_path / "o"))
    assert res.exit_code == 2 and "Traceback" not in res.output
    res = invoke("plan", COGIRO, short_path, "--rate", "-5", "-o", str(tmp_path / "o"))
    assert res.exit_code == 2 and "must be positive" in res.output


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError])
def test_interrupted_plan_leaves_nothing(tmp_path, short_path, monkeypatch, exc):
    import cdpm_plan.io.mcap_log as mcap_log

    def boom(*args, **kwargs):
        raise exc()

    monkeypatch.setattr(mcap_log, "write_plan_mcap", boom)   # after the tables are written into the temporary folder
    out = tmp_path / "o"
    res = CliRunner().invoke(cli, ["plan", COGIRO, short_path, "-o", str(out)])
    assert res.exit_code != 0
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.yaml"]


@pytest.mark.slow
def test_ctrl_c_leaves_no_result(tmp_path):
    """A real SIGINT to a running `cdpm plan` process: it stops, and neither the result nor a temporary folder stays."""
    import signal
    import subprocess
    import sys
    import time

    doc = {"name": "long", "generator": "quintic", "rate": 1000, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [2.0, 1.0, 1.5, 0, 0, 0], "duration": 60.0},
                         {"pose": [-2.0, -1.0, 1.8, 0, 0, 0], "duration": 60.0}]}
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(doc))
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan", "plan", COGIRO, str(path), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        # wait until the planner has started working (the import phase ends quickly), then interrupt it
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.yaml"]
