"""The emulated rig: one python-snap7 ``Server`` per PLC on 127.0.0.1, each running the PLC side of the protocol.

A single tick thread plays the PLC programs of all PLCs (the state machine of docs/plc-protocol.md, ring-buffer
consumption at the plan rate, watchdog on the PC heartbeat), the winches (rate-limited first-order response) and
the load cells (a callable of the actual lengths of all cables, because a load cell reads what the whole robot
pulls). The PC talks to it with exactly the client code it uses for real PLCs.
"""
from __future__ import annotations

import logging
import socket
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
import snap7
from snap7.type import SrvArea

from ..description.robot import Plc, Robot
from ..errors import RigError
from . import protocol as p
from .clock import Clock, RealClock
from .setpoints import counts_per_metre
from .transports import S7Settings

logging.getLogger("snap7").addHandler(logging.NullHandler())

_EVC_DATA_READ = 0x00020000
_EVC_DATA_WRITE = 0x00040000
LOOPBACK = "127.0.0.1"

LoadCell = Callable[[np.ndarray], np.ndarray]


def s7_settings(plc: Plc) -> S7Settings:
    """The S7 settings the emulated PLC serves (rack, slot and DB of the robot file; an s7 PLC's own, else the
    defaults): the emulator is an S7 server whatever transport the robot file names."""
    t = plc.transport
    return t if isinstance(t, S7Settings) else S7Settings(host=LOOPBACK)


def winch_step(position: np.ndarray, target: np.ndarray, dt_s: float, tau_s: float, vmax: np.ndarray) -> np.ndarray:
    """One step of the winch model: first-order lag ``tau_s`` toward ``target``, speed limited to ``vmax``.

    ``position``, ``target`` and ``vmax`` (per second) share units and shape (n,). The lag is the exact
    zero-order-hold solution ``x + (target - x) (1 - exp(-dt / tau))``; the step is then clipped to ``vmax dt``.
    """
    step = (target - position) * (-np.expm1(-dt_s / tau_s))
    return position + np.clip(step, -vmax * dt_s, vmax * dt_s)


