"""Tension objectives: which feasible distribution to choose, as strategy objects in ``registry.OBJECTIVES``.

An objective says *what* to ask of the feasible set in null-space coordinates (``nullspace.Problem``): a target to
project (``min-norm``), the smoother's recurrence (``smooth``), or the set's centre (``centroid``); the
feasible-set solver for the redundancy r says *how* (``feasible.py``). Objectives are immutable; what one call adds
(the smoother's per-sample gains, the solution before the first sample, a previous call's faces) is a ``Run``.

This module imports numpy only (the CLI's choices read the registry).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InputError
from ..registry import OBJECTIVES
from .nullspace import Problem, bmtv

if TYPE_CHECKING:
    from .feasible import FeasibleSetSolver

SMOOTH_TAU_S = 0.5       # default time constant of the smooth objective's pull toward the min-norm reference
DEFAULT_DT_S = 0.01      # sample period assumed without t_s (the paper's 100 Hz)

Choice = tuple[np.ndarray, np.ndarray, np.ndarray]     # lam (N, r), faces (N, 2), status-ready feasibility (N,)


@dataclass(frozen=True)
class Run:
    """One call's data for an objective (the objective itself stays immutable).

    gain (N,) the smoother's pull a_k in [0, 1]; start_N (n,) the solution before the first sample, or None;
    faces_guess (N, 2) a previous call's active faces (speeds the smoother up), or None."""

    gain: np.ndarray
    start_N: np.ndarray | None = None
    faces_guess: np.ndarray | None = None


class Objective:
    """A tension objective. ``choose`` returns (lam, faces, feasible) with feasible (N,) False where the set was
    found empty; a ``sequential`` objective stops at its first empty sample (the samples after it are not
    reached)."""

    name = ""
    summary = ""
    sequential = False

    def choose(self, p: Problem, solver: "FeasibleSetSolver", run: Run) -> Choice:
        raise NotImplementedError

    def with_options(self, smooth_tau_s: float | None = None) -> "Objective":
        """This objective with the planner's options bound (those it does not use are ignored)."""
        return self

    def gains(self, n_samples: int, t_s: np.ndarray | None, t_start_s: float | None = None) -> np.ndarray:
        """The per-sample pull of a smoother (zeros for objectives without one)."""
        return np.zeros(n_samples)


def check_tau(tau_s: float) -> float:
    """The one check of the smoother's time constant (s): positive; inf is the paper's pure Eq. 55."""
    try:
        tau = float(tau_s)
    except (TypeError, ValueError):
        raise InputError(f"smooth_tau_s {tau_s!r} must be a number of seconds", key="smooth_tau_s") from None
    if not tau > 0:                                   # also rejects NaN
        raise InputError(f"smooth_tau_s {tau_s!r} must be positive (inf: the paper's pure Eq. 55)",
                         key="smooth_tau_s")
    return tau


def check_gain(gain: np.ndarray | float, n_s: int) -> np.ndarray:
    """The smoother's pull a_k (n_s,) from a scalar or an array; each in [0, 1]."""
    g = np.broadcast_to(np.asarray(gain, float), (n_s,))
    bad = ~((g >= 0.0) & (g <= 1.0))
    if bad.any():
        raise InputError(f"smooth gain must lie in [0, 1], got {g[bad][0]:.6g}", key="smooth_gain")
    return g


