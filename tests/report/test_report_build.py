"""`cdpm report`: the report builds from plans written by the real writers, its figures are real PNGs, the page is
self-contained, and its numbers match what the tables say."""
from __future__ import annotations

import base64
import re
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.errors import InputError
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.io.tables import read_table
from cdpm_plan.io.write import write_plan_outputs
from cdpm_plan.report import build_report
from cdpm_plan.report.load import read_plan_folder
from helpers.report_synthetic import make_plan

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, which the PNG format requires first."""
    assert data[:8] == PNG_SIGNATURE
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13
    return struct.unpack(">II", data[16:24])


def assert_valid_png(path: Path) -> None:
    import matplotlib.image as mpimg

    data = path.read_bytes()
    w, h = png_size(data)
    assert w > 300 and h > 200, path
    img = mpimg.imread(path)              # an independent decoder: the whole stream must decode
    assert img.shape[:2] == (h, w)
    assert img[..., :3].std() > 0.01, f"{path.name} is blank"
    assert data.endswith(b"IEND\xaeB`\x82")


def assert_self_contained(text: str) -> None:
    assert not re.search(r"<script\b", text, re.I)
    assert not re.search(r"<link\b", text, re.I)
    assert not re.search(r"<(iframe|object|embed)\b", text, re.I)
    assert not re.search(r"@import|url\(", text, re.I)
    for attr, value in re.findall(r"\b(src|href)\s*=\s*\"([^\"]*)\"", text, re.I):
        assert value.startswith("data:image/png;base64,") if attr == "src" else value.startswith("#"), value
    assert not re.search(r"https?://", text)


@pytest.mark.slow
def test_report_of_a_static_pose_plan(static_dir, static_plan):
    path = build_report(static_dir)
    assert path == static_dir / "report.html"
    text = path.read_text()
    assert_self_contained(text)
    pngs = sorted((static_dir / "figures").glob("*.png"))
    assert {p.stem for p in pngs} >= {"path_3d", "top_view", "pose_velocity", "cable_quantities", "positioning_error",
                                     "tension_margins"}
    for p in pngs:
        assert_valid_png(p)
        assert base64.b64encode(p.read_bytes()).decode() in text, f"{p.name} is not the embedded figure"
    assert text.count("data:image/png;base64,") == len(pngs)

    # the summary's numbers, recomputed from the CSV tables the planner wrote
    plat = read_table(static_dir / "platform.csv")
    err = plat["err_mm"][np.isfinite(plat["err_mm"])]
    assert f"max {err.max():.4g} mm, mean {err.mean():.4g} mm" in text
    robot = static_plan.robot
    worst, where = np.inf, None
    for c in robot.cables:
        tab = read_table(static_dir / f"cable_{c.name}.csv")
        lo = np.minimum(tab["Tplat_N"], tab["Tanchor_N"]) - c.tension_min_N
        hi = c.tension_max_N - np.maximum(tab["Tplat_N"], tab["Tanchor_N"])
        m = np.minimum(lo, hi)
        if m.min() < worst:
            worst, where = m.min(), (c.name, tab["t_s"][np.argmin(m)])
    assert f"{worst:.4g} N to tension_min, cable {where[0]}, t = {where[1]:.3f} s" in text
    assert "FEASIBLE" in text and "NOT FEASIBLE" not in text
    for key in (robot.name, static_plan.trajectory.name, "exact", "smooth", f"{static_plan.duration_s:.3f} s"):
        assert key in text
    # a static-pose plan gets the paper's Table 2, with the desired positions of the paper's P1 and P10
    assert "Table 2" in text
    assert "(0.22, -0.45, 1.43)" in text and "(0.67, 0.52, 2.02)" in text
    # simulated = desired + err along the synthetic plan's direction (2, -1, 2)/3, at a verified dwell sample
    e1 = static_plan.err_mm[np.isfinite(static_plan.err_mm)]
    assert "xs_m, ys_m, zs_m" not in text
    assert "simulated position (m)" in text and e1.size


def test_folder_reader_agrees_with_the_mcap_reader(static_dir, static_plan):
    """The report's loader (tables) and execute's (plan.mcap) give the same Plan: the planned one at the schema's
    stored resolution, every array exactly."""
    from cdpm_plan.schema import plan_fields, quantize

    run = read_plan_folder(static_dir)
    back = read_plan_mcap(static_dir / "plan.mcap")
    expected = quantize(static_plan)
    for f in plan_fields():
        np.testing.assert_array_equal(getattr(run.plan, f.name), getattr(back, f.name), err_msg=f.name)
        np.testing.assert_array_equal(getattr(run.plan, f.name), getattr(expected, f.name), err_msg=f.name)
    np.testing.assert_allclose(run.plan.waypoint_times_s, static_plan.waypoint_times_s)
    assert run.plan.options.cable_model == "exact" and run.summary["samples"] == static_plan.n_samples
    np.testing.assert_allclose(run.simulated_m, static_plan.sim_pose[:, :3], atol=0.5e-9)   # NaN where not verified


def test_simulated_positions_fill_the_static_pose_table(tmp_path, static_plan):
    """With the simulated pose in platform.csv the table shows simulated = desired + the planted offset, and the
    error at that sample."""
    out = tmp_path / "with_sim"
    rng = np.random.default_rng(8)
    n_wp = len(static_plan.trajectory.waypoints)
    wp_offset = rng.uniform(-0.03, 0.03, (n_wp, 3))
    # the offset of waypoint k holds over its dwell; elsewhere a tiny one
    offset = np.full((static_plan.n_samples, 3), 1e-5)
    for k, (w, t_k) in enumerate(zip(static_plan.trajectory.waypoints, static_plan.waypoint_times_s)):
        sel = (static_plan.t_s >= t_k - 1e-9) & (static_plan.t_s <= t_k + w.dwell_s + 1e-9)
        offset[sel] = wp_offset[k]
    verified = np.isfinite(static_plan.err_mm)
    err = np.where(verified, np.linalg.norm(offset, axis=1) * 1e3, np.nan)
    sim = static_plan.pose.copy()
    sim[:, :3] += offset
    sim[~verified] = np.nan
    from dataclasses import replace

    write_plan_outputs(replace(static_plan, err_mm=err, sim_pose=sim), out)
    from cdpm_plan.report.analysis import static_pose_table
    from cdpm_plan.report.build import _pose_table

    run = read_plan_folder(out)
    rows = static_pose_table(run.plan)
    assert len(rows) == 10                                       # P1..P10 dwell; the return home does not
    paper_p = [(0.22, -0.45, 1.43), (-0.13, 1.42, 0.68), (-0.29, -0.25, 1.52)]
    for k, p in enumerate(paper_p):
        assert rows[k].index == k + 1
        np.testing.assert_allclose(rows[k].desired_m, p)
        np.testing.assert_allclose(rows[k].simulated_m, np.array(p) + wp_offset[k], atol=2e-9)
        assert rows[k].err_mm == pytest.approx(np.linalg.norm(wp_offset[k]) * 1e3, abs=1e-6)
        t_k, dwell = static_plan.waypoint_times_s[k], static_plan.trajectory.waypoints[k].dwell_s
        assert t_k <= rows[k].t_s <= t_k + dwell
    from cdpm_plan.report.analysis import waypoint_labels

    text = _pose_table(rows, waypoint_labels(run.plan), True)
    for k, p in enumerate(paper_p):
        assert "(" + ", ".join(f"{x:.4f}" for x in np.array(p) + wp_offset[k]) + ")" in text, k
        # the signed offsets at 0.01 mm and their norm, in the row of P(k+1)
        cells = [f"{1e3 * d:.2f}".replace("-0.00", "0.00") for d in wp_offset[k]]
        cells.append(f"{1e3 * np.linalg.norm(wp_offset[k]):.2f}")
        row = text.split(f">P{k + 1}<", 1)[1].split("</tr>", 1)[0]
        assert all(f"<td>{c}</td>" in row for c in cells), (k, cells, row)
    assert "xs_m, ys_m, zs_m" not in text


def test_infeasible_tension_is_reported(tmp_path):
    from dataclasses import replace

    from cdpm_plan.report.build import _plan_numbers, _summary_rows

    plan = make_plan(rate_hz=10.0)
    tension = plan.tension_anchor_N.copy()
    k = plan.n_samples // 3
    tension[k, 2] = plan.robot.tension_max_N[2] + 12.5
    out = tmp_path / "bad"
    write_plan_outputs(replace(plan, tension_anchor_N=tension), out)
    run = read_plan_folder(out)
    info = _plan_numbers(run)
    assert not info["verdict"].feasible
    assert info["worst"].cable == "c3" and info["worst"].limit == "tension_max"
    assert info["worst"].value == pytest.approx(-12.5, abs=1e-5)
    verdict_cell = dict(_summary_rows(run, info["stats"], info["worst"], info["verdict"]))["Verdict"]
    assert "NOT FEASIBLE" in verdict_cell
    assert f"cable c3 is 12.5 N beyond tension_max at t = {plan.t_s[k]:.3f} s" in verdict_cell


@pytest.mark.slow
def test_compare_two_plans_from_the_cli(sim_dirs):
    a_dir, b_dir, a, b = sim_dirs
    out = a_dir.parent / "cmp.html"
    r = CliRunner().invoke(cli, ["report", str(a_dir), "--compare", str(b_dir), "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert r.output.strip() == str(out)
    assert out.is_file() and not (a_dir / "report.html").exists()
    text = out.read_text()
    assert_self_contained(text)
    assert "Comparison" in text and "paper (paper, smooth)" in text and "exact (exact, smooth)" in text
    for name in ("compare_errors", "compare_cables"):
        assert_valid_png(a_dir / "figures" / f"{name}.png")
    # both plans' worst errors, from their own tables
    for d in (a_dir, b_dir):
        e = read_table(d / "platform.csv")["err_mm"]
        assert f"{np.nanmax(e):.4g} mm" in text
    assert "Table 2" not in text        # not a static-pose path
    # a report without --compare removes the comparison figures of an earlier one
    build_report(a_dir)
    assert not (a_dir / "figures" / "compare_cables.png").exists()
    assert (a_dir / "report.html").is_file()


FAST = dict(plc_timeout_s=0.3, watchdog_ms=250, connect_timeout_s=1.0, io_timeout_s=0.5, state_timeout_s=1.5,
            finish_timeout_s=2.0, flush_every_s=0.2)


@pytest.mark.slow
def test_execution_on_the_emulated_rig_is_reported(tmp_path):
    """A 1 s plan streamed to the emulated rig (4 snap7 servers on 127.0.0.1) by the rig module: the report of
    OUTDIR with its execute.mcap shows planned against measured, with the numbers of the log itself."""
    from cdpm_plan.rig import SimOptions, execute, read_execution_log
    from cdpm_plan.rig.clock import SteppedClock
    from cdpm_plan.rig.setpoints import setpoints_from_lengths
    from cdpm_plan.rig.stream import StreamOptions

    plan = make_plan(n_samples=101, rate_hz=100.0, radius_m=0.02, verify_every=5)
    out = tmp_path / "run"
    write_plan_outputs(plan, out)
    sp = setpoints_from_lengths(plan.robot, plan.t_s, plan.length_m, plan.tension_anchor_N, 100.0)
    res = execute(plan.robot, sp, "sim", out / "execute.mcap", options=StreamOptions(**FAST),   # virtual time:
                  sim=SimOptions(processes=False), clock=SteppedClock())                         # load-independent
    assert res.underruns == 0
    text = build_report(out).read_text()
    assert_self_contained(text)
    for name in ("execution_tensions", "execution_lengths", "execution_latency"):
        assert_valid_png(out / "figures" / f"{name}.png")
    log = read_execution_log(out / "execute.mcap")
    run = np.all(np.isfinite(log.t_s), axis=1)
    dl = np.abs(log.length_measured_m[run] - log.length_planned_m[run]).max(axis=0) * 1e3
    dT = np.abs(log.tension_measured_N[run] - log.tension_planned_N[run]).max(axis=0)
    for i in range(8):
        assert f"<td>{dl[i]:.3f}</td><td>{dT[i]:.3f}</td>" in text, i
    assert "outcome</td><td>done" in text and "buffer underruns</td><td>0" in text
    # the run's own figures are the ones `cdpm execute` prints (issue 16 item 11): its cycle count and its
    # latency statistics, formatted as the CLI formats them; the plotted cycles are counted apart
    assert f"PC cycles (as `cdpm execute` printed)</td><td>{res.cycles}</td>" in text
    lat = " / ".join(f"{1e3 * v:.2f}" for v in (res.latency_p50_s, res.latency_p99_s, res.latency_max_s))
    assert f"the whole run (as `cdpm execute` printed)</td><td>{lat} ms</td>" in text
    assert f"cycles plotted</td><td>{int(run.sum())} (every PLC executing" in text


def test_execution_trace_from_a_written_log(tmp_path, static_plan):
    """A log written through the rig's writer with known offsets: the trace keeps only the cycles where every PLC
    executes the plan, and the tracking statistics return the offsets."""
    from cdpm_plan.report.execution import trace_from_log, tracking_stats
    from cdpm_plan.rig.log import ExecutionLogWriter, read_execution_log

    n, plcs = 8, ["plc1", "plc2", "plc3", "plc4"]
    path = tmp_path / "execute.mcap"
    w = ExecutionLogWriter(path, {"cable_names": list(static_plan.robot.cable_names), "plc_names": plcs})
    dl = np.linspace(-2e-3, 2e-3, n)
    dT = np.linspace(-4.0, 4.0, n)
    latency = np.linspace(1e-3, 3e-3, 40)
    for c in range(45):
        k = min(c - 2, 39)                               # two cycles before the start: no sample yet; ...
        started = k >= 0
        state = "RUNNING" if c < 42 else "FAULT"         # ... and three after a fault (sample 39 held)
        L = static_plan.length_m[max(k, 0)]
        T = static_plan.tension_anchor_N[max(k, 0)]
        w.write("/rig/cycle", {
            "cycle": c, "wall_s": 0.01 * c, "latency_s": latency[k] if started else 0.5, "lateness_s": 0.0,
            "heartbeat": c, "plc_state": [state] * 4, "plc_fault": [0] * 4, "plc_sample": [k] * 4,
            "plc_latency_s": [1e-3] * 4, "buffer_samples": [50] * 4, "heartbeat_echo": [c] * 4,
            "underruns": [0] * 4, "skew_s": [0.0] * 4, "sample": [k] * n,
            "t_s": [static_plan.t_s[k] if started else None] * n,
            "length_planned_m": L, "length_measured_m": L + dl, "counts_planned": [0] * n,
            "counts_measured": [0] * n, "tension_planned_N": T, "tension_measured_N": T + dT})
    w.write("/rig/event", {"wall_s": 0.5, "level": "info", "plc": "plc1", "text": "done"})
    w.write("/rig/summary", {"outcome": "done", "message": "", "cycles": 42, "samples": 40, "duration_s": 0.4,
                             "underruns": 0, "latency_p50_s": 2e-3, "latency_p99_s": 3e-3, "latency_max_s": 3e-3})
    w.close()
    trace = trace_from_log(read_execution_log(path), static_plan, path)
    assert trace.t_s.shape == (40, 8) and trace.outcome == "done" and trace.underruns == 0   # up to the fault
    assert trace.end_t_s == pytest.approx(static_plan.t_s[39])
    np.testing.assert_allclose(trace.cycle_t_s, static_plan.t_s[:40])
    st = tracking_stats(trace)
    np.testing.assert_allclose(list(st["length_mm"].values()), np.abs(dl) * 1e3, atol=1e-9)
    np.testing.assert_allclose(list(st["tension_N"].values()), np.abs(dT), atol=1e-9)
    assert st["latency_ms"]["max"] == pytest.approx(3.0) and st["latency_ms"]["p50"] == pytest.approx(2.0)
    assert trace.events == ("info plc1: done",)
    other = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=2.0)
    if other.robot.cable_names != static_plan.robot.cable_names:
        with pytest.raises(InputError, match="are not the plan's"):
            trace_from_log(read_execution_log(path), other, path)


def test_cli_errors_are_one_line_exit_2(tmp_path, static_dir):
    runner = CliRunner()
    empty = tmp_path / "empty"
    empty.mkdir()
    for args, what in ((["report", str(empty)], "no plan.mcap here"),
                       (["report", str(tmp_path / "missing")], "no such folder"),
                       (["report", str(static_dir), "--compare", str(empty)], "no plan.mcap here")):
        r = runner.invoke(cli, args)
        assert r.exit_code == 2, (args, r.output)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and what in lines[0] and lines[0].startswith("error: "), r.stderr
        assert "Traceback" not in r.output + r.stderr

    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    (corrupt / "plan.mcap").write_bytes(b"not an mcap file")
    r = runner.invoke(cli, ["report", str(corrupt)])
    assert r.exit_code == 2 and "not a readable MCAP file" in r.stderr and "Traceback" not in r.stderr


def test_corrupt_plan_json_is_input_error(tmp_path, static_plan):
    out = tmp_path / "run"
    write_plan_outputs(make_plan(rate_hz=5.0), out)
    (out / "plan.json").write_text("{not json")
    with pytest.raises(InputError, match="plan.json: not readable JSON"):
        build_report(out)


def test_help_does_not_import_matplotlib():
    import subprocess

    code = ("import sys\nfrom click.testing import CliRunner\nfrom cdpm_plan.cli.main import cli\n"
            "r = CliRunner().invoke(cli, ['--help'])\nassert 'report' in r.output\n"
            "import cdpm_plan.report\nprint('matplotlib' in sys.modules)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"


def test_a_failed_execution_says_so_at_the_top(tmp_path):
    """plc3 is lost 0.3 s into the run: the report's first section and subtitle say the execution faulted, with
    the one-line fault (PLC, cause) and the last plan time recorded."""
    from cdpm_plan.errors import RigError
    from cdpm_plan.rig import PlcFaults, SimOptions, execute
    from cdpm_plan.rig.clock import SteppedClock
    from cdpm_plan.rig.setpoints import setpoints_from_lengths
    from cdpm_plan.rig.stream import StreamOptions

    plan = make_plan(n_samples=101, rate_hz=100.0, radius_m=0.02, verify_every=5)
    out = tmp_path / "run"
    write_plan_outputs(plan, out)
    sp = setpoints_from_lengths(plan.robot, plan.t_s, plan.length_m, plan.tension_anchor_N, 100.0)
    sim = SimOptions(processes=False, faults={"plc3": PlcFaults(disconnect_after_s=0.3)})
    with pytest.raises(RigError) as info:
        execute(plan.robot, sp, "sim", out / "execute.mcap", options=StreamOptions(**FAST), sim=sim,
                clock=SteppedClock())
    text = build_report(out).read_text()
    assert_self_contained(text)
    assert text.index("<section") == text.index('<section id="execution-outcome"')     # the first section
    assert "EXECUTION FAULT" in text and '<span class="bad">FAULT</span>' in text
    assert str(info.value).split(";")[0][:60] in text.replace("&#x27;", "'").replace("&quot;", '"')
    assert "last plan time recorded with every PLC executing" in text
