"""Streaming to the emulated rig over S7 on 127.0.0.1: a normal run and every fault, each bounded in time.

Each fault must end in one clear line (RigError), every PLC told to hold, and a complete, readable log. The tests
that assert timing run the streamer and the emulated PLCs on virtual time (``SteppedClock``): what they see does
not depend on the machine's load. Those that need real time (Ctrl-C from a timer, answers delayed by real sleeps,
socket timeouts) are marked slow.
"""
from __future__ import annotations

import dataclasses
import signal
import socket
import threading
import time
import uuid

import numpy as np
import pytest

from cdpm_plan.description.robot import Plc
from cdpm_plan.errors import RigError
from cdpm_plan.rig import PlannedLoadCell, PlcFaults, SimOptions, execute, read_execution_log
from cdpm_plan.rig.clock import SteppedClock
from cdpm_plan.rig.setpoints import synthetic_setpoints
from helpers.rigproc import ctrl_c, tagged, wait_until


def run_fault(robot, plan, tmp_path, fast, *, target="sim", sim=SimOptions(), bound_s=8.0, match="", clock=None,
              status=None, processes=False):
    """Run, expect a RigError matching ``match`` within ``bound_s``; returns (message, log). The emulated PLCs
    run as a thread of this process (virtual time, test callables) unless ``processes``."""
    log_path = tmp_path / "execute.mcap"
    sim = dataclasses.replace(sim, processes=processes)
    t0 = time.monotonic()
    with pytest.raises(RigError, match=match) as info:
        execute(robot, plan, target, log_path, options=fast, sim=sim, clock=clock, status=status)
    assert time.monotonic() - t0 < bound_s
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    assert info.value.exit_code == 4
    log = read_execution_log(info.value.log_path)
    moved = log.summary["moved"]                 # a run that moved nothing has its own name and replaces nothing
    assert info.value.log_path == str(log_path if moved else tmp_path / "execute-nothing-moved.mcap")
    assert moved or not log_path.exists()
    assert log.complete and log.summary["outcome"] in ("fault", "aborted")
    assert log.summary["message"] and message.startswith(log.summary["message"][:40])
    assert any(e["level"] == "fault" and "stopping all PLCs" in e["text"] for e in log.events)
    return message, log


INPROC = SimOptions(processes=False)     # the emulated PLCs as a thread of this process (virtual time possible)


def test_normal_run_follows_the_plan(robot, plan_1s, tmp_path, fast):
    res = execute(robot, plan_1s, "sim", tmp_path / "execute.mcap", options=fast, clock=SteppedClock(), sim=INPROC)
    assert res.underruns == 0 and res.samples == plan_1s.n_samples
    log = read_execution_log(tmp_path / "execute.mcap")
    assert log.complete and log.summary["outcome"] == "done" and log.summary["underruns"] == 0
    assert (log.plc_state[-1] == "DONE").all() and (log.underruns == 0).all()
    assert log.cable_names == robot.cable_names and log.plc_names == ("plc1", "plc2", "plc3", "plc4")
    assert log.setpoint_batches >= 4
    # one time base: t_s is the plan time of the executing sample
    run = (log.sample >= 0).all(axis=1)
    np.testing.assert_allclose(log.t_s[run], plan_1s.t_s[log.sample[run]])
    np.testing.assert_array_equal(log.counts_planned[run], np.take_along_axis(plan_1s.counts, log.sample[run], 0))
    # the winches lag the plan like a first-order system: error ~ v tau (tau = 20 ms), never more than
    # v (tau + a couple of samples and ticks); at the end, at rest, they are on the final setpoint
    v = np.abs(np.gradient(plan_1s.length_m, axis=0)) * plan_1s.rate_hz
    v_now = np.take_along_axis(v, log.sample[run], 0)
    v_recent = np.max([np.take_along_axis(v, np.maximum(log.sample[run] - j, 0), 0) for j in range(6)], axis=0)
    err = np.abs(log.length_measured_m[run] - log.length_planned_m[run])
    tau = SimOptions().tau_s
    assert (err <= v_recent * (tau + 0.03) + 2e-6).all()
    fast_part = v_now > 0.5 * v.max()
    ratio = err[fast_part] / (v_now[fast_part] * tau)
    assert 0.5 < np.median(ratio) < 1.6
    final = log.length_measured_m[-1] - plan_1s.length_m[-1]
    assert np.abs(final).max() < 1e-5 + v[-5:].max() * tau
    # load cells: the planned tension plus 0.5 N noise
    dev = log.tension_measured_N[run] - log.tension_planned_N[run]
    assert np.abs(dev).max() < 30 and 0.2 < dev[-20:].std() < 1.5


