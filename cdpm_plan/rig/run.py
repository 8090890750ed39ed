"""``execute``: check a plan's setpoints, stream them to the rig (emulated or real) and log everything."""
from __future__ import annotations

import platform
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ..description.robot import Robot
from ..errors import RigError
from .checks import check_setpoints
from .clock import Clock, RealClock
from .logname import nothing_moved_path
from .setpoints import Setpoints
from .stream import ExecutionResult, StreamOptions, Streamer
from .targets import TARGETS, wired_plcs



@dataclass(frozen=True)
class SimOptions:
    """The emulated rig of ``target="sim"``.

    ``loadcell(length_m (n,)) -> tension_N (n,)``; None: the planned tensions at the nearest plan sample plus
    ``noise_N`` of seeded noise (emulator.PlannedLoadCell). ``faults`` maps PLC names to emulator.PlcFaults.
    """

    loadcell: object = None
    noise_N: float = 0.5
    seed: int = 0
    ring_slots: int = 512
    tick_s: float = 0.002
    tau_s: float = 0.02
    faults: dict = field(default_factory=dict)
    program: object = None        # emulator.PlcProgramOptions (None: its defaults)
    wrap_link: object = None      # for tests: link -> RigLink around it (e.g. one that stops answering)
    processes: bool = True        # each PLC in its own process (rig.procs); False: a thread of this process (needed
    #                               for a SteppedClock, or a load cell that cannot be pickled)


def _write_scene(streamer: Streamer, log) -> None:
    """The log's scene (rig.scene), after the run; a scene that cannot be drawn is an event, never the outcome."""
    from ..errors import CdpmError

    try:
        scene = streamer.scene()
    except (CdpmError, ArithmeticError, ValueError, np.linalg.LinAlgError) as err:   # e.g. a singular simulator step
        streamer.event(f"no scene: {type(err).__name__}: {err}", level="warning")
        return
    for topic, (log_ns, messages) in scene.items():
        log.write_encoded(topic, messages, log_ns)


def execute(robot: Robot, setpoints: Setpoints, target: str = "sim", log_path: str | Path = "execute.mcap", *,
            options: StreamOptions = StreamOptions(), sim: SimOptions = SimOptions(),
            clock: Clock | None = None, status: Callable[[dict], None] | None = None) -> ExecutionResult:
    """Stream ``setpoints`` to a target of ``rig.targets.TARGETS``: the robot's PLCs (``"plc"``) or an emulated rig
    on 127.0.0.1 (``"sim"``).

    Raises InputError (exit 2) before anything moves if the plan is not this robot's or breaks a limit
    (checks.check_setpoints); RigError (exit 4) on a fault, a lost PLC or Ctrl-C, after every PLC was told to
    hold and the log ``log_path`` was written and closed. ``clock`` (rig.clock; default the real clock) times the
    streamer and the emulated rig: a ``SteppedClock`` runs them on virtual time. ``status(figures: dict)`` is called
    every ``options.status_every_s`` while streaming (Streamer.live: sample, plan time, buffer, deviations, latency).
    """
    chosen = TARGETS.get(target)
    clock = clock or RealClock()
    check_setpoints(robot, setpoints)
    wired_plcs(robot)
    from .log import ExecutionLogWriter

    log_path = Path(log_path)
    part = log_path.with_name(log_path.name + ".part")   # renamed when closed: a failed start replaces nothing
    meta = {"robot_name": robot.name, "robot_source": robot.source, "robot_sha256": robot.sha256,
            "target": target, "rate_hz": setpoints.rate_hz, "samples": setpoints.n_samples,
            "cable_names": list(robot.cable_names), "plc_names": [p.name for p in wired_plcs(robot)],
            "options": asdict(options), "python": platform.python_version()}
    log = ExecutionLogWriter(part, meta, flush_every_s=options.flush_every_s)
    session = None
    streamer = None
    res: ExecutionResult | None = None
    failure: RigError | None = None
    outcome, message = "fault", ""
    try:
        try:
            session = chosen.open(robot, setpoints, options, sim, clock)
        except KeyboardInterrupt:
            outcome, message = "aborted", "execution aborted by Ctrl-C before streaming; nothing moved"
            raise RigError(message) from None
        streamer = Streamer(robot, setpoints, session.links, log, options, target, session.health, clock, status)
        try:
            streamer.run()
            outcome = "done"
        except KeyboardInterrupt:
            outcome, message = "aborted", "execution aborted by Ctrl-C"
            streamer.stop_all(message)
            raise RigError(message + f" after {streamer.now():.2f} s; all PLCs told to hold") from None
        except RigError as err:
            message = str(err)
            streamer.stop_all(message)
            raise
    except RigError as err:
        message = message or str(err)
        failure = err
        raise
    finally:
        try:
            if streamer is not None:
                res = streamer.result(str(log_path))
                summary = {k: v for k, v in asdict(res).items() if k not in ("log_path", "target")}
                streamer.close()
            else:
                summary = {"cycles": 0, "samples": setpoints.n_samples, "duration_s": 0.0, "underruns": 0,
                           "latency_p50_s": 0.0, "latency_p99_s": 0.0, "latency_max_s": 0.0, "min_buffer_s": None,
                           "skew_p50_s": None}
            moved = streamer is not None and streamer.started
            if moved:
                _write_scene(streamer, log)
            log.write("/rig/summary", {"outcome": outcome, "message": message, "moved": moved, **summary})
        finally:
            log.close()
            final = log_path if moved else nothing_moved_path(log_path)
            os.replace(part, final)
            if failure is not None:
                failure.log_path = str(final)
            if res is not None:
                res = replace(res, log_path=str(final))
            if session is not None:
                session.close()
    return res
