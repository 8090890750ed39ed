"""Forward kinemato-statics with the exact elastic catenary: the truth simulator.

Given every cable's unstrained length L_i, find the platform pose p and the cable forces f_i = (Tx_i, Tz_i) with

    closure_i(p, f_i) = catenary_end(f_i, L_i) - (span_i(p), dz_i(p)) = 0        (2n equations)
    balance(p, f)     = sum_i [f_i; r_i x f_i] - w_required(p)       = 0        (dof equations)

by Newton's method from a nearby start, batched over samples. Eliminating the forces with the cables' analytic
flexibility J_i = d(end)/d(f_i) leaves a dof x dof system per sample (a Schur complement):

    (sum_i B_i J_i^-1 G_i + W_p) dp = -balance + sum_i B_i J_i^-1 closure_i,   df_i = J_i^-1 (G_i dp - closure_i)

with G_i = d(span_i, dz_i)/dp, B_i = d balance/d f_i and W_p = d balance/dp at fixed forces.

Stability: with generalized forces Q = [F; E(theta)^T M] the Hessian of the potential energy at the equilibrium is
K = -diag(I, E^T) (sum_i B_i J_i^-1 G_i + W_p); the equilibrium is stable when K (symmetric there) is positive
definite. The positioning error is |simulated P - desired P| (the paper's Eq. 56), in mm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import CableModelError
from .geometry import cable_geometry, cable_wrench, skew
from .wrench import euler_rate_matrix, required_wrench

CLOSURE_TOL_M = 1e-11
BALANCE_TOL_N = 1e-8
MAX_POSE_STEP = (0.2, 0.1)    # largest Newton step in position (m) and in angle (rad)


@dataclass(frozen=True)
class SimulationResult:
    """Equilibria of the platform for given unstrained lengths; arrays over N samples.

    poses            (N, 6) equilibrium pose (m, rad)
    tx_N, tz_N       (N, n) cable forces on the platform at the equilibrium
    converged        (N,) Newton reached the tolerances
    iterations       Newton iterations of the slowest sample
    balance_N        (N,) max |wrench residual| (N, N m);  closure_m (N,) max catenary closure error (m)
    stiffness_min    (N,) smallest eigenvalue of the potential energy's Hessian (N/m, N m/rad mixed)
    stable           (N,) the equilibrium is a strict minimum of the potential energy
    error_mm         (N,) |P - P_desired| in mm (zeros when no desired poses are given)
    """

    poses: np.ndarray
    tx_N: np.ndarray
    tz_N: np.ndarray
    converged: np.ndarray
    iterations: int
    balance_N: np.ndarray
    closure_m: np.ndarray
    stiffness_min: np.ndarray
    stable: np.ndarray
    error_mm: np.ndarray


def residual_and_jacobian(robot: Robot, poses: np.ndarray, tx: np.ndarray, tz: np.ndarray, length_m: np.ndarray,
                          extra_wrench: np.ndarray | None = None, hanging_m: np.ndarray | None = None):
    """Residuals and derivatives of the forward-statics equations at (poses (N, 6), tx, tz (N, n)).

    Returns closure (N, n, 2), balance (N, 6), J (N, n, 2, 2) = d closure/d(tx, tz), G (N, n, 2, 6) =
    d(span, dz)/dp (closure = end - (span, dz)), B (N, 6, n, 2) = d balance/d(tx, tz), Wp (N, 6, 6) =
    d balance/dp at fixed forces. Pose derivatives are with respect to [x, y, z, alpha, beta, gamma].
    With pulleys (``robot.has_pulleys``) each cable has a third unknown, its free length Lf (``hanging_m``,
    default: from the forces), and a third equation, its length from the anchor (``pulley.closure_and_jacobian``):
    closure (N, n, 3), J (N, n, 3, 3), G (N, n, 3, 6) and B (N, 6, n, 3) with a zero third row and column.
    """
    from ..cable import catenary

    w = robot.weight_per_length_Npm[None, :]
    ea = robot.stiffness_N[None, :]
    geo = cable_geometry(robot, poses)
    if robot.has_pulleys:
        from ..cable import pulley

        r, sg = robot.pulley_radius_m[None, :], robot.pulley_sign[None, :]
        lf = pulley.hanging_length(tx, tz, length_m, w, ea, r, sg) if hanging_m is None else hanging_m
        closure, jac = pulley.closure_and_jacobian(tx, tz, lf, geo.span_m, geo.dz_m, length_m, w, ea, r, sg)
    else:
        span, dz = catenary.end_position(tx, tz, length_m, w, ea)
        jac, _ = catenary.end_position_jacobian(tx, tz, length_m, w, ea)
        closure = np.stack([span - geo.span_m, dz - geo.dz_m], axis=-1)
    k_f = closure.shape[-1]
    w_req = required_wrench(robot, poses)
    if extra_wrench is not None:
        w_req = w_req + extra_wrench
    balance = cable_wrench(geo, tx, tz) - w_req
    n_s, n = tx.shape
    e_mat = euler_rate_matrix(poses[:, 3:6])                                 # (N, 3, 3) columns e_j
    r = geo.arm_world_m                                                      # (N, n, 3)
    # d r_i / d theta_j = e_j x r_i  -> (N, n, 3, 3)
    dr_dth = np.cross(np.swapaxes(e_mat, 1, 2)[:, None, :, :], r[:, :, None, :])   # (N, n, j, 3)
    dr_dth = np.swapaxes(dr_dth, 2, 3)                                       # (N, n, 3, j)
    db_dp = np.zeros((n_s, n, 3, 6))
    db_dp[..., 0, 0] = db_dp[..., 1, 1] = db_dp[..., 2, 2] = 1.0
    db_dp[..., 3:] = dr_dth
    h = geo.horizontal
    g_mat = np.zeros((n_s, n, k_f, 6))
    g_mat[:, :, 0] = -(h[..., None, :] @ db_dp)[..., 0, :]       # matmul: einsum is ~10x slower on tiny stacks
    g_mat[:, :, 1] = db_dp[:, :, 2]
    # forces and their pose derivatives at fixed (tx, tz)
    f = h * tx[..., None]
    f[..., 2] += tz
    proj = -(np.eye(3)[None, None] - h[..., :, None] * h[..., None, :])
    proj[..., 2, :] = 0.0
    proj[..., :, 2] = 0.0
    span_safe = np.where(geo.span_m > 0, geo.span_m, np.inf)
    dh_dp = (proj @ db_dp) / span_safe[..., None, None]
    df_dp = dh_dp * tx[..., None, None]
    dr_dp = np.zeros((n_s, n, 3, 6))
    dr_dp[..., 3:] = dr_dth
    wp = np.zeros((n_s, 6, 6))
    wp[:, :3] = df_dp.sum(axis=1)
    wp[:, 3:] = (skew(r) @ df_dp - skew(f) @ dr_dp).sum(axis=1)
    # the required wrench's moment r_c x m g z turns with the platform
    if robot.platform.type == "rigid":
        from ..conventions import rotation_matrix
        r_c = rotation_matrix(poses[:, 3:6]) @ robot.com_platform_m
        weight = np.zeros((n_s, 3))
        weight[:, 2] = robot.platform.mass_kg * robot.gravity_mps2
        drc = np.swapaxes(np.cross(np.swapaxes(e_mat, 1, 2), r_c[:, None, :]), 1, 2)   # (N, 3, j)
        wp[:, 3:, 3:] += skew(weight) @ drc
    b_mat = np.zeros((n_s, 6, n, k_f))
    b_mat[:, :3, :, 0] = np.swapaxes(h, 1, 2)
    b_mat[:, 3:, :, 0] = np.swapaxes(np.cross(r, h), 1, 2)
    zc = np.zeros_like(r)
    zc[..., 0], zc[..., 1] = r[..., 1], -r[..., 0]
    b_mat[:, :3, :, 1] = 0.0
    b_mat[:, 2, :, 1] = 1.0
    b_mat[:, 3:, :, 1] = np.swapaxes(zc, 1, 2)
    return closure, balance, jac, g_mat, b_mat, wp


def _pulley_start(robot: Robot, geo, length: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces and free lengths (N, n) of the cables over their pulleys at the start pose (``pulley.forces_status``);
    raises CableModelError naming the sample and cable that cannot reach its attachment."""
    from ..cable import pulley
    from ..cable._common import raise_for_status

    tx, tz, lf, status = pulley.forces_status(geo.span_m, geo.dz_m, length, robot.weight_per_length_Npm[None, :],
                                              robot.stiffness_N[None, :], robot.pulley_radius_m[None, :],
                                              robot.pulley_sign[None, :])
    raise_for_status(status, "pulley forces at the start pose", {"L_m": length, "span_m": geo.span_m})
    return tx, tz, lf


