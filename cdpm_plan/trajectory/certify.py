"""Tension limits of a sampled toppra motion certified from the zonotopes at the grid points only.

Between two grid points s_i < s_{i+1} (a cell, length h) toppra's time law has a constant u = s_ddot, and
x = s_dot^2 is affine in s; every sample in the cell needs the wrench w(s) = A(s) u + B(s) x + C(s) to lie in
Z(s) = {c(s) + sum_j g_j(s) tau_j : |tau_j| <= 1} (centre and generators of the cables' zonotope).

Certificate (per cell, from grid-point data only):
1. Erosion. If every generator and the centre move by at most d from s_i to s (sum of the column
   displacements), Z(s) contains Z_i eroded by the ball of radius d (support functions drop by at most d).
   So w(s) is in Z(s) if dist(w_ref, boundary of Z_i) >= d + |w(s) - w_ref| for w_ref inside Z_i; with the
   facets' unit normals that distance is min_r (g_r - F_r w_ref) (exact, every facet listed).
2. w_ref = A_i u + B_i x + C_i, with the sample's own u and x: slack affine in x, so its minimum over the cell is
   at x_a or x_b (the cell's ends) -> rho_i. Same from the right end -> rho_{i+1}.
3. Linear interpolation of f in {centre, generators, A, B, C} between the cell ends, with the remainder
   |f(s) - f_i - theta (f_{i+1} - f_i)| <= h^2 / 8 max|f''|, theta = (s - s_i) / h; so
   d + |w(s) - w_ref| <= theta P + Q from the left, (1 - theta) P + Q from the right, where
   P = sum_cols |Delta G| + max_x |Delta A u + Delta B x + Delta C| and Q = h^2/8 (M_G + M_A |u| + M_B x + M_C).
   min over theta of max(rho_i - theta P, rho_{i+1} - (1 - theta) P) - Q >= 0 certifies every sample in the cell.
max|f''| on a cell: SAFETY times the larger second divided difference of the two three-point spans containing
it (a divided difference is f'' somewhere in its span). This is the one assumption: f'' on a cell at most SAFETY
times what the neighbouring grid points show. SAFETY = 8 covers twice over a kink of f' inside the cell (a tension
bound switching between the cable's two ends: the worst case needs 4). The cells it does not certify are checked
exactly at every sample, so the assumption only matters on certified cells.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InfeasiblePlanError
from ..statics.wrench import path_wrench_coefficients
from .tension import unit_facets

SAFETY = 8.0


@dataclass(frozen=True)
class GridTension:
    """Tension data at a piece's grid points s (N + 1,) and per cell (N,). dof rows of the wrench (N, N m).

    alpha, beta, gamma (N + 1, 2 m): facet slack gamma - alpha u - beta x (unit normals, exact box; invalid rows
    0, 0, inf); bound (N + 1, 2 m): the facet half-widths (0 on invalid rows); disp (N,): sum over centre and
    generators of |Delta column|; curv_g (N,): SAFETY * sum of their second-difference norms; d_a, d_b, d_c
    (N, dof): Delta A, B, C; curv_a, curv_b, curv_c (N,): their SAFETY * second-difference norms.
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray
    bound: np.ndarray
    valid: np.ndarray
    disp: np.ndarray
    curv_g: np.ndarray
    d_a: np.ndarray
    d_b: np.ndarray
    d_c: np.ndarray
    curv_a: np.ndarray
    curv_b: np.ndarray
    curv_c: np.ndarray


def structure_at(structure_fn, q: np.ndarray, dof: int):
    """structure_fn at poses q (N, 6), cut to dof rows; InfeasiblePlanError where a cable's Tx interval is empty.

    Returns H (N, dof, n), offset (N, dof), tx_lo, tx_hi (N, n)."""
    H, offset, lo, hi = structure_fn(q)
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & (hi >= lo))
    if bad.any():
        k, j = (int(x[0]) for x in np.nonzero(bad))
        raise InfeasiblePlanError(f"no tension of cable {j} keeps its limits at pose "
                                  f"[{', '.join(f'{x:.4g}' for x in q[k])}] on the path")
    return np.asarray(H, float)[:, :dof], np.asarray(offset, float)[:, :dof], lo, hi


