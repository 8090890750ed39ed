"""Executing a plan on the rig: winch PLCs (Siemens S7 via python-snap7) or an emulated rig on 127.0.0.1.

``execute(robot, setpoints, target, log_path)`` is the entry point; ``read_execution_log`` reads its log.
Names are imported lazily so that ``from cdpm_plan.rig.setpoints import Setpoints`` does not load snap7 or mcap.
"""
from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Setpoints": "setpoints", "setpoints_from_lengths": "setpoints", "synthetic_setpoints": "setpoints",
    "check_setpoints": "checks",
    "execute": "run", "SimOptions": "run",
    "StreamOptions": "stream", "ExecutionResult": "stream",
    "read_execution_log": "log", "ExecutionLog": "log",
    "EmulatedRig": "emulator", "PlcFaults": "emulator", "PlannedLoadCell": "emulator", "PlcProgramOptions": "emulator",
    "TruthLoadCell": "loadcell", "equilibrium_sensitivity": "loadcell",
    "robot_for_plan": "fromplan", "setpoints_from_plan": "fromplan", "physical_sha256": "fromplan",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
