"""Read a plan folder (the output of `cdpm plan`) for reporting.

The robot, trajectory and options come from plan.mcap's attachments and metadata (read through its summary index,
without touching the messages); the per-sample arrays come from the CSV tables, which numpy parses in C: for a
600,000-sample plan this takes seconds where decoding every JSON message of plan.mcap takes close to a minute.
When a table is missing, the arrays are read from plan.mcap's messages instead (`read_plan_mcap`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.tables import read_table
from ..result import Plan

SIMULATED_COLUMNS = ("xs_m", "ys_m", "zs_m", "alphas_rad", "betas_rad", "gammas_rad")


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


def _plan_from_tables(folder: Path, head) -> Plan | None:
    """The Plan with arrays from the CSV tables (sim_pose from the columns xs_m ... gammas_rad, or xs_m, ys_m, zs_m
    alone, when present); None when a table is missing."""
    robot = head.robot
    tables = [folder / "platform.csv"] + [folder / f"cable_{c.name}.csv" for c in robot.cables]
    if not all(p.is_file() for p in tables):
        return None
    pose_names = ("x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad")
    plat = read_table(tables[0], ("t_s", *pose_names, "err_mm"))
    vel_names = ("vx_mps", "vy_mps", "vz_mps", "valpha_radps", "vbeta_radps", "vgamma_radps")
    n_s = plat["t_s"].shape[0]
    vel = (np.column_stack([plat[v] for v in vel_names]) if all(v in plat for v in vel_names)
           else np.full((n_s, 6), np.nan))
    keys = ("t_s", "L_m", "D_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N")
    per_cable = {k: np.empty((n_s, robot.n_cables)) for k in keys[1:]}
    winch_rad = np.full((n_s, robot.n_cables), np.nan)
    counts = np.zeros((n_s, robot.n_cables), dtype=np.int64)
    for i, (cable, path) in enumerate(zip(robot.cables, tables[1:])):
        wanted = keys + (("winch_rad", "winch_counts") if cable.winch is not None else ())
        cols = read_table(path, wanted)
        if cols["t_s"].shape != plat["t_s"].shape or not np.allclose(cols["t_s"], plat["t_s"], atol=1e-6):
            raise InputError(f"{path}: its time base differs from platform.csv's")
        for k in keys[1:]:
            per_cable[k][:, i] = cols[k]
        if cable.winch is not None:
            winch_rad[:, i] = cols["winch_rad"]
            counts[:, i] = np.rint(cols["winch_counts"]).astype(np.int64)
    sim_pose = None
    if all(c in plat for c in SIMULATED_COLUMNS[:3]):
        sim_pose = np.column_stack([plat[c] if c in plat else np.full(n_s, np.nan) for c in SIMULATED_COLUMNS])
    return Plan(robot=robot, trajectory=head.trajectory, options=head.options, t_s=plat["t_s"],
                pose=np.column_stack([plat[k] for k in pose_names]),
                vel=vel, acc=np.full((n_s, 6), np.nan), length_m=per_cable["L_m"], chord_m=per_cable["D_m"],
                tx_N=per_cable["Tx_N"], tz_N=per_cable["Tz_N"], tension_platform_N=per_cable["Tplat_N"],
                tension_anchor_N=per_cable["Tanchor_N"], winch_rad=winch_rad, winch_counts=counts,
                err_mm=plat["err_mm"], waypoint_times_s=head.waypoint_times_s, inputs=head.inputs,
                versions=head.versions, wall_s=head.wall_s, sim_pose=sim_pose)


def read_plan_folder(folder: str | Path) -> PlanRun:
    """Read OUTDIR (plan.mcap, the tables, plan.json). InputError naming the folder when it holds no plan."""
    from ..io.mcap_log import read_plan_header, read_plan_mcap
    from ..io.summary import plan_summary

    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    mcap_path = folder / "plan.mcap"
    if not mcap_path.is_file():
        raise InputError(f"{folder}: no plan.mcap here; not a plan folder (write one with `cdpm plan`)")
    plan = _plan_from_tables(folder, read_plan_header(mcap_path)) or read_plan_mcap(mcap_path)
    json_path = folder / "plan.json"
    if json_path.is_file():
        try:
            summary = json.loads(json_path.read_text())
        except (ValueError, OSError) as err:
            raise InputError(f"{json_path}: not readable JSON ({err})") from err
        if not isinstance(summary, dict):
            raise InputError(f"{json_path}: not a JSON object")
    else:
        summary = plan_summary(plan)
    return PlanRun(folder=folder, plan=plan, summary=summary)
