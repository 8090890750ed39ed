"""Which static poses to measure: a D-optimal choice among candidate poses.

Each candidate pose q, commanded with the nominal file's exact plan, contributes the rows J_q (r, k) of the
sigma-weighted, scaled Jacobian of the calibration (residuals.py) at the nominal parameters: 3 position rows, 3
orientation rows when the orientation is measured, one row per load cell. Under the stated noise the covariance of
the fitted theta is (sum_q J_q^T J_q)^-1 (identify.py), so a set of poses is better the larger the information
matrix M = sum J_q^T J_q. D-optimality maximises log det M (the volume of the confidence ellipsoid shrinks as
det M^-1/2), chosen greedily: each step adds the candidate with the largest gain

    log det(M + J_q^T J_q) - log det M = log det(I_r + J_q M^-1 J_q^T)     (matrix determinant lemma),

starting from a tiny ridge M = ridge I (a pose set that leaves a parameter undetermined scores near log ridge and is
left early). A design is local: it is optimal at the nominal parameters, which is where the rig is expected to be
within a few of their scales.
"""
from __future__ import annotations

import json

import numpy as np

from ..description.robot import Robot
from .measurements import Measurements
from .parameters import GROUPS, ParameterSet
from .residuals import Residuals, Sigmas

DEFAULT_RIDGE = 1e-6


def pose_jacobians(robot: Robot, poses: np.ndarray, fit: tuple[str, ...] = GROUPS, *, per_cable: bool = False,
                   sigmas: Sigmas = Sigmas(), orientation: bool = False, load_cells: bool = True) -> np.ndarray:
    """The rows of the weighted, scaled calibration Jacobian (N, r, k) that each pose of ``poses`` (N, 6) would
    contribute, at the nominal parameters: positions (3), orientation (3, if ``orientation`` on a rigid platform),
    every cable's load cell (if ``load_cells``). InfeasiblePlanError if the nominal plan cannot reach a pose."""
    from ..result import commanded_length
    from ..statics import solve_statics
    from ..statics.wrench import required_wrench

    poses = np.atleast_2d(np.asarray(poses, float))
    n = poses.shape[0]
    plan = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid")
    meas = Measurements(labels=tuple(f"q{k}" for k in range(n)), position_m=poses[:, :3].copy(),
                        angle_rad=poses[:, 3:6].copy(),            # also starts Newton at the pose itself
                        length_cmd_m=commanded_length(robot, plan.length_m),
                        tension_N=plan.tension_anchor_N.copy() if load_cells else None, lines=tuple(range(n)))
    params = ParameterSet(robot, tuple(fit), per_cable)
    res = Residuals(robot, meas, params, sigmas)
    _, jac, _ = res.evaluate(np.zeros(len(params)))
    if jac is None:
        from ..errors import InfeasiblePlanError

        raise InfeasiblePlanError("design: the nominal rig has no equilibrium at some candidate pose")
    jac = jac.reshape(n, res.per_pose, len(params))
    if res.use_angles and not orientation:
        jac = np.concatenate([jac[:, :3], jac[:, 6:]], axis=1)
    return jac


def d_optimal(jac: np.ndarray, n: int, *, start: tuple[int, ...] = (), ridge: float = DEFAULT_RIDGE) -> np.ndarray:
    """Indices of ``n`` candidates (rows ``jac`` (N, r, k)) chosen greedily for the largest log det of the
    information matrix (module docstring); ``start``: candidates taken first (e.g. poses that must be measured).
    Each candidate is used at most once."""
    jac = np.asarray(jac, float)
    n_cand, r, k = jac.shape
    if not 0 < n <= n_cand:
        from ..errors import InputError

        raise InputError(f"design: n = {n} poses must be between 1 and the {n_cand} candidates", key="n")
    info = ridge * np.eye(k)
    chosen = [int(c) for c in start]
    for c in chosen:
        info += jac[c].T @ jac[c]
    free = np.ones(n_cand, bool)
    free[chosen] = False
    eye = np.eye(r)
    while len(chosen) < n:
        chol = np.linalg.cholesky(info)
        half = np.linalg.solve(chol, jac.reshape(-1, k).T).T.reshape(n_cand, r, k)   # J_q L^-T
        gain = np.linalg.slogdet(eye[None] + half @ half.transpose(0, 2, 1))[1]       # log det(I + J M^-1 J^T)
        gain[~free] = -np.inf
        c = int(np.argmax(gain))
        chosen.append(c)
        free[c] = False
        info += jac[c].T @ jac[c]
    return np.array(chosen[: max(n, len(start))], dtype=int)


