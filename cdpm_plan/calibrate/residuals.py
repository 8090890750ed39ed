"""Weighted residuals of a calibration and their analytic Jacobian with respect to the fit's theta.

Per pose: measured minus simulated position (3), orientation when measured (3, wrapped to (-pi, pi], rigid
platforms) and anchor tension of every cable with a load cell, each divided by its standard deviation. The
simulated pose is the rig's equilibrium for L_cmd + offset (sensitivity.equilibria), warm-started from the last
evaluation.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from .measurements import Measurements
from .parameters import ParameterSet
from .sensitivity import Equilibria, safe_equilibria

DEFAULT_SIGMA_POS_M = 5e-5      # a laser tracker at a few metres (about 15 um + 6 um/m, 2 sigma)
DEFAULT_SIGMA_ROT_RAD = 1e-4    # a 6-DOF tracker probe, about 0.006 deg
DEFAULT_SIGMA_FORCE_N = 1.0     # an ordinary load cell of a few kN, 0.05 % of full scale
SOLVED_KEPT = 32                # equilibria kept for warm starts, by theta


@dataclass(frozen=True)
class Sigmas:
    """Measurement standard deviations: position (m), orientation (rad), load-cell tension (N)."""

    pos_m: float = DEFAULT_SIGMA_POS_M
    rot_rad: float = DEFAULT_SIGMA_ROT_RAD
    force_N: float = DEFAULT_SIGMA_FORCE_N


class Residuals:
    """Residual function of one measurement set: ``evaluate(theta)`` -> (r (M,), J (M, k) or None, equilibria)."""

    def __init__(self, robot: Robot, meas: Measurements, params: ParameterSet, sigmas: Sigmas) -> None:
        self.robot, self.meas, self.params, self.sigmas = robot, meas, params, sigmas
        self.use_angles = meas.angle_rad is not None and robot.dof == 6
        self.t_cables = meas.tension_cables
        self._start = (meas.start_poses(), None, None)
        self._cache: tuple[bytes, bool, tuple] | None = None
        self._solved: OrderedDict[bytes, tuple] = OrderedDict()    # the last SOLVED_KEPT thetas' equilibria

    @property
    def per_pose(self) -> int:
        return 3 + (3 if self.use_angles else 0) + int(self.t_cables.size)

    def kinds(self) -> np.ndarray:
        """Kind of every residual (M,): 0 position, 1 angle, 2 tension."""
        k = [0, 0, 0] + ([1, 1, 1] if self.use_angles else []) + [2] * int(self.t_cables.size)
        return np.tile(k, self.meas.n_poses)

    def simulate(self, theta: np.ndarray, derivatives: bool) -> Equilibria | None:
        values = self.params.values(theta)
        start = self._start
        eq = safe_equilibria(self.robot, values, self.meas.length_cmd_m, *start, derivatives=derivatives)
        if eq is not None and not eq.converged.all() and np.isfinite(eq.poses).all():
            # Newton stopped at its iteration limit (slow near a badly conditioned pose, measured at the edge of
            # a D-optimal design): go on from where it stopped
            eq = safe_equilibria(self.robot, values, self.meas.length_cmd_m, eq.poses, eq.tx_N, eq.tz_N,
                                 derivatives=derivatives)
        if eq is None or not eq.converged.all():
            # a far trial point: retry from the measured poses before giving up
            eq = safe_equilibria(self.robot, values, self.meas.length_cmd_m, self.meas.start_poses(),
                                 derivatives=derivatives)
        if eq is None or not eq.converged.all():
            return None
        self._start = (eq.poses, eq.tx_N, eq.tz_N)
        return eq

    def evaluate(self, theta: np.ndarray, derivatives: bool = True):
        """Weighted residuals (M,) and their Jacobian d r / d theta (M, k) at theta; (None, None, None) when the
        rig has no equilibrium there for some pose."""
        theta = np.asarray(theta, float)
        key = theta.tobytes()
        if self._cache is not None and self._cache[0] == key and (self._cache[1] or not derivatives):
            return self._cache[2]
        if key in self._solved:               # this theta was solved before: start at its equilibria (a pose
            self._start = self._solved[key]   # near a fold has a small basin; the last start may be outside)
        eq = self.simulate(theta, derivatives)
        if eq is None:
            return None, None, None
        out = (self._residual(eq), self._jacobian(eq) if derivatives else None, eq)
        self._cache = (key, derivatives, out)
        self._solved[key] = (eq.poses, eq.tx_N, eq.tz_N)
        self._solved.move_to_end(key)
        if len(self._solved) > SOLVED_KEPT:
            self._solved.popitem(last=False)
        return out

    def _residual(self, eq: Equilibria) -> np.ndarray:
        s, m = self.sigmas, self.meas
        parts = [(m.position_m - eq.poses[:, :3]) / s.pos_m]
        if self.use_angles:
            d = m.angle_rad - eq.poses[:, 3:6]
            parts.append((d + np.pi) % (2 * np.pi) - np.pi)
            parts[-1] = parts[-1] / s.rot_rad
        if self.t_cables.size:
            parts.append((m.tension_N[:, self.t_cables] - eq.tension_anchor_N[:, self.t_cables]) / s.force_N)
        return np.concatenate(parts, axis=1).ravel()

    def _jacobian(self, eq: Equilibria) -> np.ndarray:
        s = self.sigmas
        parts = [-self.params.columns(eq.d_pose[:, :3]) / s.pos_m]
        if self.use_angles:
            parts.append(-self.params.columns(eq.d_pose[:, 3:6]) / s.rot_rad)
        if self.t_cables.size:
            parts.append(-self.params.columns(eq.d_tension[:, self.t_cables]) / s.force_N)
        jac = np.concatenate(parts, axis=1)                     # (N, per_pose, k)
        return jac.reshape(-1, jac.shape[-1])
