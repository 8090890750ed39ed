"""Errors carry structure (issue 11 item 5): the CdpmError behind each `error:` line holds its `where` (file, key,
line, column, sample, ...), and cli/main.py is the one place that turns it into the line. Asserts on the fields,
not on regexes over the message."""
from __future__ import annotations

import pytest
import yaml

from cdpm_plan.cli.main import format_error, format_problem
from cdpm_plan.errors import InfeasiblePlanError, InputError, Problem, ValidationError, located

from helpers import HOP, PROTO
from helpers.cli import error_where, invoke, one_error


def test_yaml_syntax_error_has_file_line_and_column(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nplatform: [1, 2\n")
    err, where = error_where("validate", f)
    assert where["file"] == str(f) and where["line"] >= 2 and where["column"] >= 1
    assert err.exit_code == 2


def test_robot_problem_has_file_and_key(tmp_path):
    doc = yaml.safe_load(PROTO.read_text())
    doc["platform"]["mass"] = -1
    doc["cables"][2]["anchor"] = [0, 0]
    f = tmp_path / "robot.yaml"
    f.write_text(yaml.safe_dump(doc))
    err, where = error_where("validate", f)
    keys = [p.where.get("key") for p in err.details]
    assert where == {"file": str(f), "key": "platform.mass"}
    assert keys == ["platform.mass", "cables[2].anchor"]
    assert all(p.where["file"] == str(f) for p in err.details)


def test_a_plan_option_names_its_parameter_and_the_cli_shows_its_flag(tmp_path):
    err, where = error_where("plan", PROTO, HOP, "--rate", "nan", "-o", tmp_path / "o")
    assert where == {"key": "rate_hz"} and "rate_hz" in err.message and "--rate" not in err.message
    one_error(invoke("plan", PROTO, HOP, "--rate", "nan", "-o", tmp_path / "o"), "--rate nan")


def test_a_pose_outside_the_frame_names_the_waypoint(tmp_path):
    doc = yaml.safe_load(HOP.read_text())
    doc["waypoints"][0]["pose"][2] = -0.5                      # below the floor at z = 0
    f = tmp_path / "low.yaml"
    f.write_text(yaml.safe_dump(doc))
    err, where = error_where("plan", PROTO, f, "-o", tmp_path / "o")
    assert where == {"file": str(f), "key": "waypoints[0].pose"}
    assert not (tmp_path / "o").exists()


def test_a_failed_batch_row_has_file_and_line(tmp_path):
    f = tmp_path / "cases.csv"
    f.write_text("span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N\n3,-2,0.067,2e9,2e-6,,200\n\n3,-2,0.067,2e9,2e-6,,0\n")
    err, where = error_where("cable", "--cases", f, "-o", tmp_path / "r.csv")
    assert isinstance(err, InfeasiblePlanError) and where == {"file": str(f), "line": 4}


def test_format_adds_what_the_message_does_not_say():
    assert format_problem("must be positive", {"file": "r.yaml", "key": "platform.mass"}) == \
        "r.yaml: platform.mass must be positive"
    assert format_problem("r.yaml: platform.mass must be positive", {"file": "r.yaml", "key": "platform.mass"}) == \
        "r.yaml: platform.mass must be positive"
    assert format_problem("bad tab", {"file": "p.yaml", "line": 3, "column": 7}) == "p.yaml:3:7: bad tab"
    line = format_problem("no feasible tensions", {"sample": 12, "t_s": 0.125, "cables": ["c1", "c4"]})
    assert line == "no feasible tensions (sample 12; t = 0.125 s; cables c1, c4)"
    assert format_problem("rate_hz 0 Hz must be positive", {"key": "rate_hz"}, {"rate_hz": "--rate"}) == \
        "--rate 0 Hz must be positive"
    # a parameter name inside a longer word or a key path is left alone
    assert format_problem("max_rate_hz and rate_hz_x", {"key": "rate_hz"}, {"rate_hz": "--rate"}) == \
        "max_rate_hz and rate_hz_x"


def test_located_fills_in_without_overriding():
    with pytest.raises(InputError) as e:
        with located(file="a.yaml", key="rate"):
            raise InputError("too many samples", key="waypoints")
    assert e.value.where == {"key": "waypoints", "file": "a.yaml"}
    assert format_error(e.value) == ["a.yaml: waypoints too many samples"]


def test_validation_error_keeps_one_where_per_problem():
    err = ValidationError([Problem("a.yaml: x is missing", {"file": "a.yaml", "key": "x"}), "b.yaml: broken"])
    assert err.problems == ["a.yaml: x is missing", "b.yaml: broken"]
    assert err.where == {"file": "a.yaml", "key": "x"} and err.details[1].where == {}
    assert InputError("m", path="p.csv").where == {"file": "p.csv"}     # the older spelling
