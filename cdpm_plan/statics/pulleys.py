"""Statics with swivel pulleys at the anchors (docs/statics.md, "Pulleys"): the tangent lines of each cable's
Tz(Tx) over its pulley, the first-order start on the free chord, and the IK's pulley outputs.

The wheel swivels about the anchor's vertical line, so its plane is the vertical plane through A and B: the cable
plane of the fixed-anchor model. The cable's pull on the platform keeps the form (Tx toward the anchor, Tz up) and
the structure matrix of ``structure.py`` holds as it is; only Tz(Tx), L(Tx) and the anchor-end tension change, and
they come from ``cdpm_plan.cable.pulley`` with the exit point solved jointly with the cable.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..description.robot import Robot
from ..errors import InfeasiblePlanError
from .geometry import CableGeometry


@dataclass(frozen=True)
class PulleyOutputs:
    """IK outputs of cables over pulleys; arrays (N, n) unless stated (a cable without a pulley: wrap 0, E = A).

    wrap_rad          wrap angle phi on the wheel
    exit_world_m      (N, n, 3) exit point E, world frame
    chord_m           |B - E|, the free span's chord
    tension_anchor_N  tension at E (= along the wrap, at the winch)
    closure_m         (N,) max |catenary end of the free cable - (B - E)| (m)
    """

    wrap_rad: np.ndarray
    exit_world_m: np.ndarray
    chord_m: np.ndarray
    tension_anchor_N: np.ndarray
    closure_m: np.ndarray


def _where(robot: Robot, t_s: np.ndarray | None, k: int, i: int, sample_offset: int = 0) -> tuple[str, dict]:
    name = robot.cable_names[i]
    g = k + sample_offset
    when = f"t = {t_s[k]:.6g} s (sample {g})" if t_s is not None else f"sample {g}"
    return f"{when}, cable {name}", {"sample": g, "cable": name,
                                     **({"t_s": float(t_s[k])} if t_s is not None else {})}


def pulley_tangent(model, geometry: CableGeometry, robot: Robot, tx_N: np.ndarray, t_s: np.ndarray | None = None):
    """The Tangent (structure.Tangent) of every cable at tx_N (N, n), over its pulley where it has one.

    Raises InfeasiblePlanError naming the sample, time and cable where the cable over its pulley has no solution
    (an exit point beyond the attachment, a slack or vertical cable); CableModelError for bad parameters."""
    from ..cable import pulley
    from ..cable._common import NO_SOLUTION, OK, STATUS, raise_for_status
    from .structure import Tangent

    tx_N = np.asarray(tx_N, float)
    ps, status = pulley.tz_and_length_status(model, tx_N, geometry.span_m, geometry.dz_m,
                                             robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :],
                                             robot.pulley_radius_m[None, :], robot.pulley_sign[None, :],
                                             robot.gravity_mps2)
    if np.any(status != OK):
        k, i = (int(v[0]) for v in np.nonzero(status != OK))
        code = int(status[k, i])
        if code in NO_SOLUTION:
            text, where = _where(robot, t_s, k, i)
            raise InfeasiblePlanError(f"{text}: {STATUS[code][1]} (span {geometry.span_m[k, i]:.6g} m, dz "
                                      f"{geometry.dz_m[k, i]:.6g} m from the anchor, Tx {tx_N[k, i]:.6g} N)", **where)
        raise_for_status(status, "pulley tz_and_length", {"Tx_N": tx_N, "span_m": geometry.span_m})
    st = ps.state
    return Tangent(tx_N=tx_N, tz_N=st.tz_N, length_m=st.length_m, slope=st.dtz_dtx,
                   intercept_N=st.tz_N - st.dtz_dtx * tx_N, dlength_dtx=st.dlength_dtx, pulley=ps)


def check_reach(geometry: CableGeometry, robot: Robot, t_s: np.ndarray | None = None,
                sample_offset: int = 0) -> None:
    """Raise InfeasiblePlanError naming the first sample, time and cable whose attachment is inside its wheel or
    before the straight cable's exit point (a sagging cable leaves further on: ``pulley_tangent`` checks it)."""
    from ..cable.pulley import straight_exit

    eh, _, _ = straight_exit(geometry.span_m, geometry.dz_m, robot.pulley_radius_m[None, :],
                             robot.pulley_sign[None, :])
    bad = (robot.pulley_radius_m[None, :] > 0) & ~(geometry.span_m - eh > 0)
    if bad.any():
        k, i = (int(v[0]) for v in np.nonzero(bad))
        text, where = _where(robot, t_s, k, i, sample_offset)
        raise InfeasiblePlanError(f"{text}: the pulley's exit point would lie beyond the attachment (span "
                                  f"{geometry.span_m[k, i]:.6g} m from the anchor's vertical line, wheel radius "
                                  f"{robot.pulley_radius_m[i]:.6g} m)", **where)


def free_chord_geometry(geometry: CableGeometry, robot: Robot) -> CableGeometry:
    """The geometry with each pulley cable's span, dz and chord taken from the straight cable's exit point (the
    tangent from B to the wheel) to B: the first-order start of the tangent iteration. Unchanged where B is inside
    the wheel (the model's evaluation names that sample)."""
    from ..cable.pulley import straight_exit

    r = robot.pulley_radius_m[None, :]
    eh, ez, _ = straight_exit(geometry.span_m, geometry.dz_m, r, robot.pulley_sign[None, :])
    ok = np.isfinite(eh) & (geometry.span_m - eh > 0)
    span = np.where(ok, geometry.span_m - eh, geometry.span_m)
    dz = np.where(ok, geometry.dz_m - ez, geometry.dz_m)
    return replace(geometry, span_m=span, dz_m=dz, chord_m=np.hypot(span, dz))


def pulley_outputs(tangent, geometry: CableGeometry, robot: Robot) -> PulleyOutputs:
    """Wrap, exit point (world), free chord, tension at the exit and the catenary closure of the free cables."""
    from ..cable import catenary

    ps = tangent.pulley
    w = robot.weight_per_length_Npm[None, :]
    tx, tz = tangent.tx_N, tangent.tz_N
    span_f = geometry.span_m - ps.exit_h_m
    dz_f = geometry.dz_m - ps.exit_z_m
    sp, dzc = catenary.end_position(tx, tz, ps.hanging_m, w, robot.stiffness_N[None, :])
    closure = np.maximum(np.abs(sp - span_f), np.abs(dzc - dz_f)).max(axis=1)
    exit_world = robot.anchor_world_m[None] - ps.exit_h_m[..., None] * geometry.horizontal
    exit_world[..., 2] += ps.exit_z_m
    return PulleyOutputs(wrap_rad=ps.wrap_rad, exit_world_m=exit_world, chord_m=np.hypot(span_f, dz_f),
                         tension_anchor_N=np.hypot(tx, ps.tz_exit_N), closure_m=closure)
