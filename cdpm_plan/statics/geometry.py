"""Cable geometry for arrays of poses (the paper's Eq. 8-14, with the attachment at P + R b).

Every cable lies in the vertical plane through its anchor A and its attachment B. In that plane the horizontal
axis points from B toward A and z is up (docs/conventions.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..conventions import rotation_matrix
from ..description.robot import Robot


@dataclass(frozen=True)
class CableGeometry:
    """Per-sample, per-cable geometry; arrays are (n_samples, n_cables) unless stated.

    attach_world_m   (n_samples, n_cables, 3)  B_i = P + R b_i, world frame
    arm_world_m      (n_samples, n_cables, 3)  R b_i, moment arm about the platform origin P
    horizontal       (n_samples, n_cables, 3)  unit horizontal vector from B_i toward A_i (z = 0)
    span_m           horizontal distance |A_i - B_i|_xy, >= 0
    dz_m             z_B - z_A (negative when the platform hangs below the anchor)
    chord_m          D_i = |A_i - B_i|
    elevation_rad    beta_i = atan2(z_A - z_B, span): chord angle above the horizontal, seen from B
    theta_rad        the paper's theta_i = atan2(a_y, a_x), a = B - A (Eq. 13)
    """

    attach_world_m: np.ndarray
    arm_world_m: np.ndarray
    horizontal: np.ndarray
    span_m: np.ndarray
    dz_m: np.ndarray
    chord_m: np.ndarray
    elevation_rad: np.ndarray
    theta_rad: np.ndarray


def cable_geometry(robot: Robot, poses: np.ndarray) -> CableGeometry:
    """Geometry of every cable at poses (n_samples, 6) [x, y, z, alpha, beta, gamma] (m, rad)."""
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    rot = rotation_matrix(poses[:, 3:6])                                    # (N, 3, 3)
    arm = np.einsum("nij,cj->nci", rot, robot.attach_platform_m)            # (N, n, 3)
    attach = poses[:, None, :3] + arm
    to_anchor = robot.anchor_world_m[None, :, :] - attach                    # A - B
    span = np.hypot(to_anchor[..., 0], to_anchor[..., 1])
    safe = np.where(span > 0.0, span, 1.0)
    horizontal = np.zeros_like(to_anchor)
    # A vertical cable has no horizontal direction; any unit vector serves since its Tx is zero there.
    horizontal[..., 0] = np.where(span > 0.0, to_anchor[..., 0] / safe, 1.0)
    horizontal[..., 1] = np.where(span > 0.0, to_anchor[..., 1] / safe, 0.0)
    dz = -to_anchor[..., 2]
    chord = np.sqrt(span * span + dz * dz)
    elevation = np.arctan2(-dz, span)
    theta = np.arctan2(-to_anchor[..., 1], -to_anchor[..., 0])
    return CableGeometry(attach_world_m=attach, arm_world_m=arm, horizontal=horizontal, span_m=span, dz_m=dz,
                         chord_m=chord, elevation_rad=elevation, theta_rad=theta)


def cable_wrench(geometry: CableGeometry, tx_N: np.ndarray, tz_N: np.ndarray) -> np.ndarray:
    """Wrench (n_samples, 6) the cables exert on the platform: [force; moment about P], world frame (N, N m).

    tx_N, tz_N (n_samples, n_cables): each cable's pull on the platform (horizontal toward its anchor, vertical up).
    """
    f = geometry.horizontal * tx_N[..., None]
    f[..., 2] += tz_N
    force = f.sum(axis=1)
    moment = np.cross(geometry.arm_world_m, f).sum(axis=1)
    return np.concatenate([force, moment], axis=1)


def cable_curves(robot: Robot, poses: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray, length_m: np.ndarray,
                 n_points: int = 24) -> np.ndarray:
    """Every cable drawn as its elastic catenary: world points (n_samples, n_cables, n_points, 3), m.

    poses (n_samples, 6); tx_N, tz_N, length_m (n_samples, n_cables) the cable's pull on the platform and its
    unstrained length. The curve starts at the attachment B; for an exact plan it ends at the anchor A, or at the
    exit point E of the cable's pulley (for an approximate model's numbers, within that model's error).
    """
    from ..cable import catenary

    geo = cable_geometry(robot, poses)
    if robot.has_pulleys:        # the free catenary from B to the exit point E (the wrap is on the wheel)
        from ..cable.pulley import hanging_length

        length_m = hanging_length(tx_N, tz_N, length_m, robot.weight_per_length_Npm, robot.stiffness_N,
                                  robot.pulley_radius_m, robot.pulley_sign)
    hz = catenary.curve(tx_N, tz_N, length_m, robot.weight_per_length_Npm, robot.stiffness_N, n_points)
    world = geo.attach_world_m[:, :, None, :] + hz[..., 0:1] * geo.horizontal[:, :, None, :]
    world[..., 2] += hz[..., 1]
    return world


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrices [v]x (..., 3, 3) of vectors v (..., 3): [v]x u = v x u."""
    s = np.zeros(v.shape + (3,))
    s[..., 0, 1], s[..., 0, 2] = -v[..., 2], v[..., 1]
    s[..., 1, 0], s[..., 1, 2] = v[..., 2], -v[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -v[..., 1], v[..., 0]
    return s
