"""Emulated PLCs in their own processes: one process per PLC, and a supervisor that plays the rig's physics.

Process tree (``python -m cdpm_plan.rig.procs``, the spec pickled on stdin, messages as JSON lines on stdout): the
supervisor starts one process per PLC that drives a winch; each runs
``EmulatedRig(..., only=(name,))``: its S7 server on 127.0.0.1 and its PLC program with its winches, on its own
interpreter and clock. The PLCs publish their cables' actual lengths in a shared array; the supervisor computes the
load cells (a picklable ``loadcell(length_m (n,)) -> tension_N (n,)``, e.g. ``TruthLoadCell``) every tick and
publishes the tensions in another, which each PLC reads (a memory-mapped file of 2 x n doubles). So an executor's stall never stalls a PLC (and the
other way round), and killing one PLC's process is a PLC that died.

Every process stops on SIGTERM (the supervisor's SIGTERM stops its PLCs first), or when its parent dies
(``os.getppid`` changes):
killing the executor, even with SIGKILL, leaves no emulator behind. ``ProcessRig`` is the executor's handle (the
``sim`` target); ``serve`` is ``cdpm emulate`` (the supervisor in the foreground).
"""
from __future__ import annotations

import json
import os
import pickle
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from ..description.robot import Plc, Robot
from ..errors import RigError

LOOPBACK = "127.0.0.1"
START_TIMEOUT_S = 60.0          # spawning a Python process that imports numpy and snap7: seconds on a loaded machine


@dataclass(frozen=True)
class RigSpec:
    """What the emulated rig needs, picklable: the robot, where the winches stand, the load cells and the options."""

    robot: Robot
    initial_length_m: np.ndarray
    loadcell: Any                                    # picklable callable of all cables' lengths
    ring_slots: int = 512
    tick_s: float = 0.002
    tau_s: float = 0.02
    faults: dict = field(default_factory=dict)       # PLC name -> emulator.PlcFaults
    program: Any = None                              # emulator.PlcProgramOptions
    ports: dict = field(default_factory=dict)        # PLC name -> TCP port (0 or absent: a free port)

    def plc_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.robot.plcs if any(c.winch is not None and c.winch.plc == p.name
                                                            for c in self.robot.cables))


class _SharedLoads:
    """In a PLC process: publishes this PLC's cables' lengths, returns the tensions the supervisor computed."""

    def __init__(self, shared: np.ndarray, cables: np.ndarray) -> None:
        self._shared, self._cables = shared, cables          # shared (2, n): lengths, tensions

    def __call__(self, length_m: np.ndarray) -> np.ndarray:
        self._shared[0, self._cables] = length_m[self._cables]
        return np.array(self._shared[1])


def _on_signals(stop: threading.Event, sigint: bool) -> None:
    """SIGTERM (and SIGINT if ``sigint``) set ``stop``. A child ignores SIGINT: Ctrl-C in the terminal reaches the
    whole process group, and the executor, not its emulated PLCs, decides what happens then (STOP, then stop)."""
    def handler(signum, frame):  # noqa: ARG001 -- signal handler signature
        stop.set()
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler if sigint else signal.SIG_IGN)


def _say(msg: dict) -> None:
    sys.stdout.write(json.dumps(msg) + "\n")
    sys.stdout.flush()


def _spawn(args: list[str], payload: bytes) -> subprocess.Popen:
    """A ``python -m cdpm_plan.rig.procs ARGS`` child with ``payload`` on its stdin, JSON lines on its stdout."""
    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan.rig.procs", *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, close_fds=True)
    try:
        proc.stdin.write(payload)
        proc.stdin.close()
    except BaseException:                 # e.g. Ctrl-C while writing: the child must not be left waiting
        _end([proc], grace_s=1.0)
        proc.stdout.close()
        raise
    return proc


