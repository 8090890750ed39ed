"""Write every output of a plan into OUTDIR, atomically.

plan.mcap is written by a forked child process while this process writes the CSV tables: the two take about the
same time on long plans and the machine has more than one core. Where fork is not available they run one after
the other.
"""
from __future__ import annotations

import hashlib
import multiprocessing
import os
from pathlib import Path

from ..errors import CdpmError, InputError
from ..result import Plan
from .mcap_log import write_plan_mcap
from .outdir import atomic_folder
from .summary import write_summary
from .tables import write_cable_tables, write_platform_table

PARALLEL_MIN_SAMPLES = 20_000   # below this, a second process costs more than it saves


def _source_bytes(path: str, sha256: str, what: str) -> bytes:
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise InputError(f"{path}: cannot read the {what} file again to attach it: {err.strerror}") from err
    if sha256 and hashlib.sha256(data).hexdigest() != sha256:
        raise InputError(f"{path}: the {what} file changed while planning; plan again")
    return data


def _mcap_child(plan: Plan, path: Path, robot_yaml: bytes, traj_yaml: bytes) -> None:
    write_plan_mcap(plan, path, robot_yaml, traj_yaml)


def write_plan_outputs(plan: Plan, outdir: Path, force: bool = False) -> dict:
    """platform.csv, cable_<name>.csv, plan.mcap and plan.json into OUTDIR; returns the plan.json content."""
    robot_yaml = _source_bytes(plan.robot.source, plan.robot.sha256, "robot")
    traj_yaml = _source_bytes(plan.trajectory.source, plan.trajectory.sha256, "trajectory")
    with atomic_folder(Path(outdir), force=force) as tmp:
        child = None
        if plan.n_samples >= PARALLEL_MIN_SAMPLES and "fork" in multiprocessing.get_all_start_methods() \
                and (os.cpu_count() or 1) > 1:
            child = multiprocessing.get_context("fork").Process(
                target=_mcap_child, args=(plan, tmp / "plan.mcap", robot_yaml, traj_yaml), daemon=True)
            child.start()
        try:
            write_platform_table(plan, tmp / "platform.csv")
            write_cable_tables(plan, tmp)
            summary = write_summary(plan, tmp / "plan.json")
            if child is None:
                write_plan_mcap(plan, tmp / "plan.mcap", robot_yaml, traj_yaml)
            else:
                child.join()
                if child.exitcode != 0:
                    raise CdpmError(f"{outdir}: writing plan.mcap failed (exit status {child.exitcode})")
        finally:
            if child is not None and child.is_alive():
                child.terminate()
                child.join()
    return summary
