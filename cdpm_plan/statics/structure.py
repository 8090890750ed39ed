"""Sag-aware structure of the platform statics (the paper's Eq. 49-51) and each cable's admissible Tx interval.

At a fixed pose every cable's vertical pull on the platform is a function of its horizontal pull, Tz = Tz(Tx), given
by its model (``cdpm_plan.cable``). On the tangent line Tz ~ a Tx + b (a = dTz/dTx, b = Tz - a Tx at the current
Tx) the cables' wrench about the platform origin P is affine in t_x:

    w = H t_x + offset,   H[:, i] = [u_i; r_i x u_i],  u_i = h_i + a_i z,   offset = sum_i b_i [z; r_i x z]

with h_i the unit horizontal vector from B_i toward A_i and r_i = R b_i. For the affine models (``model.affine``:
``paper``, ``parabolic``, ``straight``) Tz(Tx) is affine (Eq. 28-30: a = tan(beta), b = -w D / 2 with weight), so
one tangent is exact; for ``exact`` it is nearly affine and the tangent is iterated (``solve.py``).

Tension limits at both ends: at the platform T_B = |(Tx, Tz)|, at the anchor T_A = |(Tx, Tz + w L)|. On a tangent
line each is the root of a quadratic in Tx, taken on its increasing branch (taut side of the tension minimum):

    (1 + alpha^2) Tx^2 + 2 alpha beta Tx + beta^2 = T^2,
    alpha, beta = a, b at the platform;  a + w dL/dTx, b + w (L - dL/dTx Tx_c) at the anchor.

The roots are exact at the tangent point; iterating the tangent on a bound converges to the exact bound (Newton).
The paper's Eq. 54 keeps its model where it was fitted (no lowest point inside the span): Tx >= -b / |a| + margin,
for the models that declare it (``model.eq54_margin_N`` not None).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..description.robot import Robot
from .geometry import CableGeometry, cable_geometry

if TYPE_CHECKING:
    from ..cable.model import CableModel

TX_FLOOR_N = 1e-3      # the smallest Tx considered: every sag model needs Tx > 0


@dataclass(frozen=True)
class Tangent:
    """The model relation and its tangent line at tx_N; arrays (N, n).

    tz_N, length_m  the model's Tz and unstrained L at tx_N;  slope = dTz/dTx,  intercept_N = Tz - slope Tx,
    dlength_dtx (m/N).
    """

    tx_N: np.ndarray
    tz_N: np.ndarray
    length_m: np.ndarray
    slope: np.ndarray
    intercept_N: np.ndarray
    dlength_dtx: np.ndarray
    pulley: object | None = None      # cable.pulley.PulleyState when the robot has pulleys (exit points, wraps)


def model_for(robot: Robot, model: "str | CableModel") -> "CableModel":
    """The cable model (a registered name or a model object) with the robot's parameters bound (its gravity)."""
    from ..cable import resolve_model

    return resolve_model(model, robot)


def evaluate_model(model: "CableModel", geometry: CableGeometry, robot: Robot, tx_N: np.ndarray,
                   t_s: np.ndarray | None = None) -> Tangent:
    """Model relation of every cable at tx_N (N, n) and its tangent line; the model is taken for this robot
    (``for_robot``: the paper model with the robot's g). Over its pulley where a cable has one (t_s (N,) only
    names the time of a sample whose pulley geometry is infeasible)."""
    if robot.has_pulleys:
        from .pulleys import pulley_tangent

        return pulley_tangent(model.for_robot(robot), geometry, robot, tx_N, t_s)
    st = model.for_robot(robot).tz_and_length(tx_N, geometry.span_m, geometry.dz_m,
                                              robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :])
    tz = np.asarray(st.tz_N, float)
    a = np.asarray(st.dtz_dtx, float)
    return Tangent(tx_N=tx_N, tz_N=tz, length_m=np.asarray(st.length_m, float), slope=a,
                   intercept_N=tz - a * tx_N, dlength_dtx=np.asarray(st.dlength_dtx, float))


def first_order_tangent(geometry: CableGeometry, robot: Robot, elastic: bool = False) -> Tangent:
    """The shallow-cable relation Tz = tan(beta) Tx - w D / 2 with L = D (Eq. 28-30): a start needing no model.
    elastic: with the first-order elastic stretch L = D (1 - T / EA) (a start closer to the exact catenary).
    With pulleys: on the free chord from the straight cable's exit point (the tangent from B to the wheel)."""
    if robot.has_pulleys:
        from .pulleys import free_chord_geometry

        geometry = free_chord_geometry(geometry, robot)
    span = np.where(geometry.span_m > 0, geometry.span_m, 1e-12)
    w = robot.weight_per_length_Npm[None, :]
    chord = geometry.chord_m
    # elastic stretch to first order: L = D (1 - T / EA), T = Tx D / span, so Tz = -w L / 2 + tan(beta) Tx gains
    # the slope w D^2 / (2 EA span)
    dl = -chord * chord / (robot.stiffness_N[None, :] * span) if elastic else np.zeros_like(chord)
    a = -geometry.dz_m / span - 0.5 * w * dl
    b = -0.5 * w * chord
    tx = np.zeros_like(a)
    return Tangent(tx_N=tx, tz_N=b, length_m=chord.copy(), slope=a, intercept_N=b, dlength_dtx=dl)