@pytest.mark.slow
def test_ctrl_c_stops_everything(robot, tmp_path, fast, monkeypatch, default_sigint):
    """Real time, the emulated PLCs in their own processes (as `cdpm execute` runs them): a real SIGINT to the main
    thread, sent by another thread once the status callback has seen every PLC execute the plan, 10 s long, so the
    signal provably lands while it runs. Exit 4, one line, every PLC holds, no emulator process left."""
    tag = uuid.uuid4().hex
    monkeypatch.setenv("CDPM_TEST_TAG", tag)
    plan = synthetic_setpoints(robot, 10.0, 100.0, amplitude_m=0.02)
    running = threading.Event()

    def status(figures: dict) -> None:
        if figures["sample"] >= 5:              # the slowest PLC executes sample 5 or later
            running.set()

    def interrupt() -> None:
        if running.wait(120):               # set only while streaming: never a signal after the test
            ctrl_c()

    threading.Thread(target=interrupt, daemon=True).start()
    message, log = run_fault(robot, plan, tmp_path, fast, processes=True, status=status, bound_s=90.0,
                             match=r"^execution aborted by Ctrl-C after \d+\.\d\d s; all PLCs told to hold$")
    assert log.summary["outcome"] == "aborted" and log.summary["moved"] is True
    assert 5 <= log.plc_sample[-1].min() and log.plc_sample[-1].max() < plan.n_samples - 100    # stopped mid-plan
    held = [e for e in log.events if "stop written; PLC in HOLD" in e["text"]]
    assert {e["plc"] for e in held} == {"plc1", "plc2", "plc3", "plc4"}
    wait_until(lambda: not tagged(tag), 10, "every emulator process to end")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_plc_that_disconnects_midway(robot, plan_1s, tmp_path, fast):
    sim = SimOptions(faults={"plc3": PlcFaults(disconnect_after_s=0.3)})
    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=sim, match=r"^plc3 \(127\.0\.0\.1:\d+ DB10\): ",
                             clock=SteppedClock())
    assert "failed" in message
    others = {e["plc"] for e in log.events if "stop written; PLC in HOLD" in e["text"]}
    assert others == {"plc1", "plc2", "plc4"}
    assert any(e["plc"] == "plc3" and "could not write STOP" in e["text"] for e in log.events)
    # it ran 0.3 s (30 samples at 100 Hz) and was noticed at the next PC cycle, 10 ms later
    assert 30 <= log.plc_sample[-1].max() <= 32


def test_plc_that_stops_echoing_the_heartbeat(robot, plan_1s, tmp_path, fast):
    sim = SimOptions(faults={"plc2": PlcFaults(freeze_echo_after_s=0.1)})
    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=sim, clock=SteppedClock(),
                             match=r"^plc2 .*stopped echoing the heartbeat: echo \d+ unchanged for 0\.6[01] s")
    assert "limit 0.6 s" in message


def test_load_cell_out_of_range(robot, plan_1s, tmp_path, fast):
    planned = PlannedLoadCell(plan_1s.length_m, plan_1s.tension_N, noise_N=0.5)
    clock = SteppedClock()

    def loadcell(length_m: np.ndarray) -> np.ndarray:
        out = planned(length_m)
        if clock.now() > 0.4:
            out[4] = 1600.0                       # c5: above 1500 N + 50 N margin
        return out

    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=SimOptions(loadcell=loadcell), clock=clock,
                             match=r"^plc3 .*load cell of cable c5 reads 1600\.0 N at sample \d+")
    assert "outside [-40, 1550] N" in message
    assert np.isclose(log.tension_measured_N[-1, 4], 1600.0)


@pytest.mark.slow
def test_slow_plc_with_50ms_spikes_is_absorbed(robot, plan_1s, tmp_path, fast):
    sim = SimOptions(faults={"plc1": PlcFaults(slow_spike_s=0.05, slow_every_s=0.1)}, processes=False)
    res = execute(robot, plan_1s, "sim", tmp_path / "execute.mcap", options=fast, sim=sim)
    assert res.underruns == 0 and res.latency_max_s >= 0.05     # the spikes did happen
    log = read_execution_log(tmp_path / "execute.mcap")
    assert log.summary["outcome"] == "done" and (log.plc_state[-1] == "DONE").all()
    assert (log.latency_s >= 0.05).sum() >= 5
    assert log.summary["min_buffer_s"] > 0


