"""Every class of bad input gives one line naming the file and the key, and `cdpm validate` exits 2."""
from __future__ import annotations

import copy

import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.errors import InputError

from helpers import ROOT

ROBOT = yaml.safe_load((ROOT / "robots" / "cogiro_sim.yaml").read_text())
TRAJ = yaml.safe_load((ROOT / "trajectories" / "paper_sim.yaml").read_text())


def _set(doc, path, value):
    """Set doc[path] where path is like 'cables.3.anchor'; value None deletes the key."""
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    node = doc
    for k in keys[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return doc


_DELETE = object()

ROBOT_CASES = [
    ("name", _DELETE, "name is missing"),
    ("platform.mass", "heavy", "platform.mass must be a number"),
    ("platform.mass", -5.0, "platform.mass = -5 kg must be positive"),
    ("cables.3.anchor", [1.0, 2.0], "cables[3].anchor must have 3 numbers, got 2"),
    ("cables.3.anchor", [1.0, float("nan"), 2.0], "cables[3].anchor[1] = nan is not finite"),
    ("cable.area", 0.0, "cable.area = 0 m^2 must be positive"),
    ("cable.youngs_modulus", -1.0, "cable.youngs_modulus = -1 Pa must be positive"),
    ("cable.tension_min", 2500.0, "cable.tension_min"),  # replaced below by the per-cable message
    ("cables.1.name", "c1", "cables[1].name = 'c1' is used twice"),
    ("frame.min", [8.0, -5.5, 0.0], "frame is inverted or flat along x"),
    ("platform.mas", 50.0, "platform.mas is not a known key (did you mean 'mass'?)"),
    ("cables.0.tension_mx", 5.0, "cables[0].tension_mx is not a known key (did you mean 'tension_max'?)"),
    ("cables", [], "cables is empty"),
    ("frame", "big", "frame must be a mapping"),
    ("gravity", 0, "gravity = 0 m/s^2 must be positive"),
    ("cables.2.length_offset", "long", "cables[2].length_offset must be a number"),
    ("cables.2.length_offset", float("inf"), "cables[2].length_offset = inf is not finite"),
]


@pytest.mark.parametrize("path, value, expect", ROBOT_CASES)
def test_bad_robot(tmp_path, path, value, expect):
    doc = _set(copy.deepcopy(ROBOT), path, value)
    f = tmp_path / "robot.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as info:
        load_robot(f)
    lines = info.value.problems
    if path == "cable.tension_min":
        expect = "cables[0].tension_min = 2500 N is not below tension_max = 1000 N"
    assert any(line == f"{f}: {expect}" or line.startswith(f"{f}: {expect}") for line in lines), lines
    assert all(line.startswith(f"{f}: ") and "\n" not in line for line in lines)


def test_too_few_cables_for_rigid_and_point(tmp_path):
    doc = copy.deepcopy(ROBOT)
    doc["cables"] = doc["cables"][:5]
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match=r"has 5 cables; a rigid platform \(6 DOF\) needs at least 6"):
        load_robot(f)
    doc["platform"] = {"type": "point", "mass": 10.0}
    doc["cables"] = doc["cables"][:2]
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError, match=r"has 2 cables; a point platform \(3 DOF\) needs at least 3"):
        load_robot(f)
    doc["cables"] = ROBOT["cables"][:3]
    f.write_text(yaml.safe_dump(doc))
    assert load_robot(f).dof == 3


def test_missing_cable_property_without_default(tmp_path):
    doc = copy.deepcopy(ROBOT)
    del doc["cable"]["area"]
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as info:
        load_robot(f)
    assert f"{f}: cables[0].area is missing (and no default in `cable:`)" in info.value.problems


def test_per_cable_override(tmp_path):
    doc = copy.deepcopy(ROBOT)
    doc["cables"][2]["tension_max"] = 500.0
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(doc))
    r = load_robot(f)
    assert r.tension_max_N[2] == 500.0 and r.tension_max_N[1] == 1000.0


def test_winch_refers_to_known_plc(root, tmp_path):
    doc = yaml.safe_load((root / "robots" / "paper_prototype.yaml").read_text())
    doc["cables"][0]["winch"]["plc"] = "plc9"
    doc["cables"][3]["winch"]["axis"] = 0
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as info:
        load_robot(f)
    assert f"{f}: cables[0].winch.plc = 'plc9' names no PLC in `plcs:`" in info.value.problems
    assert f"{f}: cables[3].winch.axis = 0 on PLC 'plc2' is used by another cable" in info.value.problems


