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

    Raises CableModelError when a cable cannot reach its end at the start (the caller decides what that means).
    """
    rig = values.robot(robot)
    length = np.asarray(length_cmd_m, float) + values.offset_m[None, :]
    sim = simulate_equilibrium(rig, length, start_poses, tx0_N, tz0_N)
    w = rig.weight_per_length_Npm[None, :]
    tza = sim.tz_N + w * length
    ta = np.hypot(sim.tx_N, tza)
    out = dict(poses=sim.poses, tx_N=sim.tx_N, tz_N=sim.tz_N, tension_anchor_N=ta, converged=sim.converged,
               stable=sim.stable)
    if derivatives:
        out["d_pose"], out["d_tension"] = _derivatives(rig, sim.poses, sim.tx_N, sim.tz_N, length)
    return Equilibria(**out)


def _derivatives(rig: Robot, poses: np.ndarray, tx: np.ndarray, tz: np.ndarray, length: np.ndarray):
    from ..cable import catenary

    n_s, n = tx.shape
    dof = rig.dof
    w = np.broadcast_to(rig.weight_per_length_Npm[None, :], tx.shape)
    ea = np.broadcast_to(rig.stiffness_N[None, :], tx.shape)
    g = rig.gravity_mps2
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(rig, poses, tx, tz, length)
    _, dpos_dl = catenary.end_position_jacobian(tx, tz, length, w, ea)
    from ..statics.geometry import cable_geometry

    geo = cable_geometry(rig, poses)
    h = geo.horizontal
    # ---- partials of each cable's closure with respect to its own parameters: (N, n, 2, N_KINDS)
    c_q = np.zeros((n_s, n, 2, N_KINDS))
    c_q[:, :, 0, 0] = -h[..., 0]
    c_q[:, :, 0, 1] = -h[..., 1]
    c_q[:, :, 1, 2] = 1.0
    c_q[:, :, :, 3] = dpos_dl
    inv = 1.0 / ea
    j_inext = jac.copy()
    j_inext[..., 0, 0] -= length * inv
    j_inext[..., 1, 1] += length * inv
    f = np.stack([tx, tz], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_w = -np.einsum("knab,knb->kna", j_inext, f) / w[..., None]
    d_w[..., 1] -= 0.5 * length**2 * inv
    c_q[..., 4] = g * d_w
    c_q[:, :, 0, 5] = -tx * length * inv * inv
    c_q[:, :, 1, 5] = length * (tz + 0.5 * w * length) * inv * inv
    # ---- partials of the balance (force and moment on the platform) with respect to the anchors: (N, 6, n, 3)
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
    # ---- implicit function theorem
    kinv = np.linalg.inv(jac)                                               # (N, n, 2, 2)
    red = np.einsum("kdna,knab,knbp->kdp", b_mat[:, :dof], kinv, g_mat[..., :dof]) + wp[:, :dof, :dof]
    rhs = -b_q[:, :dof] + np.einsum("kdna,knab,knbj->kdnj", b_mat[:, :dof], kinv, c_q)
    dx = np.linalg.solve(red, rhs.reshape(n_s, dof, n * N_KINDS)).reshape(n_s, dof, n, N_KINDS)
    # df_m = kinv_m (G_m dx - delta_mi c_q_i): (N, m, 2, i, kind)
    df = np.einsum("kmab,kmbp,kpij->kmaij", kinv, g_mat[..., :dof], dx)
    own = np.einsum("kmab,kmbj->kmaj", kinv, c_q)
    idx = np.arange(n)
    df[:, idx, :, idx, :] -= np.moveaxis(own, 1, 0)
    # anchor tension T = |(tx, tz + w L)|: dT = (tx dtx + tza (dtz + w dL + L dw)) / T
    tza = tz + w * length
    ta = np.hypot(tx, tza)
    d_t = (tx[..., None, None] * df[:, :, 0] + tza[..., None, None] * df[:, :, 1]) / ta[..., None, None]
    d_t[:, idx, idx, 3] += tza * w / ta
    d_t[:, idx, idx, 4] += tza * length * g / ta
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
