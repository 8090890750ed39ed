"""``execute``: check a plan's setpoints, stream them to the rig (emulated or real) and log everything."""
from __future__ import annotations

import platform
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..description.robot import Robot
from ..errors import InputError, RigError
from .checks import check_setpoints
from .setpoints import Setpoints
from .stream import ExecutionResult, StreamOptions, Streamer

TARGETS = ("sim", "plc")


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


def execute(robot: Robot, setpoints: Setpoints, target: str = "sim", log_path: str | Path = "execute.mcap", *,
            options: StreamOptions = StreamOptions(), sim: SimOptions = SimOptions()) -> ExecutionResult:
    """Stream ``setpoints`` to the robot's PLCs (``target="plc"``) or to an emulated rig on 127.0.0.1 (``"sim"``).

    Raises InputError (exit 2) before anything moves if the plan is not this robot's or breaks a limit
    (checks.check_setpoints); RigError (exit 4) on a fault, a lost PLC or Ctrl-C, after every PLC was told to
    hold and the log ``log_path`` was written and closed.
    """
    if target not in TARGETS:
        raise InputError(f"target = {target!r} is not one of {', '.join(TARGETS)}")
    check_setpoints(robot, setpoints)
    if not robot.plcs:
        raise InputError(f"{robot.source or robot.name}: no plcs: the rig needs at least one PLC")
    from .log import ExecutionLogWriter

    log_path = Path(log_path)
    meta = {"robot_name": robot.name, "robot_source": robot.source, "robot_sha256": robot.sha256,
            "target": target, "rate_hz": setpoints.rate_hz, "samples": setpoints.n_samples,
            "cable_names": list(robot.cable_names), "plc_names": [p.name for p in robot.plcs
                                                                   if any(c.winch.plc == p.name for c in robot.cables)],
            "options": asdict(options), "python": platform.python_version()}
    log = ExecutionLogWriter(log_path, meta, flush_every_s=options.flush_every_s)
    rig = None
    streamer = None
    res: ExecutionResult | None = None
    outcome, message = "fault", ""
    try:
        plcs = robot.plcs
        health = None
        if target == "sim":
            from .emulator import EmulatedRig, PlannedLoadCell

            loadcell = sim.loadcell or PlannedLoadCell(setpoints.length_m, setpoints.tension_N, noise_N=sim.noise_N,
                                                       seed=sim.seed)
            rig = EmulatedRig(robot, loadcell, setpoints.length_m[0], ring_slots=sim.ring_slots, tick_s=sim.tick_s,
                              tau_s=sim.tau_s, faults=sim.faults)
            rig.start()
            plcs = rig.plcs

            def health() -> None:
                if rig.error is not None:
                    raise RigError(f"emulated rig stopped: {type(rig.error).__name__}: {rig.error}")

        streamer = Streamer(robot, setpoints, plcs, log, options, target, health)
        try:
            streamer.run()
            outcome = "done"
        except KeyboardInterrupt:
            outcome, message = "aborted", "execution aborted by Ctrl-C"
            streamer.stop_all(message)
            raise RigError(message + f" after {streamer.now():.2f} s; all PLCs told to hold; log {log_path}") from None
        except RigError as err:
            message = str(err)
            streamer.stop_all(message)
            raise
    except RigError as err:
        message = message or str(err)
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
            log.write("/rig/summary", {"outcome": outcome, "message": message, **summary})
        finally:
            log.close()
            if rig is not None:
                rig.stop()
    return res
