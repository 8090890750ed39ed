"""Emulated PLCs in their own processes: `cdpm emulate`, the `sim` target's child processes, a killed PLC process,
and a killed executor that leaves no emulator behind. Real time and real processes (each test spawns Python
interpreters: seconds on a loaded machine), so all are marked slow; every process started is stopped."""
from __future__ import annotations

import dataclasses
import os
import queue
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest
import yaml

from cdpm_plan.description.robot import Plc
from cdpm_plan.errors import RigError
from cdpm_plan.registry import TRANSPORTS
from cdpm_plan.rig import PlannedLoadCell, execute, read_execution_log
from cdpm_plan.rig import protocol as p
from cdpm_plan.rig.procs import ProcessRig, RigSpec
from cdpm_plan.rig.setpoints import synthetic_setpoints
from cdpm_plan.rig.transports import link_for
from helpers import PROTO
from helpers.rigproc import ctrl_c, tagged, wait_until

pytestmark = pytest.mark.slow
S7 = TRANSPORTS.get("s7")
CDPM = [str(Path(sys.executable).parent / "cdpm")]


def lines_of(proc) -> queue.Queue:
    q: queue.Queue = queue.Queue()

    def run():
        for line in proc.stdout:
            q.put(line.rstrip("\n"))
    threading.Thread(target=run, daemon=True).start()
    return q


