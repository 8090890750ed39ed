"""The PC side of the protocol: connect, arm, fill the rings ahead, start all PLCs together, stream, stop.

Before anything is written, every PLC's header is read (ownership: a PLC ARMED or RUNNING under another run id is
left alone, and so are all the others). While streaming, every PLC has its own worker thread: every ``cycle_s`` it
reads status and feedback (one request), checks them, tops the ring up to ``lookahead_s`` ahead of the sample the
PLC executes and writes the control words with a new heartbeat. A monitor thread (the caller's) watches the
workers: a link that has not answered for ``plc_timeout_s`` (a silent PLC, whose worker is stuck in a request), the
PLCs' skew, the target's health and the end of the run. The first fault anywhere (a lost, silent or faulted PLC, a
load cell out of range or slack, a PLC out of step, Ctrl-C) wakes every worker at once and each writes STOP (hold)
to its own PLC, so that one silent link never delays the others' STOP. Time comes from a ``rig.clock`` clock.
"""
from __future__ import annotations

import itertools
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..description.robot import Robot
from ..errors import RigError
from . import protocol as p
from . import defaults
from .clock import Clock, RealClock
from .link import RigLink
from .log import ExecutionLogWriter
from .setpoints import Setpoints, counts_per_metre


@dataclass(frozen=True)
class StreamOptions:
    """Timing and safety settings of a run (s, N, m)."""

    cycle_s: float = 0.01             # PC cycle
    lookahead_s: float = defaults.BUFFER_S               # how far ahead of the executing sample rings are filled
    plc_timeout_s: float = defaults.WATCHDOG_MS * 1e-3   # PC watchdog: no answer, or an unchanged echo, this long
    watchdog_ms: int = defaults.WATCHDOG_MS              # PLC watchdog: the PLC holds when the heartbeat stops
    connect_timeout_s: float = 3.0
    io_timeout_s: float = 1.0
    tension_margin_N: float = 50.0    # load cells must read within [tension_min - margin, tension_max + margin]
    slack_fraction: float = 0.5       # a load cell below this fraction of the planned tension ...
    slack_floor_N: float = 1.0        # ... or below this floor ...
    slack_samples: int = 5            # ... while the PLC executes this many samples is a slack or broken cable
    start_tolerance_m: float = 0.002  # every winch must stand this close to the first setpoint
    max_skew_s: float = 0.05          # PLCs may be this far apart in plan time ...
    skew_persist_s: float = 0.2       # ... for no longer than this (a single late PLC scan is no fault)
    state_timeout_s: float = 2.0      # waiting for a PLC to reach IDLE / ARMED
    finish_timeout_s: float = 10.0    # after the plan's duration, waiting for every PLC to report DONE
    flush_every_s: float = 0.5
    status_every_s: float = 0.2       # how often the operator's status line (if any) is refreshed


@dataclass(frozen=True)
class ExecutionResult:
    """A run that finished: what it streamed and how well (s)."""

    log_path: str
    target: str
    cycles: int
    samples: int
    duration_s: float
    underruns: int
    latency_p50_s: float
    latency_p99_s: float
    latency_max_s: float
    min_buffer_s: float | None    # least time buffered ahead while streaming (None: the plan fit the buffer)
    skew_p50_s: float | None      # median spread of the PLCs' plan times (PC estimate, +- half a sample)


class _Feed:
    """What the PC knows about one PLC while streaming (written by its worker, read by the monitor)."""

    def __init__(self, link: RigLink, cables: np.ndarray) -> None:
        self.link = link
        self.name = link.plc_name
        self.cables = cables                  # (n_axes,) robot cable index per axis, -1 unused
        self.written = 0                      # next sample to write into the ring
        self.status: p.Status | None = None
        self.last_echo = -1
        self.echo_t: float | None = None      # clock time the echo last changed
        self.answer_t = 0.0                   # clock time of the last answer to a status read
        self.latency_s = 0.0                  # of the last status read
        self.cycle_latency_s = 0.0            # longest PC cycle (read, ring writes, control) since the monitor's last
                                              # log line (the monitor resets it)
        self.t_mid = 0.0
        self.buffer = 0                       # samples in the ring ahead of the executing one, before the top-up
        self.state = p.PlcState.IDLE
        self.slack_since: np.ndarray | None = None   # (n_axes,) first sample of the current slack, -1 none
        self.thread: threading.Thread | None = None
        self.silent = False                   # the monitor found it silent: its link is closed, not reconnected

    @property
    def used(self) -> np.ndarray:
        return self.cables >= 0


