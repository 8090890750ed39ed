"""World-frame geometry for the drawings: frame box, platform box, and the cables as curves."""
from __future__ import annotations

import numpy as np

from ..conventions import rotation_matrix
from ..errors import CdpmError
from ..result import Plan
from ..statics.geometry import cable_curves as geometry_curves, cable_geometry

# corner pairs of a box whose corners are numbered by bits (x, y, z) -> 0..7
BOX_EDGES = ((0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7))


def box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3) of an axis-aligned box, corner k having x from bit 0, y from bit 1, z from bit 2."""
    bits = (np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1
    return np.where(bits == 1, np.asarray(hi, dtype=float), np.asarray(lo, dtype=float))


def platform_corners(plan: Plan, samples: np.ndarray) -> np.ndarray:
    """Corners (len(samples), 8, 3) of the platform box (size platform.size_m, centred on its frame origin)."""
    half = 0.5 * np.asarray(plan.robot.platform.size_m, dtype=float)
    local = box_corners(-half, half)
    pose = plan.pose[np.asarray(samples)]
    rot = rotation_matrix(pose[:, 3:6])
    return pose[:, None, :3] + np.einsum("sij,cj->sci", rot, local)


def cable_curves(plan: Plan, samples: np.ndarray, n_points: int = 32) -> tuple[np.ndarray, bool]:
    """Every cable at the given samples as world points (len(samples), n_cables, n_points, 3), from its attachment
    to its anchor, and whether the points follow the sagging elastic catenary (True) or are straight chords (False,
    when the planned numbers have no catenary, e.g. a slack cable of an approximate model)."""
    samples = np.asarray(samples, dtype=int)
    try:
        world = geometry_curves(plan.robot, plan.pose[samples], plan.tx_N[samples], plan.tz_N[samples],
                                plan.length_m[samples], n_points)
        if np.all(np.isfinite(world)):
            return world, True
    except CdpmError:   # a drawing falls back to chords; the numbers stand
        pass
    geo = cable_geometry(plan.robot, plan.pose[samples])
    s = np.linspace(0.0, 1.0, n_points)
    world = geo.attach_world_m[:, :, None, :] + (geo.span_m[..., None] * s)[..., None] * geo.horizontal[:, :, None, :]
    world[..., 2] += -geo.dz_m[..., None] * s
    return world, False
