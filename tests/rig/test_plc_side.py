"""The emulated PLC program driven by hand over S7: state machine, PLC watchdog, underrun and step checks.

The emulator runs on virtual time (SteppedClock) and this test's thread takes part in it: the elapsed times and the
samples asserted below are those of the PLC program, whatever the machine's load."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.rig import protocol as p
from cdpm_plan.rig.clock import SteppedClock
from cdpm_plan.rig.emulator import EmulatedRig, PlannedLoadCell
from cdpm_plan.rig.transports import link_for


@pytest.fixture
def clock():
    c = SteppedClock()
    with c.participant():           # this test's thread: virtual time stands still while it talks to the PLC
        yield c


@pytest.fixture
def rig(robot, static_1s, clock):
    r = EmulatedRig(robot, PlannedLoadCell(static_1s.length_m, static_1s.tension_N), static_1s.length_m[0],
                    clock=clock)
    r.start()
    try:
        yield r
    finally:
        with_time_running(clock, r.stop)


def with_time_running(clock, fn):
    """Call fn (which waits for the emulator's thread) from a thread that does not hold virtual time still."""
    import threading

    t = threading.Thread(target=fn)
    t.start()
    while t.is_alive():
        clock.sleep_until(clock.now() + 0.01)
        t.join(0.001)


@pytest.fixture
def link(rig, clock):
    lk = link_for(rig.plcs[0], connect_timeout_s=1.0, io_timeout_s=0.5)
    lk.clock = clock                # the time base of wait_for
    lk.connect()
    try:
        lk.handshake()
        yield lk
    finally:
        lk.close()


def control(link, hb, command, period_us=10_000, watchdog_ms=100, end=100):
    link.write(p.CONTROL_OFFSET, p.encode_control(p.Control(hb, command, watchdog_ms, period_us, 0, end, 42)))


HB_WATCHDOG_MS = 1000   # while this test keeps the heartbeat going: generous, so that a loaded machine's stall
#                         of this polling loop is not taken for a lost PC (the watchdog has its own test)


def wait_for(link, pred, timeout_s=3.0, hb=None):
    """Poll the status every 5 ms of virtual time until pred(status) (bounded); with ``hb`` keep the heartbeat
    going."""
    clock = link.clock
    t_end = clock.now() + timeout_s
    k = 1000
    while True:
        if hb is not None:
            k += 1
            link.write(p.CONTROL_OFFSET, p.encode_control(p.Control(k, hb, HB_WATCHDOG_MS, 10_000, 0, 100, 42)))
        st = link.read_status()
        if pred(st):
            return st
        assert clock.now() < t_end, f"timed out in {st.state.name} fault {st.fault!r}"
        clock.sleep_until(clock.now() + 0.005)


def test_server_is_bound_to_loopback_only(rig):
    for g in rig._programs:
        assert g.server.server_socket.getsockname()[0] == "127.0.0.1"


def test_arm_then_plc_watchdog_holds(link, rig):
    control(link, 1, p.Command.ARM)
    st = wait_for(link, lambda s: s.state == p.PlcState.ARMED)
    assert st.run_id_echo == 42 and st.heartbeat_echo == 1
    t0 = link.clock.now()
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT)     # no more heartbeats
    assert st.fault == p.Fault.PC_WATCHDOG
    assert 0.1 < link.clock.now() - t0 <= 0.11                     # watchdog_ms = 100, 2 ms scans, 5 ms polls
    control(link, 2, p.Command.RESET)
    st = wait_for(link, lambda s: s.state == p.PlcState.IDLE)
    assert st.fault == p.Fault.NONE


def test_bad_config_is_refused(link):
    control(link, 1, p.Command.ARM, period_us=0)
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT)
    assert st.fault == p.Fault.BAD_CONFIG


def fill(link, static, first, m, bump=0):
    counts = static.counts[first:first + m, :2].copy()
    counts[:, 0] += bump
    for off, data in p.encode_slots(link.layout, first, counts, static.tension_N[first:first + m, :2],
                                    link.max_write_bytes):
        link.write(off, data)


