"""Tension distribution: feasible horizontal cable forces t_x for a required wrench (the paper's Eq. 52-55).

The model-agnostic core. Per sample the cables' wrench is affine in t_x (``structure.py``):

    H t_x + offset = w,        t_lo <= t_x <= t_hi                      (Eq. 49 with the limits of Eq. 54)

``distribute`` writes it in null-space coordinates, t_x = t0 + N lam (Eq. 53, ``nullspace.py``), the limits as
C lam <= d, and hands the problem to two strategies:

* the **objective** (``objectives.py``, registered in ``registry.OBJECTIVES``) says which feasible point: a target
  to project (``min-norm``), the smoother's recurrence (``smooth``), the set's centre (``centroid``);
* the **feasible-set solver** for the redundancy r = n - dof (``feasible.py``) says how: r = 0 a unique solve, r = 1
  an interval, r = 2 the exact polygon (``polygon.py``, ``projection.py``; the smoother as a prefix scan,
  ``smoother.py``), r > 2 scipy.

Every sample gets a ``Status`` instead of an exception: a singular structure, limits that cannot both hold, an
empty feasible set, or (for the sequential smoother) not reached after an earlier failure. ``distribute`` raises
``InfeasiblePlanError`` for the first failed sample unless ``raise_infeasible=False``; ``solve_statics`` reads the
statuses itself (it re-checks a failure with the model's exact bounds first).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..errors import InfeasiblePlanError
from .feasible import solver_for
from .nullspace import TOL_N, Problem, bmtv, bmv, constraints, particular_and_null, spd_solve
from .objectives import Nearest, Objective, Run, check_gain, resolve
from .projection import (Polygon, _feasible_polygon_enumerate, _project_enumerate, feasible_polygon,
                         polygon_centroid, project)
from .smoother import _verify, smooth_chain

__all__ = ["Distribution", "Polygon", "Status", "bmtv", "bmv", "conflicting_cables", "constraints", "distribute",
           "feasible_polygon", "particular_and_null", "polygon_centroid", "project", "raise_for_status",
           "smooth_chain", "spd_solve", "_feasible_polygon_enumerate", "_project_enumerate", "_verify"]


class Status(enum.IntEnum):
    """What happened at a sample."""

    OK = 0
    SINGULAR = 1          # the structure matrix is rank-deficient
    LIMITS_CROSSED = 2    # some cable's Tx interval is empty
    EMPTY = 3             # the feasible set is empty
    NOT_REACHED = 4       # a sequential objective stopped at an earlier failed sample


_REASONS = {
    Status.SINGULAR: "the structure matrix is singular (the cables cannot balance the wrench)",
    Status.LIMITS_CROSSED: "a cable's tension limits at its two ends cannot both hold",
    Status.EMPTY: "the feasible tension set is empty",
    Status.NOT_REACHED: "not solved: the series stopped at an earlier infeasible sample",
}


@dataclass(frozen=True)
class Distribution:
    """Chosen horizontal forces, the affine parametrization they come from and a status per sample.

    tx_N         (N, n)     horizontal cable forces t_x (N); meaningful where status is OK
    lam          (N, r)     null-space coordinates of t_x
    tx0_N        (N, n)     minimum-norm solution t0 of H t_x = w - offset
    null_basis   (N, n, r)  orthonormal null-space basis N
    faces        (N, 2)     ids of the active limits (2i lower, 2i + 1 upper of cable i), -1 when fewer
    status       (N,)       ``Status`` codes (int8)
    """

    tx_N: np.ndarray
    lam: np.ndarray
    tx0_N: np.ndarray
    null_basis: np.ndarray
    faces: np.ndarray
    status: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(N,) True where a feasible distribution was found."""
        return self.status == Status.OK

    def first_failure(self) -> int | None:
        """The first sample whose status is not OK, or None."""
        bad = np.flatnonzero(self.status != Status.OK)
        return int(bad[0]) if bad.size else None

    def reason(self, k: int) -> str:
        """Why sample k failed, in words."""
        if self.status[k] == Status.EMPTY and self.null_basis.shape[2] == 0:
            return "the unique tension solution violates the limits"
        return _REASONS[Status(int(self.status[k]))]


def conflicting_cables(h: np.ndarray, rhs: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                       ) -> list[tuple[int, str, float]]:
    """For one infeasible sample: the cables whose limits must be relaxed the least in total (HiGHS LP).

    Returns [(cable index, 'lower'|'upper', shortfall in N)], from min sum(s) s.t. H t = rhs,
    t_lo - s <= t <= t_hi + s, s >= 0.
    """
    from scipy.optimize import linprog

    dof, n = h.shape
    out = [(i, "lower/upper", float(tx_lo[i] - tx_hi[i])) for i in range(n) if tx_lo[i] > tx_hi[i]]
    if out:
        return out
    # variables [t (n), s (n)]
    a_ub = np.block([[-np.eye(n), -np.eye(n)], [np.eye(n), -np.eye(n)]])
    b_ub = np.r_[-tx_lo, tx_hi]
    lp = linprog(np.r_[np.zeros(n), np.ones(n)], A_ub=a_ub, b_ub=b_ub, A_eq=np.hstack([h, np.zeros((dof, n))]),
                 b_eq=rhs, bounds=[(None, None)] * n + [(0, None)] * n, method="highs")
    if lp.status != 0:
        return []
    t, s = lp.x[:n], lp.x[n:]
    return [(i, "lower" if t[i] < tx_lo[i] else "upper", float(s[i])) for i in range(n) if s[i] > 1e-6]