@dataclass(frozen=True)
class Smooth(Objective):
    """Rate-bounded tracker of the min-norm distribution: t_k = Proj_k(t_{k-1} + a_k (t_ref,k - t_{k-1})),
    a_k = 1 - exp(-dt_k / tau_s); tau_s = inf (a = 0) is the paper's Eq. 55. Starts from the min-norm solution, or
    from the run's start_N."""

    tau_s: float = SMOOTH_TAU_S
    name = "smooth"
    summary = "rate-bounded tracker of the min-norm tensions (tau = inf: the paper's Eq. 55)"
    sequential = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau_s", check_tau(self.tau_s))

    def with_options(self, smooth_tau_s: float | None = None) -> "Smooth":
        return self if smooth_tau_s is None else Smooth(tau_s=smooth_tau_s)

    def gains(self, n_samples: int, t_s: np.ndarray | None, t_start_s: float | None = None) -> np.ndarray:
        """a_k = 1 - exp(-dt_k / tau) (n_samples,); dt_k = t_k - t_{k-1}; the first sample's dt is t_0 - t_start_s
        when given, else the first interval (uniform sampling across chunks); DEFAULT_DT_S without t_s (or for a
        single sample without t_start_s)."""
        if math.isinf(self.tau_s):
            return np.zeros(n_samples)
        if t_s is None:
            return np.full(n_samples, -np.expm1(-DEFAULT_DT_S / self.tau_s))
        return -np.expm1(-_intervals(n_samples, t_s, t_start_s) / self.tau_s)

    def choose(self, p: Problem, solver: "FeasibleSetSolver", run: Run) -> Choice:
        n_s, r = p.n_samples, p.r
        gain = check_gain(run.gain, n_s)
        feas = np.ones(n_s, dtype=bool)
        lam_ref = None
        if run.start_N is None or np.any(gain > 0):
            lam_ref, _, feas = solver.project(p, np.zeros((n_s, r)))       # the min-norm reference
        g_mat = np.zeros((n_s, r, r))
        g_vec = np.zeros((n_s, r))
        g_mat[1:] = np.swapaxes(p.basis[1:], 1, 2) @ p.basis[:-1]
        g_vec[1:] = bmtv(p.basis[1:], p.tx0_N[:-1] - p.tx0_N[1:])
        if run.start_N is None:
            q0 = lam_ref[0]
        else:
            q0 = p.basis[0].T @ (np.asarray(run.start_N, float) - p.tx0_N[0])
            if lam_ref is not None:
                q0 = (1.0 - gain[0]) * q0 + gain[0] * lam_ref[0]
        if lam_ref is not None:
            # the tracker: q_k = (1 - a_k) (G_k lam_{k-1} + g_k) + a_k lam_ref,k, still affine in lam_{k-1}
            keep = 1.0 - gain[1:]
            g_mat[1:] *= keep[:, None, None]
            g_vec[1:] = keep[:, None] * g_vec[1:] + gain[1:, None] * lam_ref[1:]
        lam, faces, stop = solver.chain(p, g_mat, g_vec, q0, run.faces_guess)
        if stop < n_s:                        # the series stops there (``distribute``: not reached after it)
            feas = feas.copy()
            feas[stop] = False
        return lam, faces, feas


def _intervals(n_samples: int, t_s: np.ndarray, t_start_s: float | None) -> np.ndarray:
    """dt_k (n_samples,) of the sample times; InputError where they decrease."""
    t = np.asarray(t_s, float)
    if t.shape != (n_samples,):
        raise InputError(f"t_s has shape {t.shape}, expected ({n_samples},): one time per pose", key="t_s")
    dt = np.full(n_samples, DEFAULT_DT_S)
    dt[1:] = np.diff(t)
    if t_start_s is not None and n_samples:
        dt[0] = t[0] - float(t_start_s)
    elif n_samples > 1:
        dt[0] = dt[1]
    good = np.isfinite(dt) & (dt >= 0)
    if not good.all():
        k = int(np.argmin(good))
        raise InputError(f"t_s must be non-decreasing: sample {k} has t = {t[k]:.6g} s"
                         + (f" (t_start_s = {t_start_s:.6g} s)" if k == 0 and t_start_s is not None else ""),
                         sample=k, t_s=float(t[k]))
    return dt


class MinNorm(Objective):
    """The least-norm feasible t_x: the projection of the minimum-norm solution (lam = 0) onto the feasible set."""

    name = "min-norm"
    summary = "least-norm feasible tensions (the minimum-norm solution projected onto the limits)"

    def choose(self, p: Problem, solver: "FeasibleSetSolver", run: Run) -> Choice:
        return solver.project(p, np.zeros((p.n_samples, p.r)))


class Centroid(Objective):
    """The centre of the feasible set: the polygon's area centroid (r = 2), the interval's midpoint (r = 1), the
    Chebyshev centre (r > 2)."""

    name = "centroid"
    summary = "centre of the feasible set (area centroid, interval midpoint or Chebyshev centre)"

    def choose(self, p: Problem, solver: "FeasibleSetSolver", run: Run) -> Choice:
        lam, feas = solver.centre(p)
        return lam, np.full((p.n_samples, 2), -1), feas


@dataclass(frozen=True)
class Nearest(Objective):
    """The feasible t_x nearest to target_N (N, n) at every sample (the solver's polish; not registered)."""

    target_N: np.ndarray
    name = "nearest"

    def choose(self, p: Problem, solver: "FeasibleSetSolver", run: Run) -> Choice:
        return solver.project(p, p.lam_of(np.asarray(self.target_N, float)))


def resolve(objective: "str | Objective", smooth_tau_s: float | None = None) -> Objective:
    """The objective called ``objective`` (registry look-up: InputError with key ``objective`` if unknown), or
    the object itself, with smooth_tau_s bound (checked whichever objective is chosen)."""
    obj = OBJECTIVES.get(objective) if isinstance(objective, str) else objective
    if smooth_tau_s is None:
        return obj
    return obj.with_options(smooth_tau_s=check_tau(smooth_tau_s))


OBJECTIVES.register(Smooth())
OBJECTIVES.register(MinNorm())
OBJECTIVES.register(Centroid())
