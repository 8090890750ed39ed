"""Where ``execute`` streams to (``TARGETS``, the choices of ``cdpm execute --target``).

A target opens a ``RigSession``: the links to stream to (``rig.link.RigLink``, one per PLC that drives a winch),
a ``health()`` check called every PC cycle (raises RigError when the target itself broke, e.g. an emulator that
died) and ``close()`` (idempotent; stops whatever the target started). Importing this module is cheap: the
emulator and the vendor clients are imported when a session opens.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from ..errors import InputError, RigError
from ..registry import Registry

if TYPE_CHECKING:
    from ..description.robot import Robot
    from .setpoints import Setpoints

TARGETS: Registry = Registry("rig target", "target", "cdpm_plan.rig.targets")


@dataclass
class RigSession:
    """An open target: its links, a health check and what stops it."""

    links: list[Any]
    health: Callable[[], None] = lambda: None
    close: Callable[[], None] = lambda: None
    endpoints: dict[str, str] = field(default_factory=dict)


def wired_plcs(robot: Robot) -> tuple:
    """The robot's PLCs that drive at least one winch (the others are not talked to)."""
    if not robot.plcs:
        raise InputError(f"{robot.source or robot.name}: no plcs: the rig needs at least one PLC", key="plcs")
    return tuple(p for p in robot.plcs if any(c.winch is not None and c.winch.plc == p.name for c in robot.cables))


class PlcTarget:
    """The robot file's PLCs, each through its own transport (``plcs[].transport``)."""

    name = "plc"
    help = "the robot's PLCs (plcs: in the robot file)"

    def open(self, robot: Robot, setpoints: Setpoints, options: Any, sim: Any, clock: Any = None) -> RigSession:
        from .transports import link_for

        links = [link_for(p, connect_timeout_s=options.connect_timeout_s, io_timeout_s=options.io_timeout_s)
                 for p in wired_plcs(robot)]
        return RigSession(links)


class SimTarget:
    """An emulated rig on 127.0.0.1 (S7 servers running the PLC program of docs/plc-protocol.md)."""

    name = "sim"
    help = "an emulated rig on 127.0.0.1"

    def open(self, robot: Robot, setpoints: Setpoints, options: Any, sim: Any, clock: Any = None) -> RigSession:
        import numpy as np

        from .clock import RealClock
        from .emulator import PlannedLoadCell, PlcProgramOptions
        from .transports import link_for

        wired = {p.name for p in wired_plcs(robot)}
        loadcell = sim.loadcell or PlannedLoadCell(setpoints.length_m, setpoints.tension_N, noise_N=sim.noise_N,
                                                   seed=sim.seed)
        program = sim.program or PlcProgramOptions()
        if sim.processes:
            if clock is not None and not isinstance(clock, RealClock):
                raise InputError("emulated PLCs in their own processes run on real time: give "
                                 "SimOptions(processes=False) with a virtual clock", key="clock")
            from .procs import ProcessRig, RigSpec

            rig = ProcessRig(RigSpec(robot, np.asarray(setpoints.length_m[0], float), loadcell,
                                     ring_slots=sim.ring_slots, tick_s=sim.tick_s, tau_s=sim.tau_s,
                                     faults=dict(sim.faults), program=program))
        else:
            from .emulator import EmulatedRig

            rig = EmulatedRig(robot, loadcell, setpoints.length_m[0], ring_slots=sim.ring_slots, tick_s=sim.tick_s,
                              tau_s=sim.tau_s, faults=sim.faults, program=program, clock=clock)
        rig.start()
        try:
            links = [link_for(p, connect_timeout_s=options.connect_timeout_s, io_timeout_s=options.io_timeout_s)
                     for p in rig.plcs if p.name in wired]
            if sim.wrap_link is not None:
                links = [sim.wrap_link(lk) for lk in links]
        except BaseException:
            rig.stop()
            raise

        def health() -> None:
            if rig.error is not None:
                err = rig.error
                text = err if isinstance(err, str) else f"{type(err).__name__}: {err}"
                raise RigError(f"emulated rig stopped: {text}")

        return RigSession(links, health, rig.stop, {lk.plc_name: lk.where for lk in links})


TARGETS.register(SimTarget())
TARGETS.register(PlcTarget())
