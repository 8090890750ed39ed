"""SIGINT, SIGTERM and SIGHUP handled alike by every command: the signal becomes an `Interrupted` exception
(a KeyboardInterrupt, so that everything that cleans up on Ctrl-C cleans up on the others too: no result, no
temporary folder, children stopped), further signals are ignored while that cleanup runs, and the CLI prints one
line and exits 128 + the signal number (130, 143, 129); `execute` turns it into its own abort (exit 4).
"""
from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

SIGNALS = tuple(s for s in (getattr(signal, n, None) for n in ("SIGINT", "SIGTERM", "SIGHUP")) if s is not None)


class Interrupted(KeyboardInterrupt):
    """A signal asked the process to stop; `signum` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def _stop(signum, frame) -> None:
    for s in SIGNALS:                       # one signal is enough: let the cleanup finish
        signal.signal(s, signal.SIG_IGN)
    raise Interrupted(signum)


@contextlib.contextmanager
def handled() -> Iterator[None]:
    """Within: the three signals raise Interrupted (main thread only; elsewhere nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in SIGNALS}
    for s in SIGNALS:
        if old[s] is not signal.SIG_IGN or s == signal.SIGINT:   # a SIGHUP ignored by nohup stays ignored
            signal.signal(s, _stop)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
