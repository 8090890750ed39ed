"""A synthetic plan with arbitrary but self-consistent numbers, for the writers' and readers' tests."""
from __future__ import annotations

import numpy as np

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.result import InputFile, Plan, PlanOptions, winch_setpoints

from .paths import ROOT


def synthetic_plan(n: int = 50) -> Plan:
    """A plan with arbitrary but self-consistent numbers (the writers do no physics)."""
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    traj = load_trajectory(ROOT / "trajectories" / "paper_static_poses.yaml")
    rng = np.random.default_rng(3)
    t = np.arange(n) / 100.0
    pose = np.column_stack([0.1 * np.sin(t), 0.1 * np.cos(t), 1.5 + 0.01 * t, np.zeros((n, 3))])
    vel = np.gradient(pose, t, axis=0)
    length = 2.0 + rng.uniform(0, 0.1, (n, 8))
    chord = length - rng.uniform(0, 0.01, (n, 8))
    tx, tz = rng.uniform(20, 80, (n, 8)), rng.uniform(20, 80, (n, 8))
    w = robot.weight_per_length_Npm
    rad, counts = winch_setpoints(robot, length)
    err = np.full(n, np.nan)
    err[::7] = rng.uniform(0, 1e-3, err[::7].shape)
    acc = np.gradient(vel, t, axis=0)
    sim_pose = pose + rng.normal(0, 1e-6, pose.shape)
    sim_pose[np.isnan(err)] = np.nan
    return Plan(robot=robot, trajectory=traj, options=PlanOptions(), t_s=t, pose=pose, vel=vel, acc=acc,
                length_m=length, chord_m=chord, tx_N=tx, tz_N=tz, tension_platform_N=np.hypot(tx, tz),
                tension_anchor_N=np.hypot(tx, tz + w * length), winch_rad=rad, winch_counts=counts, err_mm=err,
                waypoint_times_s=np.array([0.1, 0.3]),
                inputs=(InputFile(robot.source, robot.sha256), InputFile(traj.source, traj.sha256)),
                versions={"cdpm": "0.1.0"}, wall_s=0.5, sim_pose=sim_pose)
