"""Conventions used everywhere in cdpm (mirrors docs/conventions.md).

* SI units: m, kg, N, s, rad (Pa for Young's modulus, m^2 for areas, kg/m for densities).
* World frame: z up; gravity acts along -z with magnitude ``STANDARD_GRAVITY`` unless the robot file says otherwise.
* Pose: ``[x, y, z, alpha, beta, gamma]``; the platform orientation is R = Rz(alpha) Ry(beta) Rx(gamma)
  (the paper's Eq. 9). An attachment point b (platform frame) is at P + R b in the world.
* Cable plane: horizontal axis from the platform attachment B toward the anchor A, z up. The force a cable exerts on
  the platform is reported as Tx >= 0 (horizontal pull toward the anchor) and Tz (vertical, positive up).
"""
from __future__ import annotations

import numpy as np

STANDARD_GRAVITY = 9.81  # m/s^2, the paper's value

POSE_AXES = ("x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad")


def rotation_matrix(angles_rad: np.ndarray) -> np.ndarray:
    """R = Rz(alpha) Ry(beta) Rx(gamma) for angles (..., 3) in rad; returns (..., 3, 3)."""
    a = np.asarray(angles_rad, dtype=float)
    ca, cb, cg = np.cos(a[..., 0]), np.cos(a[..., 1]), np.cos(a[..., 2])
    sa, sb, sg = np.sin(a[..., 0]), np.sin(a[..., 1]), np.sin(a[..., 2])
    r = np.empty(a.shape[:-1] + (3, 3))
    r[..., 0, 0] = ca * cb
    r[..., 0, 1] = ca * sb * sg - sa * cg
    r[..., 0, 2] = ca * sb * cg + sa * sg
    r[..., 1, 0] = sa * cb
    r[..., 1, 1] = sa * sb * sg + ca * cg
    r[..., 1, 2] = sa * sb * cg - ca * sg
    r[..., 2, 0] = -sb
    r[..., 2, 1] = cb * sg
    r[..., 2, 2] = cb * cg
    return r