def _reader(proc: subprocess.Popen, out: queue.Queue, tag: str) -> threading.Thread:
    """A thread that puts every JSON line of ``proc``'s stdout on ``out`` (and ``{"eof": tag}`` at the end)."""
    def run() -> None:
        with proc.stdout:               # closed at EOF: no ResourceWarning for the pipe
            for line in proc.stdout:
                try:
                    out.put(json.loads(line))
                except ValueError:
                    continue
        out.put({"eof": tag})
    t = threading.Thread(target=run, name=f"cdpm-read-{tag}", daemon=True)
    t.start()
    return t


def _end(procs: list[subprocess.Popen], grace_s: float = 3.0) -> None:
    """SIGTERM, wait (bounded), then SIGKILL: every process of ``procs`` is gone on return."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    deadline = time.monotonic() + grace_s
    for proc in procs:
        try:
            proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=2.0)


def _plc_main(name: str, shared_path: str) -> None:
    """One PLC's process: its server and program until SIGTERM or until its parent dies."""
    stop = threading.Event()
    _on_signals(stop, sigint=False)
    ppid = os.getppid()
    spec: RigSpec = pickle.load(sys.stdin.buffer)
    from .emulator import EmulatedRig, PlcProgramOptions

    robot = spec.robot
    shared = np.memmap(shared_path, dtype=float, mode="r+", shape=(2, robot.n_cables))
    cables = np.array([i for i, c in enumerate(robot.cables) if c.winch is not None and c.winch.plc == name])
    rig = EmulatedRig(robot, _SharedLoads(shared, cables), spec.initial_length_m, ring_slots=spec.ring_slots,
                      tick_s=spec.tick_s, tau_s=spec.tau_s, faults=spec.faults, ports={name: spec.ports.get(name, 0)},
                      program=spec.program or PlcProgramOptions(), only=(name,))
    try:
        rig.start()
    except RigError as err:
        _say({"error": str(err).removeprefix("emulated rig: ")})       # it names the PLC
        return
    _say({"ready": name, "port": rig.plcs[0].transport.port, "pid": os.getpid()})
    try:
        while not stop.wait(0.05):
            if os.getppid() != ppid:
                break                                   # the supervisor died: nobody may talk to us any more
            if rig.error is not None:
                _say({"error": f"{name}: {type(rig.error).__name__}: {rig.error}"})
                break
    finally:
        rig.stop()


def _supervise(spec: RigSpec, stop: threading.Event, report: Callable[[dict], None], ppid: int | None) -> None:
    """Start a process per PLC, report their endpoints, play the load cells until ``stop``; stops the PLCs."""
    n = spec.robot.n_cables
    fd, shared_path = tempfile.mkstemp(prefix="cdpm-rig-", suffix=".f64")
    os.close(fd)
    procs: list[subprocess.Popen] = []
    try:
        shared = np.memmap(shared_path, dtype=float, mode="w+", shape=(2, n))
        shared[0] = spec.initial_length_m
        shared[1] = spec.loadcell(np.asarray(spec.initial_length_m, float))
        shared.flush()
        payload = pickle.dumps(spec)
        out: queue.Queue = queue.Queue()
        for name in spec.plc_names():
            procs.append(_spawn(["plc", name, shared_path], payload))
            _reader(procs[-1], out, name)
        ready: dict[str, dict] = {}
        deadline = time.monotonic() + START_TIMEOUT_S
        while len(ready) < len(procs):
            try:
                msg = out.get(timeout=0.1)
            except queue.Empty:
                msg = {}
            if "ready" in msg:
                ready[msg["ready"]] = msg
            elif "error" in msg or "eof" in msg:
                report({"error": msg.get("error") or f"emulated PLC {msg['eof']} ended before it served"})
                return
            if time.monotonic() > deadline or stop.is_set():
                report({"error": "the emulated PLC processes did not start in time"})
                return
        report({"ready": {k: v["port"] for k, v in ready.items()}, "pids": {k: v["pid"] for k, v in ready.items()}})
        t_next = time.monotonic()
        while not stop.is_set():
            if ppid is not None and os.getppid() != ppid:
                break                                   # the executor died (even by SIGKILL): stop everything
            try:
                msg = out.get_nowait()
                if "error" in msg:
                    report(msg)
            except queue.Empty:
                pass
            shared[1] = spec.loadcell(np.array(shared[0]))
            t_next = max(t_next + spec.tick_s, time.monotonic())
            stop.wait(max(t_next - time.monotonic(), 0.0))
    finally:
        _end(procs)
        try:
            os.unlink(shared_path)
        except OSError:
            pass