def plc_robot(robot, port, host="127.0.0.1"):
    plcs = tuple(Plc(p.name, dataclasses.replace(p.transport, host=host, port=port)) if p.name == "plc1" else p
                 for p in robot.plcs)
    return dataclasses.replace(robot, plcs=plcs)


def test_connection_refused_is_quick(robot, plan_1s, tmp_path, fast, free_port):
    message, log = run_fault(plc_robot(robot, free_port), plan_1s, tmp_path, fast, target="plc", bound_s=3.0,
                             match=rf"^plc1 \(127\.0\.0\.1:{free_port} DB10\): cannot connect: .*refused")
    assert log.wall_s.size == 0


@pytest.mark.slow
def test_connection_timeout_is_bounded(robot, plan_1s, tmp_path, fast):
    """A listener that accepts TCP but never answers the ISO handshake."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as mute:
        mute.bind(("127.0.0.1", 0))
        mute.listen(4)
        port = mute.getsockname()[1]
        message, _ = run_fault(plc_robot(robot, port), plan_1s, tmp_path, fast, target="plc", bound_s=4.0,
                               match=r"^plc1 .*: connection timed out after 1 s$")


@pytest.mark.parametrize("fault, match", [
    (PlcFaults(db_number=11), r"^plc2 .*DB10\): identity read \(is the DB there\?\) of bytes 0\.\.7 failed"),
    (PlcFaults(db_size_bytes=4000), r"^plc2 .*DB size check \(the header needs 12384 bytes for 2 axes and 512 "
                                    r"slots\) of bytes 12383\.\.12383 failed"),
    (PlcFaults(protocol_version=1), r"^plc2 .*: protocol version 1, this cdpm speaks version 2: update the PLC "
                                    r"program to version 2 of docs/plc-protocol\.md$"),
    (PlcFaults(magic=0x1234), r"^plc2 .*: not a cdpm rig DB \(magic 0x1234, expected 0xCD9A\)$"),
])
def test_db_problems_are_found_before_anything_moves(robot, plan_1s, tmp_path, fast, fault, match):
    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=SimOptions(faults={"plc2": fault}), match=match)
    assert log.wall_s.size == 0                            # no cycle ran
    assert not any("ARMED" in e["text"] for e in log.events)


def test_start_position_is_checked(robot, plan_1s, tmp_path, fast):
    """A rig not at the plan's first pose does not start (the emulator stands at the plan's start: shift the plan)."""
    shifted = dataclasses.replace(plan_1s, length_m=plan_1s.length_m, counts=plan_1s.counts)
    sim_start = plan_1s.length_m[0].copy()
    sim_start[6] += 0.005
    from cdpm_plan.rig import emulator as em

    rig = em.EmulatedRig(robot, PlannedLoadCell(plan_1s.length_m, plan_1s.tension_N), sim_start)
    with rig:
        robot_at_rig = dataclasses.replace(robot, plcs=rig.plcs)
        message, log = run_fault(robot_at_rig, shifted, tmp_path, fast, target="plc",
                                 match=r"^plc4 .*: cable c7 stands \+5\.0 mm from the plan's first length")
        assert set(rig.states().values()) == {em.p.PlcState.IDLE}


def test_a_log_cut_short_still_reads(robot, plan_1s, tmp_path, fast):
    """A crash leaves the file without its summary: everything up to the last flushed chunk reads back."""
    execute(robot, plan_1s, "sim", tmp_path / "execute.mcap", options=fast, clock=SteppedClock(), sim=INPROC)
    raw = (tmp_path / "execute.mcap").read_bytes()
    full = read_execution_log(tmp_path / "execute.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: int(len(raw) * 0.6)])
    part = read_execution_log(cut)
    assert not part.complete and part.summary is None
    assert 0 < part.wall_s.size < full.wall_s.size
    np.testing.assert_array_equal(part.sample, full.sample[: part.wall_s.size])
    # flushed every 0.2 s: at most that much (plus one cycle) of the part before the cut is lost
    assert full.wall_s[part.wall_s.size] - part.wall_s[-1] < 0.5


def test_not_a_log(tmp_path):
    from cdpm_plan.errors import InputError

    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"hello")
    with pytest.raises(InputError, match="not a cdpm execution log"):
        read_execution_log(bad)


def _foreign_run(rig, name, state, run_id=77):
    """Another PC's run on PLC ``name``: ARMED, or RUNNING at 1 sample/s, with a 60 s watchdog (no heartbeat)."""
    from cdpm_plan.rig import protocol as p
    from cdpm_plan.rig.transports import link_for

    lk = link_for(next(q for q in rig.plcs if q.name == name), connect_timeout_s=1.0, io_timeout_s=0.5)
    lk.connect()
    try:
        layout = lk.handshake()
        ctl = p.Control(5, p.Command.ARM, 60000, 1_000_000, 0, 100, run_id)
        lk.write_control(ctl)
        deadline = time.monotonic() + 3.0
        while lk.read_status().state != p.PlcState.ARMED:
            assert time.monotonic() < deadline
            time.sleep(0.005)
        if state == "RUNNING":
            st = lk.read_status()
            counts = np.repeat(st.actual_counts[None, :], 50, axis=0)
            lk.write_slots(0, counts, np.full(counts.shape, 100.0))
            lk.write_control(dataclasses.replace(ctl, command=p.Command.START))
            while lk.read_status().state != p.PlcState.RUNNING:
                assert time.monotonic() < deadline
                time.sleep(0.005)
        assert lk.read_status().run_id_echo == run_id
    finally:
        lk.close()


