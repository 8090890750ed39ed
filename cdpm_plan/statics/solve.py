"""Sag-aware tension distribution and inverse kinematics for a whole trajectory (the paper's Fig. 16).

For every sample: geometry -> tangent lines of each cable's Tz(Tx) -> affine structure (``structure.py``) ->
tension distribution (``distribution.py``) -> the model's Tz and unstrained length L at the chosen Tx. For the
exact catenary the tangent lines are re-taken at the new Tx until the exact equilibrium holds: the fixed point
balances the wrench with the exact Tz(Tx), and an active tension limit is exact because its tangent is taken at the
bound itself.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import InfeasiblePlanError, InputError
from .distribution import OBJECTIVES, bmtv, bmv, conflicting_cables, distribute, spd_solve
from .geometry import cable_geometry
from .structure import (evaluate_model, exact_limits, first_order_tangent, model_for, structure_matrix,
                        tangent_limits)

WRENCH_TOL = 1e-7        # N and N m: the exact equilibrium (issue goal 1e-6)
LIMIT_TOL_N = 1e-6       # tension limits, N
POLISH_AFTER = 2         # objective iterations before the nearest-point polish
SMOOTH_TAU_S = 0.5       # default time constant of the smooth objective's pull toward the min-norm reference
DEFAULT_DT_S = 0.01      # sample period assumed without t_s (the paper's 100 Hz)


def smooth_gains(n_samples: int, t_s: np.ndarray | None, tau_s: float, t_start_s: float | None = None
                 ) -> np.ndarray:
    """Per-sample pull a_k = 1 - exp(-dt_k / tau) (n_samples,) of the smooth tracker; dt_k = t_k - t_{k-1}; the
    first sample's dt is t_0 - t_start_s when given, else the first interval (uniform sampling across chunks);
    DEFAULT_DT_S without t_s (or for a single sample without t_start_s). tau = inf gives a = 0: the paper's
    pure Eq. 55."""
    if not (tau_s > 0):                               # also rejects NaN
        raise InputError(f"smooth_tau_s {tau_s!r} must be positive (inf: the paper's pure Eq. 55)")
    if np.isinf(tau_s):
        return np.zeros(n_samples)
    if t_s is None:
        return np.full(n_samples, -np.expm1(-DEFAULT_DT_S / tau_s))
    t = np.asarray(t_s, float)
    if t.shape != (n_samples,):
        raise InputError(f"t_s has shape {t.shape}, expected ({n_samples},): one time per pose")
    dt = np.full(n_samples, DEFAULT_DT_S)
    dt[1:] = np.diff(t)
    if t_start_s is not None and n_samples:
        dt[0] = t[0] - float(t_start_s)
    elif n_samples > 1:
        dt[0] = dt[1]
    if not np.all(np.isfinite(dt) & (dt >= 0)):
        k = int(np.argmin(np.isfinite(dt) & (dt >= 0)))
        raise InputError(f"t_s must be non-decreasing: sample {k} has t = {t[k]:.6g} s"
                         + (f" (t_start_s = {t_start_s:.6g} s)" if k == 0 and t_start_s is not None else ""))
    return -np.expm1(-dt / tau_s)


@dataclass(frozen=True)
class StaticsResult:
    """Tensions and unstrained lengths along a trajectory; arrays (N, n) unless stated, SI units.

    tx_N, tz_N                 each cable's pull on the platform (horizontal toward the anchor, vertical up)
    length_m                   unstrained cable length L (the sag-aware IK)
    chord_m                    chord D = |AB|
    tension_platform_N         |(Tx, Tz)|
    tension_anchor_N           |(Tx, Tz + w L)| (what a load cell at the winch reads)
    tx_lo_N, tx_hi_N           each cable's admissible Tx interval at the solution
    iterations                 tangent-line iterations (distribution solves)
    wrench_residual            (N,) max |w(t_x, exact Tz) - w_required| over the dof components (N, N m)
    closure_m                  (N,) max over cables of |exact catenary end position - actual end| for (Tx, Tz, L)
                               (round-off for ``exact``; the model's own error otherwise)
    lam, faces                 null-space coordinates of the last distribution solve (before the final Newton
                               polish steps, which move t_x by ~1e-3 N) and the active limits
    wrap_rad, exit_m           with pulleys: wrap angle (N, n) and exit point E (N, n, 3, world); chord_m is then
                               |B - E| and tension_anchor_N the tension at E (None without pulleys)
    """

    model: str
    objective: str
    tx_N: np.ndarray
    tz_N: np.ndarray
    length_m: np.ndarray
    chord_m: np.ndarray
    tension_platform_N: np.ndarray
    tension_anchor_N: np.ndarray
    tx_lo_N: np.ndarray
    tx_hi_N: np.ndarray
    iterations: int
    wrench_residual: np.ndarray
    closure_m: np.ndarray
    lam: np.ndarray
    faces: np.ndarray
    wrap_rad: np.ndarray | None = None
    exit_m: np.ndarray | None = None


def _describe(robot: Robot, poses: np.ndarray, t_s: np.ndarray | None, k: int) -> str:
    when = f"t = {t_s[k]:.6g} s (sample {k})" if t_s is not None else f"sample {k}"
    pose = ", ".join(f"{v:.4g}" for v in poses[k])
    return f"{when}, pose [{pose}]"


def solve_statics(robot: Robot, poses: np.ndarray, wrenches: np.ndarray, model_name: str = "exact",
                  objective: str = "smooth", t_s: np.ndarray | None = None, tx_start_N: np.ndarray | None = None,
                  max_iterations: int = 8, eq54_margin_N: float | None = None, smooth_tau_s: float = SMOOTH_TAU_S,
                  t_start_s: float | None = None) -> StaticsResult:
    """Feasible, balanced tensions and unstrained lengths for every pose.

    poses (N, 6) [x, y, z, alpha, beta, gamma] (m, rad); wrenches (N, 6) the required wrench about P (N, N m,
    ``wrench.required_wrench``); t_s (N,) sample times (s) for messages and the smoother's rate; tx_start_N (n,)
    the solution before the first sample (to continue a smooth series). model_name: a registered cable model (or
    a model object), taken for the robot (``for_robot``). Eq. 54 (Tx >= -b/|a| + margin) applies to the models
    that declare it (``paper``): margin = eq54_margin_N, default the model's ``eq54_margin_N``. ``smooth``: t_k = Proj_k(t_{k-1} + a_k (t_ref,k - t_{k-1})) with t_ref the
    min-norm feasible solution and a_k = 1 - exp(-dt_k / smooth_tau_s); smooth_tau_s = inf is the paper's Eq. 55.
    t_start_s: the time of tx_start_N's sample (the first dt; default: the first interval of t_s).
    Raises InfeasiblePlanError naming the time, pose and conflicting cables of the first infeasible sample.
    """
    from ..cable import catenary

    model = model_for(robot, model_name)
    if objective not in OBJECTIVES:
        raise InputError(f"objective {objective!r} is not one of {', '.join(OBJECTIVES)}")
    poses = np.atleast_2d(np.asarray(poses, float))
    wrenches = np.atleast_2d(np.asarray(wrenches, float))
    dof = robot.dof
    geo = cable_geometry(robot, poses)
    if robot.has_pulleys:
        from .pulleys import check_reach
        check_reach(geo, robot, t_s)
    w_req = wrenches[:, :dof]
    margin = model.eq54_margin_N              # None: Eq. 54 does not apply to this model
    if margin is not None and eq54_margin_N is not None:
        margin = eq54_margin_N
    names = robot.cable_names
    gain = smooth_gains(len(poses), t_s, smooth_tau_s, t_start_s)

    def infeasible(h, offset, lo, hi):
        def report(k: int, reason: str) -> None:
            # tangent bounds are exact only at their tangent point: confirm with the model's exact bounds
            lo_k, hi_k = exact_limits(model, _sample(geo, k), robot, margin)
            from scipy.optimize import linprog
            lp = linprog(np.zeros(h.shape[2]), A_eq=h[k], b_eq=w_req[k] - offset[k],
                         bounds=list(zip(lo_k[0], np.where(np.isfinite(hi_k[0]), hi_k[0], None))), method="highs")
            if lp.status == 0 and np.all(lo_k[0] <= hi_k[0]):
                raise _Retry(k, lo_k[0], hi_k[0])
            conflicts = conflicting_cables(h[k], w_req[k] - offset[k], lo_k[0], hi_k[0])
            which = ", ".join(f"{names[i]} {side} limit (short by {s:.3g} N)" for i, side, s in conflicts)
            raise InfeasiblePlanError(f"{_describe(robot, poses, t_s, k)}: {reason}"
                                      + (f"; conflicting cables: {which}" if which else ""),
                                      sample=k, t_s=None if t_s is None else float(t_s[k]),
                                      cables=[names[i] for i, _, _ in conflicts])
        return report

    tangent = first_order_tangent(geo, robot, elastic=model.elastic_start)
    lo_t, hi_t = tangent_limits(tangent, robot, margin)
    fixed_lo: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    faces = ref = None
    dist = None
    iterations = 0
    tx = None              # set by the first distribution; the polish that reads it starts after POLISH_AFTER
    newton_ok = True
    h, offset = structure_matrix(geo, tangent.slope, tangent.intercept_N, dof)

    def advance(tx):
        """The model's tangents at tx, the next structure (exact at tx: its residual is the exact one), limits."""
        tangent = evaluate_model(model, geo, robot, tx, t_s=t_s)
        h, offset = structure_matrix(geo, tangent.slope, tangent.intercept_N, dof)
        resid = np.abs(bmv(h, tx) + offset - w_req).max(axis=1)
        lo_t, hi_t = tangent_limits(tangent, robot, margin)
        limits_ok = np.all((tx >= lo_t - LIMIT_TOL_N) & (tx <= hi_t + LIMIT_TOL_N))
        return tangent, h, offset, resid, lo_t, hi_t, resid.max() <= WRENCH_TOL and limits_ok

    for it in range(max_iterations + 1):
        lo, hi = lo_t.copy(), hi_t.copy()
        for k, (lk, hk) in fixed_lo.items():
            lo[k], hi[k] = lk, hk
        # Two iterations place the objective on the tangent structure; the next ones only move each sample to the
        # nearest point of the updated structure (Newton on the exact balance: quadratic, no objective drift),
        # first with the active limits held (a closed-form step), else by a full projection.
        polish = iterations >= POLISH_AFTER
        if polish and newton_ok:
            tx_new = _newton_step(h, offset, w_req, tx, faces, lo, hi)
            out = ~np.all((tx_new >= lo - LIMIT_TOL_N) & (tx_new <= hi + LIMIT_TOL_N) & np.isfinite(tx_new), axis=1)
            newton_ok = out.sum() <= max(16, len(poses) // 8)
            if newton_ok and out.any():        # a limit became active: those samples get the full projection
                idx = np.flatnonzero(out)
                report = infeasible(h, offset, lo, hi)
                try:
                    sub = distribute(h[idx], offset[idx], w_req[idx], lo[idx], hi[idx], "nearest",
                                     on_infeasible=lambda k, why: report(int(idx[k]), why), target_N=tx[idx])
                except _Retry as retry:
                    _remember_exact_bounds(fixed_lo, retry, robot, poses, t_s)
                    continue
                tx_new[idx] = sub.tx_N
                faces = faces.copy()
                faces[idx] = sub.faces
            if newton_ok:
                iterations += 1
                tx = np.maximum(tx_new, 1e-9)
                tangent, h, offset, resid, lo_t, hi_t, done = advance(tx)
                if done:
                    break
                continue
        try:
            dist = distribute(h, offset, w_req, lo, hi, "nearest" if polish else objective, tx_start_N, faces, ref,
                              infeasible(h, offset, lo, hi), target_N=tx if polish else None, smooth_gain=gain)
        except _Retry as retry:
            _remember_exact_bounds(fixed_lo, retry, robot, poses, t_s)
            continue
        iterations += 1
        faces = dist.faces
        ref = dist.null_basis if dist.null_basis.shape[2] > 0 else None
        tx = np.maximum(dist.tx_N, 1e-9)
        tangent, h, offset, resid, lo_t, hi_t, done = advance(tx)
        if done:
            break
    else:
        k = int(np.argmax(resid))
        raise InfeasiblePlanError(f"{_describe(robot, poses, t_s, k)}: the {model.name} tension distribution did "
                                  f"not converge in {max_iterations} iterations (wrench residual "
                                  f"{resid[k]:.3g})", sample=k)
    tz, length = tangent.tz_N, tangent.length_m
    w = robot.weight_per_length_Npm[None, :]
    ea = robot.stiffness_N[None, :]
    span, dz = catenary.end_position(tx, tz, length, w, ea)
    closure = np.maximum(np.abs(span - geo.span_m), np.abs(dz - geo.dz_m)).max(axis=1)
    chord, t_anchor, extra = geo.chord_m, np.hypot(tx, tz + w * length), {}
    if tangent.pulley is not None:
        from .pulleys import pulley_outputs
        out = pulley_outputs(tangent, geo, robot)
        chord, t_anchor, closure = out.chord_m, out.tension_anchor_N, out.closure_m
        extra = {"wrap_rad": out.wrap_rad, "exit_m": out.exit_world_m}
    return StaticsResult(model=model.name, objective=objective, tx_N=tx, tz_N=tz, length_m=length,
                         chord_m=chord, tension_platform_N=np.hypot(tx, tz),
                         tension_anchor_N=t_anchor, tx_lo_N=lo_t, tx_hi_N=hi_t,
                         iterations=iterations, wrench_residual=resid, closure_m=closure, lam=dist.lam,
                         faces=faces, **extra)


def _newton_step(h: np.ndarray, offset: np.ndarray, w_req: np.ndarray, tx: np.ndarray, faces: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The nearest balanced t_x (N, n) to tx with the active limits of ``faces`` held: cables on a face move to
    that limit, the free ones by the least change, min |d_free| s.t. H (tx + d) + offset = w_req (one dof x dof
    solve per sample). On the tangent structure at tx this is a Newton step of the exact balance."""
    n_s, dof, n = h.shape
    rows = np.arange(n_s)
    delta = np.zeros_like(tx)
    free = np.ones(tx.shape, dtype=bool)
    for col in range(faces.shape[1]):
        f = faces[:, col]
        on = f >= 0
        i = np.where(on, f // 2, 0)
        bound = np.where(f % 2 == 1, hi[rows, i], lo[rows, i])
        delta[rows[on], i[on]] = bound[on] - tx[rows[on], i[on]]
        free[rows[on], i[on]] = False
    rhs = w_req - offset - bmv(h, tx + delta)
    hf = h * free[:, None, :]
    try:
        y = spd_solve(hf @ np.swapaxes(h, 1, 2), rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:          # singular: no Newton step (the caller's limit check rejects NaN)
        return np.full_like(tx, np.nan)
    return tx + delta + bmtv(hf, y)


class _Retry(Exception):
    def __init__(self, k: int, lo: np.ndarray, hi: np.ndarray) -> None:
        super().__init__(k)
        self.k, self.lo, self.hi = k, lo, hi


def _remember_exact_bounds(fixed: dict, retry: _Retry, robot: Robot, poses: np.ndarray,
                           t_s: np.ndarray | None) -> None:
    """Hold a sample's exact Tx bounds for the next solves; a sample that needs it twice is feasible only within
    round-off (InfeasiblePlanError)."""
    if len(fixed) > 50 or retry.k in fixed:
        raise InfeasiblePlanError(f"{_describe(robot, poses, t_s, retry.k)}: the tension limits are met only "
                                  f"within round-off", sample=retry.k) from None
    fixed[retry.k] = (retry.lo, retry.hi)


def _sample(geo, k: int):
    from dataclasses import fields, replace
    return replace(geo, **{f.name: getattr(geo, f.name)[k:k + 1] for f in fields(geo)})
