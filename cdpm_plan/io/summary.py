"""plan.json: the plan's summary and provenance."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..result import Plan
from ..schema import columns_summary
from ..verdict import assess, tension_margins
from .mcap_log import created_utc


def plan_summary(plan: Plan) -> dict:
    """The content of plan.json (JSON-ready; no NaN)."""
    tension = {c.name: {"min": float(np.min(plan.tension_anchor_N[:, i], initial=math.inf)),
                        "max": float(np.max(plan.tension_anchor_N[:, i], initial=-math.inf)),
                        "platform_min": float(np.min(plan.tension_platform_N[:, i], initial=math.inf)),
                        "platform_max": float(np.max(plan.tension_platform_N[:, i], initial=-math.inf))}
               for i, c in enumerate(plan.robot.cables)}
    margin_low, margin_high = tension_margins(plan)        # at both ends of every cable
    return {
        "robot": plan.robot.name,
        "trajectory": plan.trajectory.name,
        "model": plan.options.cable_model,
        "objective": plan.options.objective,
        "smooth_tau_s": plan.options.smooth_tau_s if np.isfinite(plan.options.smooth_tau_s) else "inf",
        "wrench": "dynamic" if plan.options.dynamic else "quasi-static",
        "rate_hz": _rate_hz(plan),
        "samples": plan.n_samples,
        "duration_s": plan.duration_s,
        "cables": list(plan.robot.cable_names),
        "inputs": [{"path": f.path, "sha256": f.sha256} for f in plan.inputs],
        "positioning_error_mm": plan.error_stats_mm(),
        "stiffness": plan.stiffness_stats(),
        "tension_N": tension,
        "tension_margin_N": {"to_min": float(margin_low.min()) if margin_low.size else None,
                             "to_max": float(margin_high.min()) if margin_high.size else None,
                             **_where_smallest(plan, margin_low, "to_min"),
                             **_where_smallest(plan, margin_high, "to_max")},
        **assess(plan),                    # verdict, reasons, verdict_details (cdpm_plan/verdict.py)
        "waypoint_times_s": [float(t) for t in plan.waypoint_times_s],
        "infeasible_samples": [],
        "versions": dict(plan.versions),
        "wall_s": float(plan.wall_s),
        "created_utc": created_utc(plan.created_ns),
        "log_epoch_ns": int(plan.created_ns),
        "columns": columns_summary(),
    }


def _where_smallest(plan: Plan, margin: np.ndarray, name: str) -> dict:
    """The cable and time of the smallest margin: {name_cable, name_t_s} (empty for an empty plan)."""
    if not margin.size:
        return {}
    k, i = np.unravel_index(int(np.argmin(margin)), margin.shape)
    return {f"{name}_cable": plan.robot.cable_names[i], f"{name}_t_s": float(plan.t_s[k])}


def _rate_hz(plan: Plan) -> float | None:
    """The sample rate as given (--rate, else the trajectory file's), not recomputed from the time base."""
    rate = plan.options.rate_hz if plan.options.rate_hz is not None else getattr(plan.trajectory, "rate_hz", None)
    if rate is not None:
        return float(rate)
    return float(1.0 / np.median(np.diff(plan.t_s))) if plan.n_samples > 1 else None


def write_summary(plan: Plan, path: Path, summary: dict | None = None) -> dict:
    """plan.json: `summary` (plan_summary(plan) when None, computed here)."""
    s = plan_summary(plan) if summary is None else summary
    Path(path).write_text(json.dumps(s, indent=2, allow_nan=False) + "\n")
    return s
