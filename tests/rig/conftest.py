"""Rig fixtures: the prototype robot, short synthetic plans, fast timeouts, free loopback ports."""
from __future__ import annotations

import signal
import socket

import pytest

from cdpm_plan.rig.setpoints import synthetic_setpoints
from cdpm_plan.rig.stream import StreamOptions



@pytest.fixture(scope="session")
def robot(prototype):
    """The rig tests' robot: the paper's prototype (it has winches and PLCs)."""
    return prototype


@pytest.fixture(scope="session")
def plan_1s(robot):
    """1 s of smooth motion at 100 Hz for the 8 cables (cable speeds up to ~0.2 m/s)."""
    return synthetic_setpoints(robot, 1.0, 100.0, amplitude_m=0.02)


@pytest.fixture(scope="session")
def static_1s(robot):
    """1 s at rest at 100 Hz: any change made by a test is the only motion."""
    return synthetic_setpoints(robot, 1.0, 100.0, amplitude_m=0.0)


@pytest.fixture
def fast():
    """Timeouts short enough for tests, long enough for a 2-core machine loaded by other jobs (stalls of 0.2 s)."""
    return StreamOptions(lookahead_s=0.5, plc_timeout_s=0.6, watchdog_ms=800, connect_timeout_s=1.0,
                         io_timeout_s=0.8, state_timeout_s=2.0, finish_timeout_s=2.0, flush_every_s=0.2)


@pytest.fixture
def free_port():
    """A TCP port on 127.0.0.1 that nothing listens on (bound by the OS, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def default_sigint():
    """SIGINT raises KeyboardInterrupt in this process during the test, whatever it inherited: a background job of a
    non-interactive shell (`pytest ... &`, a script's job) starts with SIGINT ignored, Python then installs no
    handler, and neither a real SIGINT nor ``_thread.interrupt_main`` does anything (the tests' "DID NOT RAISE")."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)

