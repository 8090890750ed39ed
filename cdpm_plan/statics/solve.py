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
from ..errors import InfeasiblePlanError
from .distribution import Distribution, conflicting_cables, distribute
from .nullspace import bmtv, bmv, spd_solve
from .objectives import DEFAULT_DT_S, SMOOTH_TAU_S, Nearest, Objective, Smooth, resolve
from .geometry import cable_geometry
from .structure import (Tangent, evaluate_model, exact_limits, first_order_tangent, model_for, structure_matrix,
                        tangent_limits)

WRENCH_TOL = 1e-7        # N and N m: the exact equilibrium (issue goal 1e-6)
LIMIT_TOL_N = 1e-6       # tension limits, N
POLISH_AFTER = 2         # objective iterations before the nearest-point polish

__all__ = ["Continuation", "DEFAULT_DT_S", "SMOOTH_TAU_S", "StaticsResult", "smooth_gains",
           "solve_statics"]


def smooth_gains(n_samples: int, t_s: np.ndarray | None, tau_s: float, t_start_s: float | None = None
                 ) -> np.ndarray:
    """Per-sample pull a_k = 1 - exp(-dt_k / tau) (n_samples,) of the smooth tracker (``Smooth.gains``)."""
    return Smooth(tau_s=tau_s).gains(n_samples, t_s, t_start_s)


@dataclass(frozen=True)
class Continuation:
    """Where a series of solves stands after a chunk, for the next chunk to start from (the robot stays
    immutable; this is the per-call state between calls).

    tx_N (n,) horizontal forces at the last sample (None: start from the objective's own start); t_s its time
    (s; None: the first interval of the next chunk's times); sample: samples before the next chunk (for messages).
    """

    tx_N: np.ndarray | None = None
    t_s: float | None = None
    sample: int = 0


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
    continuation               where the series stands after the last sample (pass it to the next chunk)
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
    continuation: Continuation | None = None


def solve_statics(robot: Robot, poses: np.ndarray, wrenches: np.ndarray, model_name: str = "exact",
                  objective: str | Objective = "smooth", t_s: np.ndarray | None = None,
                  tx_start_N: np.ndarray | None = None, max_iterations: int = 8, eq54_margin_N: float | None = None,
                  smooth_tau_s: float | None = None, t_start_s: float | None = None, *,
                  continuation: Continuation | None = None) -> StaticsResult:
    """Feasible, balanced tensions and unstrained lengths for every pose.

    poses (N, 6) [x, y, z, alpha, beta, gamma] (m, rad); wrenches (N, 6) the required wrench about P (N, N m,
    ``wrench.required_wrench``); t_s (N,) sample times (s) for messages and the smoother's rate. ``objective``: a
    registered name (``registry.OBJECTIVES``) or an ``Objective``; smooth_tau_s binds the smoother's time constant
    (default: the objective's own, 0.5 s for ``smooth``; inf is the paper's Eq. 55). model_name: a registered
    cable model (or a model object), taken for the robot (``for_robot``). Eq. 54 (Tx >= -b/|a| + margin) applies to
    the models that declare it (``paper``): margin = eq54_margin_N, default the model's ``eq54_margin_N``.
    ``continuation``: the previous chunk's
    ``StaticsResult.continuation`` (its last solution, time and sample count); tx_start_N (n,) and t_start_s (s)
    give the same as separate values.
    Raises InfeasiblePlanError for the first infeasible sample, with ``where`` fields sample, t_s, pose, cables.
    """
    model = model_for(robot, model_name)
    obj = resolve(objective, smooth_tau_s)
    poses = np.atleast_2d(np.asarray(poses, float))
    wrenches = np.atleast_2d(np.asarray(wrenches, float))
    if continuation is None:
        continuation = Continuation(tx_N=tx_start_N, t_s=t_start_s)
    margin = model.eq54_margin_N              # None: Eq. 54 does not apply to this model
    if margin is not None and eq54_margin_N is not None:
        margin = eq54_margin_N
    work = _Work(robot, model, poses, wrenches[:, :robot.dof], t_s, margin, continuation.sample)
    gain = obj.gains(len(poses), t_s, continuation.t_s)
    it = work.start(elastic=model.elastic_start)
    for _ in range(max_iterations + 1):
        lo, hi = work.limits(it)
        # Two iterations place the objective on the tangent structure; the next ones only move each sample to the
        # nearest point of the updated structure (Newton on the exact balance: quadratic, no objective drift),
        # first with the active limits held (a closed-form step), else by a full projection.
        polish = it.iterations >= POLISH_AFTER
        if polish and it.newton_ok:
            stepped = work.newton(it, lo, hi)
            if stepped is None:                          # held a sample's exact bounds: solve again
                continue
            if stepped:
                if it.done:
                    break
                continue
        target = Nearest(it.tx) if polish else obj
        if work.solve(it, lo, hi, target, continuation.tx_N, gain) and it.done:
            break
    else:
        k = int(np.argmax(it.resid))
        raise InfeasiblePlanError(f"{work.describe(k)}: the {model.name} tension distribution did not converge in "
                                  f"{max_iterations} iterations (wrench residual {it.resid[k]:.3g})", **work.where(k))
    return work.result(it, model.name, obj.name)


