"""The tension certificate cdpm used before issue 14 (per-cell erosion, curvature = 8 x the neighbouring second
differences), kept as a reference: the adversarial tests show it certifying samples that violate the limits.

Not used by cdpm. Same inputs as cdpm_plan.trajectory.certify: a structure function, the path at the grid
points, and per cell a constant s_ddot u with s_dot^2 from x_a to x_b.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from cdpm_plan.trajectory.certify import _second_differences, grid_tension, structure_at
from cdpm_plan.trajectory.tension import unit_facets

SAFETY = 8.0


def _cell_curvature(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """SAFETY * max second divided difference norm of f (N + 1, dof, k) over the spans containing each cell."""
    return SAFETY * _second_differences(f, s)


def old_grid_tension(robot, structure_fn, derivs, s):
    """The old per-cell data: the facet slacks at the grid (as today) and the displacements and curvatures."""
    now = grid_tension(robot, structure_fn, derivs, s)
    H, offset, lo, hi = structure_at(structure_fn, derivs[0], robot.dof)
    centre = unit_facets(H, offset, lo, hi)[2]
    cols = np.concatenate([centre[:, :, None], H * (0.5 * (hi - lo))[:, None, :]], axis=2)
    a, b, c = now.a, now.b, now.c
    return SimpleNamespace(
        s=s, alpha=now.alpha, beta=now.beta, gamma=now.gamma,
        disp=np.linalg.norm(np.diff(cols, axis=0), axis=1).sum(axis=1), curv_g=_cell_curvature(cols, s),
        d_a=np.diff(a, axis=0), d_b=np.diff(b, axis=0), d_c=np.diff(c, axis=0),
        curv_a=_cell_curvature(a[:, :, None], s), curv_b=_cell_curvature(b[:, :, None], s),
        curv_c=_cell_curvature(c[:, :, None], s))


def old_cell_margins(gt, u, x_a, x_b):
    """The old per-cell margin (N,): > 0 meant every sample of the cell was taken as keeping the limits."""
    def rho(j):
        base = gt.gamma[j] - gt.alpha[j] * u[:, None]
        return np.minimum(base - gt.beta[j] * x_a[:, None], base - gt.beta[j] * x_b[:, None]).min(axis=1)

    r_left, r_right = rho(slice(0, -1)), rho(slice(1, None))
    dw = np.maximum(np.linalg.norm(gt.d_a * u[:, None] + gt.d_b * x_a[:, None] + gt.d_c, axis=1),
                    np.linalg.norm(gt.d_a * u[:, None] + gt.d_b * x_b[:, None] + gt.d_c, axis=1))
    P = gt.disp + dw
    h = np.diff(gt.s)
    Q = h * h / 8.0 * (gt.curv_g + gt.curv_a * np.abs(u) + gt.curv_b * np.maximum(x_a, x_b) + gt.curv_c)
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = (r_left - r_right + P) / (2.0 * P)
    worst = np.where(theta <= 0.0, r_right - P, np.where(theta >= 1.0, r_left - P, 0.5 * (r_left + r_right - P)))
    worst = np.where(P > 0.0, worst, np.maximum(r_left, r_right))
    return worst - Q
