"""From plan.mcap to setpoints: which robot files may execute a plan, the setpoints themselves, buffer sizing."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdpm_plan.errors import InputError
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.rig.fromplan import (choose_buffer_s, physical_sha256, ring_slots_for, robot_for_plan,
                                    setpoints_from_plan)

from helpers import ROOT

PROTO = ROOT / "robots" / "paper_prototype.yaml"


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    from click.testing import CliRunner

    from cdpm_plan.cli.main import cli

    d = tmp_path_factory.mktemp("plan")
    doc = {"name": "hop", "generator": "quintic", "rate": 50, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.02, 0.0, 1.5, 0, 0, 0]}]}
    (d / "hop.yaml").write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(cli, ["plan", str(PROTO), str(d / "hop.yaml"), "-o", str(d / "out")],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return read_plan_mcap(d / "out" / "plan.mcap")


def edited(tmp_path, name, edit):
    doc = yaml.safe_load(PROTO.read_text())
    edit(doc)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def test_the_plans_own_robot_and_an_identical_file_are_accepted(plan, tmp_path):
    assert robot_for_plan(plan) is plan.robot
    assert plan.robot.sha256 == hashlib.sha256(PROTO.read_bytes()).hexdigest()
    assert robot_for_plan(plan, str(PROTO)).sha256 == plan.robot.sha256
    # same content, other bytes (no comments, other layout): accepted through the physical description
    same = edited(tmp_path, "same.yaml", lambda d: None)
    assert robot_for_plan(plan, same).sha256 != plan.robot.sha256


def test_other_plc_endpoints_are_accepted_and_used(plan, tmp_path):
    def move(doc):
        for i, p in enumerate(doc["plcs"]):
            p.update(host="127.0.0.1", port=20000 + i, db=11, slot=2)
    robot = robot_for_plan(plan, edited(tmp_path, "ports.yaml", move))
    assert [p.transport.port for p in robot.plcs] == [20000, 20001, 20002, 20003] and robot.plcs[0].transport.db == 11
    assert physical_sha256(robot) == physical_sha256(plan.robot)


@pytest.mark.parametrize("edit", [
    lambda d: d["platform"].update(mass=50.5),
    lambda d: d["cables"][3].update(anchor=[-1.5, 2.9, 2.99]),
    lambda d: d["cables"][0]["winch"].update(counts_per_rev=65536),
    lambda d: d["cables"][0]["winch"].update(axis=1) or d["cables"][1]["winch"].update(axis=0),
    lambda d: d["plcs"][0].update(name="plcA") or [c["winch"].update(plc="plcA") for c in d["cables"][:2]],
])
def test_any_physical_change_is_refused_naming_both_hashes(plan, tmp_path, edit):
    path = edited(tmp_path, "other.yaml", edit)
    other = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    with pytest.raises(InputError) as info:
        robot_for_plan(plan, path)
    msg = str(info.value)
    assert "\n" not in msg and info.value.exit_code == 2
    assert other[:12] in msg and plan.robot.sha256[:12] in msg


def test_setpoints_are_the_plans_lengths_counts_and_anchor_tensions(plan):
    sp = setpoints_from_plan(plan, plan.robot)
    assert sp.rate_hz == 50.0 and sp.n_samples == plan.n_samples
    np.testing.assert_array_equal(sp.length_m, plan.length_m)
    np.testing.assert_array_equal(sp.tension_N, plan.tension_anchor_N)
    # counts from the winch data of the robot file, computed here independently
    w = yaml.safe_load(PROTO.read_text())["cables"][0]["winch"]
    cpm = w["counts_per_rev"] * w["gear_ratio"] / (2 * np.pi * w["drum_radius"])
    np.testing.assert_array_equal(sp.counts, np.rint(plan.length_m * cpm).astype(np.int64))
    assert np.all(sp.tension_N > np.hypot(plan.tx_N, plan.tz_N))   # the anchor also carries the cable's weight


def test_buffer_defaults_and_floors():
    assert choose_buffer_s(100.0, 0.01) == pytest.approx(0.5)          # the measured default (rig.defaults)
    assert choose_buffer_s(1000.0, 0.01) == pytest.approx(0.5)
    assert choose_buffer_s(10.0, 0.01) == pytest.approx(0.5)
    assert choose_buffer_s(5.0, 0.01) == pytest.approx(0.8)            # 4 samples
    assert choose_buffer_s(100.0, 0.2) == pytest.approx(0.6)           # 3 PC cycles
    assert choose_buffer_s(100.0, 0.01, 0.05) == 0.05
    with pytest.raises(InputError, match="below 2 PC cycles"):
        choose_buffer_s(100.0, 0.01, 0.02)
    assert ring_slots_for(0.25, 1000.0) == 512
    assert ring_slots_for(1.0, 1000.0) == 1002
