"""Wherever a natural frequency is shown, the user is told that the cables' own mass and vibration are not in the
model: the plan's verdict line and plan.json, the plan report, the workspace command's output, workspace.json and
the workspace report."""
from __future__ import annotations

import json

from helpers import HOP, PROTO
from helpers.cli import invoke

NOTE = "not modelled"


def test_every_place_a_plans_frequency_appears_carries_the_note(tmp_path):
    res = invoke("plan", PROTO, HOP, "--rate", 50, "--min-frequency", 1000, "-o", tmp_path / "o")
    assert res.exit_code == 0, res.output
    shown = [ln for ln in res.output.splitlines() if "Hz" in ln]
    assert shown and all(NOTE in ln for ln in shown), shown
    s = json.loads((tmp_path / "o" / "plan.json").read_text())
    assert NOTE in s["stiffness"]["note"]
    assert [r["kind"] for r in s["reasons"]] == ["frequency"] and NOTE in s["reasons"][0]["message"]
    res = invoke("report", tmp_path / "o")
    assert res.exit_code == 0, res.output
    page = (tmp_path / "o" / "report.html").read_text()
    assert 'id="fig-stiffness"' in page and "own mass and vibration are not modelled" in page


def test_every_place_a_workspaces_frequency_appears_carries_the_note(tmp_path):
    from helpers.paths import COGIRO

    res = invoke("workspace", COGIRO, "--step", "2.0", "--workers", "1", "-o", tmp_path / "w")
    assert res.exit_code == 0, res.output
    shown = [ln for ln in res.output.splitlines() if "f1" in ln]
    assert shown and all(NOTE in ln for ln in shown), res.output
    s = json.loads((tmp_path / "w" / "workspace.json").read_text())
    assert s["f1_hz_min"]["value"] > 0 and NOTE in s["f1_hz_min"]["note"]
    res = invoke("report", tmp_path / "w")
    assert res.exit_code == 0, res.output
    assert "lowest natural frequency" in (tmp_path / "w" / "report.html").read_text()
    assert NOTE in (tmp_path / "w" / "report.html").read_text()
