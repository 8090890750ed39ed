"""A synthetic "real rig" for tests, the demo and benchmarks: a robot file's rig with its parameters perturbed,
measured at static poses through the truth simulator with tracker and load-cell noise."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import InfeasiblePlanError
from .measurements import Measurements
from .parameters import RigValues
from .sensitivity import equilibria

# Luan & Thinh 2020, Table 2: the prototype's ten test positions (m), orientation zero
TABLE2_POSITIONS_M = np.array([[0.22, -0.45, 1.43], [-0.13, 1.42, 0.68], [-0.29, -0.25, 1.52], [0.30, 1.26, 2.31],
                               [-0.47, 0.80, 2.17], [0.48, -0.85, 0.72], [-1.08, -0.75, 2.54], [0.26, 1.06, 0.44],
                               [0.45, -1.73, 1.71], [0.67, 0.52, 2.02]])


@dataclass(frozen=True)
class Perturbation:
    """How far the synthetic rig is from its file: anchors up to ``anchor_m`` per axis, offsets up to
    ``offset_m`` (uniform, both signs), density and EA scaled by ``density_factor``, ``modulus_factor``."""

    anchor_m: float = 0.015
    offset_m: float = 0.020
    density_factor: float = 1.08
    modulus_factor: float = 0.85


def true_values(robot: Robot, perturbation: Perturbation = Perturbation(), seed: int = 1) -> RigValues:
    """The synthetic rig's parameter values."""
    rng = np.random.default_rng(seed)
    nominal = RigValues.of(robot)
    n = robot.n_cables
    return RigValues(anchor_m=nominal.anchor_m + rng.uniform(-1, 1, (n, 3)) * perturbation.anchor_m,
                     offset_m=nominal.offset_m + rng.uniform(-1, 1, n) * perturbation.offset_m,
                     rho_kgpm=nominal.rho_kgpm * perturbation.density_factor,
                     ea_N=nominal.ea_N * perturbation.modulus_factor)


def random_poses(robot: Robot, n: int, seed: int = 2, margin_m: float = 0.5, angle_rad: float = 0.0,
                 max_draws: int | None = None) -> np.ndarray:
    """n poses (n, 6) drawn uniformly in the frame shrunk by margin_m (z from 0.4 m to 0.85 of the height), with
    angles up to angle_rad, where the robot file's exact plan is feasible (others are redrawn, at most
    ``max_draws`` draws in all, default 50 n + 100: InfeasiblePlanError beyond; InputError for an empty box)."""
    from ..errors import InputError
    from ..statics import solve_statics
    from ..statics.wrench import required_wrench

    rng = np.random.default_rng(seed)
    lo = np.array(robot.frame_min_m, float) + margin_m
    hi = np.array(robot.frame_max_m, float) - margin_m
    lo[2] = robot.frame_min_m[2] + 0.4
    hi[2] = robot.frame_min_m[2] + 0.85 * (robot.frame_max_m[2] - robot.frame_min_m[2])
    if np.any(lo >= hi):
        raise InputError(f"random poses: the frame shrunk by margin {margin_m:g} m is empty", key="margin_m")
    out: list[np.ndarray] = []
    budget = 50 * n + 100 if max_draws is None else max_draws
    draws = 0
    while len(out) < n:
        draws += 1
        if draws > budget:
            raise InfeasiblePlanError(f"random poses: {len(out)} of {n} feasible poses in {budget} draws")
        p = np.zeros(6)
        p[:3] = rng.uniform(lo, hi)
        if robot.dof == 6:
            p[3:] = rng.uniform(-angle_rad, angle_rad, 3)
        try:
            solve_statics(robot, p[None], required_wrench(robot, p[None]), "exact", "centroid")
        except InfeasiblePlanError:
            continue
        out.append(p)
    return np.array(out).reshape(n, 6)


def measure(robot: Robot, truth: RigValues, poses: np.ndarray, *, sigma_pos_m: float = 5e-5,
            sigma_rot_rad: float | None = None, sigma_force_N: float | None = 1.0, seed: int = 3,
            labels: list[str] | None = None) -> tuple[Measurements, np.ndarray]:
    """Command the lengths that ``robot``'s exact plan gives for ``poses`` (N, 6) (centroid tensions), let the
    rig with ``truth`` settle, and measure it with Gaussian noise (orientation only if sigma_rot_rad, load cells
    only if sigma_force_N). Returns (measurements, the true equilibrium poses (N, 6))."""
    from ..result import commanded_length
    from ..statics import solve_statics
    from ..statics.wrench import required_wrench

    poses = np.atleast_2d(np.asarray(poses, float))
    plan = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid")
    lcmd = commanded_length(robot, plan.length_m)
    eq = equilibria(robot, truth, lcmd, poses, derivatives=False)
    if not eq.converged.all():
        raise InfeasiblePlanError(f"synthetic rig: no equilibrium at pose {int(np.argmin(eq.converged))}")
    rng = np.random.default_rng(seed)
    n = poses.shape[0]
    pos = eq.poses[:, :3] + rng.normal(0.0, sigma_pos_m, (n, 3))
    ang = None if sigma_rot_rad is None else eq.poses[:, 3:6] + rng.normal(0.0, sigma_rot_rad, (n, 3))
    ten = None
    if sigma_force_N is not None:
        ten = np.round(eq.tension_anchor_N + rng.normal(0.0, sigma_force_N, eq.tension_anchor_N.shape), 4)
    labels = labels or [f"Q{k + 1}" for k in range(n)]
    meas = Measurements(labels=tuple(labels), position_m=np.round(pos, 9),
                        angle_rad=None if ang is None else np.round(ang, 9), length_cmd_m=np.round(lcmd, 9),
                        tension_N=ten, lines=tuple(range(2, n + 2)))
    return meas, eq.poses


def rig_poses(robot: Robot, n_extra: int, seed: int = 2, angle_rad: float = 0.0) -> tuple[np.ndarray, list[str]]:
    """Table 2's positions P1..P10 and home (0, 0, 1.5) plus n_extra random feasible poses, with labels."""
    table = np.zeros((11, 6))
    table[:10, :3] = TABLE2_POSITIONS_M
    table[10, :3] = (0.0, 0.0, 1.5)
    labels = [f"P{k + 1}" for k in range(10)] + ["home"]
    extra = random_poses(robot, n_extra, seed=seed, angle_rad=angle_rad) if n_extra else np.zeros((0, 6))
    return np.vstack([table, extra]), labels + [f"R{k + 1}" for k in range(n_extra)]