def _cell_curvature(f: np.ndarray, s: np.ndarray) -> np.ndarray:
    """SAFETY * max second divided difference norm of f (N + 1, dof, k) over the spans containing each cell -> (N,).

    Norms over axis 1, summed over axis 2. inf for a cell with no three-point span (a one-cell piece)."""
    n_cell = s.size - 1
    if n_cell < 2:
        return np.full(n_cell, np.inf)
    h = np.diff(s)
    d1 = np.diff(f, axis=0) / h[:, None, None]
    d2 = 2.0 * np.diff(d1, axis=0) / (h[:-1] + h[1:])[:, None, None]     # at interior points 1..N-1
    norm = np.linalg.norm(d2, axis=1).sum(axis=1)                          # (N - 1,)
    left = np.concatenate([[0.0], norm])                                   # span centred on the cell's left end
    right = np.concatenate([norm, [0.0]])                                  # ... on its right end
    return SAFETY * np.maximum(left, right)


def grid_tension(robot, structure_fn, q: np.ndarray, q1: np.ndarray, q2: np.ndarray, s: np.ndarray
                 ) -> GridTension:
    """Tension data along a path at grid points s (N + 1,): q, q1 = dq/ds, q2 = d2q/ds2 (N + 1, 6)."""
    dof = robot.dof
    a, b, c = (x[:, :dof] for x in path_wrench_coefficients(robot, q, q1, q2))
    H, offset, lo, hi = structure_at(structure_fn, q, dof)
    normal, bound, centre, ok = unit_facets(H, offset, lo, hi)
    F = np.concatenate([normal, -normal], axis=1)
    valid = np.concatenate([ok, ok], axis=1)
    nc = np.einsum("prd,pd->pr", normal, centre)
    g = np.concatenate([bound + nc, bound - nc], axis=1)
    alpha = np.where(valid, np.einsum("prd,pd->pr", F, a), 0.0)
    beta = np.where(valid, np.einsum("prd,pd->pr", F, b), 0.0)
    gamma = np.where(valid, g - np.einsum("prd,pd->pr", F, c), np.inf)
    gen = H * (0.5 * (hi - lo))[:, None, :]
    cols = np.concatenate([centre[:, :, None], gen], axis=2)                # (N + 1, dof, n + 1)
    return GridTension(
        s=s, a=a, b=b, c=c, alpha=alpha, beta=beta, gamma=gamma,
        bound=np.where(valid, np.concatenate([bound, bound], axis=1), 0.0), valid=valid,
        disp=np.linalg.norm(np.diff(cols, axis=0), axis=1).sum(axis=1), curv_g=_cell_curvature(cols, s),
        d_a=np.diff(a, axis=0), d_b=np.diff(b, axis=0), d_c=np.diff(c, axis=0),
        curv_a=_cell_curvature(a[:, :, None], s), curv_b=_cell_curvature(b[:, :, None], s),
        curv_c=_cell_curvature(c[:, :, None], s))


def toppra_rows(gt: GridTension, q1: np.ndarray, q2: np.ndarray, v_max: np.ndarray, a_max: np.ndarray,
                shrink: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """toppra's tension rows a u + b x + c <= 0 (N + 1, K) with the box half-widths times shrink, without the
    rows the (shrunk) velocity and acceleration limits already imply at that grid point; None if no row is left.

    Implied: on the box 0 <= x <= X = min_j (shrink v_j / |q1_j|)^2, |u| <= U = min_j (shrink a_j + |q2_j| X) / |q1_j|
    (which contains the kinematic feasible set), the row's maximum |a| U + max(b X, 0) + c is <= 0. Dropping such
    rows leaves toppra's feasible sets unchanged."""
    c = np.where(gt.valid, -(gt.gamma - (1.0 - shrink) * gt.bound), -1.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # an unbounded axis gives inf: no bound
        aq1 = np.abs(q1)
        X = np.min(np.where(aq1 > 0, (shrink * v_max / aq1) ** 2, np.inf), axis=1)
        U = np.min(np.where(aq1 > 0, (shrink * a_max + np.abs(q2) * X[:, None]) / aq1, np.inf), axis=1)
        score = np.abs(gt.alpha) * U[:, None] + np.maximum(gt.beta * X[:, None], 0.0) + c
    keep = ~(score <= 0.0)                      # NaN (unbounded box) keeps the row
    K = int(keep.sum(axis=1).max())
    if K == 0:
        return None
    score = np.where(keep, np.where(np.isnan(score), np.inf, score), -np.inf)
    idx = np.argsort(-score, axis=1, kind="stable")[:, :K]
    return tuple(np.take_along_axis(x, idx, axis=1) for x in (gt.alpha, gt.beta, c))


def cell_margins(gt: GridTension, u: np.ndarray, x_a: np.ndarray, x_b: np.ndarray) -> np.ndarray:
    """Certified lower bound (N,) of every sample's distance inside its zonotope (N, N m), per cell with
    constant u and x between x_a and x_b (the cell's ends). > 0: every sample in the cell keeps the tension limits."""
    def rho(j: slice) -> np.ndarray:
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
