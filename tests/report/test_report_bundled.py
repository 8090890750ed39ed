"""The report of the bundled paper example, planned for real (at a reduced rate to stay quick)."""
from __future__ import annotations

import json
import re
from html import escape as html_escape

import pytest
from click.testing import CliRunner

from cdpm_plan.cli.main import cli

from helpers import ROOT


@pytest.mark.slow
def test_report_of_the_bundled_static_pose_plan(tmp_path):
    out = tmp_path / "static"
    res = CliRunner().invoke(cli, ["plan", str(ROOT / "robots" / "paper_prototype.yaml"),
                                   str(ROOT / "trajectories" / "paper_static_poses.yaml"), "-o", str(out),
                                   "--rate", "10"])
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(cli, ["report", str(out)])
    assert res.exit_code == 0, res.output
    html = (out / "report.html").read_text()
    assert "paper-prototype" in html and "paper-static-poses" in html
    # the planner's verdict and every one of its reasons, in the header (plan.json is what the planner decided)
    summary = json.loads((out / "plan.json").read_text())
    header = html.split('<div class="verdict">', 1)[1].split("</div>", 1)[0]
    assert summary["verdict"] in header
    for r in summary["reasons"]:
        assert html_escape(r["message"]) in header
    # Table 2's ten test positions and home, each with its simulated position and error
    for x, y, z in [(0.22, -0.45, 1.43), (-1.08, -0.75, 2.54), (0.67, 0.52, 2.02)]:
        assert re.search(rf"{x:.3f}.*?{y:.3f}.*?{z:.3f}", html, re.S), (x, y, z)
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert {"path_3d.png", "cable_quantities.png", "positioning_error.png", "tension_margins.png"} <= set(pngs)
    assert html.count("data:image/png;base64,") == len(pngs)


@pytest.mark.slow
def test_report_header_judges_f1_by_its_own_threshold(tmp_path):
    """The hop is FEASIBLE as planned; `cdpm report --min-frequency` above its lowest f1 makes the header MARGINAL
    with the frequency reason (its sample and time from the tables), below it leaves it FEASIBLE."""
    out = tmp_path / "hop"
    res = CliRunner().invoke(cli, ["plan", str(ROOT / "robots" / "paper_prototype.yaml"),
                                   str(ROOT / "trajectories" / "prototype_hop.yaml"), "-o", str(out), "--rate", "20"])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "plan.json").read_text())
    assert summary["verdict"] == "FEASIBLE"
    f1 = summary["verdict_details"]["frequency"]["f1_hz"]

    def header(*extra):
        r = CliRunner().invoke(cli, ["report", str(out), *extra])
        assert r.exit_code == 0, r.output
        return (out / "report.html").read_text().split('<div class="verdict">', 1)[1].split("</div>", 1)[0]

    assert "FEASIBLE" in header() and "MARGINAL" not in header()
    h = header("--min-frequency", f"{1.5 * f1:.6g}")
    assert "MARGINAL" in h and f"f1 {f1:.4g} Hz" in h and f"below {1.5 * f1:.6g} Hz" in h
    assert "MARGINAL" not in header("--min-frequency", f"{0.5 * f1:.6g}")