def _supervisor_main() -> None:
    stop = threading.Event()
    _on_signals(stop, sigint=False)
    ppid = os.getppid()
    try:
        spec = pickle.load(sys.stdin.buffer)
        _supervise(spec, stop, _say, ppid)
    except Exception as err:  # noqa: BLE001 -- the executor hears of it as one line
        _say({"error": f"{type(err).__name__}: {err}"})


class ProcessRig:
    """The executor's handle on an emulated rig in child processes (``with ProcessRig(spec) as rig:``)."""

    def __init__(self, spec: RigSpec) -> None:
        self._spec = spec
        self._proc: subprocess.Popen | None = None
        self._out: queue.Queue = queue.Queue()
        self._ports: dict[str, int] = {}
        self.pids: dict[str, int] = {}       # PLC name -> its process id
        self._error: str | None = None
        self._stopping = False

    def __enter__(self) -> "ProcessRig":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def supervisor_pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def start(self, timeout_s: float = START_TIMEOUT_S + 5.0) -> None:
        """Start the processes and wait until every PLC serves; RigError (everything stopped) otherwise."""
        try:
            self._proc = _spawn(["supervise"], pickle.dumps(self._spec))
            _reader(self._proc, self._out, "supervisor")
            try:
                msg = self._out.get(timeout=timeout_s)
            except queue.Empty:
                msg = {"error": f"no answer within {timeout_s:g} s"}
        except BaseException:             # Ctrl-C while the processes start: none may be left behind
            self.stop()
            raise
        if "ready" not in msg:
            self.stop()
            raise RigError(f"emulated rig: cannot start the PLC processes on {LOOPBACK}: "
                           f"{msg.get('error') or 'the supervisor ended'}")
        self._ports, self.pids = msg["ready"], msg["pids"]

    @property
    def plcs(self) -> tuple[Plc, ...]:
        """The robot's PLCs with the emulator's endpoints."""
        from .emulator import s7_settings

        return tuple(Plc(p.name, replace(s7_settings(p), host=LOOPBACK, port=self._ports[p.name]))
                     for p in self._spec.robot.plcs if p.name in self._ports)

    @property
    def error(self) -> str | None:
        """A message from a process that failed, else None."""
        if self._error is None and not self._stopping:
            try:
                msg = self._out.get_nowait()
                if "error" in msg:
                    self._error = msg["error"]
                elif "eof" in msg:
                    self._error = f"the emulator's supervisor process ended (exit code {self._proc.poll()})"
            except queue.Empty:
                pass
        return self._error

    def stop(self) -> None:
        """Stop every process (idempotent, bounded: SIGTERM, then SIGKILL)."""
        self._stopping = True
        if self._proc is not None:
            _end([self._proc], grace_s=6.0)


def serve(spec: RigSpec, on_ready: Callable[[dict[str, int]], None]) -> None:
    """``cdpm emulate``: run the rig in this process's foreground until SIGTERM or Ctrl-C; ``on_ready(ports)`` is
    called once every PLC serves. Raises RigError if a PLC cannot start or fails."""
    stop = threading.Event()
    _on_signals(stop, sigint=True)
    failure: list[str] = []

    def report(msg: dict) -> None:
        if "ready" in msg:
            on_ready(msg["ready"])
        else:
            failure.append(msg["error"])
            stop.set()

    _supervise(spec, stop, report, None)
    if failure:
        raise RigError(f"emulated rig: {failure[0]}")


if __name__ == "__main__":
    if sys.argv[1] == "supervise":
        _supervisor_main()
    else:
        _plc_main(sys.argv[2], sys.argv[3])
