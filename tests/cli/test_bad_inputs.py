"""Bad input paths of every command: one `error:` line naming the file or option, exit 2, never a traceback."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from helpers import HOP, PROTO, ROOT
from helpers.cli import invoke, one_error


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    """A plan folder of a 1 s move of the prototype at 20 Hz."""
    d = tmp_path_factory.mktemp("bad_inputs")
    doc = {"name": "tiny", "generator": "quintic", "rate": 20, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [0.02, 0.0, 1.5, 0, 0, 0], "duration": 1.0}]}
    (d / "tiny.yaml").write_text(yaml.safe_dump(doc))
    res = invoke("plan", PROTO, d / "tiny.yaml", "-o", d / "out")
    assert res.exit_code == 0, res.output
    return d / "out"


def test_plan_with_the_files_swapped(tmp_path):
    one_error(invoke("plan", HOP, PROTO, "-o", tmp_path / "o"), HOP, "trajectory file", "not a robot file")
    one_error(invoke("plan", PROTO, PROTO, "-o", tmp_path / "o"), PROTO, "robot file", "not a trajectory file")
    assert not (tmp_path / "o").exists()


def test_execute_with_a_trajectory_as_robot(planned):
    one_error(invoke("execute", planned / "plan.mcap", "--robot", HOP), HOP, "not a robot file")


def test_plan_into_a_folder_below_a_file(tmp_path):
    (tmp_path / "afile").write_text("x")
    target = tmp_path / "afile" / "sub"
    one_error(invoke("plan", PROTO, HOP, "-o", target), str(target), "cannot create the output folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.slow
def test_report_into_a_folder_below_a_file(planned, tmp_path):
    (tmp_path / "afile").write_text("x")
    target = tmp_path / "afile" / "r.html"
    one_error(invoke("report", planned, "-o", target), str(target), "cannot write the report")


@pytest.mark.parametrize("value, words", [("nan", ["--buffer-s nan", "not a finite"]),
                                          ("inf", ["--buffer-s inf", "not a finite"]),
                                          ("-1", ["--buffer-s -1", "below"]),
                                          ("0", ["--buffer-s 0", "below"]),
                                          ("1e9", ["--buffer-s 1e+09", "ring"])])
def test_execute_bad_buffer(planned, tmp_path, value, words):
    one_error(invoke("execute", planned / "plan.mcap", "--buffer-s", value, "-o", tmp_path / "l.mcap"), *words)
    assert not (tmp_path / "l.mcap").exists()


@pytest.mark.parametrize("rate, words", [("nan", ["--rate nan", "positive and finite"]),
                                         ("inf", ["--rate inf", "positive and finite"]),
                                         ("1e12", ["--rate = 1e+12 Hz", "samples, more than"]),
                                         ("1e300", ["--rate = 1e+300 Hz", "samples, more than"])])
def test_plan_bad_rate(tmp_path, rate, words):
    one_error(invoke("plan", PROTO, HOP, "--rate", rate, "-o", tmp_path / "o"), *words)
    assert not (tmp_path / "o").exists()


def test_ruckig_and_toppra_refuse_a_huge_rate(tmp_path):
    for name in ("paper_sim_ruckig.yaml", "paper_sim_toppra.yaml"):
        one_error(invoke("plan", ROOT / "robots" / "cogiro_sim.yaml", ROOT / "trajectories" / name,
                         "--rate", "1e12", "-o", tmp_path / "o"), "--rate = 1e+12 Hz", "samples, more than")


def test_cable_json_of_an_inextensible_cable_is_strict_json():
    """--E inf: EA_N is null in strict JSON (no Infinity), and L is the inextensible catenary's closed form."""
    import json
    import math

    res = invoke("cable", "--span", "10", "--dz", "-4", "--rho", "0.067", "--E", "inf", "--area", "2e-6",
                 "--tx", "200", "--json")
    assert res.exit_code == 0, res.output

    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    v = json.loads(res.output, parse_constant=refuse)
    assert v["EA_N"] is None
    w, h = 0.067 * 9.81, 200.0   # the default --gravity
    expected = math.hypot(4.0, 2 * h / w * math.sinh(w * 10.0 / (2 * h)))
    assert abs(v["L_m"] - expected) < 1e-9 * expected
    text = invoke("cable", "--span", "10", "--dz", "-4", "--rho", "0.067", "--E", "inf", "--area", "2e-6",
                  "--tx", "200")
    assert "EA_N       inf" in text.output


def test_empty_or_truncated_plan_mcap(planned, tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    one_error(invoke("execute", empty), str(empty), "not a readable MCAP file", "empty or truncated")
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "plan.mcap").write_bytes(b"")
    one_error(invoke("report", folder), "plan.mcap", "empty or truncated")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes((planned / "plan.mcap").read_bytes()[:300])
    one_error(invoke("execute", cut), str(cut), "not a readable MCAP file")
