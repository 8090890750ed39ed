"""A waypoint's `tolerance` key: a number (position, m) or {position: m, orientation: rad}; bad values are one line
naming the file and the key, `cdpm validate` exits 2."""
from __future__ import annotations

import copy

import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_trajectory
from cdpm_plan.errors import InputError

from helpers import ROOT

TRAJ = yaml.safe_load((ROOT / "trajectories" / "paper_sim_rounded.yaml").read_text())


def _write(tmp_path, value):
    doc = copy.deepcopy(TRAJ)
    doc["waypoints"][2]["tolerance"] = value
    f = tmp_path / "rounded.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


@pytest.mark.parametrize("value, m, rad", [(0.3, 0.3, 0.0), ({"position": 0.1, "orientation": 0.02}, 0.1, 0.02),
                                            ({"orientation": 0.05}, 0.0, 0.05), (0, 0.0, 0.0)])
def test_tolerance_forms(tmp_path, value, m, rad):
    w = load_trajectory(_write(tmp_path, value)).waypoints[2]
    assert (w.tolerance_m, w.tolerance_rad) == (m, rad)


@pytest.mark.parametrize("value, expect", [
    (-0.1, "waypoints[2].tolerance = -0.1 m must not be negative"),
    ("wide", "waypoints[2].tolerance must be a number, got the string"),
    (float("nan"), "waypoints[2].tolerance = nan is not finite"),
    ({"position": -1}, "waypoints[2].tolerance.position = -1 m must not be negative"),
    ({"orientation": "x"}, "waypoints[2].tolerance.orientation must be a number"),
    ({"angle": 0.1}, "waypoints[2].tolerance.angle is not a known key"),
    ({}, "waypoints[2].tolerance is empty"),
    ([0.1, 0.2], "waypoints[2].tolerance must be a number"),
    (1e5, "waypoints[2].tolerance = 100000 m is beyond the limit"),
])
def test_bad_tolerance_is_one_line_naming_the_key(tmp_path, value, expect):
    f = _write(tmp_path, value)
    with pytest.raises(InputError) as info:
        load_trajectory(f)
    assert any(line.startswith(f"{f}: {expect}") for line in info.value.problems), info.value.problems
    res = CliRunner().invoke(cli, ["validate", str(f)])
    assert res.exit_code == 2
    assert expect in res.output and "Traceback" not in res.output


def test_tolerance_in_code_built_specs_is_checked():
    import dataclasses

    from cdpm_plan.trajectory import generate
    spec = load_trajectory(ROOT / "trajectories" / "paper_sim_rounded.yaml")
    bad = dataclasses.replace(spec, waypoints=(dataclasses.replace(spec.waypoints[0], tolerance_rad=-1.0),)
                              + spec.waypoints[1:])
    with pytest.raises(InputError, match=r"waypoints\[0\].tolerance.orientation = -1 rad must not be negative"):
        generate(bad)
