"""Write every output of a plan into OUTDIR, atomically."""
from __future__ import annotations

import hashlib
from pathlib import Path

from ..errors import InputError
from ..result import Plan
from .mcap_log import CurveFn, write_plan_mcap
from .outdir import atomic_folder
from .summary import write_summary
from .tables import write_cable_tables, write_platform_table


def _source_bytes(path: str, sha256: str, what: str) -> bytes:
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise InputError(f"{path}: cannot read the {what} file again to attach it: {err.strerror}") from err
    if sha256 and hashlib.sha256(data).hexdigest() != sha256:
        raise InputError(f"{path}: the {what} file changed while planning; plan again")
    return data


def write_plan_outputs(plan: Plan, outdir: Path, force: bool = False, curves: CurveFn | None = None) -> dict:
    """platform.csv, cable_<name>.csv, plan.mcap and plan.json into OUTDIR; returns the plan.json content."""
    robot_yaml = _source_bytes(plan.robot.source, plan.robot.sha256, "robot")
    traj_yaml = _source_bytes(plan.trajectory.source, plan.trajectory.sha256, "trajectory")
    with atomic_folder(Path(outdir), force=force) as tmp:
        write_platform_table(plan, tmp / "platform.csv")
        write_cable_tables(plan, tmp)
        write_plan_mcap(plan, tmp / "plan.mcap", robot_yaml, traj_yaml, curves=curves)
        summary = write_summary(plan, tmp / "plan.json")
    return summary
