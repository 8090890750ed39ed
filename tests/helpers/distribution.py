"""Random tension-distribution cases and the independent SLSQP references the distribution tests compare against.

The SLSQP references must converge: each asserts ``success``. SLSQP's ``ftol`` bounds the change of the objective
absolutely, so the objective is scaled to order 1 (by its value at the start) and ftol = 1e-12 asks for what double
precision can give (with the raw objective, ~1e5 N^2, and ftol 1e-14 or 1e-15 about half of the solves stopped on
"Positive directional derivative for linesearch" or the iteration limit, after thousands of iterations);
converged, the references agree with the exact projections to ~1e-10 N.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

SLSQP_OPTIONS = {"ftol": 1e-12, "maxiter": 500}


def random_case(rng, n_s, dof, n, spread=1.0):
    """A feasible random case: wrench produced by tensions inside the limits."""
    h = rng.normal(size=(n_s, dof, n))
    off = rng.normal(size=(n_s, dof)) * 10
    lo = rng.uniform(5, 20, (n_s, n))
    hi = lo + rng.uniform(50, 300, (n_s, n))
    t_in = lo + (hi - lo) * rng.uniform(0.5 - 0.5 * spread, 0.5 + 0.5 * spread, (n_s, n))
    w = np.einsum("kdi,ki->kd", h, t_in) + off
    return h, off, w, lo, hi


def moving_case(n_s, dof, n, seed=3):
    """A structure, limits and wrench that all vary smoothly with the sample index."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n_s)[:, None, None]
    h = rng.normal(size=(1, dof, n)) + 0.3 * np.sin(2 * np.pi * s + rng.normal(size=(1, dof, n)))
    lo = 10 + 5 * np.cos(3 * s[..., 0] + rng.normal(size=(1, n)))
    hi = lo + 200
    t_in = lo + 60 + 40 * np.sin(5 * s[..., 0] + rng.normal(size=(1, n)))
    off = np.zeros((n_s, dof))
    w = np.einsum("kdi,ki->kd", h, t_in)
    return h, off, w, lo, hi


def check_balance_and_limits(h, off, w, lo, hi, tx):
    np.testing.assert_allclose(np.einsum("kdi,ki->kd", h, tx) + off, w, atol=1e-8 * (1 + np.abs(w).max()))
    assert np.all(tx >= lo - 1e-6) and np.all(tx <= hi + 1e-6)


def slsqp_nearest(h, off, w, lo, hi, target, start=None):
    """The balanced t within [lo, hi] nearest to target (min |t - target|^2 s.t. H t + off = w), by SLSQP; one
    sample (h (dof, n)). Asserts convergence."""
    x0 = np.clip(target if start is None else start, lo, hi)
    scale = 1.0 + ((x0 - target) ** 2).sum()         # f of order 1: ftol is an absolute bound on f
    res = minimize(lambda t: 0.5 * ((t - target) ** 2).sum() / scale, x0, jac=lambda t: (t - target) / scale,
                   bounds=list(zip(lo, hi)), method="SLSQP",
                   constraints=[{"type": "eq", "fun": lambda t: h @ t + off - w, "jac": lambda t: h}],
                   options=SLSQP_OPTIONS)
    assert res.success, res.message
    return res.x


def slsqp_project(c, d, q, start):
    """The point of {x: C x <= d} nearest to q, by SLSQP from start (one sample). Asserts convergence."""
    scale = 1.0 + ((start - q) ** 2).sum()
    res = minimize(lambda x: 0.5 * ((x - q) ** 2).sum() / scale, start, jac=lambda x: (x - q) / scale,
                   method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda x: d - c @ x, "jac": lambda x: -c}],
                   options=SLSQP_OPTIONS)
    assert res.success, res.message
    return res.x