def _reduced(jac, g_mat, b_mat, wp, dof):
    kinv = np.linalg.inv(jac)                                                # (N, n, 2, 2) cable stiffness
    kg = kinv @ g_mat[..., :dof]                                             # (N, n, 2, dof)
    n_s, n, k_f = kg.shape[:3]
    red = b_mat[:, :dof].reshape(n_s, dof, n * k_f) @ kg.reshape(n_s, n * k_f, dof) + wp[:, :dof, :dof]
    return kinv, red


def simulate_equilibrium(robot: Robot, length_m: np.ndarray, start_poses: np.ndarray,
                         tx0_N: np.ndarray | None = None, tz0_N: np.ndarray | None = None,
                         desired_poses: np.ndarray | None = None, extra_wrench: np.ndarray | None = None,
                         max_iterations: int = 40) -> SimulationResult:
    """Equilibrium pose and cable forces for unstrained lengths (N, n), from start poses (N, 6).

    tx0_N, tz0_N (N, n) optional starting forces (default: the exact catenary's at the start pose).
    desired_poses (N, 6) for the positioning error (default: the start poses). extra_wrench (N, 6) is added to
    the weight (e.g. inertial terms of a dynamic plan, held fixed). Samples that fail to converge are flagged,
    not raised; a cable that cannot reach its end at the start raises CableModelError.
    """
    from ..cable import catenary

    length = np.atleast_2d(np.asarray(length_m, float))
    p = np.atleast_2d(np.asarray(start_poses, float)).copy()
    desired = p.copy() if desired_poses is None else np.atleast_2d(np.asarray(desired_poses, float))
    dof = robot.dof
    w = robot.weight_per_length_Npm[None, :]
    ea = robot.stiffness_N[None, :]
    pulleys = robot.has_pulleys
    lf = None
    if tx0_N is None or tz0_N is None:
        geo = cable_geometry(robot, p)
        shape = length.shape
        if pulleys:
            tx, tz, lf = _pulley_start(robot, geo, length)
        else:
            # (samples, cables): an error names the sample and cable, not a flat index
            tx, tz = catenary.forces(geo.span_m.reshape(shape), geo.dz_m.reshape(shape), length,
                                     np.broadcast_to(w, shape), np.broadcast_to(ea, shape))
    else:
        tx = np.array(tx0_N, float)
        tz = np.array(tz0_N, float)
    if pulleys and lf is None:
        from ..cable import pulley
        lf = pulley.hanging_length(tx, tz, length, w, ea, robot.pulley_radius_m[None, :], robot.pulley_sign[None, :])
    n_s = p.shape[0]
    converged = np.zeros(n_s, dtype=bool)
    it = 0
    for it in range(1, max_iterations + 1):
        closure, balance, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, p, tx, tz, length, extra_wrench, lf)
        c_err = np.abs(closure).max(axis=(1, 2))
        b_err = np.abs(balance[:, :dof]).max(axis=1)
        converged = (c_err <= CLOSURE_TOL_M) & (b_err <= BALANCE_TOL_N)
        if converged.all():
            break
        kinv, red = _reduced(jac, g_mat, b_mat, wp, dof)
        rhs = -balance[:, :dof] + np.einsum("kdna,knab,knb->kd", b_mat[:, :dof], kinv, closure)
        dp = np.linalg.solve(red, rhs[..., None])[..., 0]
        df = np.einsum("knab,knbp,kp->kna", kinv, g_mat[..., :dof], dp) - np.einsum("knab,knb->kna", kinv, closure)
        # damping: bounded pose steps, Tx kept positive
        lim = np.r_[np.full(3, MAX_POSE_STEP[0]), np.full(3, MAX_POSE_STEP[1])][:dof]
        alpha = np.minimum(1.0, (lim / np.maximum(np.abs(dp), 1e-300)).min(axis=1))
        shrink = np.where(df[..., 0] < -0.5 * tx, -0.5 * tx / np.minimum(df[..., 0], -1e-300), 1.0).min(axis=1)
        if pulleys:           # the free lengths stay positive too
            shrink = np.minimum(shrink, np.where(df[..., 2] < -0.5 * lf, -0.5 * lf / np.minimum(df[..., 2], -1e-300),
                                                 1.0).min(axis=1))
        alpha = np.where(converged, 0.0, np.minimum(alpha, shrink))
        if pulleys:
            lf = lf + alpha[:, None] * df[..., 2]
        p[:, :dof] += alpha[:, None] * dp
        tx = tx + alpha[:, None] * df[..., 0]
        tz = tz + alpha[:, None] * df[..., 1]
    closure, balance, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, p, tx, tz, length, extra_wrench, lf)
    _, red = _reduced(jac, g_mat, b_mat, wp, dof)
    t = np.zeros((n_s, dof, dof))
    t[:, :3, :3] = np.eye(3)
    if dof == 6:
        t[:, 3:, 3:] = np.swapaxes(euler_rate_matrix(p[:, 3:6]), 1, 2)
    hess = -t @ red
    eig = np.linalg.eigvalsh(0.5 * (hess + np.swapaxes(hess, 1, 2)))
    c_err = np.abs(closure).max(axis=(1, 2))
    b_err = np.abs(balance[:, :dof]).max(axis=1)
    converged = (c_err <= CLOSURE_TOL_M * 10) & (b_err <= BALANCE_TOL_N * 10)
    if not np.all(np.isfinite(p)):
        raise CableModelError("forward statics diverged (non-finite pose)")
    err = np.linalg.norm(p[:, :3] - desired[:, :3], axis=1) * 1e3
    return SimulationResult(poses=p, tx_N=tx, tz_N=tz, converged=converged, iterations=it, balance_N=b_err,
                            closure_m=c_err, stiffness_min=eig[:, 0], stable=eig[:, 0] > 0, error_mm=err)


