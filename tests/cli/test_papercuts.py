"""Issue 16's papercuts through the CLI: numbers as printed, messages that name their file, the licence form."""
from __future__ import annotations

import json
import sys

import pytest
import yaml

from cdpm_plan.cli.plan import _fixed

from helpers import HOP, PROTO, ROOT
from helpers.cli import invoke, one_error


@pytest.fixture(scope="module")
def hop_plan(tmp_path_factory):
    d = tmp_path_factory.mktemp("papercuts")
    doc = yaml.safe_load(HOP.read_text())
    doc["rate"] = 20
    (d / "hop.yaml").write_text(yaml.safe_dump(doc))
    res = invoke("plan", PROTO, d / "hop.yaml", "-o", d / "out")
    assert res.exit_code == 0, res.output
    return d / "out", res.output


def test_the_smallest_tension_margin_names_its_cable_and_time(hop_plan):
    out, printed = hop_plan
    m = json.loads((out / "plan.json").read_text())["tension_margin_N"]
    cables = [c["name"] for c in yaml.safe_load(PROTO.read_text())["cables"]]
    assert m["to_min_cable"] in cables and m["to_max_cable"] in cables
    assert 0.0 <= m["to_min_t_s"] <= 20.0 and 0.0 <= m["to_max_t_s"] <= 20.0
    line = next(ln for ln in printed.splitlines() if ln.startswith("tension margin:"))
    assert f"(cable {m['to_min_cable']}, t = {m['to_min_t_s']:.6g} s) to min" in line
    assert "-0.00" not in printed


@pytest.mark.parametrize("v, text", [(-0.001, "0.00"), (-0.0, "0.00"), (0.004, "0.00"), (-0.006, "-0.01"),
                                     (12.345, "12.35")])
def test_no_negative_zero(v, text):
    assert _fixed(v) == text


def test_the_sample_cap_names_the_trajectory_file(tmp_path):
    one_error(invoke("plan", PROTO, HOP, "--rate", "1e12", "-o", tmp_path / "o"), f"{HOP}:", "samples, more than")


@pytest.mark.slow
def test_the_static_pose_table_is_titled_from_its_trajectory(hop_plan):
    out, _ = hop_plan
    res = invoke("report", out)
    assert res.exit_code == 0, res.output
    html = (out / "report.html").read_text()
    assert "Static poses of prototype-hop" in html and "Static poses (the paper's Table 2)" not in html


def test_the_licence_is_an_spdx_expression():
    if sys.version_info < (3, 11):
        pytest.skip("tomllib")
    import tomllib

    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["license"] == "MIT"             # not the deprecated {text = ...} table
    assert any(r.startswith("setuptools>=77") for r in meta["build-system"]["requires"])
