"""Read a plan folder (the output of `cdpm plan`) for reporting.

The robot, trajectory and options come from plan.mcap's attachments and metadata (read through its summary index,
without touching the messages); the per-sample arrays come from the tables (CSV or Parquet, read by pyarrow; every column of cdpm_plan.schema).
When a table is missing, the arrays are read from plan.mcap's messages instead (`read_plan_mcap`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.tables import read_plan_tables
from ..result import Plan

@dataclass(frozen=True)
class PlanRun:
    """A plan folder: the Plan (with sim_pose when platform.csv has the simulated pose) and plan.json's content."""

    folder: Path
    plan: Plan
    summary: dict

    @property
    def simulated_m(self) -> np.ndarray | None:
        """(N, 3) the truth simulator's platform position (m), NaN where not verified; None when not written."""
        return None if self.plan.sim_pose is None else self.plan.sim_pose[:, :3]


def read_plan_folder(folder: str | Path) -> PlanRun:
    """Read OUTDIR (plan.mcap, the tables, plan.json). InputError naming the folder when it holds no plan."""
    from ..io.mcap_log import read_plan_header, read_plan_mcap
    from ..io.summary import plan_summary

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    mcap_path = folder / "plan.mcap"
    if not mcap_path.is_file():
        if mcap_path.exists() or mcap_path.is_symlink():
            raise InputError(f"{mcap_path}: cannot read: not a regular file", file=str(mcap_path))
        raise InputError(f"{folder}: no plan.mcap here; not a plan folder (write one with `cdpm plan`)")
    plan = read_plan_tables(folder, read_plan_header(mcap_path)) or read_plan_mcap(mcap_path)
    if plan.n_samples < 2:
        raise InputError(f"{mcap_path}: the plan holds {plan.n_samples} sample(s); a report needs at least 2",
                         file=str(mcap_path), key="samples")
    json_path = folder / "plan.json"
    if json_path.is_file():
        try:
            summary = json.loads(json_path.read_text())
        except (ValueError, OSError) as err:
            raise InputError(f"{json_path}: not readable JSON ({err})") from err
        if not isinstance(summary, dict):
            raise InputError(f"{json_path}: not a JSON object", file=str(json_path))
        _check_summary(json_path, summary)
    else:
        summary = plan_summary(plan)
    return PlanRun(folder=folder, plan=plan, summary=summary)


_NUMBER = (int, float)
SUMMARY_TYPES: dict[str, tuple[tuple[type, ...], str]] = {
    "samples": ((int,), "an integer"),
    "rate_hz": ((*_NUMBER, type(None)), "a number or null"),
    "duration_s": (_NUMBER, "a number"),
    "infeasible_samples": ((list,), "a list"),
    "waypoint_times_s": ((list,), "a list"),
    "positioning_error_mm": ((dict,), "an object"),
    "tension_N": ((dict,), "an object"),
    "tension_margin_N": ((dict,), "an object"),
    "cables": ((list,), "a list"),
    "verdict": ((str,), "a string"),
    "reasons": ((list,), "a list"),
}


def _check_summary(path: Path, summary: dict) -> None:
    """InputError naming the key when a plan.json entry the report uses has the wrong type."""
    for key, (types, what) in SUMMARY_TYPES.items():
        if key in summary and (not isinstance(summary[key], types) or isinstance(summary[key], bool)):
            raise InputError(f"{path}: {key} must be {what}, got {type(summary[key]).__name__}", file=str(path),
                             key=key)
