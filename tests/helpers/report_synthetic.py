"""Synthetic plans for the report tests: geometry from the real robot files, made-up but plausible tensions.

The report does no physics of its own, so the numbers need not balance the platform; they only need the shapes,
signs and consistency of a real plan: every cable is an exact elastic catenary from its attachment to its anchor
for a made-up Tx (so d = L - D, Tplat = hypot(Tx, Tz), Tanchor with the cable's weight all hold).
"""
from __future__ import annotations


import numpy as np

from cdpm_plan.cable.catenary import tz_and_length
from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.result import InputFile, Plan, PlanOptions, winch_setpoints
from cdpm_plan.statics.geometry import cable_geometry

from .paths import ROOT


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
              err_scale_mm: float = 1e-3, n_samples: int | None = None, radius_m: float = 0.5) -> Plan:
    """A Plan along the trajectory file's waypoints (or, when n_samples is given, one rest-to-rest turn of a circle of radius_m
    about (0, radius_m, 1.5) in n_samples samples). The simulated pose is the desired one moved by err_mm along a
    fixed direction on the verified samples."""
    robot = load_robot(ROOT / "robots" / robot_file)
    traj = load_trajectory(ROOT / "trajectories" / traj_file)
    rate = rate_hz or traj.rate_hz
    if n_samples is None:
        t, pose, arrivals = quintic_path(np.array(traj.start), traj.waypoints, rate, 0.3)
    else:
        t = np.arange(n_samples) / rate
        u = t / max(t[-1], 1e-9)
        phase = 2 * np.pi * (10 * u**3 - 15 * u**4 + 6 * u**5)      # from rest to rest
        pose = np.zeros((n_samples, 6))
        pose[:, 0], pose[:, 1], pose[:, 2] = radius_m * np.sin(phase), radius_m * (1 - np.cos(phase)), 1.5
        arrivals = np.zeros(0)
    vel = np.gradient(pose, t, axis=0)
    geo = cable_geometry(robot, pose)
    chord = geo.chord_m
    tension = 60.0 + 40.0 * np.cos(geo.elevation_rad) ** 2 + 5.0 * np.sin(t)[:, None]
    tx = tension * np.cos(geo.elevation_rad)
    w = robot.weight_per_length_Npm
    # each cable is a true elastic catenary between its attachment and its anchor for this Tx
    state = tz_and_length(tx, geo.span_m, geo.dz_m, w, robot.stiffness_N)
    tz, length = state.tz_N, state.length_m
    rad, counts = winch_setpoints(robot, length)
    err = np.full(t.shape, np.nan)
    err[::verify_every] = err_scale_mm * (1.0 + np.sin(t[::verify_every]) ** 2)
    err[-1] = err_scale_mm
    direction = np.array([2.0, -1.0, 2.0]) / 3.0
    sim_pose = pose + np.concatenate([direction * 1e-3, np.zeros(3)])[None, :] * err[:, None]
    return Plan(robot=robot, trajectory=traj,
                options=PlanOptions(cable_model=model, rate_hz=rate, verify_every=verify_every),
                t_s=t, pose=pose, vel=vel, acc=np.gradient(vel, t, axis=0), length_m=length, chord_m=chord,
                tx_N=tx, tz_N=tz, tension_platform_N=np.hypot(tx, tz), tension_anchor_N=np.hypot(tx, tz + w * length),
                winch_rad=rad, winch_counts=counts, err_mm=err, waypoint_times_s=arrivals,
                inputs=(InputFile(robot.source, robot.sha256), InputFile(traj.source, traj.sha256)),
                versions={"cdpm": "0.1.0"}, wall_s=1.0, sim_pose=sim_pose)
