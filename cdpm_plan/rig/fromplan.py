"""From a plan (plan.mcap) to what the rig streams: the robot to use, its setpoints and the buffer sizing.

Robot identity. A plan records the sha256 of the robot file it was made from and carries that file as an
attachment. ``cdpm execute --robot FILE`` accepts FILE if its sha256 equals the plan's, or else if its *physical*
description equals the plan's: ``physical_sha256``, the sha256 of the canonical JSON of the parsed robot with the
``transport`` of every ``plcs:`` entry (kind, host, port, rack, slot, db for S7) and the file's path left out.
Everything that shapes the motion (frame, platform, every cable's anchor, attachment, material and limits, every
winch's drum, encoder, speed limits and PLC/axis wiring, the PLC names) is covered; so a robot file that only points
the PLCs at other addresses (the real rig's, or test servers on free loopback ports) executes the plan, and any
other change is refused.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, replace

import numpy as np

from ..description.robot import Robot
from ..errors import InputError
from ..result import Plan, commanded_length
from .defaults import BUFFER_S as DEFAULT_BUFFER_S
from .setpoints import Setpoints

MIN_BUFFER_SAMPLES = 4      # below this a sample period or two of jitter empties a ring
MAX_RING_SLOTS = 65535      # the DB header's ring_slots is a UINT (protocol.IDENTITY)


def physical_sha256(robot: Robot) -> str:
    """sha256 (hex) of the robot's physical description: everything but the PLCs' ``transport`` settings (left out
    by field name) and the file path."""
    doc = asdict(replace(robot, source="", sha256=""))
    for plc in doc["plcs"]:
        del plc["transport"]           # by name: how the PC reaches a PLC never changes the motion
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def robot_for_plan(plan: Plan, robot_path: str | None = None) -> Robot:
    """The robot to execute ``plan`` on: the plan's own (attached) robot, or the file ``robot_path`` if it is the
    same file (sha256) or the same physical robot (physical_sha256). InputError (exit 2) otherwise."""
    if robot_path is None:
        return plan.robot
    from ..description import load_robot

    robot = load_robot(robot_path)
    if robot.sha256 == plan.robot.sha256:
        return robot
    phys_file, phys_plan = physical_sha256(robot), physical_sha256(plan.robot)
    if phys_file != phys_plan:
        raise InputError(f"{robot_path}: sha256 {robot.sha256[:12]}... is not the plan's robot "
                         f"{plan.robot.sha256[:12] or '(none)'}... and its physical description differs too "
                         f"(physical sha256 {phys_file[:12]}... vs {phys_plan[:12]}...): plan again with this file")
    return robot


def setpoints_from_plan(plan: Plan, robot: Robot) -> Setpoints:
    """The plan's setpoints for ``robot`` (robot_for_plan's): commanded lengths (L - length_offset, what the winches
    realise), the plan's encoder counts (computed from them) and the
    anchor tensions (the load cells' expectation and the feed-forward), on the plan's time base.

    InputError if ``robot`` is not physically the plan's robot or the plan's time base is not uniform.
    """
    if robot.sha256 != plan.robot.sha256 and physical_sha256(robot) != physical_sha256(plan.robot):
        raise InputError(f"{robot.source or robot.name}: not the robot the plan was made for")
    if plan.n_samples < 2:
        raise InputError(f"the plan holds samples = {plan.n_samples}; at least 2 are needed to execute it",
                         key="samples")
    rate = plan.options.rate_hz or plan.trajectory.rate_hz
    return Setpoints(rate_hz=float(rate), t_s=plan.t_s, cable_names=robot.cable_names,
                     length_m=commanded_length(plan.robot, plan.length_m),
                     tension_N=plan.tension_anchor_N, counts=plan.winch_counts, robot_sha256=robot.sha256,
                     pose=plan.pose, epoch_ns=int(plan.created_ns))


def choose_buffer_s(rate_hz: float, cycle_s: float, requested_s: float | None = None) -> float:
    """How far ahead (s) the PC keeps every ring filled.

    Default: DEFAULT_BUFFER_S, raised to MIN_BUFFER_SAMPLES samples and to 3 PC cycles for slow plans. A requested
    buffer is taken as given if it holds at least 2 PC cycles plus 1 sample (else InputError: the rings would run
    dry on every cycle) and fits a ring of the protocol's at most MAX_RING_SLOTS slots (else InputError).
    """
    period = 1.0 / rate_hz
    if requested_s is None:
        return max(DEFAULT_BUFFER_S, MIN_BUFFER_SAMPLES * period, 3.0 * cycle_s)
    if not math.isfinite(requested_s):
        raise InputError(f"buffer_s {requested_s} is not a finite number of seconds", key="buffer_s")
    floor = 2.0 * cycle_s + period
    need = math.ceil(requested_s * rate_hz)
    if need + 2 > MAX_RING_SLOTS:    # ring_slots_for's slots
        raise InputError(f"buffer_s {requested_s:g} needs {need} samples at {rate_hz:g} Hz, more than the "
                         f"{MAX_RING_SLOTS - 2} a ring holds (ring_slots is a UINT: at most {MAX_RING_SLOTS} slots)",
                         key="buffer_s")
    if requested_s < floor:
        raise InputError(f"buffer_s {requested_s:g} is below 2 PC cycles + 1 sample = {floor:g} s at "
                         f"{rate_hz:g} Hz: the rings would run dry", key="buffer_s")
    return float(requested_s)


def ring_slots_for(buffer_s: float, rate_hz: float, minimum: int = 512) -> int:
    """Ring slots an emulated PLC needs to hold ``buffer_s`` of samples at ``rate_hz`` (with 2 spare slots)."""
    return max(minimum, int(math.ceil(buffer_s * rate_hz)) + 2)


def tracking_stats(log) -> dict[str, np.ndarray]:
    """Per cable, over the cycles where every PLC was executing: max |measured - planned| length (m) and load-cell
    tension (N) of an ExecutionLog (arrays (n_cables,); NaN where no cycle ran)."""
    run = (log.sample >= 0).all(axis=1) if log.sample.size else np.zeros(0, bool)
    n = len(log.cable_names)
    if not run.any():
        return {"tracking_m": np.full(n, np.nan), "load_dev_N": np.full(n, np.nan)}
    return {"tracking_m": np.abs(log.length_measured_m[run] - log.length_planned_m[run]).max(axis=0),
            "load_dev_N": np.abs(log.tension_measured_N[run] - log.tension_planned_N[run]).max(axis=0)}