def test_underrun_faults_at_the_first_missing_sample(link, static_1s):
    control(link, 1, p.Command.ARM)
    wait_for(link, lambda s: s.state == p.PlcState.ARMED, hb=p.Command.ARM)
    fill(link, static_1s, 0, 10)                     # 10 samples = 100 ms of plan, then nothing
    t0 = link.clock.now()
    st = wait_for(link, lambda s: s.state != p.PlcState.ARMED, hb=p.Command.START)
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT, hb=p.Command.START)
    elapsed = link.clock.now() - t0
    assert st.fault == p.Fault.UNDERRUN and st.current_sample == 9 and st.underruns >= 1
    assert 0.1 <= elapsed <= 0.11                    # consumed at the plan rate, 10 ms per sample (2 ms scans, 5 ms polls)


def test_a_setpoint_step_beyond_the_winch_faults(link, static_1s):
    control(link, 1, p.Command.ARM)
    wait_for(link, lambda s: s.state == p.PlcState.ARMED, hb=p.Command.ARM)
    fill(link, static_1s, 0, 5)
    # 2 v_max period = 2 x 1 m/s x 10 ms = 20 mm; a 30 mm step at sample 5
    fill(link, static_1s, 5, 20, bump=int(0.03 * 4.172e6))
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT, hb=p.Command.START)
    assert st.fault == p.Fault.SETPOINT_STEP and st.current_sample == 4


def test_stop_holds_at_the_actual_position(link, static_1s, rig):
    control(link, 1, p.Command.ARM)
    wait_for(link, lambda s: s.state == p.PlcState.ARMED, hb=p.Command.ARM)
    ramp = static_1s.counts[:50, :2].copy()
    ramp[:, 0] += (np.arange(50) ** 2 * 200).astype(np.int64)   # accelerating pay-out on axis 0
    for off, data in p.encode_slots(link.layout, 0, ramp, static_1s.tension_N[:50, :2], link.max_write_bytes):
        link.write(off, data)
    wait_for(link, lambda s: s.current_sample >= 20, hb=p.Command.START)
    st = wait_for(link, lambda s: s.state == p.PlcState.HOLD, hb=p.Command.STOP)
    held = st.actual_counts[0]
    link.clock.sleep_until(link.clock.now() + 0.1)
    st2 = wait_for(link, lambda s: True, hb=p.Command.STOP)
    assert abs(st2.actual_counts[0] - held) <= 1 and st2.setpoint_counts[0] == st2.actual_counts[0]
    assert ramp[10, 0] < held < ramp[49, 0]          # stopped part-way, behind the setpoint by the lag


def test_v2_the_configuration_is_latched_at_arm(link):
    """A watchdog_ms written after ARM does not change the armed watchdog (100 ms)."""
    control(link, 1, p.Command.ARM, watchdog_ms=100)
    wait_for(link, lambda s: s.state == p.PlcState.ARMED)
    t0 = link.clock.now()
    control(link, 1, p.Command.ARM, watchdog_ms=5000)            # same heartbeat: the PC went silent
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT)
    assert st.fault == p.Fault.PC_WATCHDOG and link.clock.now() - t0 <= 0.11


def test_v2_the_start_sample_is_checked_against_the_actual_position(link, static_1s):
    control(link, 1, p.Command.ARM)
    wait_for(link, lambda s: s.state == p.PlcState.ARMED, hb=p.Command.ARM)
    fill(link, static_1s, 0, 20, bump=int(0.03 * 4.172e6))        # 30 mm away from where the winch stands
    st = wait_for(link, lambda s: s.state == p.PlcState.FAULT, hb=p.Command.START)
    assert st.fault == p.Fault.SETPOINT_STEP and st.current_sample == -1


def test_v2_states_commands_and_flags(link, static_1s):
    st = link.read_status()
    assert st.state == p.PlcState.IDLE and not (st.axis_status & p.AxisStatus.ENABLED).any()
    wait_for(link, lambda s: s.state == p.PlcState.IDLE, hb=p.Command.STOP)    # STOP in IDLE: nothing happens
    control(link, 1, p.Command.ARM)
    st = wait_for(link, lambda s: s.state == p.PlcState.ARMED, hb=p.Command.ARM)
    assert (st.axis_status & p.AxisStatus.ENABLED).all() and st.underruns == 0
    fill(link, static_1s, 0, 100)
    st = wait_for(link, lambda s: s.state == p.PlcState.DONE, hb=p.Command.START)
    assert st.current_sample == 99 and st.underruns == 0
    wait_for(link, lambda s: s.state == p.PlcState.DONE, hb=p.Command.ARM)     # ARM in DONE: ignored
    st = wait_for(link, lambda s: s.state == p.PlcState.IDLE, hb=p.Command.RESET)
    assert st.current_sample == -1 and st.fault == p.Fault.NONE