@pytest.mark.parametrize("state", ["ARMED", "RUNNING"])
def test_a_plc_running_another_run_is_not_written_at_all(robot, static_1s, tmp_path, fast, state):
    from cdpm_plan.rig import emulator as em
    from cdpm_plan.rig import protocol as p

    rig = em.EmulatedRig(robot, PlannedLoadCell(static_1s.length_m, static_1s.tension_N), static_1s.length_m[0])
    with rig:
        _foreign_run(rig, "plc2", state)
        writes = rig.write_requests()
        assert writes["plc2"] > 0                                   # the counter does count the other PC's writes
        layout = rig._programs[0].layout
        pc_part = [slice(8, 32), slice(layout.ring_offset, layout.db_size)]   # all a PC ever writes
        before = {q.name: rig.db_image(q.name) for q in rig.plcs}
        robot_at_rig = dataclasses.replace(robot, plcs=rig.plcs)
        t0 = time.monotonic()
        with pytest.raises(RigError) as info:
            execute(robot_at_rig, static_1s, "plc", tmp_path / "execute.mcap", options=fast)
        assert time.monotonic() - t0 < 3.0
        err = info.value
        assert err.exit_code == 4 and "\n" not in str(err)
        assert str(err).startswith(f"plc2 (127.0.0.1:") and f"is {state} under run 77" in str(err)
        assert err.where == {"plc": "plc2", "state": state, "run_id": 77}
        assert rig.write_requests() == writes                       # not one write request to any PLC
        for q in rig.plcs:
            after = rig.db_image(q.name)
            for part in pc_part:
                assert after[part] == before[q.name][part], q.name
        assert rig.states()["plc2"] == p.PlcState[state] and rig._programs[1].run_id_echo == 77
        assert {s for n, s in rig.states().items() if n != "plc2"} == {p.PlcState.IDLE}
    log = read_execution_log(tmp_path / "execute-nothing-moved.mcap")
    assert log.summary["moved"] is False
    assert log.complete and log.summary["outcome"] == "fault" and log.wall_s.size == 0
    assert any("nothing was written to any PLC" in e["text"] for e in log.events)


NEVER = 10**6     # slack_samples that switches one side's SLACK check off, to see the other side's


@pytest.mark.parametrize("tension_N", [0.0, 3.0])          # a broken cable, a slack one
def test_a_slack_cable_is_found_by_the_pc(robot, plan_1s, tmp_path, fast, tension_N):
    from cdpm_plan.rig import PlcProgramOptions

    sim = SimOptions(faults={"plc3": PlcFaults(slack_axis=0, slack_at_sample=30, slack_tension_N=tension_N)},
                     program=PlcProgramOptions(slack_samples=NEVER))
    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=sim, clock=SteppedClock(),
                             match=rf"^plc3 .*: fault SLACK: load cell of cable c5 reads {tension_N:.1f} N at sample")
    assert "below 50% of the planned" in message
    # found at the first reading 5 samples (slack_samples) after the first slack reading (the next PC cycle)
    k = int(message.split(" at sample ")[1].split()[0])
    since = int(message.split("since sample ")[1].split(":")[0])
    assert since in (30, 31) and k == since + 5