def structure_matrix(geometry: CableGeometry, slope: np.ndarray, intercept_N: np.ndarray, dof: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """H (N, dof, n) and offset (N, dof) of w = H t_x + offset for tangent lines Tz = slope Tx + intercept."""
    u = geometry.horizontal.copy()
    u[..., 2] += slope
    r = geometry.arm_world_m
    n_s, n = slope.shape
    ht = np.empty((n_s, n, 6))                       # built cable-major (contiguous), returned as a view
    ht[..., :3] = u
    rx, ry, rz = r[..., 0], r[..., 1], r[..., 2]
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    ht[..., 3] = ry * uz - rz * uy
    ht[..., 4] = rz * ux - rx * uz
    ht[..., 5] = rx * uy - ry * ux
    h = np.swapaxes(ht, 1, 2)
    zc = np.stack([r[..., 1], -r[..., 0]], axis=-1)                    # r x z = (r_y, -r_x, 0)
    offset = np.zeros((n_s, 6))
    offset[:, 2] = intercept_N.sum(axis=1)
    offset[:, 3:5] = (intercept_N[:, None, :] @ zc)[:, 0, :]
    return h[:, :dof], offset[:, :dof]


def _root_plus(alpha: np.ndarray, beta: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest root of (1 + alpha^2) x^2 + 2 alpha beta x + beta^2 = t^2 and whether it exists."""
    k = 1.0 + alpha * alpha
    disc = k * t * t - beta * beta
    root = (-alpha * beta + np.sqrt(np.maximum(disc, 0.0))) / k
    return root, disc >= 0.0


def tangent_limits(tangent: Tangent, robot: Robot, eq54_margin_N: float | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Tx interval [lo, hi] (N, n) in which the tensions at both ends are within [tension_min, tension_max],
    from the tangent lines (exact at the tangent point). hi = -inf where the limits cannot hold.
    eq54_margin_N: apply the paper's Eq. 54 (Tx >= -b/|a| + margin) when not None."""
    w = robot.weight_per_length_Npm[None, :]
    tmin, tmax = robot.tension_min_N[None, :], robot.tension_max_N[None, :]
    a, b = tangent.slope, tangent.intercept_N
    if tangent.pulley is not None:          # the anchor end is the exit point: T_E = |(Tx, Tz_E)|
        a_e = tangent.pulley.dtz_exit_dtx
        ends = ((a, b), (a_e, tangent.pulley.tz_exit_N - a_e * tangent.tx_N))
    else:
        ends = ((a, b), (a + w * tangent.dlength_dtx,
                         b + w * (tangent.length_m - tangent.dlength_dtx * tangent.tx_N)))
    lo = np.full(a.shape, TX_FLOOR_N)
    hi = np.full(a.shape, np.inf)
    for alpha, beta in ends:
        r_lo, _ = _root_plus(alpha, beta, tmin)           # no root: the vertex (all tensions exceed tmin)
        r_hi, ok = _root_plus(alpha, beta, tmax)
        lo = np.maximum(lo, r_lo)
        hi = np.minimum(hi, np.where(ok, r_hi, -np.inf))
    if eq54_margin_N is not None:
        abs_a = np.abs(a)
        lo = np.maximum(lo, np.where(abs_a > 0, -b / np.where(abs_a > 0, abs_a, 1.0), np.inf) + eq54_margin_N)
    return lo, hi


def exact_limits(model, geometry: CableGeometry, robot: Robot, eq54_margin_N: float | None = None,
                 iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Tx interval (N, n) of the tension limits at both ends from the model itself: each bound is iterated on
    its own tangent (Newton on T(Tx) = limit) until it is exact to ~1e-10 N."""
    cos_b = np.cos(geometry.elevation_rad)
    shape = geometry.span_m.shape
    x_lo = np.maximum(np.broadcast_to(robot.tension_min_N, shape) * cos_b, 1.0)
    x_hi = np.broadcast_to(robot.tension_max_N, shape) * cos_b
    lo = hi = None
    for _ in range(iterations):
        lo_new = tangent_limits(evaluate_model(model, geometry, robot, x_lo), robot, eq54_margin_N)[0]
        hi_new = tangent_limits(evaluate_model(model, geometry, robot, x_hi), robot, eq54_margin_N)[1]
        done = (lo is not None and np.allclose(lo_new, lo, rtol=1e-12, atol=1e-10)
                and np.allclose(hi_new, hi, rtol=1e-12, atol=1e-10, equal_nan=True))
        lo, hi = lo_new, hi_new
        if done:
            break
        x_lo = np.maximum(lo, TX_FLOOR_N)
        x_hi = np.where(np.isfinite(hi) & (hi > TX_FLOOR_N), hi, x_hi)
    return lo, hi


def linear_structure(robot: Robot, poses: np.ndarray, model_name: str, tx_N: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The cables' wrench as an affine function of t_x, and each cable's admissible Tx interval.

    poses (N, 6). tx_N (N, n): where to take each cable's tangent line (default: the horizontal force of a
    tension sqrt(tension_min tension_max) along the chord; irrelevant for the affine models).
    Returns H (N, dof, n), offset (N, dof) with wrench = H t_x + offset about P (N, N m), and tx_lo_N, tx_hi_N
    (N, n): the interval where tension_min <= tension <= tension_max holds at both ends (exact for the model;
    tx_hi < tx_lo where no Tx satisfies them). Eq. 54 applies to the models that declare it (``paper``).
    model_name: a registered cable model's name (or a model object).
    """
    model = model_for(robot, model_name)
    geo = cable_geometry(robot, poses)
    if tx_N is None:
        tx_N = np.sqrt(robot.tension_min_N * robot.tension_max_N)[None, :] * np.cos(geo.elevation_rad)
    tan = evaluate_model(model, geo, robot, np.asarray(tx_N, float))
    h, offset = structure_matrix(geo, tan.slope, tan.intercept_N, robot.dof)
    lo, hi = exact_limits(model, geo, robot, model.eq54_margin_N)
    return h, offset, lo, hi