def energy_hessian(robot: Robot, poses: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray, length_m: np.ndarray,
                   extra_wrench: np.ndarray | None = None) -> np.ndarray:
    """K (N, dof, dof): the Hessian of the potential energy (cables and gravity) with respect to the pose
    [x, y, z, alpha, beta, gamma] at equilibria (poses (N, 6), cable forces tx_N, tz_N and unstrained lengths
    length_m (N, n) that balance there), the unstrained lengths held fixed: the matrix of the stability check in
    ``simulate_equilibrium``. Units N/m, N (= N m/m, N/rad) and N m/rad; symmetrized (it is symmetric at an
    equilibrium)."""
    poses = np.atleast_2d(np.asarray(poses, float))
    dof = robot.dof
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, poses, np.asarray(tx_N, float),
                                                        np.asarray(tz_N, float), np.asarray(length_m, float),
                                                        extra_wrench)
    _, red = _reduced(jac, g_mat, b_mat, wp, dof)
    t = np.zeros((poses.shape[0], dof, dof))
    t[:, :3, :3] = np.eye(3)
    if dof == 6:
        t[:, 3:, 3:] = np.swapaxes(euler_rate_matrix(poses[:, 3:6]), 1, 2)
    hess = -t @ red
    return 0.5 * (hess + np.swapaxes(hess, 1, 2))
