"""Does a planned path pass near the boundary of a workspace computed with `cdpm workspace`?

A sample at P is "within one grid step of the boundary" when a grid point q with |q - P| <= step is not feasible
and stable (for the workspace's orientations), or when P is closer than one step to the grid's edge (the computed
region ends there).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..description.robot import Robot
from ..errors import InputError

_CHUNK = 65_536


def load_workspace_mask(ws_dir: str | Path, robot: Robot) -> tuple[dict, np.ndarray]:
    """workspace.json and the feasible-and-stable flags as a (nz, ny, nx) boolean array. InputError when the
    folder holds no workspace or one of another robot."""
    from .output import read_vti

    ws_dir = Path(ws_dir)
    try:
        summary = json.loads((ws_dir / "workspace.json").read_text())
        fields = read_vti(ws_dir / "workspace.vti")
    except (OSError, ValueError, KeyError, AttributeError) as err:
        raise InputError(f"{ws_dir}: not a workspace folder (write one with `cdpm workspace`): {err}",
                         file=str(ws_dir)) from None
    if robot.sha256 and summary.get("robot_sha256") and summary["robot_sha256"] != robot.sha256:
        raise InputError(f"{ws_dir}: the workspace was computed for another robot file "
                         f"({summary.get('robot_file')}, robot '{summary.get('robot')}')", file=str(ws_dir))
    nx, ny, nz = summary["grid"]["shape"]
    ok = (fields["feasible"] > 0) & (fields["stable"] > 0)
    return summary, ok.reshape(nz, ny, nx)


def near_boundary(summary: dict, ok: np.ndarray, positions_m: np.ndarray) -> np.ndarray:
    """(N,) True where a position (N, 3) is within one grid step of a grid point that is not feasible and stable
    (or of the grid's edge)."""
    g = summary["grid"]
    origin, step = np.asarray(g["origin_m"], float), float(g["step_m"])
    shape = np.asarray(g["shape"])                                   # nx, ny, nz
    offsets = np.stack(np.meshgrid(*([np.arange(-1, 3)] * 3), indexing="ij"), -1).reshape(-1, 3)
    pos = np.atleast_2d(np.asarray(positions_m, float))
    lo, hi = origin, origin + step * (shape - 1)
    out = np.zeros(pos.shape[0], dtype=bool)
    for s in range(0, pos.shape[0], _CHUNK):
        p = pos[s:s + _CHUNK]
        base = np.floor((p - origin) / step).astype(np.int64)
        q = base[:, None, :] + offsets[None, :, :]                   # (k, 64, 3) candidate grid indices
        close = np.linalg.norm(origin + step * q - p[:, None, :], axis=2) <= step * (1 + 1e-9)
        inside = np.all((q >= 0) & (q < shape), axis=2)
        qc = np.clip(q, 0, shape - 1)
        good = ok[qc[..., 2], qc[..., 1], qc[..., 0]] & inside
        # the grid's own edge (where the computed region ends) counts as boundary, on axes it extends along
        edge = np.any(((p - lo < step) | (hi - p < step)) & (shape > 1), axis=1)
        out[s:s + _CHUNK] = np.any(close & ~good, axis=1) | edge
    return out


def check_path(robot: Robot, t_s: np.ndarray, positions_m: np.ndarray, ws_dir: str | Path) -> dict:
    """The path check for plan.json: {workspace, step_m, near_boundary, samples_near, first_t_s}."""
    summary, ok = load_workspace_mask(ws_dir, robot)
    near = near_boundary(summary, ok, positions_m)
    k = np.flatnonzero(near)
    return {"workspace": str(ws_dir), "step_m": summary["grid"]["step_m"], "near_boundary": bool(k.size),
            "samples_near": int(k.size), "samples": int(near.size),
            "first_t_s": float(t_s[k[0]]) if k.size else None,
            "first_position_m": np.asarray(positions_m)[k[0]].tolist() if k.size else None}


def warning_line(check: dict) -> str | None:
    """The one-line warning, or None when the path stays clear."""
    if not check["near_boundary"]:
        return None
    p = ", ".join(f"{v:.3g}" for v in check["first_position_m"])
    return (f"warning: the path passes within one grid step ({check['step_m']:.3g} m) of the workspace boundary "
            f"of {check['workspace']}: {check['samples_near']} of {check['samples']} samples, first at "
            f"t = {check['first_t_s']:.4g} s ({p} m)")
