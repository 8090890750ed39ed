"""Issue 16 item 11: `cdpm execute`'s summary line and `cdpm report`'s execution section give the same PC cycle
count and cycle latency, because both come from one function (cdpm_plan.rig.cycles.log_cycle_stats) over the log."""
from __future__ import annotations

import re

import numpy as np
import yaml

from cdpm_plan.rig import read_execution_log
from cdpm_plan.rig.cycles import cycle_stats, log_cycle_stats

from helpers import PROTO
from helpers.cli import invoke


def test_cycle_stats_counts_every_logged_cycle():
    s = cycle_stats([0.002, 0.004, np.nan, 0.001], [False, True, True, True])
    assert (s.cycles, s.executing) == (4, 3)
    assert s.latency_p50_s == np.percentile([0.002, 0.004, 0.001], 50) and s.latency_max_s == 0.004
    empty = cycle_stats([], [])
    assert (empty.cycles, empty.executing, empty.latency_max_s) == (0, 0, 0.0)


def test_execute_and_report_print_the_same_cycles_and_latency(tmp_path):
    doc = {"name": "hop", "generator": "quintic", "rate": 100, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.03, 0.02, 1.48, 0, 0, 0]}]}
    (tmp_path / "hop.yaml").write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    assert invoke("plan", PROTO, tmp_path / "hop.yaml", "-o", out).exit_code == 0
    res = invoke("execute", out / "plan.mcap", "--virtual-time", "--watchdog-ms", "800", "--buffer-s", "0.5")
    assert res.exit_code == 0, res.output
    m = re.search(r"(\d+) PC cycles \((\d+) with every PLC executing\)", res.output)
    lat = re.search(r"cycle latency p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms", res.output)
    assert m and lat, res.output
    log_path = next(out.glob("execute-*.mcap"))
    log = read_execution_log(log_path)
    stats = log_cycle_stats(log)
    # the summary record, the CLI line and the log agree: every logged cycle counted, the running ones apart
    assert (int(m.group(1)), int(m.group(2))) == (stats.cycles, stats.executing) == \
        (len(log.latency_s), int(((log.sample >= 0).all(axis=1)
                                  & np.isin(log.plc_state, ("RUNNING", "DONE")).all(axis=1)).sum()))
    assert stats.executing < stats.cycles          # the first cycle precedes START
    assert log.summary["cycles"] == stats.cycles and log.summary["latency_p50_s"] == stats.latency_p50_s
    assert float(lat.group(1)) == round(stats.latency_p50_s * 1e3, 2)
    rep = invoke("report", out)
    assert rep.exit_code == 0, rep.output
    html = (out / "report.html").read_text()
    assert re.search(rf"PC cycles \(as `cdpm execute` printed\).*?>{stats.cycles}<", html, flags=re.S)
    assert f"{lat.group(1)} / {lat.group(2)} / {lat.group(3)} ms" in html


def test_tension_margin_is_one_definition_at_both_ends():
    """plan.json, the verdict and the report's margins are verdict.tension_margins: the smaller end tension
    counts toward tension_min (at the anchor for a cable anchored below), the larger toward tension_max."""
    from cdpm_plan.io.summary import plan_summary
    from cdpm_plan.report.analysis import tension_margins
    from cdpm_plan.verdict import assess

    from helpers.plans import synthetic_plan

    import dataclasses

    plan = synthetic_plan(40)
    anchor = plan.tension_anchor_N.copy()
    anchor[:, 0] = plan.tension_platform_N[:, 0] - 5.0          # cable 0 as if anchored below the platform
    plan = dataclasses.replace(plan, tension_anchor_N=anchor)
    low = np.minimum(plan.tension_platform_N, plan.tension_anchor_N) - plan.robot.tension_min_N
    high = plan.robot.tension_max_N - np.maximum(plan.tension_platform_N, plan.tension_anchor_N)
    assert (plan.tension_anchor_N < plan.tension_platform_N).any() and \
        (plan.tension_anchor_N > plan.tension_platform_N).any()          # both ends matter in this plan
    m = tension_margins(plan)
    np.testing.assert_array_equal(m.to_min_N, low)
    np.testing.assert_array_equal(m.to_max_N, high)
    s = plan_summary(plan)["tension_margin_N"]
    assert s["to_min"] == low.min() and s["to_max"] == high.min()
    assert assess(plan)["verdict_details"]["smallest_margin"]["value_N"] == np.minimum(low, high).min()
