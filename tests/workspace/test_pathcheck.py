"""`cdpm plan --workspace`: the path check against a workspace's boundary."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.workspace.pathcheck import near_boundary

ROOT = Path(__file__).resolve().parents[2]
COGIRO = str(ROOT / "robots" / "cogiro_sim.yaml")


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_near_boundary_on_a_synthetic_mask():
    summary = {"grid": {"origin_m": [0.0, 0.0, 0.0], "step_m": 0.5, "shape": [9, 9, 9]}}
    ok = np.ones((9, 9, 9), dtype=bool)
    ok[4, 4, 4] = False                                  # the point (2, 2, 2) m is outside the workspace
    pts = np.array([[2.0, 2.0, 2.49], [2.0, 2.0, 2.51], [2.3, 2.3, 2.0], [2.4, 2.4, 2.0],
                    [0.3, 2.0, 2.0], [2.0, 3.8, 2.0], [0.6, 3.4, 0.6]])
    # distances to (2, 2, 2): 0.49, 0.51, 0.42, 0.57; then 0.3 m from the grid's edge x = 0, 0.2 m from y = 4,
    # and one clear of both
    assert near_boundary(summary, ok, pts).tolist() == [True, False, True, False, True, True, False]


def _path(tmp: Path, x_end: float) -> Path:
    doc = {"name": f"line{x_end:g}", "generator": "quintic", "rate": 10, "start": [0, 0, 2.0, 0, 0, 0],
           "waypoints": [{"pose": [x_end, 0.0, 2.0, 0, 0, 0], "duration": 4.0}]}
    p = tmp / f"line{x_end:g}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.fixture(scope="module")
def ws(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wsp") / "ws"
    res = invoke("workspace", COGIRO, "--step", "0.8", "--workers", "1", "-o", out)
    assert res.exit_code == 0, res.output
    return out


def test_plan_clear_of_the_boundary_has_no_warning(ws, tmp_path):
    res = invoke("plan", COGIRO, _path(tmp_path, 2.0), "--workspace", ws, "-o", tmp_path / "p")
    assert res.exit_code == 0, res.output + res.stderr
    assert "warning" not in res.stderr
    check = json.loads((tmp_path / "p" / "plan.json").read_text())["workspace_check"]
    assert check["near_boundary"] is False and check["samples_near"] == 0


def test_plan_near_the_boundary_warns_once(ws, tmp_path):
    res = invoke("plan", COGIRO, _path(tmp_path, 6.6), "--workspace", ws, "-o", tmp_path / "p")
    assert res.exit_code == 0, res.output + res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("warning")]
    assert len(lines) == 1 and "within one grid step" in lines[0]
    check = json.loads((tmp_path / "p" / "plan.json").read_text())["workspace_check"]
    assert check["near_boundary"] is True and 0 < check["samples_near"] < check["samples"]
    assert check["first_position_m"][0] > 5.0


def test_workspace_of_another_robot_is_refused(ws, tmp_path):
    res = invoke("plan", ROOT / "robots" / "ipanema_sim.yaml", _path(tmp_path, 2.0), "--workspace", ws, "-o",
                 tmp_path / "p")
    assert res.exit_code == 2
    assert "another robot" in res.stderr and "Traceback" not in res.stderr + res.output
    assert not (tmp_path / "p").exists()


def test_not_a_workspace_folder_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    res = invoke("plan", COGIRO, _path(tmp_path, 2.0), "--workspace", tmp_path / "empty", "-o", tmp_path / "p")
    assert res.exit_code == 2 and "not a workspace folder" in res.stderr
