"""The independent check of the workspace tests: HiGHS on the planner's exact sag-aware structure."""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import linprog

from cdpm_plan.statics.structure import linear_structure
from cdpm_plan.statics.wrench import required_wrench


def shifted(robot, m: float):
    """The robot with both tension limits moved inward by m (outward for m < 0)."""
    cables = tuple(dataclasses.replace(c, tension_min_N=c.tension_min_N + m, tension_max_N=c.tension_max_N - m)
                   for c in robot.cables)
    return dataclasses.replace(robot, cables=cables)


def lp_feasible(robot, pose, tx_tangent) -> bool:
    """Independent check: HiGHS on the exact model's structure at tx_tangent, with the exact Tx bounds of the
    tension limits at both ends (statics.structure.linear_structure)."""
    h, off, lo, hi = linear_structure(robot, pose[None, :], "exact",
                                      tx_N=None if tx_tangent is None else tx_tangent[None, :])
    if np.any(hi[0] < lo[0]):
        return False
    w = required_wrench(robot, pose[None, :])[0, :robot.dof]
    res = linprog(np.zeros(robot.n_cables), A_eq=h[0], b_eq=w - off[0], bounds=list(zip(lo[0], hi[0])),
                  method="highs")
    return res.status == 0
