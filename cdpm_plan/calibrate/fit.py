"""Identification of the rig's parameters: trust-region least squares on the weighted residuals.

scipy's ``least_squares`` (method 'trf') minimises |r(theta)|^2 over the identified parameters (identify.py) with
the analytic Jacobian of the equilibria (sensitivity.py); held parameters stay nominal. Standard errors come from
(J^T J)^-1 at the solution under the stated sigmas; ``chi2_reduced`` = |r|^2 / (M - k) says whether the stated
sigmas fit the residuals (about 1 when the model and the sigmas are right).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..description.robot import Robot
from ..errors import InfeasiblePlanError, InputError
from .identify import MAX_RELATIVE_SE, Identifiability, covariance, identify
from .measurements import Measurements
from .parameters import GROUPS, ParameterSet, RigValues
from .residuals import Residuals, Sigmas


@dataclass(frozen=True)
class PoseErrors:
    """Per-pose residuals of one measurement set for one set of parameter values: position error |dP| (mm),
    orientation error (max |d angle|, mrad; NaN when not measured), load-cell residual RMS (N; NaN without)."""

    labels: tuple[str, ...]
    position_mm: np.ndarray
    angle_mrad: np.ndarray
    tension_rms_N: np.ndarray

    def stats(self) -> dict:
        def s(a: np.ndarray) -> dict | None:
            a = a[np.isfinite(a)]
            if a.size == 0:
                return None
            return {"max": float(a.max()), "rms": float(np.sqrt(np.mean(a * a))), "mean": float(a.mean())}
        return {"position_mm": s(self.position_mm), "angle_mrad": s(self.angle_mrad),
                "tension_N": s(self.tension_rms_N)}


@dataclass(frozen=True)
class Calibration:
    """The result of a calibration.

    params: the ParameterSet; theta (k,) the fitted coordinates (0 for held parameters); value, nominal, se (k,)
    each parameter's fitted value, nominal value and standard error (physical units; NaN se for held ones);
    ident: the identifiability at the nominal parameters; singular_values_fit: those of the fitted columns at the
    solution; values: the fitted RigValues; robot: the calibrated Robot; before/after: PoseErrors of the fit set
    and (holdout_before/holdout_after) of the held-out poses (None without); fit_rows, holdout_rows: row indices.
    """

    params: ParameterSet
    theta: np.ndarray
    value: np.ndarray
    nominal: np.ndarray
    se: np.ndarray
    ident: Identifiability
    singular_values_fit: np.ndarray
    values: RigValues
    robot: Robot
    before: PoseErrors
    after: PoseErrors
    holdout_before: PoseErrors | None
    holdout_after: PoseErrors | None
    fit_rows: np.ndarray
    holdout_rows: np.ndarray
    sigmas: Sigmas
    cost_before: float
    cost_after: float
    chi2_reduced: float
    n_residuals: int
    nfev: int
    wall_s: float
    residuals_after: np.ndarray = field(repr=False, default=None)   # weighted residuals at the solution (M,)
    residual_kinds: np.ndarray = field(repr=False, default=None)    # 0 position, 1 angle, 2 tension (M,)
    message: str = ""
    max_relative_se: float = MAX_RELATIVE_SE

    @property
    def free(self) -> np.ndarray:
        return self.ident.free


def holdout_rows(n_rows: int, k: int) -> np.ndarray:
    """K row indices spread evenly over the file (deterministic), for validation."""
    if k <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.floor((np.arange(k) + 0.5) * n_rows / k).astype(int))


def pose_errors(res: Residuals, r: np.ndarray) -> PoseErrors:
    """Per-pose errors from weighted residuals r (M,) of ``res``."""
    s = res.sigmas
    r = r.reshape(res.meas.n_poses, res.per_pose)
    pos = np.linalg.norm(r[:, :3], axis=1) * s.pos_m * 1e3
    nan = np.full(res.meas.n_poses, np.nan)
    ang = np.abs(r[:, 3:6]).max(axis=1) * s.rot_rad * 1e3 if res.use_angles else nan
    off = 6 if res.use_angles else 3
    ten = np.sqrt(np.mean(r[:, off:] ** 2, axis=1)) * s.force_N if res.t_cables.size else nan
    return PoseErrors(res.meas.labels, pos, ang, ten)


def calibrate(robot: Robot, meas: Measurements, fit: tuple[str, ...] = GROUPS, *, per_cable: bool = False,
              holdout: int = 0, sigmas: Sigmas = Sigmas(), max_relative_se: float = MAX_RELATIVE_SE) -> Calibration:
    """Fit the rig's parameters in ``fit`` (parameters.GROUPS) to measurements; see the module docstring.

    InputError when the nominal robot cannot reach a measured pose's lengths, for too few rows, a bad holdout.
    """
    import scipy.linalg  # noqa: F401  (loaded before the limit: threadpoolctl limits only the BLAS loaded so far,
    import scipy.optimize  # noqa: F401  and scipy's own OpenBLAS ran the trust region's SVDs on every thread)
    from threadpoolctl import threadpool_limits

    # every matrix here is small (hundreds x tens): BLAS threads only contend, 10x slower on a loaded machine
    with threadpool_limits(limits=1, user_api="blas"):
        return _calibrate(robot, meas, fit, per_cable, holdout, sigmas, max_relative_se)


def _calibrate(robot: Robot, meas: Measurements, fit: tuple[str, ...], per_cable: bool, holdout: int,
               sigmas: Sigmas, max_relative_se: float) -> Calibration:
    t0 = time.perf_counter()
    for name, v in (("sigma_pos_m", sigmas.pos_m), ("sigma_rot_rad", sigmas.rot_rad),
                    ("sigma_force_N", sigmas.force_N)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} = {v} must be a positive number", key=name)
    params = ParameterSet(robot, tuple(fit), per_cable)
    n_rows = meas.n_poses
    if holdout < 0 or holdout >= n_rows:
        raise InputError(f"holdout = {holdout} must be between 0 and {n_rows - 1} (the file has {n_rows} rows)",
                         key="holdout", file=meas.path)
    hold = holdout_rows(n_rows, holdout)
    rows = np.setdiff1d(np.arange(n_rows), hold)
    train = meas.subset(rows)
    res = Residuals(robot, train, params, sigmas)
    need = int(np.ceil(len(params) / res.per_pose))
    if rows.size < need:
        raise InputError(f"{meas.path}: line {meas.lines[-1]}: {rows.size} rows for the fit"
                         f"{f' ({holdout} held out)' if holdout else ''}, {len(params)} parameters need at least "
                         f"{need} ({res.per_pose} measurements per row)", file=meas.path, line=meas.lines[-1])
    zero = np.zeros(len(params))
    r0, j0, eq0 = res.evaluate(zero)
    if r0 is None:
        raise InputError(f"{meas.path}: the robot file's rig has no equilibrium for the commanded lengths of some "
                         f"row (are the lengths for this robot?)", file=meas.path)
    ident = identify(j0, params.names, max_relative_se)
    free = ident.free
    theta = zero.copy()
    nfev = 1
    message = "no parameter is identified: nothing fitted"
    if free.any():
        from scipy.optimize import least_squares

        idx = np.flatnonzero(free)

        def full(t):
            out = zero.copy()
            out[idx] = t
            return out

        def fun(t):
            r, _, _ = res.evaluate(full(t), derivatives=False)
            return np.full(r0.size, np.nan) if r is None else r

        last_jac = [j0[:, idx]]

        def jac(t):
            _, j, _ = res.evaluate(full(t), derivatives=True)
            if j is not None:                # else (Newton failed where fun did not): the last one, approximate
                last_jac[0] = j[:, idx]
            return last_jac[0]

        sol = least_squares(fun, zero[idx], jac=jac, method="trf", x_scale=1.0, xtol=1e-12, ftol=1e-12,
                            gtol=1e-10, max_nfev=200)
        theta = full(sol.x)
        nfev = int(sol.nfev) + 1
        message = str(sol.message)
    r1, j1, _ = res.evaluate(theta)
    if r1 is None:
        raise InfeasiblePlanError(f"{meas.path}: the fitted parameters leave some row without an equilibrium "
                                  f"(a pose at the edge of the workspace?)", file=meas.path)
    idx = np.flatnonzero(free)
    se_theta = np.full(len(params), np.nan)
    sv_fit = np.zeros(0)
    if idx.size:
        cov = covariance(j1[:, idx])
        se_theta[idx] = np.sqrt(np.diag(cov))
        sv_fit = np.linalg.svd(j1[:, idx], compute_uv=False)
    scales = np.array([p.scale for p in params.params])
    values = params.values(theta)
    dof_res = max(r1.size - idx.size, 1)
    hb = ha = None
    if hold.size:
        hres = Residuals(robot, meas.subset(hold), params, sigmas)
        rb, _, _ = hres.evaluate(zero, derivatives=False)
        ra, _, _ = hres.evaluate(theta, derivatives=False)
        if rb is None or ra is None:
            raise InputError(f"{meas.path}: a held-out row has no equilibrium for the "
                             f"{'nominal' if rb is None else 'calibrated'} parameters", file=meas.path)
        hb, ha = pose_errors(hres, rb), pose_errors(hres, ra)
    return Calibration(params=params, theta=theta, value=params.physical(theta),
                       nominal=np.array([p.nominal for p in params.params]), se=se_theta * scales, ident=ident,
                       singular_values_fit=sv_fit, values=values, robot=values.robot(robot),
                       before=pose_errors(res, r0), after=pose_errors(res, r1), holdout_before=hb,
                       holdout_after=ha, fit_rows=rows, holdout_rows=hold, sigmas=sigmas,
                       cost_before=float(r0 @ r0), cost_after=float(r1 @ r1), chi2_reduced=float(r1 @ r1) / dof_res,
                       n_residuals=int(r1.size), nfev=nfev, wall_s=time.perf_counter() - t0,
                       residuals_after=r1, residual_kinds=res.kinds(), message=message,
                       max_relative_se=max_relative_se)
