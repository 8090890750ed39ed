"""What `cdpm plan` writes, through the CLI: the rate as given, no negative zeros, the table format chosen."""
from __future__ import annotations

import json
import re

import pytest

from helpers.cli import invoke
from helpers.paths import HOP, PROTO

NEG_ZERO = re.compile(r"(^|,)-0(\.0*)?(,|$)")


@pytest.mark.parametrize("rate", [None, "30", "7.3"])
def test_rate_is_stored_as_given_and_no_negative_zero(tmp_path, rate):
    import yaml

    out = tmp_path / "o"
    args = ["plan", PROTO, HOP, "-o", out] + (["--rate", rate] if rate else [])
    res = invoke(*args)
    assert res.exit_code == 0, res.output
    s = json.loads((out / "plan.json").read_text())
    expected = float(rate) if rate else float(yaml.safe_load(HOP.read_text())["rate"])
    assert s["rate_hz"] == expected          # not 1 / median(diff(t)), e.g. 100.0000000000199
    for p in out.glob("*.csv"):
        for k, line in enumerate(p.read_text().splitlines()):
            assert not NEG_ZERO.search(line), f"{p.name}:{k + 1}: {line}"
    assert s["columns"]["cable"]["L_m"] == "m" and s["columns"]["platform"]["ax_mps2"] == "m/s²"


def test_parquet_tables_are_read_by_the_report(tmp_path):
    out = tmp_path / "o"
    assert invoke("plan", PROTO, HOP, "-o", out, "--format", "parquet", "--rate", "20").exit_code == 0
    assert (out / "platform.parquet").is_file() and not list(out.glob("*.csv"))
    res = invoke("report", out)
    assert res.exit_code == 0, res.output


def test_progress_moves_through_writing(tmp_path):
    """write_plan_outputs reports the writing as it goes (tables and the forked plan.mcap writer), up to 1."""
    from dataclasses import replace

    import numpy as np

    from cdpm_plan.io.write import PARALLEL_MIN_SAMPLES, write_plan_outputs
    from helpers.report_synthetic import make_plan

    plan = make_plan(n_samples=PARALLEL_MIN_SAMPLES + 200_000, rate_hz=1000.0, verify_every=1000)
    seen: list[float] = []
    summary = write_plan_outputs(replace(plan), tmp_path / "o", progress=lambda stage, f: seen.append(f))
    import json

    assert summary == json.loads((tmp_path / "o" / "plan.json").read_text())   # written by the forked writer
    assert summary["samples"] == plan.n_samples
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    assert len({round(f, 2) for f in seen if 0.0 < f < 1.0}) >= 5, seen[:20]
    assert np.isfinite(seen).all()