def log_det_information(jac: np.ndarray) -> float:
    """log det of sum_q J_q^T J_q for rows ``jac`` (N, r, k) (-inf when singular)."""
    flat = np.asarray(jac, float).reshape(-1, jac.shape[-1])
    sign, value = np.linalg.slogdet(flat.T @ flat)
    return float(value) if sign > 0 else float("-inf")


def candidate_poses(robot: Robot, n: int, *, seed: int = 11, margin_m: float = 0.3, angle_rad: float = 0.1,
                    tension_margin_N: float = 40.0) -> np.ndarray:
    """n candidate poses (n, 6): drawn uniformly in the frame shrunk by ``margin_m`` with angles up to
    ``angle_rad`` (synthetic.random_poses), kept where the nominal exact plan (centroid tensions) holds every cable
    at least ``tension_margin_N`` above its tension_min. The margin keeps the design off the workspace's edge,
    where the information is largest but a rig that is not its file may slacken a cable or barely balance (its
    equilibrium is then ill-conditioned: measured, Newton failing near the solution of the fit)."""
    from ..statics import solve_statics
    from ..statics.wrench import required_wrench
    from .synthetic import random_poses

    out: list[np.ndarray] = []
    batch = 0
    while sum(len(b) for b in out) < n:
        poses = random_poses(robot, n, seed=seed + 1000 * batch, margin_m=margin_m, angle_rad=angle_rad)
        plan = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid")
        keep = np.all(plan.tension_anchor_N >= robot.tension_min_N[None, :] + tension_margin_N, axis=1)
        out.append(poses[keep])
        batch += 1
        if batch > 20:
            from ..errors import InfeasiblePlanError

            raise InfeasiblePlanError(f"design: fewer than {n} poses with a tension margin of "
                                      f"{tension_margin_N:g} N in 20 x {n} draws")
    return np.concatenate(out)[:n]


def tour(poses: np.ndarray, start_m: np.ndarray) -> np.ndarray:
    """An order (n,) of ``poses`` (n, 6) for a short run: nearest neighbour by position from ``start_m`` (3,)."""
    left = list(range(len(poses)))
    at = np.asarray(start_m, float)
    order = []
    while left:
        d = np.linalg.norm(poses[left, :3] - at, axis=1)
        k = left.pop(int(np.argmin(d)))
        order.append(k)
        at = poses[k, :3]
    return np.array(order, dtype=int)


def trajectory_text(robot: Robot, poses: np.ndarray, start: np.ndarray, dwell_s: float, header: list[str]) -> str:
    """A trajectory file (docs/trajectories) visiting ``poses`` (n, 6) from ``start`` (6,) with a dwell of
    ``dwell_s`` at each, quintic moves at 0.2 m/s and 0.1 rad/s (accelerations 0.2 m/s^2, 0.1 rad/s^2);
    ``header`` lines become comments."""
    def vec(p: np.ndarray) -> str:
        return "[" + ", ".join(f"{v:.4f}" for v in p) + "]"

    lines = [f"# {h}" for h in header]
    lines += [f"name: {json.dumps(robot.name + '-calibration-poses')}", "generator: quintic", "rate: 100", f"start: {vec(start)}",
              "limits:", "  velocity: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]",
              "  acceleration: [0.2, 0.2, 0.2, 0.1, 0.1, 0.1]", "waypoints:"]
    lines += [f"  - {{pose: {vec(p)}, dwell: {dwell_s:g}}}" for p in poses]
    return "\n".join(lines) + "\n"