def listening(port: int) -> list[str]:
    """The local addresses (hex, as /proc/net/tcp{,6} writes them) of the sockets listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.split(":")[1], 16) == port:
                out.append(local.split(":")[0])
    return out


def _default_signals() -> None:
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)


@pytest.mark.parametrize("how", ["SIGTERM", "Ctrl-C"])
def test_cdpm_emulate_serves_each_plc_from_its_own_process_until_stopped(how):
    """`cdpm emulate` (default signal handlers, its own session): one line per PLC, each served from its own
    process on 127.0.0.1 only; SIGTERM to it, or SIGINT to its whole process group as a terminal's Ctrl-C, stops
    every process (exit 0, "stopped") and frees every port."""
    tag = uuid.uuid4().hex
    env = {**os.environ, "CDPM_TEST_TAG": tag}
    proc = subprocess.Popen([*CDPM, "emulate", str(PROTO), "--ports", "0,0,0,0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_default_signals,
                            start_new_session=True)
    try:
        out = lines_of(proc)
        lines = [out.get(timeout=90) for _ in range(4)]
        names = [line.split()[0] for line in lines]
        assert names == ["plc1", "plc2", "plc3", "plc4"]
        endpoints = {line.split()[0]: line.split()[1] for line in lines}
        assert all(e.startswith("127.0.0.1:") for e in endpoints.values()) and all(ln.endswith(" DB10") for ln in lines)
        ports = [int(e.split(":")[1]) for e in endpoints.values()]
        assert all(listening(port) == ["0100007F"] for port in ports)      # 127.0.0.1, and no other address
        assert len(tagged(tag)) == 5                       # cdpm emulate + one process per PLC
        for name, endpoint in endpoints.items():
            lk = link_for(Plc(name, S7.loopback(int(endpoint.split(":")[1]))), connect_timeout_s=2.0,
                          io_timeout_s=2.0)
            lk.connect()
            try:
                assert lk.handshake().n_axes == 2 and lk.read_status().state == p.PlcState.IDLE
            finally:
                lk.close()
        if how == "SIGTERM":
            proc.send_signal(signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGINT)             # the PLC processes get it too, and ignore it
        assert proc.wait(timeout=15) == 0
        err = proc.stderr.read()
        assert err.strip().splitlines()[-1] == "stopped" and "Traceback" not in err
        wait_until(lambda: not tagged(tag), 10, "every emulator process to end")
        assert not any(listening(port) for port in ports)
        for endpoint in endpoints.values():
            lk = link_for(Plc("x", S7.loopback(int(endpoint.split(":")[1]))), connect_timeout_s=1.0,
                          io_timeout_s=1.0)
            with pytest.raises(RigError, match="cannot connect"):
                lk.connect()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for pid in tagged(tag):
            os.kill(pid, signal.SIGKILL)


def test_cdpm_emulate_refuses_a_port_another_emulator_serves(robot, free_port):
    """Exit 4, one line naming the PLC and the port, nothing left running, when plc1's port is served already (by
    another emulated rig: snap7 binds with SO_REUSEPORT, so without a check the two would share the port); a bad
    --ports is exit 2."""
    from cdpm_plan.rig import emulator as em
    from helpers.cli import assert_no_traceback

    tag = uuid.uuid4().hex
    env = {**os.environ, "CDPM_TEST_TAG": tag}
    other = em.EmulatedRig(robot, em.ConstantLoadCell(robot.tension_min_N), robot.length_offset_m * 0 + 3.0,
                           ports={"plc1": free_port}, only=("plc1",))
    with other:
        assert other.plcs[0].transport.port == free_port
        res = subprocess.run([*CDPM, "emulate", str(PROTO), "--ports", f"{free_port},0,0,0"], capture_output=True,
                             text=True, env=env, timeout=120)
    assert res.returncode == 4 and res.stdout == ""
    line, = res.stderr.strip().splitlines()
    assert line.startswith("error: emulated rig: ") and f"plc1: port {free_port} is taken" in line
    assert_no_traceback(res.stderr)
    wait_until(lambda: not tagged(tag), 10, "every emulator process to end")
    res = subprocess.run([*CDPM, "emulate", str(PROTO), "--ports", "1,2"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2 and res.stderr == ("error: --ports '1,2': give 4 TCP port numbers (0-65535), one per PLC "
                                                 "(plc1, plc2, plc3, plc4)\n")


def test_a_killed_plc_process_stops_the_other_plcs(robot, tmp_path, monkeypatch, fast):
    tag = uuid.uuid4().hex
    monkeypatch.setenv("CDPM_TEST_TAG", tag)
    plan = synthetic_setpoints(robot, 3.0, 100.0, amplitude_m=0.02)
    spec = RigSpec(robot, plan.length_m[0], PlannedLoadCell(plan.length_m, plan.tension_N))
    with ProcessRig(spec) as rig:
        assert len(set(rig.pids.values()) | {os.getpid(), rig.supervisor_pid}) == 6
        killed: list[int] = []

        def status(figures: dict) -> None:          # once every PLC executes sample 20: provably mid-run
            if figures["sample"] >= 20 and not killed:
                killed.append(figures["sample"])
                os.kill(rig.pids["plc2"], signal.SIGKILL)

        with pytest.raises(RigError, match=r"^plc2 \(127\.0\.0\.1:\d+ DB10\): .*failed") as info:
            execute(dataclasses.replace(robot, plcs=rig.plcs), plan, "plc", tmp_path / "x.mcap", options=fast,
                    status=status)
        assert killed
        assert info.value.exit_code == 4
    wait_until(lambda: not tagged(tag), 10, "every emulator process to end")
    log = read_execution_log(tmp_path / "x.mcap")
    t_detect = next(e["wall_s"] for e in log.events if "stopping all PLCs" in e["text"])
    stops = {e["plc"]: e["wall_s"] for e in log.events if e["text"] == "STOP written"}
    assert max(stops[n] for n in ("plc1", "plc3", "plc4")) - t_detect <= 0.1
    assert {e["plc"] for e in log.events if "stop written; PLC in HOLD" in e["text"]} == {"plc1", "plc3", "plc4"}


def test_the_sim_target_runs_the_plcs_as_child_processes_and_stops_them(robot, tmp_path, monkeypatch, fast):
    tag = uuid.uuid4().hex
    monkeypatch.setenv("CDPM_TEST_TAG", tag)
    plan = synthetic_setpoints(robot, 1.0, 100.0, amplitude_m=0.02)
    seen: list[int] = []

    def watch():
        while not done.is_set():
            seen.append(len(tagged(tag)))
            time.sleep(0.2)
    done = threading.Event()
    threading.Thread(target=watch, daemon=True).start()
    try:
        res = execute(robot, plan, "sim", tmp_path / "x.mcap", options=fast)
    finally:
        done.set()
    assert res.underruns == 0 and read_execution_log(tmp_path / "x.mcap").summary["outcome"] == "done"
    assert max(seen) == 5                                  # a supervisor and one process per PLC
    assert not tagged(tag)                                 # all stopped when execute returned


def test_killing_the_executor_leaves_no_emulator(tmp_path):
    """`cdpm execute --target sim` killed with SIGKILL mid-run: its emulated PLCs notice and end."""
    from click.testing import CliRunner

    from cdpm_plan.cli.main import cli

    doc = {"name": "hop", "generator": "quintic", "rate": 100, "start": [0, 0, 1.5, 0, 0, 0],
           "limits": {"velocity": [0.05] * 3 + [0.1] * 3, "acceleration": [0.1] * 3 + [0.1] * 3},
           "waypoints": [{"pose": [0.04, 0.03, 1.47, 0, 0, 0], "dwell": 5.0}, {"pose": [0, 0, 1.5, 0, 0, 0]}]}
    (tmp_path / "hop.yaml").write_text(yaml.safe_dump(doc))
    res = CliRunner().invoke(cli, ["plan", str(PROTO), str(tmp_path / "hop.yaml"), "-o", str(tmp_path / "out")])
    assert res.exit_code == 0, res.output
    tag = uuid.uuid4().hex
    env = {**os.environ, "CDPM_TEST_TAG": tag}
    proc = subprocess.Popen([*CDPM, "execute", str(tmp_path / "out" / "plan.mcap"), "--planned-loadcell"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        wait_until(lambda: len(tagged(tag)) >= 6, 90, "the executor's emulator processes")
        time.sleep(1.0)
        assert proc.poll() is None                         # still streaming
        proc.kill()
        proc.wait(timeout=5)
        wait_until(lambda: not tagged(tag), 10, "every emulator process to end after the executor was killed")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in tagged(tag):
            os.kill(pid, signal.SIGKILL)


def test_ctrl_c_while_the_plc_processes_start(robot, tmp_path, monkeypatch, default_sigint):
    """A real SIGINT while `execute` waits for its emulated PLC processes: the supervisor's "ready" is held back
    until the signal is pending, so the signal provably lands during start-up, whatever the machine's load (a
    timer from the call could land before the processes exist or after streaming began)."""
    from cdpm_plan.rig import procs

    tag = uuid.uuid4().hex
    monkeypatch.setenv("CDPM_TEST_TAG", tag)
    plan = synthetic_setpoints(robot, 1.0, 100.0, amplitude_m=0.02)
    sent = threading.Event()
    reader = procs._reader

    def held_reader(proc, out, name):
        if name != "supervisor":
            return reader(proc, out, name)
        inner: queue.Queue = queue.Queue()

        def relay():
            while True:
                msg = inner.get()
                sent.wait(120)                  # nothing reaches the executor before the Ctrl-C is pending
                out.put(msg)
                if "eof" in msg:
                    return
        threading.Thread(target=relay, daemon=True).start()
        return reader(proc, inner, name)

    def interrupt():
        wait_until(lambda: len(tagged(tag)) >= 2, 90, "the supervisor and a PLC process")   # starting
        ctrl_c()
        sent.set()

    monkeypatch.setattr(procs, "_reader", held_reader)
    threading.Thread(target=interrupt, daemon=True).start()
    try:
        with pytest.raises(RigError, match=r"^execution aborted by Ctrl-C before streaming; nothing moved$") as info:
            execute(robot, plan, "sim", tmp_path / "x.mcap")
    finally:
        sent.set()
    assert sent.is_set() and info.value.exit_code == 4
    assert info.value.log_path == str(tmp_path / "x-nothing-moved.mcap") and not (tmp_path / "x.mcap").exists()
    log = read_execution_log(info.value.log_path)
    assert log.complete and log.summary["outcome"] == "aborted" and log.wall_s.size == 0
    wait_until(lambda: not tagged(tag), 10, "every emulator process to end")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
