"""Cable curves for the 3D scene of plan.mcap: each cable's exact catenary, in the world frame."""
from __future__ import annotations

import numpy as np

from ..result import Plan

CURVE_POINTS = 24


def cable_curves(plan: Plan, k: int) -> np.ndarray:
    """(n_cables, CURVE_POINTS, 3) world points of every cable at sample k, from the attachment to the anchor."""
    from ..cable import catenary
    from ..statics.geometry import cable_geometry

    robot = plan.robot
    geo = cable_geometry(robot, plan.pose[k:k + 1])
    hz = catenary.curve(plan.tx_N[k], plan.tz_N[k], plan.length_m[k], robot.weight_per_length_Npm,
                        robot.stiffness_N, CURVE_POINTS)                     # (n, P, 2): h toward A, z up, at B
    b = geo.attach_world_m[0]                                               # (n, 3)
    pts = b[:, None, :] + hz[..., 0:1] * geo.horizontal[0][:, None, :]
    pts[..., 2] += hz[..., 1]
    return pts
