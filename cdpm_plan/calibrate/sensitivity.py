"""The rig's equilibria for commanded lengths and their analytic derivatives with respect to its parameters.

For pose k the platform is at the exact forward-statics equilibrium (statics.simulate) of the unstrained lengths
L = L_cmd + o: F(x, f; q) = 0 with x the pose, f the cable forces and q the rig's parameters (anchors A_i,
offsets o_i, densities rho_i, stiffnesses EA_i). By the implicit function theorem dx/dq = -F_x^-1 F_q; with the
forces eliminated as in the simulator (closure_i = end(f_i, L_i) - (span_i, dz_i), balance = sum B_i f_i - w):

    (sum_i B_i J_i^-1 G_i + W_p) dx = -db/dq + sum_i B_i J_i^-1 dc_i/dq,     df_i = J_i^-1 (G_i dx - dc_i/dq)

Partial derivatives of the closure of cable i (the other cables' closures do not depend on its parameters):
- anchor: span = |A - B|_xy, dz = z_B - z_A, so dc/dA = -[[h_x, h_y, 0], [0, 0, -1]]; the pull's horizontal
  direction h turns with A: dh/dA = (I - h h^T)_xy / span, which enters the balance (force and moment);
- offset: dc/do = d end/dL (catenary.end_position_jacobian's second output);
- EA: end = inextensible part + (tx L, -(tz L + w L^2/2)) / EA, so d end/dEA = -(tx L, -L (tz + w L/2)) / EA^2;
- density (w = rho g): the inextensible part is homogeneous of degree 0 in (tx, tz, w), so by Euler's theorem
  w d inext/dw = -(J - J_el) f with J_el = diag(L/EA, -L/EA); the elastic part adds (0, -L^2/(2 EA)).
The load cell reads T_A = |(tx, tz + w L)|, whose derivative follows from df, dL and dw.

With swivel pulleys (statics.simulate's third unknown per cable, the free span's unstrained length Lf, and third
closure row W + Lf - L, W the length on the wheel) the same elimination runs on 3 x 3 blocks: the offset enters
the third row (-1), EA also the wrap length W, and the density also the exit point and W through Tz_E = Tz + w Lf;
the load cell reads the tension at the exit point |(tx, tz + w Lf)|. Pulley radii are not fitted.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import CableModelError
from ..statics.simulate import residual_and_jacobian, simulate_equilibrium
from .parameters import N_KINDS, RigValues


@dataclass(frozen=True)
class Equilibria:
    """Equilibria of the rig at N poses (n cables, dof = the platform's).

    poses (N, 6), tx_N, tz_N (N, n) the forces on the platform, tension_anchor_N (N, n) the load cells' reading,
    converged, stable (N,); d_pose (N, 6, n, N_KINDS) and d_tension (N, n, n, N_KINDS): derivatives with respect
    to each cable's physical parameters (anchor x, y, z (m), offset (m), density (kg/m), EA (N)); the angle rows
    of d_pose are zero for a point platform. None when not asked for.
    """

    poses: np.ndarray
    tx_N: np.ndarray
    tz_N: np.ndarray
    tension_anchor_N: np.ndarray
    converged: np.ndarray
    stable: np.ndarray
    d_pose: np.ndarray | None = None
    d_tension: np.ndarray | None = None


def equilibria(robot: Robot, values: RigValues, length_cmd_m: np.ndarray, start_poses: np.ndarray,
               tx0_N: np.ndarray | None = None, tz0_N: np.ndarray | None = None,
               derivatives: bool = True) -> Equilibria:
    """Equilibria of ``robot`` with ``values`` for commanded lengths (N, n) m, Newton from start poses (N, 6).

    With pulleys the load cells read the tension at the exit point (= at the winch, frictionless wheel).
    Raises CableModelError when a cable cannot reach its end at the start (the caller decides what that means).
    """
    rig = values.robot(robot)
    length = np.asarray(length_cmd_m, float) + values.offset_m[None, :]
    sim = simulate_equilibrium(rig, length, start_poses, tx0_N, tz0_N)
    w = rig.weight_per_length_Npm[None, :]
    free = _free_length(rig, sim.tx_N, sim.tz_N, length)
    ta = np.hypot(sim.tx_N, sim.tz_N + w * free)
    out = dict(poses=sim.poses, tx_N=sim.tx_N, tz_N=sim.tz_N, tension_anchor_N=ta, converged=sim.converged,
               stable=sim.stable)
    if derivatives:
        out["d_pose"], out["d_tension"] = _derivatives(rig, sim.poses, sim.tx_N, sim.tz_N, length, free)
    return Equilibria(**out)


def _free_length(rig: Robot, tx: np.ndarray, tz: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Unstrained length of each cable's free span (N, n): L itself, or L minus the wrap on its pulley."""
    if not rig.has_pulleys:
        return length
    from ..cable import pulley

    return pulley.hanging_length(tx, tz, length, rig.weight_per_length_Npm[None, :], rig.stiffness_N[None, :],
                                 rig.pulley_radius_m[None, :], rig.pulley_sign[None, :])


def _closure_partials(rig: Robot, geo, tx, tz, free, k_f: int) -> np.ndarray:
    """Partials of each cable's closure with respect to its own parameters, (N, n, k_f, N_KINDS).

    Fixed anchor (k_f = 2): c = end(Tx, Tz, L) - (span, dz). Pulley (k_f = 3, statics.simulate's form):
    c = [end_free(Tx, Tz, Lf) + E(Tx, Tz_E) - (span, dz),  W(Tx, Tz_E) + Lf - L], Tz_E = Tz + w Lf, W the
    unstrained length on the wheel R phi / (1 + T_E/EA); the density also moves Tz_E, EA also W.
    """
    from ..cable import catenary

    n_s, n = tx.shape
    w = np.broadcast_to(rig.weight_per_length_Npm[None, :], tx.shape)
    ea = np.broadcast_to(rig.stiffness_N[None, :], tx.shape)
    inv = 1.0 / ea
    g = rig.gravity_mps2
    jac2, dpos_dl = catenary.end_position_jacobian(tx, tz, free, w, ea)
    h = geo.horizontal
    c_q = np.zeros((n_s, n, k_f, N_KINDS))
    c_q[:, :, 0, 0] = -h[..., 0]
    c_q[:, :, 0, 1] = -h[..., 1]
    c_q[:, :, 1, 2] = 1.0
    # density: Euler's theorem on the inextensible part (homogeneous of degree 0 in (tx, tz, w))
    j_inext = jac2.copy()
    j_inext[..., 0, 0] -= free * inv
    j_inext[..., 1, 1] += free * inv
    with np.errstate(divide="ignore", invalid="ignore"):
        d_w = -np.einsum("knab,knb->kna", j_inext, np.stack([tx, tz], axis=-1)) / w[..., None]
    d_w[..., 1] -= 0.5 * free**2 * inv
    c_q[:, :, :2, 4] = g * d_w
    c_q[:, :, 0, 5] = -tx * free * inv * inv
    c_q[:, :, 1, 5] = free * (tz + 0.5 * w * free) * inv * inv
    if k_f == 2:
        c_q[..., 3] = dpos_dl
        return c_q
    from ..cable import pulley

    r, sg = rig.pulley_radius_m[None, :], rig.pulley_sign[None, :]
    tze = tz + w * free
    te = np.hypot(tx, tze)
    wrap, _, wrap_tze = pulley.wrap_length(tx, tze, r, sg, ea)
    k_e = sg * r * tx / te**3                       # dE/dTz_E = k_e (Tx, -Tz_E)
    c_q[:, :, 0, 4] += g * free * k_e * tx
    c_q[:, :, 1, 4] -= g * free * k_e * tze
    c_q[:, :, 2, 4] = g * free * wrap_tze
    c_q[:, :, 2, 5] = wrap * te * inv * inv / (1.0 + te * inv)
    c_q[:, :, 2, 3] = -1.0
    return c_q


def _derivatives(rig: Robot, poses, tx, tz, length, free):
    """d pose / d q (N, 6, n, N_KINDS) and d tension / d q (N, n, n, N_KINDS) by the implicit function theorem."""
    from ..statics.geometry import cable_geometry

    n_s, n = tx.shape
    dof = rig.dof
    pulleys = rig.has_pulleys
    k_f = 3 if pulleys else 2
    w = np.broadcast_to(rig.weight_per_length_Npm[None, :], tx.shape)
    g = rig.gravity_mps2
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(rig, poses, tx, tz, length,
                                                        hanging_m=free if pulleys else None)
    geo = cable_geometry(rig, poses)
    c_q = _closure_partials(rig, geo, tx, tz, free, k_f)
    # the balance (force and moment on the platform) moves with the anchors: the pull's direction h turns
    h = geo.horizontal
    span = np.where(geo.span_m > 0, geo.span_m, np.inf)
    proj = -h[..., :, None] * h[..., None, :]
    proj[..., 0, 0] += 1.0
    proj[..., 1, 1] += 1.0
    proj[..., 2, :] = 0.0
    proj[..., :, 2] = 0.0
    df_da = proj * (tx / span)[..., None, None]                             # (N, n, 3 force, 3 anchor)
    b_q = np.zeros((n_s, 6, n, N_KINDS))
    b_q[:, :3, :, :3] = np.moveaxis(df_da, 1, 2)
    b_q[:, 3:, :, :3] = np.moveaxis(np.cross(geo.arm_world_m[..., :, None], df_da, axisa=2, axisb=2, axisc=2),
                                    1, 2)
    # implicit function theorem
    kinv = np.linalg.inv(jac)                                               # (N, n, k_f, k_f)
    red = np.einsum("kdna,knab,knbp->kdp", b_mat[:, :dof], kinv, g_mat[..., :dof]) + wp[:, :dof, :dof]
    rhs = -b_q[:, :dof] + np.einsum("kdna,knab,knbj->kdnj", b_mat[:, :dof], kinv, c_q)
    dx = np.linalg.solve(red, rhs.reshape(n_s, dof, n * N_KINDS)).reshape(n_s, dof, n, N_KINDS)
    # df_m = kinv_m (G_m dx - delta_mi c_q_i): (N, m, k_f, i, kind)
    df = np.einsum("kmab,kmbp,kpij->kmaij", kinv, g_mat[..., :dof], dx)
    own = np.einsum("kmab,kmbj->kmaj", kinv, c_q)
    idx = np.arange(n)
    df[:, idx, :, idx, :] -= np.moveaxis(own, 1, 0)
    # load cell T = |(tx, tz + w Lf)|: dT = (tx dtx + tz_E (dtz + w dLf + Lf dw)) / T
    tze = tz + w * free
    te = np.hypot(tx, tze)
    d_free = df[:, :, 2] if pulleys else 0.0
    d_t = (tx[..., None, None] * df[:, :, 0] + tze[..., None, None] * (df[:, :, 1] + w[..., None, None] * d_free)
           ) / te[..., None, None]
    if not pulleys:                         # Lf = L = L_cmd + offset
        d_t[:, idx, idx, 3] += tze * w / te
    d_t[:, idx, idx, 4] += tze * free * g / te
    d_pose = np.zeros((n_s, 6, n, N_KINDS))
    d_pose[:, :dof] = dx
    return d_pose, d_t


def safe_equilibria(robot: Robot, values: RigValues, length_cmd_m: np.ndarray, start_poses: np.ndarray,
                    tx0_N=None, tz0_N=None, derivatives: bool = True) -> Equilibria | None:
    """``equilibria``, or None where the parameters make a cable unable to reach its end (a trial point of the
    fit far from the data: the caller treats it as an infinitely bad one)."""
    try:
        with np.errstate(all="ignore"):
            return equilibria(robot, values, length_cmd_m, start_poses, tx0_N, tz0_N, derivatives)
    except CableModelError:
        return None