def test_yaml_syntax_error_reports_line_and_column(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\ncables:\n  - name: [c1\n    anchor: 1\n")
    with pytest.raises(InputError, match=r"broken.yaml: YAML error at line \d+, column \d+"):
        load_robot(f)


def test_duplicate_yaml_key_is_an_error(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text("name: a\nname: b\n")
    with pytest.raises(InputError, match=r"dup.yaml: YAML error at line 2, column 1: duplicate key 'name'"):
        load_robot(f)


def test_safe_loading_refuses_python_objects(tmp_path):
    f = tmp_path / "evil.yaml"
    f.write_text("name: !!python/object/apply:os.system ['echo hacked']\n")
    with pytest.raises(InputError, match="YAML error"):
        load_robot(f)


TRAJ_CASES = [
    ("waypoints", [], "waypoints is empty"),
    ("generator", "spline", "generator = 'spline' is not one of quintic, ruckig, toppra"),
    ("rate", 0, "rate = 0 Hz must be positive"),
    ("rate", -10, "rate = -10 Hz must be positive"),
    ("waypoints.0.duration", 0.0, "waypoints[0].duration = 0 s must be positive"),
    ("waypoints.1.dwell", -1.0, "waypoints[1].dwell = -1 s must not be negative"),
    ("limits.velocity", [1, 1, 0, 1, 1, 1], "limits.velocity[2] = 0 must be positive"),
    ("start", [0, 0, 1.5], "start must have 6 numbers, got 3"),
    ("waypoints.0.pose", [0.0, 0.0, 1.5, 0.0, 0.0, 0.0], "waypoints[0].pose is identical to the start pose"),
    ("waypoints.2.pose", [5.0, 3.5, 1.5, 0.0, 0.0, 0.0], "waypoints[2].pose is identical to waypoints[1]"),
    ("waypoints.0.speed", 1.0, "waypoints[0].speed is not a known key"),
    ("limit", {}, "limit is not a known key (did you mean 'limits'?)"),
]


@pytest.mark.parametrize("path, value, expect", TRAJ_CASES)
def test_bad_trajectory(tmp_path, path, value, expect):
    doc = _set(copy.deepcopy(TRAJ), path, value)
    f = tmp_path / "path.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as info:
        load_trajectory(f)
    assert any(line.startswith(f"{f}: {expect}") for line in info.value.problems), info.value.problems


@pytest.mark.parametrize("generator, drop, expect", [
    ("ruckig", "jerk", "limits.jerk is missing: generator 'ruckig' needs velocity, acceleration, jerk limits"),
    ("toppra", "acceleration", "limits.acceleration is missing: generator 'toppra' needs velocity, acceleration"),
    ("quintic", "all", "waypoints[0].duration is missing and there are no velocity and acceleration limits"),
])
def test_generator_needs_limits(tmp_path, generator, drop, expect):
    doc = copy.deepcopy(TRAJ)
    doc["generator"] = generator
    if drop == "all":
        del doc["limits"]
        del doc["waypoints"][0]["duration"]
    else:
        del doc["limits"][drop]
    f = tmp_path / "p.yaml"
    f.write_text(yaml.safe_dump(doc))
    with pytest.raises(InputError) as info:
        load_trajectory(f)
    assert any(line.startswith(f"{f}: {expect}") for line in info.value.problems), info.value.problems


def test_cli_validate_bundled_files_exit_0(root):
    files = sorted(str(p) for p in (root / "robots").glob("*.yaml")) + \
        sorted(str(p) for p in (root / "trajectories").glob("*.yaml"))
    res = CliRunner().invoke(cli, ["validate", *files])
    assert res.exit_code == 0, res.output
    assert res.output.count(": valid ") == len(files)


def test_cli_validate_reports_every_problem_and_exits_2(tmp_path):
    doc = copy.deepcopy(ROBOT)
    doc["platform"]["mass"] = -1
    doc["cables"][4]["anchor"] = [1, 2]
    bad_robot = tmp_path / "bad_robot.yaml"
    bad_robot.write_text(yaml.safe_dump(doc))
    bad_traj = tmp_path / "bad_traj.yaml"
    bad_traj.write_text(yaml.safe_dump({**TRAJ, "rate": -1}))
    neither = tmp_path / "neither.yaml"
    neither.write_text("foo: 1\n")
    res = CliRunner().invoke(cli, ["validate", str(bad_robot), str(bad_traj), str(neither)])
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines() if hasattr(res, "stderr") else res.output.strip().splitlines()
    assert f"error: {bad_robot}: platform.mass = -1 kg must be positive" in lines
    assert f"error: {bad_robot}: cables[4].anchor must have 3 numbers, got 2" in lines
    assert f"error: {bad_traj}: rate = -1 Hz must be positive" in lines
    assert any(line.startswith(f"error: {neither}: neither a robot file") for line in lines)
    assert "Traceback" not in res.output


def test_cli_validate_missing_file_exit_2(tmp_path):
    res = CliRunner().invoke(cli, ["validate", str(tmp_path / "nope.yaml")])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "nope.yaml: cannot read" in res.output


def test_cdpm_help_is_fast_and_imports_nothing_heavy():
    import subprocess
    import sys
    code = ("import sys; from cdpm_plan.cli.main import cli\n"
            "try:\n    cli(['--help'])\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in ('toppra', 'matplotlib', 'snap7', 'ruckig', 'mcap', 'scipy') if m in sys.modules]\n"
            "print('HEAVY', heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "HEAVY []" in out
