"""Clocks for the streamer and the emulated PLCs: real time, or virtual time that advances only when every
participating thread sleeps.

``RealClock`` is the monotonic clock. ``SteppedClock`` is a discrete-event clock: the threads that take part in a
run (the streamer's monitor and PLC workers, the emulator's scan thread) register with ``participant()``; virtual
time stands still while any of them works (socket requests included, whatever their real duration) and jumps to the
earliest wake-up once all of them sleep. A run on a SteppedClock therefore sees the same timing on an idle machine
and under load: the rig tests that assert timing run on it. Time that only real waiting can show (a request that
never returns, a killed process) needs the RealClock.

The emulated PLCs take part as *followers* (``participant(follower=True)``): they never advance time on their own.
Without a driver (a participant that is not a follower, or any other thread sleeping on the clock) virtual time
stands still and the followers wait. Otherwise a PLC program alone on the clock would jump from scan to scan as fast
as the CPU allows, holding its DB lock and the interpreter lock nearly all the time, and a request from a thread
outside virtual time (the PC's last control write after a run, a test reading a DB) would wait on it for up to a
second of real time on a loaded machine (measured: p99 159 ms, max 368 ms for a control write, against 4 / 10 ms
while the writer takes part).
"""
from __future__ import annotations

import threading
import time
from contextlib import contextmanager
from typing import Iterator, Protocol


class Clock(Protocol):
    """Seconds on some monotonic time base."""

    def now(self) -> float: ...

    def sleep_until(self, t: float, wake: threading.Event | None = None) -> None:
        """Return at time ``t`` or, on a RealClock, as soon as ``wake`` is set."""

    def participant(self, follower: bool = False) -> "contextmanager[None]":
        """Context in which the calling thread takes part in advancing time (no-op on a RealClock); a follower
        never advances it on its own (the emulated PLCs)."""


class RealClock:
    """The monotonic clock (time.perf_counter)."""

    def now(self) -> float:
        return time.perf_counter()

    def sleep_until(self, t: float, wake: threading.Event | None = None) -> None:
        pause = t - time.perf_counter()
        if pause <= 0:
            return
        if wake is None:
            time.sleep(pause)
        else:
            wake.wait(pause)

    @contextmanager
    def participant(self, follower: bool = False) -> Iterator[None]:
        yield


class SteppedClock:
    """Virtual time (s from ``start``) that advances when every participant sleeps (see the module docstring).

    A thread that is not a participant takes part only while it sleeps (as a driver). A ``wake`` event is polled
    every ``poll_s`` of real time, so that a run can be stopped even while virtual time stands still.
    """

    def __init__(self, start: float = 0.0, poll_s: float = 0.05) -> None:
        self._t = float(start)
        self._poll_s = float(poll_s)
        self._lock = threading.Lock()
        self._running: dict[int, int] = {}        # participant thread -> nesting depth
        # sleeping thread -> (wake-up time, its depth, its own condition on the clock's lock): a jump wakes only
        # the threads that are due (waking every sleeper at every jump cost ~20 % of a run's interpreter time)
        self._sleeping: dict[int, tuple[float, int, threading.Condition]] = {}
        self._followers: dict[int, int] = {}      # follower thread -> nesting depth of its follower contexts

    def now(self) -> float:
        return self._t

    @contextmanager
    def participant(self, follower: bool = False) -> Iterator[None]:
        me = threading.get_ident()
        with self._lock:
            self._running[me] = self._running.get(me, 0) + 1
            if follower:
                self._followers[me] = self._followers.get(me, 0) + 1
        try:
            yield
        finally:
            with self._lock:
                depth = self._running.pop(me) - 1
                if depth:
                    self._running[me] = depth
                if follower:
                    left = self._followers.pop(me) - 1
                    if left:
                        self._followers[me] = left
                self._advance()

    def sleep_until(self, t: float, wake: threading.Event | None = None) -> None:
        me = threading.get_ident()
        with self._lock:
            if t <= self._t:
                return
            depth = self._running.pop(me, 0)
            mine = threading.Condition(self._lock)
            self._sleeping[me] = (t, depth, mine)
            try:
                self._advance()
                while me in self._sleeping:
                    if wake is not None and wake.is_set():
                        break
                    mine.wait(self._poll_s if wake is not None else None)
            finally:                   # woken early (wake, or an exception such as Ctrl-C): running again
                if self._sleeping.pop(me, None) is not None and depth:
                    self._running[me] = depth
                self._advance()

    def _advance(self) -> None:
        """With every participant asleep and a driver among the sleepers: jump to the earliest wake-up and wake
        whoever is due (lock held). A woken participant counts as running from here on, so time cannot jump again
        before it has run. Followers alone leave time where it is."""
        if self._running or not self._sleeping or all(ident in self._followers for ident in self._sleeping):
            return
        self._t = max(self._t, min(t for t, _, _ in self._sleeping.values()))
        for ident, (t, depth, cond) in list(self._sleeping.items()):
            if t <= self._t:
                del self._sleeping[ident]
                if depth:
                    self._running[ident] = depth
                cond.notify()
