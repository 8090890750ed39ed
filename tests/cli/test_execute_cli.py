"""`cdpm execute`: a planned prototype path streamed to the emulated rig (and to test PLCs through --target plc),
a fault, Ctrl-C, and the input errors. Loopback only; every server is stopped; each run is bounded in time."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.rig import EmulatedRig, read_execution_log
from cdpm_plan.rig.loadcell import TruthLoadCell
from cdpm_plan.rig.protocol import PlcState

from helpers import PROTO
from helpers.cli import invoke

TIMEOUTS = ["--watchdog-ms", "800", "--buffer-s", "0.5"]    # a 2-core machine shared with other test runs


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    """plan.mcap of a 2.4 s hop of the prototype at 100 Hz, made with `cdpm plan`."""
    d = tmp_path_factory.mktemp("execute")
    doc = {"name": "hop", "generator": "quintic", "rate": 100, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.2] * 3 + [0.1] * 3, "acceleration": [0.2] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.04, 0.03, 1.47, 0, 0, 0], "dwell": 0.2}, {"pose": [0, 0, 1.5, 0, 0, 0]}]}
    (d / "hop.yaml").write_text(yaml.safe_dump(doc))
    res = invoke("plan", PROTO, d / "hop.yaml", "-o", d / "out")
    assert res.exit_code == 0, res.output
    return d / "out" / "plan.mcap"


def check_normal_log(log_path: Path, plan_path: Path) -> None:
    plan = read_plan_mcap(plan_path)
    log = read_execution_log(log_path)
    assert log.complete and log.summary["outcome"] == "done" and log.summary["underruns"] == 0
    assert (log.underruns == 0).all() and (log.plc_state[-1] == "DONE").all()
    run = (log.sample >= 0).all(axis=1)
    assert log.sample[run].max() == plan.n_samples - 1
    np.testing.assert_array_equal(log.length_planned_m[run], np.take_along_axis(plan.length_m, log.sample[run], 0))


def check_tensions_at_rest(log_path: Path, plan_path: Path) -> None:
    """At the end, at rest on the last setpoint, the truth load cells read the plan's anchor tensions (noise 0.5 N).
    Only on virtual time: in real time on a loaded machine the last records can precede the rig's settled reading."""
    plan = read_plan_mcap(plan_path)
    log = read_execution_log(log_path)
    last = log.tension_measured_N[-10:]
    np.testing.assert_allclose(last.mean(axis=0), plan.tension_anchor_N[-1], atol=4 * 0.5 / np.sqrt(10) + 0.05)


def check_scene(log_path: Path, plan_path: Path) -> None:
    """The log's /scene at 10 Hz on plan.mcap's time base (epoch + time since START), the planned pose beside the
    estimated one; at rest at the end the forward statics of the measured lengths put the platform on the plan's
    last pose (planned by inverse statics: an independent check), within the encoders' quantization."""
    from cdpm_plan.rig.scene import read_scene

    plan = read_plan_mcap(plan_path)
    scene = read_scene(log_path)
    t_planned, xyz_planned = scene["planned"]
    t_est, xyz_est = scene["estimated"]
    epoch = int(getattr(plan, "created_ns", 0))
    t = (t_planned - epoch) * 1e-9
    assert 0 <= t[0] <= 0.03 and np.all(np.diff(t)[:-1] >= 0.1 - 0.011)     # 10 Hz from START (+ 2 cycles), and
    assert t[-1] - t[-2] > 0                                                  # the last cycle recorded
    assert t.size >= int(plan.t_s[-1] * 10) and t[-1] >= plan.t_s[-1]
    k = np.clip(np.floor(t * 100 + 1e-6).astype(int), 0, plan.n_samples - 1)      # the sample due at time t
    np.testing.assert_allclose(xyz_planned, plan.pose[k, :3], atol=1e-9)
    assert t_est.size >= 0.9 * t_planned.size and np.isin(t_est, t_planned).all()
    assert np.linalg.norm(xyz_est[-1] - plan.pose[-1, :3]) < 2e-4                            # m
    moving = np.linalg.norm(xyz_est - plan.pose[np.clip(np.rint((t_est - epoch) * 1e-7).astype(int), 0,
                                                         plan.n_samples - 1), :3], axis=1)
    assert moving.max() < 0.01                     # tracking within the winches' lag (20 ms at <= 0.2 m/s)