def raise_for_status(dist: Distribution, h: np.ndarray, rhs: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                     ) -> None:
    """InfeasiblePlanError for the first failed sample of dist (naming the conflicting cables by index), if any."""
    k = dist.first_failure()
    if k is None:
        return
    conflicts = conflicting_cables(h[k], rhs[k], tx_lo[k], tx_hi[k])
    which = ", ".join(f"cable {i} {side} limit (short by {s:.3g} N)" for i, side, s in conflicts)
    raise InfeasiblePlanError(f"sample {k}: {dist.reason(k)}" + (f"; conflicting: {which}" if which else ""),
                              sample=k, cables=[i for i, _, _ in conflicts])


def distribute(h: np.ndarray, offset: np.ndarray, wrench: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray,
               objective: str | Objective = "smooth", tx_start_N: np.ndarray | None = None,
               faces_guess: np.ndarray | None = None, ref_basis: np.ndarray | None = None, *,
               target_N: np.ndarray | None = None, smooth_gain: np.ndarray | float = 0.0,
               raise_infeasible: bool = True) -> Distribution:
    """Feasible t_x (N, n) with H t_x + offset = wrench and tx_lo <= t_x <= tx_hi, chosen by ``objective``.

    h (N, dof, n), offset and wrench (N, dof), tx_lo and tx_hi (N, n) in N. ``objective``: a registered name or an
    ``Objective``; the name ``nearest`` with target_N (N, n) takes the feasible point nearest to target_N.
    ``tx_start_N`` (n,) is the solution before the first sample (smooth); ``faces_guess`` (N, 2) a previous call's
    faces (speeds the smoother up); ``ref_basis`` (N, n, r) a previous call's null bases (continuity).
    ``smooth_gain`` (N,) or scalar in [0, 1]: the smoother's pull a_k toward the min-norm reference,
    t_k = Proj_k(t_{k-1} + a_k (t_ref,k - t_{k-1})); 0 is the paper's pure Eq. 55 (``Smooth.gains`` gives a_k
    from its time constant and the sample times).
    Returns the distribution with a status per sample; unless raise_infeasible is False, the first failed sample
    raises InfeasiblePlanError naming it and the conflicting cables.
    """
    obj = Nearest(target_N) if objective == "nearest" and target_N is not None else resolve(objective)
    rhs = wrench - offset
    tx0, basis, ok = particular_and_null(h, rhs, ref_basis)
    status = np.where(ok, Status.OK, Status.SINGULAR).astype(np.int8)
    status[ok & np.any(tx_lo > tx_hi + TOL_N, axis=1)] = Status.LIMITS_CROSSED
    problem = Problem(tx0, basis, *constraints(tx0, basis, tx_lo, tx_hi))
    run = Run(gain=check_gain(smooth_gain, h.shape[0]), start_N=tx_start_N, faces_guess=faces_guess)
    lam, faces = _choose(obj, problem, run, status)
    dist = Distribution(tx_N=problem.tx_of(lam), lam=lam, tx0_N=tx0, null_basis=basis, faces=faces, status=status)
    if raise_infeasible:
        raise_for_status(dist, h, rhs, tx_lo, tx_hi)
    return dist


def _choose(obj: Objective, problem: Problem, run: Run, status: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run the objective on the samples whose structure is sound; writes EMPTY and NOT_REACHED into status."""
    n_s, r = problem.n_samples, problem.r
    solver = solver_for(r)
    valid = np.flatnonzero(status == Status.OK)
    if obj.sequential and valid.size < n_s:
        valid = np.arange(int(np.argmax(status != Status.OK)))        # the prefix before the first failure
    lam = np.zeros((n_s, r))
    faces = np.full((n_s, 2), -1)
    if valid.size == n_s:
        lam, faces, feas = obj.choose(problem, solver, run)
    elif valid.size:
        guess = None if run.faces_guess is None else run.faces_guess[valid]
        sub = Run(gain=run.gain[valid], start_N=run.start_N, faces_guess=guess)
        lam[valid], faces[valid], feas_v = obj.choose(problem.take(valid), solver, sub)
        feas = np.zeros(n_s, dtype=bool)
        feas[valid] = feas_v
    else:
        feas = np.zeros(n_s, dtype=bool)
    status[(status == Status.OK) & ~feas] = Status.EMPTY
    if obj.sequential:
        bad = np.flatnonzero(status != Status.OK)
        if bad.size:
            rest = status[bad[0] + 1:]
            rest[rest == Status.OK] = Status.NOT_REACHED
            lam[bad[0]:] = 0.0
    return lam, faces