def _refuse_taken(port: int) -> None:
    """OSError if something already listens on 127.0.0.1:``port``. snap7's server binds with
    SO_REUSEPORT, so a second emulator on the same port would otherwise start too and share the connections."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)    # past connections in TIME_WAIT are no conflict;
    try:                                                           # without SO_REUSEPORT a listener is
        probe.bind((LOOPBACK, port))
    except OSError as err:
        raise OSError(err.errno, f"port {port} is taken ({err.strerror})") from None
    finally:
        probe.close()


class PlannedLoadCell:
    """Stand-in load cells: the planned anchor tensions at the plan sample nearest to the actual lengths, plus noise.

    ``length_m`` and ``tension_N`` are (N, n) plan arrays; a call takes the actual lengths (n,) m and returns
    tensions (n,) N. Nearest is in the n-dimensional length space, searched in a window about the last match
    (the rig moves continuously), so that a call costs O(window), not O(N). Gaussian noise of ``noise_N``
    from a seeded generator.
    """

    def __init__(self, length_m: np.ndarray, tension_N: np.ndarray, *, noise_N: float = 0.5, seed: int = 0,
                 window: int = 64) -> None:
        self._length = np.asarray(length_m, float)
        self._tension = np.asarray(tension_N, float)
        self._noise = float(noise_N)
        self._rng = np.random.default_rng(seed)
        self._window = int(window)
        self._k = 0

    def nearest(self, length_m: np.ndarray) -> int:
        """Index of the plan sample nearest to ``length_m`` (n,)."""
        n = self._length.shape[0]
        lo, hi = max(self._k - self._window, 0), min(self._k + self._window + 1, n)
        seg = self._length[lo:hi]
        d = np.sum((seg - length_m) ** 2, axis=1)
        j = int(np.argmin(d))
        # Far from every sample of the window (more than a quarter window of steps, or 1 mm rms at rest): the rig
        # is elsewhere on the path; search it all once.
        step2 = float(np.max(np.sum(np.diff(seg, axis=0) ** 2, axis=1))) if seg.shape[0] > 1 else 0.0
        if d[j] > max((self._window / 4) ** 2 * step2, 1e-6) or (j in (0, seg.shape[0] - 1) and 0 < lo + j < n - 1):
            self._k = int(np.argmin(np.sum((self._length - length_m) ** 2, axis=1)))
        else:
            self._k = lo + j
        return self._k

    def __call__(self, length_m: np.ndarray) -> np.ndarray:
        k = self.nearest(np.asarray(length_m, float))
        return self._tension[k] + self._noise * self._rng.standard_normal(self._tension.shape[1])


class ConstantLoadCell:
    """Load cells that read fixed tensions ``tension_N`` (n,) N whatever the lengths (a rig at rest, no plan)."""

    def __init__(self, tension_N: np.ndarray) -> None:
        self.tension_N = np.array(tension_N, float)

    def __call__(self, length_m: np.ndarray) -> np.ndarray:
        return self.tension_N.copy()


@dataclass(frozen=True)
class PlcFaults:
    """Faults to inject into one emulated PLC (tests and demonstrations)."""

    disconnect_after_s: float | None = None   # stop the server this long after entering RUNNING
    freeze_echo_after_s: float | None = None  # stop echoing the heartbeat this long after entering RUNNING
    slow_spike_s: float = 0.0                 # delay one answer by this much ...
    slow_every_s: float = 0.2                 # ... this often
    protocol_version: int = p.PROTOCOL_VERSION
    magic: int = p.MAGIC
    db_size_bytes: int | None = None          # register a DB of this size instead of the layout's
    db_number: int | None = None              # register the DB under this number instead of the robot's
    slack_axis: int | None = None             # from sample slack_at_sample on, this axis's load cell reads ...
    slack_at_sample: int = 0
    slack_tension_N: float = 0.0              # ... this (0: a broken cable; a few N: a slack one)


@dataclass(frozen=True)
class PlcProgramOptions:
    """Settings of the emulated PLC program itself (on a real PLC: constants of its program, not sent by the PC).

    SLACK: in RUNNING, a load cell below ``slack_fraction`` x the planned (feed-forward) tension of the executing
    sample, or below ``slack_floor_N``, for ``slack_samples`` consecutive samples faults the PLC (Fault.SLACK).
    """

    slack_fraction: float = 0.5
    slack_floor_N: float = 1.0
    slack_samples: int = 5


@dataclass
class _Axes:
    cable_index: np.ndarray       # (n_axes,) index into the robot's cables, -1 for an unused axis
    cpm: np.ndarray               # counts per metre
    vmax_counts: np.ndarray       # counts/s
    position: np.ndarray          # counts (float: the model's continuous state)
    target: np.ndarray            # counts


@dataclass
class _PlcProgram:
    """The PLC side of the protocol for one PLC (its program's static data)."""

    plc: Plc
    layout: p.Layout
    db: bytearray
    db_number: int
    server: snap7.Server
    axes: _Axes
    faults: PlcFaults
    state: p.PlcState = p.PlcState.IDLE
    fault: p.Fault = p.Fault.NONE
    current_sample: int = -1
    underruns: int = 0
    run_id_echo: int = 0
    echo: int = 0
    last_hb: int = -1
    last_hb_t: float = 0.0
    t0: float | None = None
    config: p.Control = field(default_factory=p.Control)
    disconnected: bool = False
    last_spike_t: float = 0.0
    write_requests: int = 0
    tension_ff: np.ndarray | None = None     # (n_axes,) feed-forward tension of the executing sample, N
    slack_since: np.ndarray | None = None    # (n_axes,) first sample of a slack reading, -1 none
    slack_injected: bool = False
    port: int = 0


class EmulatedRig:
    """The rig of ``robot`` emulated on 127.0.0.1: start with ``with EmulatedRig(...) as rig:``.

    ``loadcell(length_m (n_cables,)) -> tension_N (n_cables,)``; ``initial_length_m`` (n_cables,) is where the
    winches stand (the homed start pose). ``ports`` maps PLC names to TCP ports (default: free ports from the OS).
    ``only``: emulate these PLCs only (one PLC per process, rig.procs); the load cell still gets every cable's length
    (0 for the cables of the PLCs emulated elsewhere). ``clock`` (rig.clock) times the PLC programs.
    """

    def __init__(self, robot: Robot, loadcell: LoadCell, initial_length_m: np.ndarray, *, ring_slots: int = 512,
                 tick_s: float = 0.002, tau_s: float = 0.02, faults: dict[str, PlcFaults] | None = None,
                 ports: dict[str, int] | None = None, program: PlcProgramOptions = PlcProgramOptions(),
                 clock: Clock | None = None, only: tuple[str, ...] | None = None) -> None:
        if not robot.plcs:
            raise RigError(f"{robot.source or robot.name}: no plcs: the rig needs at least one PLC")
        cpm = counts_per_metre(robot)
        self._robot = robot
        self._loadcell = loadcell
        self._tick_s = float(tick_s)
        self._tau_s = float(tau_s)
        self._faults = dict(faults or {})
        self._ports = dict(ports or {})
        self._program = program
        self._cpm = cpm
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._clock = clock or RealClock()
        self._t_origin = self._clock.now()
        self._error: BaseException | None = None
        initial = np.rint(np.asarray(initial_length_m, float) * cpm)
        self._programs: list[_PlcProgram] = []
        for plc in robot.plcs:
            if only is not None and plc.name not in only:
                continue                  # another process emulates it (rig.procs)
            idx = [i for i, c in enumerate(robot.cables) if c.winch.plc == plc.name]
            n_axes = max([robot.cables[i].winch.axis for i in idx], default=-1) + 1
            cable_index = np.full(n_axes, -1)
            for i in idx:
                cable_index[robot.cables[i].winch.axis] = i
            used = cable_index >= 0
            ax_cpm = np.where(used, cpm[np.maximum(cable_index, 0)], 1.0)
            vmax = np.array([robot.cables[i].winch.max_speed_mps if i >= 0 else 0.0 for i in cable_index]) * ax_cpm
            pos = np.where(used, initial[np.maximum(cable_index, 0)], 0.0)
            layout = p.Layout(max(n_axes, 1), ring_slots)
            f = self._faults.get(plc.name, PlcFaults())
            db = bytearray(f.db_size_bytes if f.db_size_bytes is not None else layout.db_size)
            if len(db) >= 8:
                p.encode_identity(db, layout, version=f.protocol_version, magic=f.magic)
            server = snap7.Server(log=False)
            prog = _PlcProgram(plc, layout, db, f.db_number if f.db_number is not None else s7_settings(plc).db, server,
                               _Axes(cable_index, ax_cpm, vmax, pos.astype(float), pos.astype(float)), f)
            self._programs.append(prog)

    # lifecycle -------------------------------------------------------------------------------------------------
    def __enter__(self) -> "EmulatedRig":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        """Bind every server to 127.0.0.1 and start the PLC programs."""
        name = ""
        try:
            for prog in self._programs:
                name = prog.plc.name
                prog.server.register_area(SrvArea.DB, prog.db_number, prog.db)
                prog.server.set_events_callback(self._make_event_callback(prog))
                port = self._ports.get(name, 0)
                if port:
                    _refuse_taken(port)
                prog.server.start_to(LOOPBACK, port)
                prog.port = prog.server.server_socket.getsockname()[1]
                if len(prog.db) >= p.HEADER_SIZE:
                    self._write_status(prog, self._loads_for(prog, self._loads()))
        except Exception as err:   # noqa: BLE001 -- any failure to bind becomes one RigError; servers are stopped
            self.stop()
            why = err.strerror if isinstance(err, OSError) and err.strerror else err
            raise RigError(f"emulated rig: cannot start the PLC servers on {LOOPBACK}: {name}: {why}") from err
        self._thread = threading.Thread(target=self._run, name="cdpm-emulated-rig", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the tick thread and every server (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        # all servers at once: each waits up to 0.1 s for its accept loop to notice (snap7's poll), 0.4 s in a row
        stopping = [threading.Thread(target=prog.server.stop, daemon=True) for prog in self._programs]
        for t in stopping:
            t.start()
        for t in stopping:
            t.join(timeout=10.0)

    # views for the PC side and for tests ---------------------------------------------------------------------
    @property
    def plcs(self) -> tuple[Plc, ...]:
        """The robot's PLCs with the emulator's host and ports (what the client connects to)."""
        return tuple(Plc(g.plc.name, replace(s7_settings(g.plc), host=LOOPBACK, port=g.port)) for g in self._programs)

    def start_times_s(self) -> dict[str, float | None]:
        """Monotonic time at which each PLC entered RUNNING (None if it did not)."""
        return {g.plc.name: g.t0 for g in self._programs}

    def write_requests(self) -> dict[str, int]:
        """Write requests each PLC's server has received from clients since it started."""
        return {g.plc.name: g.write_requests for g in self._programs}

    def db_image(self, name: str) -> bytes:
        """A copy of PLC ``name``'s whole DB (taken under the DB lock)."""
        g = next(g for g in self._programs if g.plc.name == name)
        g.server.lock_area(SrvArea.DB, g.db_number)
        try:
            return bytes(g.db)
        finally:
            g.server.unlock_area(SrvArea.DB, g.db_number)

    def states(self) -> dict[str, p.PlcState]:
        return {g.plc.name: g.state for g in self._programs}

    def length_m(self) -> np.ndarray:
        """Actual unstrained lengths of all cables, (n_cables,) m."""
        out = np.zeros(self._robot.n_cables)
        for g in self._programs:
            used = g.axes.cable_index >= 0
            out[g.axes.cable_index[used]] = g.axes.position[used] / g.axes.cpm[used]
        return out

    @property
    def error(self) -> BaseException | None:
        """An exception that stopped the tick thread (a bug or a failing load-cell callable), else None."""
        return self._error

    # the PLC programs --------------------------------------------------------------------------------------------
    def _make_event_callback(self, prog: _PlcProgram) -> Callable[[object], None]:
        """Counts the write requests a PLC received; delays answers when a slow spike is injected."""
        def on_event(event: object) -> None:
            code = getattr(event, "EvtCode", 0)
            if code == _EVC_DATA_WRITE:
                prog.write_requests += 1
            if prog.faults.slow_spike_s > 0 and code in (_EVC_DATA_READ, _EVC_DATA_WRITE):
                now = time.monotonic()
                if now - prog.last_spike_t >= prog.faults.slow_every_s:
                    prog.last_spike_t = now
                    time.sleep(prog.faults.slow_spike_s)   # runs in the server's connection thread: delays the answer
        return on_event

    def _loads(self) -> np.ndarray:
        tension = np.asarray(self._loadcell(self.length_m()), float)
        if tension.shape != (self._robot.n_cables,):
            raise RigError(f"emulated rig: load cell returned shape {tension.shape}, expected ({self._robot.n_cables},)")
        return tension

    @staticmethod
    def _loads_for(prog: _PlcProgram, tension: np.ndarray) -> np.ndarray:
        """The load cells of this PLC's axes."""
        used = prog.axes.cable_index >= 0
        return np.where(used, tension[np.maximum(prog.axes.cable_index, 0)], 0.0)

    @staticmethod
    def _inject_slack(prog: _PlcProgram, load_N: np.ndarray) -> np.ndarray:
        """An injected slack or broken cable: from the scan that executes its sample on (it stays broken)."""
        f = prog.faults
        if f.slack_axis is None:
            return load_N
        if prog.current_sample >= f.slack_at_sample and prog.state != p.PlcState.IDLE:
            prog.slack_injected = True
        if prog.slack_injected:
            load_N = load_N.copy()
            load_N[f.slack_axis] = f.slack_tension_N
        return load_N

    def _run(self) -> None:
        clock = self._clock
        try:
            with clock.participant(follower=True):    # a PLC never drives virtual time on its own (rig.clock)
                last = next_t = clock.now()
                while not self._stop.is_set():
                    next_t += self._tick_s
                    clock.sleep_until(next_t, self._stop)
                    if self._stop.is_set():
                        break
                    now = clock.now()
                    dt, last = now - last, now
                    next_t = max(next_t, now - self._tick_s)    # late: no burst of catch-up scans
                    tension = self._loads()
                    for prog in self._programs:
                        if len(prog.db) >= p.HEADER_SIZE and len(prog.db) >= prog.layout.db_size:
                            self._scan(prog, now, dt, self._loads_for(prog, tension))
        except BaseException as err:  # noqa: BLE001 -- recorded; the PLCs then stop answering heartbeats
            self._error = err

    def _scan(self, prog: _PlcProgram, now: float, dt: float, load_N: np.ndarray) -> None:
        """One PLC scan: read the PC's words, run the state machine and the winches, write status and feedback."""
        server, S = prog.server, p.PlcState
        server.lock_area(SrvArea.DB, prog.db_number)
        try:
            ctl = p.decode_control(prog.db)
            if ctl.heartbeat != prog.last_hb:
                prog.last_hb, prog.last_hb_t = ctl.heartbeat, now
            running_for = now - prog.t0 if prog.t0 is not None and prog.state == S.RUNNING else 0.0
            f = prog.faults
            if f.freeze_echo_after_s is None or running_for < f.freeze_echo_after_s:
                prog.echo = ctl.heartbeat
            if f.disconnect_after_s is not None and running_for >= f.disconnect_after_s and not prog.disconnected:
                prog.disconnected = True
                threading.Thread(target=server.stop, daemon=True).start()
            self._state_machine(prog, ctl, now)
            load_N = self._inject_slack(prog, load_N)
            if prog.state == S.RUNNING:
                self._check_slack(prog, load_N)
            prog.axes.position = winch_step(prog.axes.position, prog.axes.target, dt, self._tau_s, prog.axes.vmax_counts)
            self._write_status(prog, load_N)
        finally:
            server.unlock_area(SrvArea.DB, prog.db_number)

    def _state_machine(self, prog: _PlcProgram, ctl: p.Control, now: float) -> None:
        S, C, F = p.PlcState, p.Command, p.Fault
        axes = prog.axes
        if prog.state in (S.ARMED, S.RUNNING) and now - prog.last_hb_t > max(prog.config.watchdog_ms, 1) * 1e-3:
            self._hold(prog, S.FAULT, F.PC_WATCHDOG)
        if ctl.command == C.STOP and prog.state in (S.ARMED, S.RUNNING):
            self._hold(prog, S.HOLD, F.NONE)
        elif ctl.command == C.RESET and prog.state in (S.ARMED, S.HOLD, S.FAULT, S.DONE):
            prog.state, prog.fault, prog.current_sample, prog.t0 = S.IDLE, F.NONE, -1, None
        elif ctl.command == C.ARM and prog.state == S.IDLE:
            if ctl.period_us <= 0 or ctl.watchdog_ms <= 0 or not 0 <= ctl.start_sample < ctl.end_sample:
                self._hold(prog, S.FAULT, F.BAD_CONFIG)
            else:
                start = prog.layout.ring_offset
                prog.db[start:prog.layout.db_size] = bytes(prog.layout.db_size - start)   # clear the ring
                prog.config, prog.run_id_echo, prog.underruns = ctl, ctl.run_id, 0
                prog.last_hb_t = now
                axes.target = axes.position.copy()
                prog.state = S.ARMED
        elif ctl.command == C.START and prog.state == S.ARMED:
            ring = p.decode_ring(prog.db, prog.layout)
            present, counts, ff = p.ring_lookup(ring, prog.layout, np.array([prog.config.start_sample]))
            used = axes.cable_index >= 0
            if not present[0]:
                prog.underruns += 1
                self._hold(prog, S.FAULT, F.UNDERRUN)
            elif np.any(np.abs(counts[0] - axes.position)[used] > self._max_step(prog)[used]):
                self._hold(prog, S.FAULT, F.SETPOINT_STEP)     # v2: the start sample against the actual position
            else:
                prog.state, prog.t0, prog.current_sample = S.RUNNING, now, prog.config.start_sample
                prog.tension_ff, prog.slack_since = ff[0], np.full(ff.shape[1], -1)
                axes.target = np.where(axes.cable_index >= 0, counts[0], axes.target).astype(float)
        if prog.state == S.RUNNING:
            self._consume(prog, now)

    def _consume(self, prog: _PlcProgram, now: float) -> None:
        """Advance to the sample due at ``now`` (the PLC's own clock), checking every sample on the way."""
        cfg, axes = prog.config, prog.axes
        due = cfg.start_sample + int((now - prog.t0) * 1e6 // cfg.period_us)
        last = min(due, cfg.end_sample - 1)
        if last > prog.current_sample:
            samples = np.arange(prog.current_sample + 1, last + 1)
            present, counts, ff = p.ring_lookup(p.decode_ring(prog.db, prog.layout), prog.layout, samples)
            if not present.all():
                prog.underruns += int(np.count_nonzero(~present))
                self._hold(prog, p.PlcState.FAULT, p.Fault.UNDERRUN)
                return
            used = axes.cable_index >= 0
            prev = np.vstack([axes.target[None, :], counts.astype(float)])
            if np.any(np.abs(np.diff(prev, axis=0))[:, used] > self._max_step(prog)[used]):
                self._hold(prog, p.PlcState.FAULT, p.Fault.SETPOINT_STEP)
                return
            axes.target = np.where(used, counts[-1], axes.target).astype(float)
            prog.current_sample, prog.tension_ff = last, ff[-1]
        if due >= cfg.end_sample - 1 and prog.current_sample == cfg.end_sample - 1:
            prog.state = p.PlcState.DONE

    @staticmethod
    def _max_step(prog: _PlcProgram) -> np.ndarray:
        """SETPOINT_STEP limit per axis, counts: 2 v_max period + 2 (v_max: the PLC's own axis configuration)."""
        return 2.0 * prog.axes.vmax_counts * prog.config.period_us * 1e-6 + 2.0

    def _check_slack(self, prog: _PlcProgram, load_N: np.ndarray) -> None:
        """The PLC's own SLACK check (PlcProgramOptions), counted in executed samples."""
        opt, k = self._program, prog.current_sample
        used = prog.axes.cable_index >= 0
        slack = used & ((load_N < opt.slack_fraction * prog.tension_ff) | (load_N < opt.slack_floor_N))
        since = prog.slack_since
        since[~slack] = -1
        since[slack & (since < 0)] = k
        if np.any(slack & (k - since >= opt.slack_samples)):
            self._hold(prog, p.PlcState.FAULT, p.Fault.SLACK)

    @staticmethod
    def _hold(prog: _PlcProgram, state: p.PlcState, fault: p.Fault) -> None:
        prog.axes.target = prog.axes.position.copy()
        prog.state = state
        prog.fault |= fault

    def _write_status(self, prog: _PlcProgram, load_N: np.ndarray) -> None:
        axes = prog.axes
        used = axes.cable_index >= 0
        moving = np.abs(axes.target - axes.position) > 0.5
        enabled = used & (prog.state != p.PlcState.IDLE)        # v2: drives enabled from ARM until RESET
        status = np.where(enabled, p.AxisStatus.ENABLED, 0) | np.where(used & moving, p.AxisStatus.MOVING, 0)
        p.encode_status(prog.db, prog.layout, heartbeat_echo=prog.echo, state=prog.state, fault=prog.fault,
                        current_sample=prog.current_sample, underruns=prog.underruns,
                        plc_time_ms=int((self._clock.now() - self._t_origin) * 1e3), run_id_echo=prog.run_id_echo,
                        actual_counts=np.rint(axes.position).astype(np.int64), load_N=load_N,
                        setpoint_counts=np.rint(axes.target).astype(np.int64), axis_status=status)