def test_a_broken_cable_is_found_by_the_plc_program(robot, plan_1s, tmp_path, fast):
    opts = dataclasses.replace(fast, slack_samples=NEVER)
    sim = SimOptions(faults={"plc2": PlcFaults(slack_axis=1, slack_at_sample=40)})
    message, log = run_fault(robot, plan_1s, tmp_path, opts, sim=sim, clock=SteppedClock(),
                             match=r"^plc2 .*: PLC fault SLACK \(0x40\) in state FAULT at sample 45 ")
    assert log.plc_fault[-1, 1] == 64 and log.tension_measured_N[-1, 3] == 0.0


def test_the_slack_floor(robot, static_1s, tmp_path, fast):
    """With the fraction off, a reading below the floor faults and one above it does not."""
    from cdpm_plan.rig import PlcProgramOptions

    off = PlcProgramOptions(slack_samples=NEVER)
    opts = dataclasses.replace(fast, slack_fraction=0.0, slack_floor_N=2.5)
    ok = SimOptions(faults={"plc1": PlcFaults(slack_axis=0, slack_at_sample=10, slack_tension_N=3.0)}, program=off,
                    processes=False)
    res = execute(robot, static_1s, "sim", tmp_path / "ok.mcap", options=opts, sim=ok, clock=SteppedClock())
    assert res.samples == static_1s.n_samples
    low = SimOptions(faults={"plc1": PlcFaults(slack_axis=0, slack_at_sample=10, slack_tension_N=2.0)}, program=off)
    run_fault(robot, static_1s, tmp_path, opts, sim=low, clock=SteppedClock(),
              match=r"^plc1 .*fault SLACK: .* cable c1 reads 2\.0 N")


class SilentLink:
    """Wraps a RigLink; ``after_s`` (virtual time) after it first read RUNNING, every request hangs for ``hang_s``
    and then fails, as a link whose socket stays open but never answers (a blackhole) does until its I/O timeout."""

    def __init__(self, link, clock, after_s: float, hang_s: float) -> None:
        self._link, self._clock, self._after, self._hang = link, clock, after_s, hang_s
        self._t_run: float | None = None
        self.plc_name, self.where = link.plc_name, link.where

    def __getattr__(self, name):
        return getattr(self._link, name)

    def _maybe_hang(self, what: str) -> None:
        if self._t_run is not None and self._clock.now() >= self._t_run + self._after:
            self._clock.sleep_until(self._clock.now() + self._hang)
            self._link.close()
            raise RigError(f"{self.where}: {what} failed: timed out")

    def read_status(self):
        self._maybe_hang("status read")
        st = self._link.read_status()
        if self._t_run is None and st.state.name == "RUNNING":
            self._t_run = self._clock.now()
        return st

    def write_control(self, control, what="control write"):
        self._maybe_hang(what)
        return self._link.write_control(control, what)

    def write_slots(self, first, counts, ff):
        self._maybe_hang("ring write")
        return self._link.write_slots(first, counts, ff)


def test_a_silent_plc_stops_every_other_plc_at_once(robot, plan_1s, tmp_path, fast):
    """plc2 stops answering 0.3 s into the run (its requests hang for io_timeout_s = 0.8 s). The PC notices within
    plc_timeout_s (0.6 s) and every other PLC has STOP within 100 ms of that, long before plc2's request gives
    up; plc2 then gets its STOP after a reconnect."""
    clock = SteppedClock()
    links: list = []

    def wrap(link):
        if link.plc_name == "plc2":
            link = SilentLink(link, clock, after_s=0.3, hang_s=fast.io_timeout_s)
            links.append(link)
        return link

    message, log = run_fault(robot, plan_1s, tmp_path, fast, sim=SimOptions(wrap_link=wrap), clock=clock,
                             match=r"^plc2 .*: PLC does not answer: no status for 0\.6\d s \(limit 0\.6 s\)")
    t_detect = next(e["wall_s"] for e in log.events if "stopping all PLCs" in e["text"])
    stops = {e["plc"]: e["wall_s"] for e in log.events if e["text"] == "STOP written"}
    others = ("plc1", "plc3", "plc4")
    assert max(stops[n] for n in others) - t_detect <= 0.1
    assert "plc2" not in stops            # not reconnected: it holds by its own watchdog
    assert any(e["plc"] == "plc2" and "holds by its own watchdog" in e["text"] for e in log.events)
    held = {e["plc"] for e in log.events if "stop written; PLC in HOLD" in e["text"]}
    assert held >= set(others)