@dataclass
class _Iterate:
    """The tangent-line iteration's state: the structure at the current t_x and what the next solve starts from."""

    tangent: Tangent
    h: np.ndarray
    offset: np.ndarray
    lo_t: np.ndarray
    hi_t: np.ndarray
    resid: np.ndarray
    done: bool = False
    tx: np.ndarray | None = None           # set by the first distribution; the polish reads it after POLISH_AFTER
    faces: np.ndarray | None = None
    ref: np.ndarray | None = None
    dist: Distribution | None = None
    iterations: int = 0
    newton_ok: bool = True


class _Work:
    """solve_statics' per-call workspace: the poses, their geometry and the exact bounds held for retries (the
    robot and the cable model stay immutable)."""

    def __init__(self, robot: Robot, model, poses: np.ndarray, w_req: np.ndarray, t_s: np.ndarray | None,
                 margin: float | None, sample_offset: int) -> None:
        self.robot, self.model, self.poses, self.w_req, self.t_s = robot, model, poses, w_req, t_s
        self.margin, self.sample_offset = margin, sample_offset
        self.geo = cable_geometry(robot, poses)
        if robot.has_pulleys:
            from .pulleys import check_reach
            check_reach(self.geo, robot, t_s, sample_offset)
        self.fixed: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ messages
    def describe(self, k: int) -> str:
        g = self.sample_offset + k
        when = f"t = {self.t_s[k]:.6g} s (sample {g})" if self.t_s is not None else f"sample {g}"
        pose = ", ".join(f"{v:.4g}" for v in self.poses[k])
        return f"{when}, pose [{pose}]"

    def where(self, k: int, cables: list[str] | None = None) -> dict:
        out = {"sample": self.sample_offset + k, "t_s": None if self.t_s is None else float(self.t_s[k]),
               "pose": [float(v) for v in self.poses[k]]}
        if cables is not None:
            out["cables"] = cables
        return out

    # ------------------------------------------------------------------ structure
    def start(self, elastic: bool) -> _Iterate:
        """The first structure: the first-order tangents (elastic for the exact catenary), no model call."""
        tangent = first_order_tangent(self.geo, self.robot, elastic=elastic)
        lo_t, hi_t = tangent_limits(tangent, self.robot, self.margin)
        h, offset = structure_matrix(self.geo, tangent.slope, tangent.intercept_N, self.robot.dof)
        return _Iterate(tangent, h, offset, lo_t, hi_t, resid=np.full(len(self.poses), np.inf))

    def limits(self, it: _Iterate) -> tuple[np.ndarray, np.ndarray]:
        """The tangent limits, with the exact bounds held at retried samples."""
        lo, hi = it.lo_t.copy(), it.hi_t.copy()
        for k, (lk, hk) in self.fixed.items():
            lo[k], hi[k] = lk, hk
        return lo, hi

    def advance(self, it: _Iterate, tx: np.ndarray) -> None:
        """The model's tangents at tx, the next structure (exact at tx: its residual is the exact one), limits."""
        it.iterations += 1
        it.tx = np.maximum(tx, 1e-9)
        it.tangent = evaluate_model(self.model, self.geo, self.robot, it.tx, t_s=self.t_s)
        it.h, it.offset = structure_matrix(self.geo, it.tangent.slope, it.tangent.intercept_N, self.robot.dof)
        it.resid = np.abs(bmv(it.h, it.tx) + it.offset - self.w_req).max(axis=1)
        it.lo_t, it.hi_t = tangent_limits(it.tangent, self.robot, self.margin)
        limits_ok = np.all((it.tx >= it.lo_t - LIMIT_TOL_N) & (it.tx <= it.hi_t + LIMIT_TOL_N))
        it.done = bool(it.resid.max() <= WRENCH_TOL and limits_ok)

    # ------------------------------------------------------------------ steps
    def solve(self, it: _Iterate, lo: np.ndarray, hi: np.ndarray, objective: Objective,
              tx_start_N: np.ndarray | None, gain: np.ndarray) -> bool:
        """One distribution on the current structure; False if a failed sample was re-checked (solve again)."""
        dist = distribute(it.h, it.offset, self.w_req, lo, hi, objective, tx_start_N, it.faces, it.ref,
                          smooth_gain=gain, raise_infeasible=False)
        if not self.accept(it, dist, lo, hi):
            return False
        it.faces = dist.faces
        it.ref = dist.null_basis if dist.null_basis.shape[2] > 0 else None
        it.dist = dist
        self.advance(it, dist.tx_N)
        return True

    def newton(self, it: _Iterate, lo: np.ndarray, hi: np.ndarray) -> bool | None:
        """The Newton polish with the active limits held; samples where a free cable crosses a limit get the full
        projection. True: stepped; False: too many crossings (the caller projects everything); None: retry."""
        tx_new = _newton_step(it.h, it.offset, self.w_req, it.tx, it.faces, lo, hi)
        out = ~np.all((tx_new >= lo - LIMIT_TOL_N) & (tx_new <= hi + LIMIT_TOL_N) & np.isfinite(tx_new), axis=1)
        it.newton_ok = out.sum() <= max(16, len(self.poses) // 8)
        if not it.newton_ok:
            return False
        if out.any():        # a limit became active: those samples get the full projection
            idx = np.flatnonzero(out)
            sub = distribute(it.h[idx], it.offset[idx], self.w_req[idx], lo[idx], hi[idx], Nearest(it.tx[idx]),
                             raise_infeasible=False)
            if not self.accept(it, sub, lo, hi, idx):
                return None
            tx_new[idx] = sub.tx_N
            it.faces = it.faces.copy()
            it.faces[idx] = sub.faces
        self.advance(it, tx_new)
        return True

    # ------------------------------------------------------------------ failures
    def accept(self, it: _Iterate, dist: Distribution, lo: np.ndarray, hi: np.ndarray,
               idx: np.ndarray | None = None) -> bool:
        """True if every sample of dist (samples idx of the path) is feasible. Otherwise the first failed sample is
        re-checked with the model's exact bounds (tangent bounds are exact only at their tangent point): feasible
        with them, they are held for the next solves (False); infeasible, InfeasiblePlanError."""
        k = dist.first_failure()
        if k is None:
            return True
        reason = dist.reason(k)
        k = k if idx is None else int(idx[k])
        from scipy.optimize import linprog

        lo_k, hi_k = exact_limits(self.model, _sample(self.geo, k), self.robot, self.margin)
        rhs = self.w_req[k] - it.offset[k]
        lp = linprog(np.zeros(it.h.shape[2]), A_eq=it.h[k], b_eq=rhs,
                     bounds=list(zip(lo_k[0], np.where(np.isfinite(hi_k[0]), hi_k[0], None))), method="highs")
        if lp.status == 0 and np.all(lo_k[0] <= hi_k[0]):
            self.hold_exact_bounds(k, lo_k[0], hi_k[0])
            return False
        names = self.robot.cable_names
        conflicts = conflicting_cables(it.h[k], rhs, lo_k[0], hi_k[0])
        which = ", ".join(f"{names[i]} {side} limit (short by {s:.3g} N)" for i, side, s in conflicts)
        raise InfeasiblePlanError(f"{self.describe(k)}: {reason}" + (f"; conflicting cables: {which}" if which else ""),
                                  **self.where(k, [names[i] for i, _, _ in conflicts]))

    def hold_exact_bounds(self, k: int, lo: np.ndarray, hi: np.ndarray) -> None:
        """Hold a sample's exact Tx bounds for the next solves; a sample that needs it twice is feasible only
        within round-off (InfeasiblePlanError)."""
        if len(self.fixed) > 50 or k in self.fixed:
            raise InfeasiblePlanError(f"{self.describe(k)}: the tension limits are met only within round-off",
                                      **self.where(k))
        self.fixed[k] = (lo, hi)

    # ------------------------------------------------------------------ result
    def result(self, it: _Iterate, model_name: str, objective_name: str) -> StaticsResult:
        from ..cable import catenary

        tx, tz, length = it.tx, it.tangent.tz_N, it.tangent.length_m
        w = self.robot.weight_per_length_Npm[None, :]
        ea = self.robot.stiffness_N[None, :]
        span, dz = catenary.end_position(tx, tz, length, w, ea)
        closure = np.maximum(np.abs(span - self.geo.span_m), np.abs(dz - self.geo.dz_m)).max(axis=1)
        chord, t_anchor, extra = self.geo.chord_m, np.hypot(tx, tz + w * length), {}
        if it.tangent.pulley is not None:
            from .pulleys import pulley_outputs
            out = pulley_outputs(it.tangent, self.geo, self.robot)
            chord, t_anchor, closure = out.chord_m, out.tension_anchor_N, out.closure_m
            extra = {"wrap_rad": out.wrap_rad, "exit_m": out.exit_world_m}
        n_s = len(self.poses)
        cont = Continuation(tx_N=tx[-1].copy() if n_s else None,
                            t_s=float(self.t_s[-1]) if self.t_s is not None and n_s else None,
                            sample=self.sample_offset + n_s)
        return StaticsResult(model=model_name, objective=objective_name, tx_N=tx, tz_N=tz, length_m=length,
                             chord_m=chord, tension_platform_N=np.hypot(tx, tz), tension_anchor_N=t_anchor,
                             tx_lo_N=it.lo_t, tx_hi_N=it.hi_t, iterations=it.iterations, wrench_residual=it.resid,
                             closure_m=closure, lam=it.dist.lam, faces=it.faces, continuation=cont, **extra)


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


def _sample(geo, k: int):
    from dataclasses import fields, replace
    return replace(geo, **{f.name: getattr(geo, f.name)[k:k + 1] for f in fields(geo)})
