"""Stiffness and natural frequencies of the platform on its cables (small motions about a static equilibrium).

K is the potential energy's Hessian with respect to the pose q = [x, y, z, alpha, beta, gamma] at an equilibrium,
the unstrained lengths held fixed (``simulate.energy_hessian``: the matrix of the stability check). The kinetic
energy of the rigid platform, with C = P + R c its centre of mass, v_C = v_P + omega x r_c and omega = E(theta)
theta_dot, is T = 1/2 q_dot^T M(q) q_dot with

    M = J^T [[m I, -m [r_c]x], [m [r_c]x, I_C + m [r_c]x^T [r_c]x]] J,   J = diag(I, E(theta)),

I_C = R I_c R^T the inertia about C in the world frame (``platform.inertia``, or a uniform solid box of
``platform.size``). The natural frequencies are sqrt(lambda) / 2 pi for the generalized eigenvalues K v = lambda M v
(congruent in any pose coordinates, so the Euler angles do not change them). A point mass has M = m I (3 x 3).

Not modelled: the cables' own mass and vibration (their transverse and axial modes; the cables enter only through
their quasi-static stiffness), damping, the winches' compliance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import rotation_matrix
from ..description.robot import Robot
from .geometry import skew
from .wrench import euler_rate_matrix

NOT_MODELLED = "cables' own mass and vibration not modelled (platform on quasi-static cable stiffness)"


def mass_matrix(robot: Robot, angles_rad: np.ndarray) -> np.ndarray:
    """M (N, dof, dof) of the platform in the pose coordinates at orientations angles_rad (N, 3) (kg, kg m,
    kg m^2)."""
    angles = np.atleast_2d(np.asarray(angles_rad, float))
    n_s = angles.shape[0]
    m = robot.platform.mass_kg
    if robot.dof == 3:
        return np.broadcast_to(m * np.eye(3), (n_s, 3, 3)).copy()
    rot = rotation_matrix(angles)
    r_c = rot @ robot.com_platform_m
    sk = skew(r_c)
    inertia = rot @ robot.inertia_kgm2 @ np.swapaxes(rot, 1, 2)
    tw = np.zeros((n_s, 6, 6))
    tw[:, :3, :3] = m * np.eye(3)
    tw[:, :3, 3:] = -m * sk
    tw[:, 3:, :3] = m * sk
    tw[:, 3:, 3:] = inertia + m * np.swapaxes(sk, 1, 2) @ sk
    jac = np.zeros((n_s, 6, 6))
    jac[:, :3, :3] = np.eye(3)
    jac[:, 3:, 3:] = euler_rate_matrix(angles)
    return np.swapaxes(jac, 1, 2) @ tw @ jac


@dataclass(frozen=True)
class Modal:
    """Small-motion properties at N equilibria.

    eigenvalues   (N, dof) generalized eigenvalues lambda = omega^2 of K v = lambda M v, ascending (1/s^2)
    kmin_Npm      (N,) smallest eigenvalue of K's translational 3 x 3 block (N/m)
    f1_hz         (N,) lowest natural frequency sqrt(lambda_1) / 2 pi (0 where lambda_1 <= 0)
    stable        (N,) K positive definite (lambda_1 > 0): a strict minimum of the potential energy
    """

    eigenvalues: np.ndarray
    kmin_Npm: np.ndarray
    f1_hz: np.ndarray
    stable: np.ndarray


def modal(robot: Robot, poses: np.ndarray, hessian: np.ndarray) -> Modal:
    """Frequencies, translational stiffness and stability from K (N, dof, dof) at poses (N, 6)."""
    poses = np.atleast_2d(np.asarray(poses, float))
    k = np.asarray(hessian, float)
    angles = poses[:, 3:6]
    if angles.shape[0] and np.all(angles == angles[0]):       # one orientation (a workspace slice): one M
        chol = np.linalg.cholesky(mass_matrix(robot, angles[:1]))[0]
        inv = np.linalg.inv(chol)
        a = inv @ k @ inv.T
    else:
        chol = np.linalg.cholesky(mass_matrix(robot, angles))
        inv = np.linalg.inv(chol)
        a = inv @ k @ np.swapaxes(inv, 1, 2)
    lam = np.linalg.eigvalsh(0.5 * (a + np.swapaxes(a, 1, 2)))
    kmin = np.linalg.eigvalsh(k[:, :3, :3])[:, 0]
    f1 = np.sqrt(np.maximum(lam[:, 0], 0.0)) / (2.0 * np.pi)
    return Modal(eigenvalues=lam, kmin_Npm=kmin, f1_hz=f1, stable=lam[:, 0] > 0.0)