@pytest.mark.slow
def test_a_blackholed_plc_stops_every_other_plc_within_100_ms(robot, plan_1s, tmp_path, fast):
    """Real time and real sockets: plc2 is reached through a proxy that stops forwarding (its socket stays open)
    once every PLC executes sample 20 or later (the status callback; a timer from the call could land before
    START on a loaded machine). The PC notices within plc_timeout_s; every other PLC has STOP within 100 ms."""
    from cdpm_plan.rig import emulator as em
    from cdpm_plan.rig.setpoints import synthetic_setpoints
    from helpers.blackhole import Blackhole

    plan = synthetic_setpoints(robot, 3.0, 100.0, amplitude_m=0.02)      # still running when the fault is seen
    rig = em.EmulatedRig(robot, PlannedLoadCell(plan.length_m, plan.tension_N), plan.length_m[0])
    with rig:
        plc2 = next(q for q in rig.plcs if q.name == "plc2")
        with Blackhole(plc2.transport.port) as hole:
            plcs = tuple(Plc(q.name, dataclasses.replace(q.transport, port=hole.port)) if q.name == "plc2" else q
                         for q in rig.plcs)
            def status(figures: dict) -> None:
                if figures["sample"] >= 20 and hole.muted_at is None:
                    hole.mute()

            message, log = run_fault(dataclasses.replace(robot, plcs=plcs), plan, tmp_path, fast, target="plc",
                                     status=status, match=r"^plc2 .*: PLC does not answer: no status for")
            assert hole.muted_at is not None
        states = rig.states()
        assert {states[n] for n in ("plc1", "plc3", "plc4")} == {em.p.PlcState.HOLD}
    t_detect = next(e["wall_s"] for e in log.events if "stopping all PLCs" in e["text"])
    stops = {e["plc"]: e["wall_s"] for e in log.events if e["text"] == "STOP written"}
    assert max(stops[n] for n in ("plc1", "plc3", "plc4")) - t_detect <= 0.1
    held = {e["plc"] for e in log.events if "stop written; PLC in HOLD" in e["text"]}
    assert held >= {"plc1", "plc3", "plc4"}


def test_the_stepped_clock():
    """Virtual time jumps to the earliest wake-up once every participant sleeps, and stands still while one works."""
    clock = SteppedClock()
    seen: dict[str, list[float]] = {"a": [], "b": []}

    def run(name: str, period: float, n: int) -> None:
        with clock.participant():
            t = 0.0
            for _ in range(n):
                t += period
                clock.sleep_until(t)
                seen[name].append(clock.now())
                time.sleep(0.002)                      # real work: no virtual time passes
    threads = [threading.Thread(target=run, args=("a", 0.002, 50)), threading.Thread(target=run, args=("b", 0.01, 10))]
    with clock.participant():                          # hold time still until both have started
        for t in threads:
            t.start()
        time.sleep(0.05)
    for t in threads:
        t.join(10)
    np.testing.assert_allclose(seen["a"], 0.002 * np.arange(1, 51), atol=1e-12)
    np.testing.assert_allclose(seen["b"], 0.01 * np.arange(1, 11), atol=1e-12)
    assert clock.now() == pytest.approx(0.1)


class SlowRingLink:
    """Wraps a RigLink; every ring write takes ``s_per_sample`` of virtual time per sample it carries (a PC slowed
    down by other jobs: its requests take time)."""

    def __init__(self, link, clock, s_per_sample: float) -> None:
        self._link, self._clock, self._s = link, clock, s_per_sample
        self.plc_name, self.where = link.plc_name, link.where

    def __getattr__(self, name):
        return getattr(self._link, name)

    def write_slots(self, first_sample, counts, tension_ff_N):
        self._clock.sleep_until(self._clock.now() + self._s * counts.shape[0])
        return self._link.write_slots(first_sample, counts, tension_ff_N)


