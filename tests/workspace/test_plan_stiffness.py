"""Stiffness along a plan: kmin_Npm and f1_hz at the verified samples against finite differences of the truth
simulator's restoring wrench and a hand-built mass matrix; plan.json's minimum; the report's figure and flag; the
robot file's platform.inertia."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml
from click.testing import CliRunner

from cdpm_plan.cable import catenary
from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_robot
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.wrench import euler_rate_matrix, required_wrench

ROOT = Path(__file__).resolve().parents[2]


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _robot_file(tmp: Path, inertia=None) -> Path:
    doc = yaml.safe_load((ROOT / "robots" / "cogiro_sim.yaml").read_text())
    if inertia is not None:
        doc["platform"]["inertia"] = inertia
    p = tmp / ("robot_inertia.yaml" if inertia is not None else "robot.yaml")
    p.write_text(yaml.safe_dump(doc))
    return p


def _path_file(tmp: Path) -> Path:
    doc = {"name": "hop", "generator": "quintic", "rate": 20, "start": [0, 0, 2.0, 0, 0, 0],
           "waypoints": [{"pose": [1.0, 0.5, 2.5, 0.05, 0.0, -0.03], "duration": 2.0}]}
    p = tmp / "hop.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def _read(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    rows = [[float(v) if v else np.nan for v in ln.split(",")] for ln in lines[1:]]
    data = np.array(rows)
    return {h: data[:, j] for j, h in enumerate(header)}


def _restoring(robot, pose, length):
    geo = cable_geometry(robot, pose[None, :])
    tx, tz = catenary.forces(geo.span_m, geo.dz_m, length[None, :], robot.weight_per_length_Npm[None, :],
                             robot.stiffness_N[None, :])
    w = (cable_wrench(geo, tx, tz) - required_wrench(robot, pose[None, :]))[0]
    return np.concatenate([w[:3], euler_rate_matrix(pose[3:6]).T @ w[3:]])


def _mass(robot, pose, inertia_c):
    """M in the pose coordinates from the platform's mass and its inertia about the centre (at P here)."""
    from cdpm_plan.conventions import rotation_matrix

    rot = rotation_matrix(pose[None, 3:6])[0]
    e = euler_rate_matrix(pose[3:6])
    m = np.zeros((6, 6))
    m[:3, :3] = robot.platform.mass_kg * np.eye(3)
    m[3:, 3:] = e.T @ (rot @ inertia_c @ rot.T) @ e
    return m


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("stiff")
    out = {}
    for name, inertia in (("box", None), ("given", [[40.0, 1.0, 0.0], [1.0, 30.0, 0.0], [0.0, 0.0, 60.0]])):
        robot_file = _robot_file(tmp, inertia)
        res = invoke("plan", robot_file, _path_file(tmp), "--verify-every", "10", "-o", tmp / name)
        assert res.exit_code == 0, res.output
        out[name] = (robot_file, tmp / name)
    return out


@pytest.mark.parametrize("case", ["box", "given"])
def test_kmin_and_f1_against_finite_differences(planned, case):
    robot_file, folder = planned[case]
    robot = load_robot(robot_file)
    plat = _read(folder / "platform.csv")
    lengths = np.column_stack([_read(folder / f"cable_{c}.csv")["L_m"] for c in robot.cable_names])
    verified = np.isfinite(plat["err_mm"])
    assert np.array_equal(np.isfinite(plat["f1_hz"]), verified)
    assert np.array_equal(np.isfinite(plat["kmin_Npm"]), verified)
    sx, sy, sz = robot.platform.size_m
    m = robot.platform.mass_kg
    box = np.diag([m * (sy ** 2 + sz ** 2) / 12, m * (sx ** 2 + sz ** 2) / 12, m * (sx ** 2 + sy ** 2) / 12])
    inertia = box if case == "box" else np.array([[40.0, 1.0, 0.0], [1.0, 30.0, 0.0], [0.0, 0.0, 60.0]])
    for k in np.flatnonzero(verified)[[0, -1]]:
        pose = np.array([plat[c][k] for c in ("xs_m", "ys_m", "zs_m", "alphas_rad", "betas_rad", "gammas_rad")])
        fd = np.empty((6, 6))
        for j in range(6):
            dp = np.zeros(6)
            dp[j] = 1e-6
            fd[:, j] = -(_restoring(robot, pose + dp, lengths[k]) - _restoring(robot, pose - dp, lengths[k])) / 2e-6
        fd = 0.5 * (fd + fd.T)
        lam = scipy.linalg.eigh(fd, _mass(robot, pose, inertia), eigvals_only=True)
        assert plat["f1_hz"][k] == pytest.approx(np.sqrt(lam[0]) / (2 * np.pi), rel=1e-5)
        assert plat["kmin_Npm"][k] == pytest.approx(np.linalg.eigvalsh(fd[:3, :3])[0], rel=1e-5)
    summary = json.loads((folder / "plan.json").read_text())["stiffness"]
    k = int(np.nanargmin(plat["f1_hz"]))
    assert summary["f1_hz"]["min"] == pytest.approx(plat["f1_hz"][k], rel=1e-8)
    assert summary["f1_hz"]["t_s"] == pytest.approx(plat["t_s"][k])
    assert summary["kmin_Npm"]["min"] == pytest.approx(np.nanmin(plat["kmin_Npm"]), rel=1e-8)
    assert "not modelled" in summary["note"]


def test_inertia_changes_the_frequencies(planned):
    a = _read(planned["box"][1] / "platform.csv")["f1_hz"]
    b = _read(planned["given"][1] / "platform.csv")["f1_hz"]
    ok = np.isfinite(a)
    assert np.all(np.abs(a[ok] - b[ok]) > 0.01 * a[ok])     # a heavy platform: its first mode rotates


def test_report_figure_and_flag(planned):
    folder = planned["box"][1]
    f1_min = json.loads((folder / "plan.json").read_text())["stiffness"]["f1_hz"]["min"]
    for threshold, word in ((f1_min * 1.01, "f1 below"), (f1_min * 0.99, "f1 above")):
        res = invoke("report", folder, "--min-frequency", threshold)
        assert res.exit_code == 0, res.output
        page = (folder / "report.html").read_text()
        assert word in page
        assert "own mass and vibration are not modelled" in page
        assert 'id="fig-stiffness"' in page


def test_bad_min_frequency(planned):
    res = invoke("report", planned["box"][1], "--min-frequency", "-1")
    assert res.exit_code == 2 and "min-frequency" in res.output


@pytest.mark.parametrize("inertia,words", [
    ([[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "symmetric"),
    ([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], "positive definite"),
    ([[1.0, 0.0], [0.0, 1.0]], "3 x 3"),
])
def test_validator_checks_the_inertia(tmp_path, inertia, words):
    robot_file = _robot_file(tmp_path, inertia)
    res = invoke("validate", robot_file)
    assert res.exit_code == 2
    assert "platform.inertia" in res.output and words in res.output
