"""Rig tests' process helpers: a real Ctrl-C, the processes a test started (tagged by environment), waiting."""
from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path


def ctrl_c() -> None:
    """A real SIGINT to the main thread (where Python runs its handler; a terminal's Ctrl-C reaches a process's main
    thread too). It is pending on the main thread when this returns: whatever the caller does next comes after it."""
    signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)


def tagged(tag: str) -> list[int]:
    """Live processes whose environment carries CDPM_TEST_TAG=tag (a test's children, grandchildren ...)."""
    want = f"CDPM_TEST_TAG={tag}".encode()
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit() and int(d) != os.getpid():
            try:
                env = Path(f"/proc/{d}/environ").read_bytes()
                state = Path(f"/proc/{d}/stat").read_text().rsplit(") ", 1)[1][0]
            except (OSError, IndexError):
                continue
            if want in env.split(b"\0") and state != "Z":
                out.append(int(d))
    return out


def wait_until(pred, timeout_s: float, what: str):
    """``pred()``'s first true value, polled every 50 ms; AssertionError after ``timeout_s`` of real time."""
    t_end = time.monotonic() + timeout_s
    while True:
        value = pred()
        if value:
            return value
        assert time.monotonic() < t_end, f"timed out waiting for {what}"
        time.sleep(0.05)
