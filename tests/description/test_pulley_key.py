"""The optional per-cable `pulley:` key: parsed into Robot arrays, and every bad value is one line naming the key."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from helpers.paths import ROOT

from cdpm_plan.description import robot_from_document
from cdpm_plan.description.load import read_yaml
from cdpm_plan.errors import RobotFileError

ROBOT = read_yaml(ROOT / "robots" / "cogiro_sim.yaml")[0]


def _with_pulley(value, cable=2):
    doc = copy.deepcopy(ROBOT)
    doc["cables"][cable]["pulley"] = value
    return doc


def test_pulley_is_parsed_into_per_cable_arrays():
    robot = robot_from_document(_with_pulley({"radius": 0.04, "inlet": "above"}), "r.yaml")
    assert robot.has_pulleys
    np.testing.assert_array_equal(robot.pulley_radius_m, [0, 0, 0.04, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(robot.pulley_sign, [1, 1, -1, 1, 1, 1, 1, 1])
    assert robot.cables[2].pulley.inlet == "above"
    plain = robot_from_document(copy.deepcopy(ROBOT), "r.yaml")
    assert not plain.has_pulleys and plain.cables[0].pulley is None


@pytest.mark.parametrize("value,expect", [
    ({"radius": 0.0, "inlet": "below"}, "cables[2].pulley.radius = 0 m must be positive"),
    ({"radius": -0.02, "inlet": "below"}, "cables[2].pulley.radius = -0.02 m must be positive"),
    ({"radius": float("inf"), "inlet": "below"}, "cables[2].pulley.radius = inf is not finite"),
    ({"radius": float("nan"), "inlet": "below"}, "cables[2].pulley.radius = nan is not finite"),
    ({"radius": "big", "inlet": "below"}, "cables[2].pulley.radius must be a number, got the string 'big'"),
    ({"radius": 0.04, "inlet": "sideways"}, "cables[2].pulley.inlet = 'sideways' is not one of below, above"),
    ({"radius": 0.04}, "cables[2].pulley.inlet is missing"),
    ({"inlet": "below"}, "cables[2].pulley.radius is missing"),
    ({"radius": 0.04, "inlet": "below", "width": 1}, "cables[2].pulley.width is not a known key"),
    (0.04, "cables[2].pulley must be a mapping, got float 0.04"),
])
def test_bad_pulley_is_one_line_naming_the_key(value, expect):
    with pytest.raises(RobotFileError) as err:
        robot_from_document(_with_pulley(value), "r.yaml")
    assert err.value.problems == [f"r.yaml: {expect}"]
