"""Synthetic plans for the report tests: geometry from the real robot files, made-up but plausible tensions.

The report does no physics of its own, so the numbers need not balance the platform; they only need the shapes,
signs and consistency of a real plan (d = L - D, Tplat = hypot(Tx, Tz), Tanchor with the cable's weight).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.result import InputFile, Plan, PlanOptions, winch_setpoints
from cdpm_plan.statics.geometry import cable_geometry

ROOT = Path(__file__).resolve().parents[2]


def quintic_path(start: np.ndarray, waypoints, rate_hz: float, vmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest quintic segments through the waypoints with their dwells; returns (t_s (N,), pose (N, 6)) and
    the arrival times (n_waypoints,)."""
    t_all, p_all, arrivals = [np.zeros(1)], [np.asarray(start, dtype=float)[None, :]], []
    t0, prev = 0.0, np.asarray(start, dtype=float)
    dt = 1.0 / rate_hz
    for w in waypoints:
        goal = np.asarray(w.pose, dtype=float)
        dur = w.duration_s or max(1.0, 1.875 * np.linalg.norm(goal[:3] - prev[:3]) / vmax)
        s = np.arange(1, int(round(dur * rate_hz)) + 1) * dt / dur
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        t_all.append(t0 + s * dur)
        p_all.append(prev + blend[:, None] * (goal - prev))
        t0 += dur
        arrivals.append(t0)
        n_dwell = int(round(w.dwell_s * rate_hz))
        if n_dwell:
            t_all.append(t0 + np.arange(1, n_dwell + 1) * dt)
            p_all.append(np.repeat(goal[None, :], n_dwell, axis=0))
            t0 += n_dwell * dt
        prev = goal
    return np.concatenate(t_all), np.concatenate(p_all), np.array(arrivals)


def make_plan(robot_file: str = "paper_prototype.yaml", traj_file: str = "paper_static_poses.yaml",
              model: str = "exact", rate_hz: float | None = None, verify_every: int = 10,
              err_scale_mm: float = 1e-3, n_samples: int | None = None) -> Plan:
    """A Plan along the trajectory file's waypoints (or a circle of n_samples samples when n_samples is given)."""
    robot = load_robot(ROOT / "robots" / robot_file)
    traj = load_trajectory(ROOT / "trajectories" / traj_file)
    rate = rate_hz or traj.rate_hz
    if n_samples is None:
        t, pose, arrivals = quintic_path(np.array(traj.start), traj.waypoints, rate, 0.3)
    else:
        t = np.arange(n_samples) / rate
        phase = 2 * np.pi * t / max(t[-1], 1e-9)
        pose = np.zeros((n_samples, 6))
        pose[:, 0], pose[:, 1], pose[:, 2] = 0.5 * np.sin(phase), 0.5 * (1 - np.cos(phase)), 1.5
        arrivals = np.zeros(0)
    vel = np.gradient(pose, t, axis=0)
    geo = cable_geometry(robot, pose)
    chord = geo.chord_m
    tension = 60.0 + 40.0 * np.cos(geo.elevation_rad) ** 2 + 5.0 * np.sin(t)[:, None]
    tx = tension * np.cos(geo.elevation_rad)
    tz = tension * np.sin(geo.elevation_rad)
    w = robot.weight_per_length_Npm
    sag = w**2 * chord**3 * np.cos(geo.elevation_rad) ** 4 / (24 * tx**2)
    length = chord + sag
    rad, counts = winch_setpoints(robot, length)
    err = np.full(t.shape, np.nan)
    err[::verify_every] = err_scale_mm * (1.0 + np.sin(t[::verify_every]) ** 2)
    err[-1] = err_scale_mm
    return Plan(robot=robot, trajectory=traj,
                options=PlanOptions(cable_model=model, rate_hz=rate, verify_every=verify_every),
                t_s=t, pose=pose, vel=vel, acc=np.gradient(vel, t, axis=0), length_m=length, chord_m=chord,
                tx_N=tx, tz_N=tz, tension_platform_N=np.hypot(tx, tz), tension_anchor_N=np.hypot(tx, tz + w * length),
                winch_rad=rad, winch_counts=counts, err_mm=err, waypoint_times_s=arrivals,
                inputs=(InputFile(robot.source, robot.sha256), InputFile(traj.source, traj.sha256)),
                versions={"cdpm": "0.1.0"}, wall_s=1.0)


def add_simulated_columns(folder: Path, offset_m: np.ndarray) -> None:
    """Append xs_m, ys_m, zs_m to platform.csv: desired + offset_m (N, 3) on verified samples, empty elsewhere,
    as a planner that writes the simulated positions would."""
    path = folder / "platform.csv"
    lines = path.read_text().splitlines()
    header, rows = lines[0], lines[1:]
    out = [header + ",xs_m,ys_m,zs_m"]
    for row, off in zip(rows, offset_m):
        f = row.split(",")
        if f[7] == "":
            out.append(row + ",,,")
        else:
            out.append(row + "," + ",".join(f"{float(f[1 + k]) + off[k]:.9f}" for k in range(3)))
    path.write_text("\n".join(out) + "\n")