def test_a_long_buffer_is_filled_without_tripping_the_plc_watchdog(robot, tmp_path, fast):
    """A 1 s buffer at 1 kHz, ring writes at 0.2 ms per sample (virtual time): filling the four rings before START
    takes 0.8 s, beyond the 250 ms watchdog that runs from ARM. The PC fills a slice of every ring at a time with a
    fresh heartbeat to every PLC in between, so the run completes."""
    from cdpm_plan.rig.fromplan import ring_slots_for
    from cdpm_plan.rig.setpoints import synthetic_setpoints

    clock = SteppedClock()
    sp = synthetic_setpoints(robot, 1.5, 1000.0, amplitude_m=0.01)
    opts = dataclasses.replace(fast, lookahead_s=1.0, watchdog_ms=250)
    sim = SimOptions(processes=False, ring_slots=ring_slots_for(1.0, 1000.0),
                     wrap_link=lambda lk: SlowRingLink(lk, clock, 2e-4))
    res = execute(robot, sp, "sim", tmp_path / "x.mcap", options=opts, sim=sim, clock=clock)
    assert res.underruns == 0
    log = read_execution_log(tmp_path / "x.mcap")
    assert log.summary["outcome"] == "done" and (log.plc_state[-1] == "DONE").all()


def test_followers_alone_leave_virtual_time_where_it_is():
    """An emulated PLC (a follower) never advances virtual time on its own: alone on the clock it waits, however
    long in real time; a driver sleeping on the clock moves time on, and the follower wakes at its own time."""
    clock = SteppedClock()
    woke: list[float] = []
    stop = threading.Event()

    def plc() -> None:
        with clock.participant(follower=True):
            clock.sleep_until(1.0, stop)
            woke.append(clock.now())
            clock.sleep_until(5.0, stop)             # until stopped: nobody drives time that far

    t = threading.Thread(target=plc)
    t.start()
    try:
        time.sleep(0.2)                              # real time passes, no driver: virtual time stands still
        assert clock.now() == 0.0 and woke == []
        clock.sleep_until(0.5)                       # this thread drives (it sleeps on the clock)
        assert clock.now() == 0.5 and woke == []
        clock.sleep_until(2.0)
        assert woke == [1.0] and clock.now() == 2.0
        time.sleep(0.1)
        assert clock.now() == 2.0                    # the follower alone again
    finally:
        stop.set()
        t.join(5)
    assert not t.is_alive()


def test_the_pc_leaves_command_none_after_a_run(robot, static_1s, tmp_path, fast):
    from cdpm_plan.rig import emulator as em
    from cdpm_plan.rig import protocol as p

    clock = SteppedClock()
    rig = em.EmulatedRig(robot, PlannedLoadCell(static_1s.length_m, static_1s.tension_N), static_1s.length_m[0],
                         clock=clock)
    with rig:
        execute(dataclasses.replace(robot, plcs=rig.plcs), static_1s, "plc", tmp_path / "x.mcap", options=fast,
                clock=clock)
        assert set(rig.states().values()) == {p.PlcState.DONE}
        for q in rig.plcs:
            assert p.decode_control(rig.db_image(q.name)).command == p.Command.NONE
        t_end = clock.now()        # nobody drives the clock any more: the PLC programs do not race ahead alone
        time.sleep(0.2)            # (they used to, holding their DB locks, and stalled the PC's last writes)
        assert clock.now() == t_end


def test_a_run_that_moved_nothing_replaces_no_log(robot, plan_1s, tmp_path, fast, free_port):
    from cdpm_plan.rig.logname import default_log_path, latest_log

    good = tmp_path / "execute-a.mcap"
    execute(robot, plan_1s, "sim", good, options=fast, clock=SteppedClock(), sim=INPROC)
    before = good.read_bytes()
    with pytest.raises(RigError, match="cannot connect") as info:          # fails before anything moved
        execute(plc_robot(robot, free_port), plan_1s, "plc", good, options=fast)
    assert good.read_bytes() == before
    assert info.value.log_path == str(tmp_path / "execute-a-nothing-moved.mcap")
    log = read_execution_log(info.value.log_path)
    assert log.complete and log.summary["moved"] is False and log.summary["outcome"] == "fault"
    assert read_execution_log(good).summary["moved"] is True
    assert latest_log(tmp_path) == good                                    # what `cdpm report` shows
    first = default_log_path(tmp_path, now_s=0.0)
    assert first.name == "execute-19700101T000000Z.mcap"
    first.write_bytes(b"")
    assert default_log_path(tmp_path, now_s=0.0).name == "execute-19700101T000000Z-2.mcap"
