"""The wrench the cables must supply for a platform motion (Newton-Euler, the paper's Eq. 5).

The wrench is [force; moment about the platform origin P], world frame, in N and N m. With R = Rz(alpha) Ry(beta)
Rx(gamma), the angular velocity is omega = E(theta) theta_dot with E's columns z, Rz(alpha) y and Rz(alpha) Ry(beta) x.
For a centre of mass C = P + R c:

    F = m (a_C + g z)                       a_C = P_ddot + omega_dot x r_c + omega x (omega x r_c),  r_c = R c
    M = r_c x F + I omega_dot + omega x I omega            I = R I_c R^T (inertia about C, world frame)

Quasi-static (the paper's choice for slow motions) keeps only the gravity terms: F = m g z, M = r_c x F.
"""
from __future__ import annotations

import numpy as np

from ..conventions import rotation_matrix
from ..description.robot import Robot


def euler_rate_matrix(angles_rad: np.ndarray) -> np.ndarray:
    """E(theta) (..., 3, 3) with omega = E theta_dot for R = Rz(alpha) Ry(beta) Rx(gamma)."""
    a = np.asarray(angles_rad, dtype=float)
    ca, sa = np.cos(a[..., 0]), np.sin(a[..., 0])
    cb, sb = np.cos(a[..., 1]), np.sin(a[..., 1])
    e = np.zeros(a.shape[:-1] + (3, 3))
    e[..., 2, 0] = 1.0
    e[..., 0, 1], e[..., 1, 1] = -sa, ca
    e[..., 0, 2], e[..., 1, 2], e[..., 2, 2] = ca * cb, sa * cb, -sb
    return e


def angular_velocity_acceleration(angles_rad: np.ndarray, rates: np.ndarray, accels: np.ndarray
                                  ) -> tuple[np.ndarray, np.ndarray]:
    """omega and omega_dot (..., 3), world frame, from Euler angles, their rates and accelerations."""
    a = np.asarray(angles_rad, dtype=float)
    rates = np.asarray(rates, dtype=float)
    e = euler_rate_matrix(a)
    omega = np.einsum("...ij,...j->...i", e, rates)
    ca, sa = np.cos(a[..., 0]), np.sin(a[..., 0])
    cb, sb = np.cos(a[..., 1]), np.sin(a[..., 1])
    da, db, dg = rates[..., 0], rates[..., 1], rates[..., 2]
    # d/dt(E) theta_dot: column 2 turns with alpha, column 3 with alpha and beta.
    edot_rates = np.stack([
        -ca * da * db + (-sa * cb * da - ca * sb * db) * dg,
        -sa * da * db + (ca * cb * da - sa * sb * db) * dg,
        -cb * db * dg,
    ], axis=-1)
    omega_dot = np.einsum("...ij,...j->...i", e, np.asarray(accels, dtype=float)) + edot_rates
    return omega, omega_dot


def required_wrench(robot: Robot, poses: np.ndarray, velocities: np.ndarray | None = None,
                    accelerations: np.ndarray | None = None, dynamic: bool = False) -> np.ndarray:
    """Wrench (n_samples, 6) the cables must exert on the platform at poses (n_samples, 6).

    velocities, accelerations (n_samples, 6) are the pose derivatives (m/s, rad/s, m/s^2, rad/s^2); they are
    used only with dynamic=True. A point-mass platform has no orientation: its moments are zero.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    n = poses.shape[0]
    m = robot.platform.mass_kg
    g = robot.gravity_mps2
    rot = rotation_matrix(poses[:, 3:6])
    r_c = rot @ robot.com_platform_m
    force = np.zeros((n, 3))
    force[:, 2] = m * g
    moment = np.zeros((n, 3))
    if dynamic:
        if velocities is None or accelerations is None:
            raise ValueError("dynamic wrench needs velocities and accelerations")
        vel = np.atleast_2d(np.asarray(velocities, dtype=float))
        acc = np.atleast_2d(np.asarray(accelerations, dtype=float))
        omega, omega_dot = angular_velocity_acceleration(poses[:, 3:6], vel[:, 3:6], acc[:, 3:6])
        a_c = acc[:, :3] + np.cross(omega_dot, r_c) + np.cross(omega, np.cross(omega, r_c))
        force = force + m * a_c
        inertia = np.einsum("nij,jk,nlk->nil", rot, robot.inertia_kgm2, rot)
        i_omega = np.einsum("nij,nj->ni", inertia, omega)
        moment = np.einsum("nij,nj->ni", inertia, omega_dot) + np.cross(omega, i_omega)
    moment = moment + np.cross(r_c, force)
    if robot.platform.type == "point":
        moment[:] = 0.0
    return np.concatenate([force, moment], axis=1)


def path_wrench_coefficients(robot: Robot, q: np.ndarray, dq_ds: np.ndarray, d2q_ds2: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Along a path q(s): required wrench = A s_ddot + B s_dot^2 + C, each (n_points, 6).

    Exact because the wrench is linear in the pose acceleration and quadratic in the pose velocity, with
    q_dot = q' s_dot and q_ddot = q' s_ddot + q'' s_dot^2 (the form toppra's second-order constraints take).
    """
    zero = np.zeros_like(np.asarray(q, dtype=float))
    c = required_wrench(robot, q, zero, zero, dynamic=True)
    a = required_wrench(robot, q, zero, dq_ds, dynamic=True) - c
    b = required_wrench(robot, q, dq_ds, d2q_ds2, dynamic=True) - c
    return a, b, c