def test_execute_streams_the_plan_to_the_emulated_rig(planned):
    res = invoke("execute", planned, "--virtual-time", *TIMEOUTS)       # timing independent of the machine's load
    assert res.exit_code == 0, res.output
    logs = sorted(planned.parent.glob("execute-*.mcap"))   # a new name per run, beside the plan
    assert len(logs) == 1 and "nothing-moved" not in logs[0].name
    log_path = logs[0]
    check_normal_log(log_path, planned)
    check_scene(log_path, planned)
    plan = read_plan_mcap(planned)     # bounded on virtual time: the plan, the 0.5 s buffer and a few cycles
    assert plan.t_s[-1] <= read_execution_log(log_path).summary["duration_s"] <= plan.t_s[-1] + 0.5 + 0.3
    check_tensions_at_rest(log_path, planned)
    out = res.output
    assert "underruns 0;" in out and "p50" in out and "p99" in out and f"wrote {log_path}" in out
    assert "samples at 100 Hz" in out and "buffer 0.5 s" in out
    # the per-cable table matches the log, recomputed here
    log = read_execution_log(log_path)
    run = (log.sample >= 0).all(axis=1)
    err_mm = np.abs(log.length_measured_m[run] - log.length_planned_m[run]).max(axis=0) * 1e3
    dev_N = np.abs(log.tension_measured_N[run] - log.tension_planned_N[run]).max(axis=0)
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines() if line.split()[0] in log.cable_names}
    for i, name in enumerate(log.cable_names):
        assert float(rows[name][0]) == pytest.approx(err_mm[i], abs=6e-4)
        assert float(rows[name][1]) == pytest.approx(dev_N[i], abs=6e-3)
    assert len(out.splitlines()) <= 24


@pytest.mark.parametrize("form", ["s7 keys in the entry", "transport mapping"])
def test_execute_to_plcs_named_by_a_robot_file(planned, tmp_path, form, monkeypatch):
    """--target plc with a robot file that points the PLCs at servers this test runs on free loopback ports, in
    the older form (host/port in the plcs entry) and as a `transport:` mapping. The test's emulated PLCs and the
    command share one virtual clock (the command's clock is injected where `execute` takes its default), so
    that the run does not depend on the machine's load (at load 13 it faulted on skew in real time)."""
    from cdpm_plan.rig import run
    from cdpm_plan.rig.clock import SteppedClock

    clock = SteppedClock()
    monkeypatch.setattr(run, "RealClock", lambda: clock)
    plan = read_plan_mcap(planned)
    rig = EmulatedRig(plan.robot, TruthLoadCell(plan.robot, plan.pose, plan.length_m), plan.length_m[0], clock=clock)
    with rig:
        doc = yaml.safe_load(PROTO.read_text())
        ports = {p.name: p.transport.port for p in rig.plcs}
        for p in doc["plcs"]:
            if form == "transport mapping":
                for k in ("host", "port", "rack", "slot", "db"):
                    p.pop(k, None)
                p["transport"] = {"kind": "s7", "host": "127.0.0.1", "port": ports[p["name"]], "db": 10}
            else:
                p.update(host="127.0.0.1", port=ports[p["name"]])
        robot_file = tmp_path / "rig.yaml"
        robot_file.write_text(yaml.safe_dump(doc))
        res = invoke("execute", planned, "--target", "plc", "--robot", robot_file, "-o", tmp_path / "log.mcap",
                     *TIMEOUTS)
        assert res.exit_code == 0, res.output
        assert set(rig.states().values()) == {PlcState.DONE}
    check_normal_log(tmp_path / "log.mcap", planned)
    assert read_execution_log(tmp_path / "log.mcap").metadata["target"] == "plc"


def check_fault(res, log_path: Path, match: str) -> None:
    assert res.exit_code == 4, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and match in lines[0]
    assert str(log_path) in lines[0] and "Traceback" not in res.output
    log = read_execution_log(log_path)
    assert log.complete and log.summary["outcome"] in ("fault", "aborted")
    assert any("stopping all PLCs" in e["text"] for e in log.events)


def test_a_plc_that_disconnects_ends_in_exit_4_and_a_complete_log(planned, tmp_path):
    t0 = time.monotonic()
    res = invoke("execute", planned, "-o", tmp_path / "f.mcap", "--sim-fault", "plc3:disconnect_after_s=0.4", "--virtual-time",
                 *TIMEOUTS)
    assert time.monotonic() - t0 < 10
    check_fault(res, tmp_path / "f.mcap", "plc3 (127.0.0.1:")


def test_ctrl_c_ends_in_exit_4_and_a_complete_log(planned, tmp_path, monkeypatch):
    """A real SIGINT once every PLC executes sample 20 or later (the monitor's reading, on virtual time: the same
    point whatever the machine's load; a timer lands before START or after the end depending on it): exit 4, one
    line, the log complete and named as a run's, every PLC holds."""
    from cdpm_plan.rig import protocol as p
    from cdpm_plan.rig.stream import Streamer
    from helpers.rigproc import ctrl_c

    monitor_once = Streamer.monitor_once
    sent: list[int] = []

    def monitor_then_interrupt(self) -> bool:
        done = monitor_once(self)
        if not sent and all(f.status.state == p.PlcState.RUNNING and f.status.current_sample >= 20
                            for f in self.feeds):
            sent.append(min(f.status.current_sample for f in self.feeds))
            ctrl_c()                            # this is the main thread: the signal is handled right here
        return done

    monkeypatch.setattr(Streamer, "monitor_once", monitor_then_interrupt)
    res = invoke("execute", planned, "-o", tmp_path / "c.mcap", "--virtual-time", *TIMEOUTS)
    assert sent
    check_fault(res, tmp_path / "c.mcap", "aborted by Ctrl-C")
    log = read_execution_log(tmp_path / "c.mcap")
    assert log.summary["outcome"] == "aborted" and log.summary["moved"] is True
    assert sent[0] <= log.plc_sample[-1].min() and log.plc_sample[-1].max() < read_plan_mcap(planned).n_samples - 1
    held = {e["plc"] for e in log.events if "stop written; PLC in HOLD" in e["text"]}
    assert held == {"plc1", "plc2", "plc3", "plc4"}


