"""The tension certificate cdpm used before issue 14 (per-cell erosion, curvature = 8 x the neighbouring second
differences), kept as a reference: the adversarial tests show it certifying samples that violate the limits.

Not used by cdpm. Same inputs as cdpm_plan.trajectory.certify: a structure function, the path at the grid
points, and per cell a constant s_ddot u with s_dot^2 from x_a to x_b.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from cdpm_plan.statics.wrench import path_wrench_coefficients
from cdpm_plan.trajectory.certify import structure_at
from cdpm_plan.trajectory.tension import unit_facets

SAFETY = 8.0


def _cell_curvature(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """SAFETY * max second divided difference norm of f (N + 1, dof, k) over the spans containing each cell."""
    n_cell = s.size - 1
    if n_cell < 2:
        return np.full(n_cell, np.inf)
    h = np.diff(s)
    d1 = np.diff(f, axis=0) / h[:, None, None]
    d2 = 2.0 * np.diff(d1, axis=0) / (h[:-1] + h[1:])[:, None, None]
    norm = np.linalg.norm(d2, axis=1).sum(axis=1)
    return SAFETY * np.maximum(np.concatenate([[0.0], norm]), np.concatenate([norm, [0.0]]))


def old_grid_tension(robot, structure_fn, q, q1, q2, s):
    dof = robot.dof
    a, b, c = (x[:, :dof] for x in path_wrench_coefficients(robot, q, q1, q2))
    H, offset, lo, hi = structure_at(structure_fn, q, dof)
    normal, bound, centre, ok = unit_facets(H, offset, lo, hi)
    F = np.concatenate([normal, -normal], axis=1)
    valid = np.concatenate([ok, ok], axis=1)
    nc = np.einsum("prd,pd->pr", normal, centre)
    g = np.concatenate([bound + nc, bound - nc], axis=1)
    cols = np.concatenate([centre[:, :, None], H * (0.5 * (hi - lo))[:, None, :]], axis=2)
    return SimpleNamespace(
        s=s, alpha=np.where(valid, np.einsum("prd,pd->pr", F, a), 0.0),
        beta=np.where(valid, np.einsum("prd,pd->pr", F, b), 0.0),
        gamma=np.where(valid, g - np.einsum("prd,pd->pr", F, c), np.inf),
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