class _LockedLog:
    """The log shared by the workers and the monitor (the MCAP writer is not thread-safe)."""

    def __init__(self, log: ExecutionLogWriter) -> None:
        self._log = log
        self._lock = threading.Lock()

    def write(self, topic: str, message: dict) -> None:
        with self._lock:
            self._log.write(topic, message)

    def maybe_flush(self, now: float) -> None:
        with self._lock:
            self._log.maybe_flush(now)


class Streamer:
    """Streams ``setpoints`` over ``links`` (one RigLink per PLC that drives a winch, any transport) and logs to
    ``log``. The links are made by the caller (a target, rig.targets); the streamer knows no vendor."""

    def __init__(self, robot: Robot, sp: Setpoints, links: list[RigLink], log: ExecutionLogWriter,
                 options: StreamOptions, target: str, health: Callable[[], None] | None = None,
                 clock: Clock | None = None, status: Callable[[dict], None] | None = None) -> None:
        self.robot, self.sp, self.opt, self.target = robot, sp, options, target
        self.log = _LockedLog(log)
        self.health = health or (lambda: None)
        self.status = status                  # called by the monitor every status_every_s with live figures
        self._status_t = -math.inf
        self.clock = clock or RealClock()
        self.cpm = counts_per_metre(robot)
        self.period_us = int(round(1e6 / sp.rate_hz))
        self.end = sp.n_samples
        self.t_origin = self.clock.now()
        self._hb = itertools.count(1)
        self.heartbeat = 0
        self.run_id = int(time.time_ns() // 1000) & 0x7FFFFFFF
        self.feeds: list[_Feed] = []
        for link in links:
            idx = [i for i, c in enumerate(robot.cables) if c.winch.plc == link.plc_name]
            if not idx:
                continue
            n_axes = max(robot.cables[i].winch.axis for i in idx) + 1
            cables = np.full(n_axes, -1)
            for i in idx:
                cables[robot.cables[i].winch.axis] = i
            self.feeds.append(_Feed(link, cables))
        self.logged_latency: list[float] = []       # per logged cycle: what cycles.cycle_stats counts
        self.logged_executing: list[bool] = []
        self.min_buffer = math.inf
        self.cycles = 0
        self.spreads: list[float] = []
        self.skew_since: float | None = None
        self.command = p.Command.NONE
        self.writable = False                 # set by check_ownership: until then nothing is written to any PLC
        self.started = False                  # START was (being) written: the rig may have moved
        self.fault: BaseException | None = None   # the first fault while streaming (RigError or KeyboardInterrupt)
        self.fault_t: float | None = None         # when it was detected (clock)
        self.halt = threading.Event()             # set on the first fault or at the end: the workers stop
        self.stopped = False                      # STOP was written by the workers: stop_all has nothing to do
        self.stop_times: dict[str, float] = {}    # PLC -> clock time its STOP was written
        self.start_t: float | None = None         # now() when START was written: plan time 0
        self.tracked: list[tuple[float, np.ndarray, np.ndarray]] = []   # (now(), sample, measured length) of the
        #                                           cycles where every PLC executed the plan: the log's scene

    # helpers -----------------------------------------------------------------------------------------------------
    def now(self) -> float:
        return self.clock.now() - self.t_origin

    def event(self, text: str, plc: str = "", level: str = "info") -> None:
        self.log.write("/rig/event", {"wall_s": self.now(), "level": level, "plc": plc, "text": text})

    def control(self, feed: _Feed, command: p.Command) -> None:
        if not self.writable:
            raise RigError(f"{feed.link.where}: internal error: a write before the ownership check")
        self.heartbeat = next(self._hb)
        ctl = p.Control(self.heartbeat, command, self.opt.watchdog_ms, self.period_us, 0, self.end, self.run_id)
        feed.link.write_control(ctl, f"control write ({command.name})")

    def read(self, feed: _Feed) -> p.Status:
        t0 = self.clock.now()
        st = feed.link.read_status()
        t1 = self.clock.now()
        feed.latency_s, feed.t_mid, feed.answer_t = t1 - t0, 0.5 * (t0 + t1), t1
        if st.heartbeat_echo != feed.last_echo:
            feed.last_echo, feed.echo_t = st.heartbeat_echo, t1
        if st.state != feed.state:
            self.event(f"state {feed.state.name} -> {st.state.name}" + (f" (fault {st.fault!r})" if st.fault else ""),
                       feed.name, "fault" if st.state == p.PlcState.FAULT else "info")
            feed.state = st.state
        feed.status = st
        return st

    def check(self, feed: _Feed, st: p.Status, expect: tuple[p.PlcState, ...]) -> None:
        """Raise RigError for a PLC fault, an unexpected state, a silent PLC or a load cell out of range."""
        where = feed.link.where
        k = st.current_sample
        at = f" at sample {k} (t = {self.sp.t_s[k]:.3f} s)" if 0 <= k < self.end else ""
        if st.fault or st.state == p.PlcState.FAULT:
            names = "|".join(f.name for f in p.Fault if f and f in st.fault) or "none"
            raise RigError(f"{where}: PLC fault {names} (0x{int(st.fault):X}) in state {st.state.name}{at}")
        if st.state not in expect:
            raise RigError(f"{where}: PLC in state {st.state.name}{at}, expected {'/'.join(s.name for s in expect)}")
        silent = self.clock.now() - (feed.echo_t if feed.echo_t is not None else self.clock.now())
        if silent > self.opt.plc_timeout_s:
            raise RigError(f"{where}: PLC stopped echoing the heartbeat: echo {st.heartbeat_echo} unchanged for "
                           f"{silent:.2f} s (limit {self.opt.plc_timeout_s:g} s){at}", plc=feed.name)
        used = feed.used
        lo = self.robot.tension_min_N[feed.cables[used]] - self.opt.tension_margin_N
        hi = self.robot.tension_max_N[feed.cables[used]] + self.opt.tension_margin_N
        load = st.load_N[used]
        out = np.flatnonzero(~((load >= lo) & (load <= hi)))
        if out.size:
            j = out[0]
            name = self.robot.cable_names[feed.cables[used][j]]
            raise RigError(f"{where}: load cell of cable {name} reads {load[j]:.1f} N{at}, outside "
                           f"[{lo[j]:g}, {hi[j]:g}] N (tension limits -+ margin {self.opt.tension_margin_N:g} N)")
        if st.state == p.PlcState.RUNNING and 0 <= k < self.end:
            self.check_slack(feed, st)

    def check_slack(self, feed: _Feed, st: p.Status) -> None:
        """SLACK: a load cell below ``slack_fraction`` of the planned tension or below ``slack_floor_N`` while the
        PLC executed ``slack_samples`` samples (a slack or broken cable); RigError naming the cable."""
        used = feed.used
        cab = feed.cables[used]
        k = st.current_sample
        planned = self.sp.tension_N[k, cab]
        load = st.load_N[used]
        slack = (load < self.opt.slack_fraction * planned) | (load < self.opt.slack_floor_N)
        if feed.slack_since is None:
            feed.slack_since = np.full(cab.size, -1)
        since = feed.slack_since
        since[~slack] = -1
        since[slack & (since < 0)] = k
        long = np.flatnonzero(slack & (k - since >= self.opt.slack_samples))
        if long.size:
            j = long[0]
            name = self.robot.cable_names[cab[j]]
            raise RigError(f"{feed.link.where}: fault SLACK: load cell of cable {name} reads {load[j]:.1f} N at "
                           f"sample {k} (t = {self.sp.t_s[k]:.3f} s), below {self.opt.slack_fraction:.0%} of the "
                           f"planned {planned[j]:.1f} N or {self.opt.slack_floor_N:g} N since sample {since[j]}: a "
                           f"slack or broken cable", plc=feed.name, cable=name, sample=int(k),
                           t_s=float(self.sp.t_s[k]))

    def fill(self, feed: _Feed, executing: int, limit: int | None = None) -> None:
        """Top the ring up to ``lookahead`` samples ahead of the sample the PLC executes (and below sample
        ``limit``, if given)."""
        ring = feed.link.layout.ring_slots
        ahead = max(int(math.ceil(self.opt.lookahead_s * self.sp.rate_hz)), 1)
        upto = min(executing + 1 + min(ahead, ring - 2), self.end, self.end if limit is None else limit)
        if upto <= feed.written:
            return
        rows = np.arange(feed.written, upto)
        cab = np.maximum(feed.cables, 0)
        counts = np.where(feed.used, self.sp.counts[rows][:, cab], 0)
        ff = np.where(feed.used, self.sp.tension_N[rows][:, cab], 0.0)
        feed.link.write_slots(feed.written, counts, ff)
        self.log.write("/rig/setpoints", {"wall_s": self.now(), "plc": feed.name, "first_sample": feed.written,
                                          "n_samples": upto - feed.written, "counts": counts, "tension_ff_N": ff})
        feed.written = upto

    def wait_state(self, want: p.PlcState, command: p.Command, expect: tuple[p.PlcState, ...]) -> None:
        """Write ``command`` with fresh heartbeats until every PLC reports ``want`` (bounded)."""
        deadline = self.clock.now() + self.opt.state_timeout_s
        pending = list(self.feeds)
        while pending:
            for feed in pending:
                self.control(feed, command)
            self.clock.sleep_until(self.clock.now() + min(self.opt.cycle_s, 0.01))
            for feed in list(pending):
                st = self.read(feed)
                if st.state == want and (want != p.PlcState.ARMED or st.run_id_echo == self.run_id):
                    pending.remove(feed)
                elif want == p.PlcState.IDLE and st.state in (p.PlcState.HOLD, p.PlcState.FAULT, p.PlcState.DONE):
                    continue                      # RESET pending
                else:
                    self.check(feed, st, expect)
            if pending and self.clock.now() > deadline:
                names = ", ".join(f"{f.link.where} in {f.state.name}" for f in pending)
                raise RigError(f"{names}: did not reach {want.name} within {self.opt.state_timeout_s:g} s")

    # the run -----------------------------------------------------------------------------------------------------
    def prepare(self) -> None:
        """Connect, check every DB, check ownership, reset, check the start position, arm and fill the rings."""
        for feed in self.feeds:
            feed.link.connect()
            layout = feed.link.handshake()
            if layout.n_axes < feed.cables.size:
                raise RigError(f"{feed.link.where}: DB has {layout.n_axes} axes, the robot wires "
                               f"{feed.cables.size} to this PLC")
            feed.cables = np.concatenate([feed.cables, np.full(layout.n_axes - feed.cables.size, -1)])
            self.event(f"connected: protocol {p.PROTOCOL_VERSION}, {layout.n_axes} axes, {layout.ring_slots} slots",
                       feed.name)
        any_state = tuple(p.PlcState)
        for feed in self.feeds:
            self.read(feed)
        self.check_ownership()
        if any(f.status.state != p.PlcState.IDLE for f in self.feeds):
            self.wait_state(p.PlcState.IDLE, p.Command.RESET, any_state)
        for feed in self.feeds:
            st = feed.status
            used = feed.used
            cab = feed.cables[used]
            off_m = (st.actual_counts[used] - self.sp.counts[0, cab]) / self.cpm[cab]
            j = int(np.argmax(np.abs(off_m)))
            if abs(off_m[j]) > self.opt.start_tolerance_m:
                raise RigError(f"{feed.link.where}: cable {self.robot.cable_names[cab[j]]} stands "
                               f"{off_m[j] * 1e3:+.1f} mm from the plan's first length (tolerance "
                               f"{self.opt.start_tolerance_m * 1e3:g} mm): move the rig to the start pose first")
        self.wait_state(p.PlcState.ARMED, p.Command.ARM, (p.PlcState.IDLE, p.PlcState.ARMED))
        self.event(f"all PLCs armed (run {self.run_id})")
        self.prefill()

    def prefill(self, slice_s: float = 0.05) -> None:
        """Fill every ring before START, ``slice_s`` of samples per PLC at a time with a fresh heartbeat (ARM) to
        every PLC after each slice: the PLCs' watchdogs run from ARM, and a long buffer takes many requests to fill
        (a 1 s buffer at 1 kHz: ~50 per PLC), longer than the watchdog on a loaded PC."""
        step = max(int(math.ceil(slice_s * self.sp.rate_hz)), 1)
        while True:
            before = [f.written for f in self.feeds]
            for feed in self.feeds:
                self.fill(feed, -1, limit=feed.written + step)
            if [f.written for f in self.feeds] == before:
                return
            for feed in self.feeds:
                self.control(feed, p.Command.ARM)     # ignored in ARMED; its new heartbeat holds the watchdog off

    def check_ownership(self) -> None:
        """Refuse (RigError, nothing written to any PLC) when a PLC is ARMED or RUNNING under another run id:
        another PC may be streaming to it. Only after this check may the streamer write (``writable``)."""
        busy = (p.PlcState.ARMED, p.PlcState.RUNNING)
        for feed in self.feeds:
            st = feed.status
            if st.state in busy and st.run_id_echo != self.run_id:
                raise RigError(f"{feed.link.where}: PLC is {st.state.name} under run {st.run_id_echo}, not this "
                               f"run ({self.run_id}): another PC may be streaming to it; nothing was written to "
                               f"any PLC", plc=feed.name, state=st.state.name, run_id=st.run_id_echo)
        self.writable = True

    def start(self) -> None:
        """START on every PLC back to back: they begin at the common sample 0 within a few requests' time."""
        self.command = p.Command.START
        self.started = True                  # from here a PLC may move: the log is a run's log
        self.start_t = self.now()
        t0 = time.perf_counter()
        for feed in self.feeds:
            self.control(feed, p.Command.START)
        self.event(f"START written to {len(self.feeds)} PLCs in {(time.perf_counter() - t0) * 1e3:.2f} ms "
                   f"(common start sample 0)")

    # streaming: one worker per PLC ------------------------------------------------------------------------------
    def raise_fault(self, err: BaseException) -> None:
        """Record the first fault and wake every worker (they write STOP at once)."""
        if self.fault is None:
            self.fault, self.fault_t = err, self.clock.now()
            self.event(f"stopping all PLCs: {err or 'execution aborted by Ctrl-C'}", level="fault")
        self.halt.set()

    def cycle_once(self, feed: _Feed) -> None:
        """One PC cycle of one PLC: read, check, top the ring up, write the control words (RigError on a fault)."""
        t0 = self.clock.now()
        st = self.read(feed)
        executing = st.current_sample if st.state != p.PlcState.ARMED else -1
        feed.buffer = feed.written - 1 - executing           # samples in hand before this cycle's top-up
        self.check(feed, st, (p.PlcState.ARMED, p.PlcState.RUNNING, p.PlcState.DONE))
        if st.state == p.PlcState.RUNNING and feed.written < self.end:
            self.min_buffer = min(self.min_buffer, feed.buffer / self.sp.rate_hz)
        self.fill(feed, executing)
        self.control(feed, self.command)
        latency = self.clock.now() - t0
        feed.cycle_latency_s = max(feed.cycle_latency_s, latency)

    def worker(self, feed: _Feed) -> None:
        """The loop of one PLC until the run ends or faults; then, on a fault, STOP to this PLC."""
        with self.clock.participant():
            next_t = self.clock.now()
            while not self.halt.is_set():
                try:
                    self.cycle_once(feed)
                except RigError as err:
                    self.raise_fault(err)
                    break
                except Exception as err:   # noqa: BLE001 -- a bug must still stop the rig, and say where
                    self.raise_fault(RigError(f"{feed.link.where}: internal error: {type(err).__name__}: {err}"))
                    break
                next_t += self.opt.cycle_s
                if next_t < self.clock.now():
                    next_t = self.clock.now()     # late: do not try to catch up with a burst
                self.clock.sleep_until(next_t, self.halt)
            if self.fault is not None:
                self.stop_feed(feed)

    def monitor_once(self) -> bool:
        """One monitor cycle: health, silent links, skew, the log; True when every PLC is DONE."""
        self.health()
        now = self.clock.now()
        for feed in self.feeds:
            silent = now - feed.answer_t
            if silent > self.opt.plc_timeout_s:
                feed.silent = True
                raise RigError(f"{feed.link.where}: PLC does not answer: no status for {silent:.2f} s (limit "
                               f"{self.opt.plc_timeout_s:g} s)", plc=feed.name)
        self.cycles += 1
        latency = self.take_latency()
        # DONE is final: judged before the record is taken (the workers update the readings meanwhile in real
        # time), the last record of a finished run shows every PLC DONE
        done = all(f.status.state == p.PlcState.DONE for f in self.feeds)
        self.log_cycle(latency, 0.0, now, [f.buffer for f in self.feeds])
        if self.status is not None and now - self._status_t >= self.opt.status_every_s:
            self._status_t = now
            self.status(self.live(latency))
        self.log.maybe_flush(self.clock.now())
        return done

    def live(self, latency_s: float) -> dict:
        """What the operator's status line shows: the executing sample (the slowest PLC's) and its plan time (s),
        the least buffer (s), the worst |measured - planned| length (mm) and tension (N) now, the cycle latency
        (s)."""
        k = min(f.status.current_sample for f in self.feeds)
        row = min(max(k, 0), self.end - 1)
        dl, dT = 0.0, 0.0
        for f in self.feeds:
            st, used = f.status, f.used
            if st.current_sample < 0:
                continue
            cab = f.cables[used]
            j = min(st.current_sample, self.end - 1)
            dl = max(dl, float(np.abs(st.actual_counts[used] / self.cpm[cab] - self.sp.length_m[j, cab]).max()))
            dT = max(dT, float(np.abs(st.load_N[used] - self.sp.tension_N[j, cab]).max()))
        return {"sample": k, "samples": self.end, "t_s": float(self.sp.t_s[row]) if k >= 0 else None,
                "duration_s": self.sp.duration_s, "buffer_s": min(f.buffer for f in self.feeds) / self.sp.rate_hz,
                "length_dev_mm": dl * 1e3, "tension_dev_N": dT, "latency_s": latency_s}

    def take_latency(self) -> float:
        """The longest PC cycle of any PLC since the last call (s)."""
        worst = 0.0
        for f in self.feeds:
            worst, f.cycle_latency_s = max(worst, f.cycle_latency_s), 0.0
        return worst

    def run(self) -> None:
        """Stream the whole plan; returns when every PLC is DONE, raises RigError on any fault (every PLC was then
        told to hold) and KeyboardInterrupt on Ctrl-C (likewise)."""
        with self.clock.participant():
            self.prepare()
            self.start()
            for feed in self.feeds:
                feed.answer_t = self.clock.now()
                feed.thread = threading.Thread(target=self.worker, args=(feed,), name=f"cdpm-plc-{feed.name}",
                                               daemon=True)
            for feed in self.feeds:
                feed.thread.start()
            try:
                self.monitor()
            except (RigError, KeyboardInterrupt) as err:
                self.raise_fault(err)
            finally:
                self.halt.set()
                for feed in self.feeds:
                    if feed.silent:
                        feed.link.close()        # wakes its worker's blocked request: it holds by its own watchdog
                if self.fault is not None:       # the readings that showed the fault
                    self.log_cycle(self.take_latency(), 0.0, self.clock.now(),
                                   [f.buffer for f in self.feeds], check_skew=False)
                self.join_workers()
            if self.fault is not None:
                raise self.fault
            self.command = p.Command.NONE       # v2: what the PC leaves in the DB after a run that ended in DONE
            for feed in self.feeds:             # still taking part in the clock: no virtual time passes meanwhile
                self.control(feed, p.Command.NONE)
        self.event("all PLCs DONE")

    def monitor(self) -> None:
        deadline = self.clock.now() + self.sp.duration_s + self.opt.lookahead_s + self.opt.finish_timeout_s
        next_t = self.clock.now() + 0.5 * self.opt.cycle_s      # half a cycle after the workers: fresh readings
        while not self.halt.is_set():
            self.clock.sleep_until(next_t, self.halt)
            if self.halt.is_set() or self.monitor_once():
                return
            if self.clock.now() > deadline:
                raise RigError(f"the PLCs did not all finish within {self.opt.finish_timeout_s:g} s after the "
                               f"plan's end: " + ", ".join(f"{f.name} {f.state.name}" for f in self.feeds))
            next_t = max(next_t + self.opt.cycle_s, self.clock.now())

    def join_workers(self) -> None:
        """Wait (bounded) for the workers; one stuck in a request gets its I/O timeout plus its STOP's time."""
        limit = time.monotonic() + self.opt.io_timeout_s * 3 + self.opt.watchdog_ms * 1e-3 + 1.0
        for feed in self.feeds:
            if feed.thread is None:
                continue
            while feed.thread.is_alive() and time.monotonic() < limit:
                self.clock.sleep_until(self.clock.now() + 0.01)   # lets virtual time run for them
                feed.thread.join(0.01)
            if feed.thread.is_alive():
                self.event(f"worker still blocked in a request after {self.opt.io_timeout_s * 3:g} s", feed.name,
                           "warning")
        self.stopped = self.fault is not None

    def stop_feed(self, feed: _Feed) -> None:
        """STOP to one PLC (reconnecting once if its link broke), then wait (bounded) until it reports HOLD."""
        if feed.link.layout is None or not self.writable:
            return
        if feed.silent:
            self.event(f"no STOP: the PLC does not answer; it holds by its own watchdog within "
                       f"{self.opt.watchdog_ms} ms of the last heartbeat", feed.name, "fault")
            return
        for attempt in range(2):
            try:
                if not feed.link.connected:
                    feed.link.connect()
                self.control(feed, p.Command.STOP)
                self.stop_times[feed.name] = self.clock.now()
                self.event("STOP written", feed.name)
                break
            except (RigError, KeyboardInterrupt) as err:
                feed.link.close()
                if attempt == 1:
                    self.event(f"could not write STOP: {err}", feed.name, "fault")
                    return
        deadline = self.clock.now() + max(self.opt.watchdog_ms * 1e-3, 0.1) + 0.2
        settled = (p.PlcState.HOLD, p.PlcState.IDLE, p.PlcState.DONE, p.PlcState.FAULT)
        while True:
            try:
                st = self.read(feed)
                if st.state in settled or self.clock.now() > deadline:
                    self.event(f"stop written; PLC in {st.state.name}", feed.name,
                               "info" if st.state in settled else "warning")
                    return
                self.control(feed, p.Command.STOP)
            except (RigError, KeyboardInterrupt) as err:
                self.event(f"STOP written, state unknown: {err}", feed.name, "warning")
                return
            self.clock.sleep_until(self.clock.now() + 0.005)

    def stop_all(self, reason: str) -> None:
        """STOP on every PLC (for a fault before streaming began, or a second time after the workers' STOP);
        never raises."""
        if self.stopped:
            return
        if self.fault is None:
            self.event(f"stopping all PLCs: {reason}", level="fault")
        if not self.writable:
            self.event("nothing was written to any PLC: nothing to stop", level="info")
            return
        with self.clock.participant():
            for feed in self.feeds:
                self.stop_feed(feed)
        self.stopped = True

    def close(self) -> None:
        for feed in self.feeds:
            feed.link.close()

    def scene(self) -> dict:
        """The log's scene (rig.scene.execution_scene) of the cycles where every PLC executed the plan: topic ->
        (log times ns, messages); empty without planned poses or without such cycles."""
        if self.sp.pose is None or not self.tracked:
            return {}
        from .scene import execution_scene

        t = np.array([r[0] for r in self.tracked])
        sample = np.array([r[1] for r in self.tracked])
        length = np.array([r[2] for r in self.tracked])
        now_k = np.clip(np.floor(t * self.sp.rate_hz + 1e-6).astype(np.int64), 0, self.end - 1)   # due at time t
        return execution_scene(self.robot, t, length, self.sp.pose[sample.min(axis=1)], self.sp.pose[now_k],
                               self.sp.epoch_ns)

    def result(self, log_path: str) -> ExecutionResult:
        from .cycles import cycle_stats

        cs = cycle_stats(self.logged_latency, self.logged_executing)
        return ExecutionResult(
            log_path=log_path, target=self.target, cycles=cs.cycles, samples=self.end,
            duration_s=self.now(), underruns=sum(f.status.underruns for f in self.feeds if f.status),
            latency_p50_s=cs.latency_p50_s, latency_p99_s=cs.latency_p99_s,
            latency_max_s=cs.latency_max_s, min_buffer_s=None if math.isinf(self.min_buffer) else float(self.min_buffer),
            skew_p50_s=float(np.median(self.spreads)) if self.spreads else None)

    def skews(self, t_ref: float) -> tuple[list[float | None], float | None]:
        """Each running PLC's plan time minus the median, referred to the PC time ``t_ref`` (s), and a lower bound
        of the spread between PLCs (s).

        A PLC's plan time is known to within half a sample plus half its request's round trip (when in the
        round trip the PLC answered), so the lower bound is max(e_i - u_i) - min(e_j + u_j).
        """
        est, unc = [], []
        for f in self.feeds:
            st = f.status
            if st.state == p.PlcState.RUNNING and 0 <= st.current_sample < self.end - 1:
                est.append((st.current_sample + 0.5) / self.sp.rate_hz + (t_ref - f.t_mid))
                unc.append(0.5 / self.sp.rate_hz + 0.5 * f.latency_s)
            else:
                est.append(None)
                unc.append(None)
        valid = [(e, u) for e, u in zip(est, unc) if e is not None]
        if len(valid) < 2:
            return [None] * len(est), None
        med = float(np.median([e for e, _ in valid]))
        spread = max(e - u for e, u in valid) - min(e + u for e, u in valid)
        self.spreads.append(max(e for e, _ in valid) - min(e for e, _ in valid))
        return [None if e is None else e - med for e in est], spread

    def log_cycle(self, latency: float, lateness: float, t_ref: float, buffers: list[int],
                  check_skew: bool = True) -> None:
        n = self.robot.n_cables
        sample = np.zeros(n, np.int64)
        counts_meas = np.zeros(n, np.int64)
        load = np.zeros(n)
        states, faults, samples, lat, echoes, under = [], [], [], [], [], []
        for f in self.feeds:
            st = f.status
            used = f.used
            k = st.current_sample
            sample[f.cables[used]] = k
            counts_meas[f.cables[used]] = st.actual_counts[used]
            load[f.cables[used]] = st.load_N[used]
            states.append(st.state.name)
            faults.append(int(st.fault))
            samples.append(k)
            lat.append(f.latency_s)
            echoes.append(st.heartbeat_echo)
            under.append(st.underruns)
        skew, spread = self.skews(t_ref)
        if self.start_t is not None and all(s in ("RUNNING", "DONE") for s in states) and (sample >= 0).all():
            self.tracked.append((self.now() - self.start_t, sample, counts_meas / self.cpm))
        rows = np.clip(sample, 0, self.end - 1)
        cols = np.arange(n)
        t_s = np.where(sample >= 0, self.sp.t_s[rows], np.nan)
        self.logged_latency.append(latency)
        self.logged_executing.append(bool((sample >= 0).all()) and all(s in ("RUNNING", "DONE") for s in states))
        self.log.write("/rig/cycle", {
            "cycle": self.cycles, "wall_s": self.now(), "latency_s": latency, "lateness_s": lateness,
            "heartbeat": self.heartbeat, "plc_state": states, "plc_fault": faults, "plc_sample": samples,
            "plc_latency_s": lat, "buffer_samples": buffers, "heartbeat_echo": echoes, "underruns": under,
            "skew_s": skew, "sample": sample, "t_s": t_s,
            "length_planned_m": self.sp.length_m[rows, cols], "length_measured_m": counts_meas / self.cpm,
            "counts_planned": self.sp.counts[rows, cols], "counts_measured": counts_meas,
            "tension_planned_N": self.sp.tension_N[rows, cols], "tension_measured_N": load,
        })
        now = self.clock.now()
        if not check_skew:
            return
        if spread is None or spread <= self.opt.max_skew_s:
            self.skew_since = None
        elif self.skew_since is None:
            self.skew_since = now
        if self.skew_since is not None and now - self.skew_since >= self.opt.skew_persist_s:
            s, f = max(((abs(s), f) for s, f in zip(skew, self.feeds) if s is not None), key=lambda sf: sf[0])
            raise RigError(f"{f.link.where}: PLC is at least {spread * 1e3:.1f} ms out of step with the others at "
                           f"sample {f.status.current_sample} for {(now - self.skew_since) * 1e3:.0f} ms (limit "
                           f"{self.opt.max_skew_s * 1e3:g} ms for {self.opt.skew_persist_s * 1e3:g} ms)")