@pytest.mark.parametrize("flags, faults", [([], False), (["--slack-fraction", "0.8"], True),
                                          (["--slack-fraction", "0", "--slack-floor", "FLOOR"], True)])
def test_the_slack_rule_is_set_on_the_command_line(planned, tmp_path, flags, faults):
    """A load cell (plc2 axis 1, cable c4) that reads 65 % of its smallest planned tension from sample 40 on: no
    fault with the default 50 %, SLACK with --slack-fraction 0.8, and SLACK below a --slack-floor above it."""
    plan = read_plan_mcap(planned)
    tension = plan.tension_anchor_N[:, 3]
    reading = 0.65 * tension.min()
    assert 0.5 * tension.max() < reading < 0.8 * tension.min()       # the three cases mean what they say
    flags = [f if f != "FLOOR" else f"{reading + 1:.3f}" for f in flags]
    log_path = tmp_path / "s.mcap"
    res = invoke("execute", planned, "-o", log_path, "--virtual-time", "--planned-loadcell", *TIMEOUTS, *flags,
                 "--sim-fault", "plc2:slack_axis=1", "--sim-fault", "plc2:slack_at_sample=40",
                 "--sim-fault", f"plc2:slack_tension_N={reading:.3f}")
    if not faults:
        assert res.exit_code == 0, res.output
        assert np.isclose(read_execution_log(log_path).tension_measured_N[-1, 3], reading, atol=1e-3)
        return
    check_fault(res, log_path, "SLACK")
    assert "plc2 (127.0.0.1:" in res.stderr
    assert read_execution_log(log_path).plc_sample[-1].max() >= 45           # after 5 slack samples


def test_a_robot_file_with_other_geometry_is_refused(planned, tmp_path):
    doc = yaml.safe_load(PROTO.read_text())
    doc["platform"]["mass"] = 55.0
    (tmp_path / "heavy.yaml").write_text(yaml.safe_dump(doc))
    res = invoke("execute", planned, "--robot", tmp_path / "heavy.yaml", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2
    line, = res.stderr.strip().splitlines()
    plan = read_plan_mcap(planned)
    assert plan.robot.sha256[:12] in line and "physical description differs" in line
    assert not (tmp_path / "x.mcap").exists()                 # refused before anything was started


@pytest.mark.parametrize("content", [None, b"", b"not an mcap file\n"])
def test_a_missing_or_corrupt_plan_is_exit_2(tmp_path, content):
    path = tmp_path / "plan.mcap"
    if content is not None:
        path.write_bytes(content)
    res = invoke("execute", path)
    assert res.exit_code == 2
    line, = res.stderr.strip().splitlines()
    assert line.startswith(f"error: {path}: ")
    assert not (tmp_path / "execute.mcap").exists()


def test_bad_options_are_exit_2(planned, tmp_path):
    res = invoke("execute", planned, "--buffer-s", "0.001", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2 and "--buffer-s 0.001 is below" in res.stderr
    res = invoke("execute", planned, "--watchdog-ms", "5", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2
    res = invoke("execute", planned, "--sim-fault", "plc9", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2 and "PLC:FIELD=VALUE" in res.stderr
    res = invoke("execute", planned, "--target", "plc", "--sim-fault", "plc1:slow_spike_s=0.05", "-o", tmp_path / "x.mcap")
    assert res.exit_code == 2 and "need --target sim" in res.stderr
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.slow
def test_a_live_status_line_on_a_terminal_only(planned, tmp_path):
    """stderr a terminal (a pty): the line `sample k/N  t ... buffer ... worst dev ... latency ...` is rewritten in
    place; stderr not a terminal (the other tests, CliRunner): nothing of it."""
    import os
    import pty
    import subprocess
    import sys

    master, slave = pty.openpty()
    cdpm = str(Path(sys.executable).parent / "cdpm")
    proc = subprocess.Popen([cdpm, "execute", str(planned), "-o", str(tmp_path / "t.mcap"), "--virtual-time",
                             "--planned-loadcell", *TIMEOUTS], stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    out, _ = proc.communicate(timeout=60)
    os.close(master)
    assert proc.returncode == 0 and "underruns 0;" in out and "\rsample" not in out
    text = seen.decode()
    assert "\rsample " in text and " ms  worst dev " in text and " latency " in text
    assert text.count("\rsample ") >= 5                       # refreshed every 0.2 s during a 2.4 s plan
    assert text.endswith("\r")                                # and cleared at the end
    res = invoke("execute", planned, "-o", tmp_path / "u.mcap", "--virtual-time", *TIMEOUTS)
    assert res.exit_code == 0 and "sample " not in res.stderr
