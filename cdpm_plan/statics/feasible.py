"""Feasible-set solvers: the three operations an objective asks of the set {lam: C lam <= d}, one solver per
redundancy r (toppra's split of its algorithm from its solver wrappers).

* ``project(problem, q)``: the feasible point nearest to q (N, r), with the active faces;
* ``centre(problem)``: a central point (the polygon's area centroid, the interval's midpoint, the Chebyshev centre);
* ``chain(problem, g_mat, g_vec, q0, faces_guess)``: the recurrence lam_k = proj_k(G_k lam_{k-1} + g_k) from
  q_0 = q0 (the smoother), stopping at the first empty set.

Every operation returns a feasibility flag per sample instead of raising: ``distribute`` turns it into a status.

| r | solver | how |
|---|---|---|
| 0 | ``Unique`` | t_x = t0, feasible or not |
| 1 | ``Interval`` | closed form: the interval of each sample |
| 2 | ``Polygon2`` | the exact polygon, edge by edge (``polygon.py``, ``projection.py``); the smoother as a prefix scan |
| > 2 | ``Scipy`` | one sample at a time: HiGHS ``linprog`` (feasibility, Chebyshev centre), SLSQP (projections) |
"""
from __future__ import annotations

import numpy as np

from .nullspace import TOL_N, Problem, bmv
from .projection import enumerated_centroids, feasible_edges, project
from .polygon import edges_centroid
from .smoother import smooth_chain

Projection = tuple[np.ndarray, np.ndarray, np.ndarray]      # lam (N, r), faces (N, 2), feasible (N,)


def _no_faces(n_s: int) -> np.ndarray:
    return np.full((n_s, 2), -1)


class FeasibleSetSolver:
    """The interface (and the ``chain`` shared by the closed-form solvers, r = 1 and 2)."""

    name = "?"

    def project(self, p: Problem, q: np.ndarray) -> Projection:
        """Nearest feasible lam (N, r) to q (N, r) (q itself where feasible), its active faces and feasibility."""
        lam = q.copy()
        faces = _no_faces(q.shape[0])
        feas = np.ones(q.shape[0], dtype=bool)
        out = np.flatnonzero(np.any(bmv(p.c, lam) - p.d > TOL_N, axis=1))
        if out.size:
            lam[out], faces[out], feas[out] = project(p.c[out], p.d[out], lam[out])
            lam[out[~feas[out]]] = q[out[~feas[out]]]
        return lam, faces, feas

    def centre(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        """A central feasible lam (N, r) and feasibility (N,)."""
        raise NotImplementedError

    def chain(self, p: Problem, g_mat: np.ndarray, g_vec: np.ndarray, q0: np.ndarray,
              faces_guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
        """The smoother's recurrence: (lam (N, r), faces (N, 2), stop), stop the first infeasible sample (N: none)."""
        return smooth_chain(p.c, p.d, g_mat, g_vec, q0, faces_guess)


class Unique(FeasibleSetSolver):
    """r = 0: the balance has one solution, t0; it is feasible or not."""

    name = "unique"

    def _inside(self, p: Problem) -> np.ndarray:
        return np.all(p.d >= -TOL_N, axis=1)        # d = (t0 - lo, hi - t0) per cable

    def project(self, p: Problem, q: np.ndarray) -> Projection:
        return q.copy(), _no_faces(q.shape[0]), self._inside(p)

    def centre(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((p.n_samples, 0)), self._inside(p)

    def chain(self, p: Problem, g_mat, g_vec, q0, faces_guess=None) -> tuple[np.ndarray, np.ndarray, int]:
        inside = self._inside(p)
        stop = p.n_samples if inside.all() else int(np.argmin(inside))
        return np.zeros((p.n_samples, 0)), _no_faces(p.n_samples), stop


class Interval(FeasibleSetSolver):
    """r = 1: an interval [lo, hi] of lam per sample, in closed form."""

    name = "interval"

    def centre(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        a = p.c[..., 0]
        lo = np.where(a < 0, p.d / np.where(a < 0, a, -1.0), -np.inf).max(axis=1)
        hi = np.where(a > 0, p.d / np.where(a > 0, a, 1.0), np.inf).min(axis=1)
        feas = ~(lo > hi + TOL_N)
        return np.where(feas, 0.5 * (lo + hi), 0.0)[:, None], feas


class Polygon2(FeasibleSetSolver):
    """r = 2: the exact polygon, edge by edge; polygons thinner than round-off by the enumeration of the faces."""

    name = "polygon"

    def centre(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        edges = feasible_edges(p.c, p.d)
        lam, _ = edges_centroid(edges)
        feas = np.ones(p.n_samples, dtype=bool)
        empty = np.flatnonzero(~edges.nonempty)
        if empty.size:
            lam[empty], count = enumerated_centroids(p.c[empty], p.d[empty])
            feas[empty] = count > 0
        return lam, feas


class Scipy(FeasibleSetSolver):
    """r > 2: scipy, one sample at a time (slow; no bundled robot has more than two redundant cables)."""

    name = "scipy"

    def project(self, p: Problem, q: np.ndarray) -> Projection:
        lam = q.copy()
        feas = np.ones(q.shape[0], dtype=bool)
        for k in range(q.shape[0]):
            lam[k], feas[k] = _project_nd(p.c[k], p.d[k], q[k])
        return lam, _no_faces(q.shape[0]), feas

    def centre(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        lam = np.zeros((p.n_samples, p.r))
        feas = np.ones(p.n_samples, dtype=bool)
        for k in range(p.n_samples):
            lam[k], feas[k] = _chebyshev_centre(p.c[k], p.d[k])
        return lam, feas

    def chain(self, p: Problem, g_mat, g_vec, q0, faces_guess=None) -> tuple[np.ndarray, np.ndarray, int]:
        lam = np.zeros((p.n_samples, p.r))
        q = np.asarray(q0, float)
        for k in range(p.n_samples):
            if k:
                q = g_mat[k] @ lam[k - 1] + g_vec[k]
            x, feas = _project_nd(p.c[k], p.d[k], q)
            if not feas:
                return lam, _no_faces(p.n_samples), k
            lam[k] = x
        return lam, _no_faces(p.n_samples), p.n_samples


_SOLVERS = (Unique(), Interval(), Polygon2())
_SCIPY = Scipy()


def solver_for(r: int) -> FeasibleSetSolver:
    """The feasible-set solver for redundancy r (0, 1, 2: closed form; more: scipy)."""
    return _SOLVERS[r] if r < len(_SOLVERS) else _SCIPY


def _project_nd(c: np.ndarray, d: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, bool]:
    """Projection of q onto {C lam <= d} for one sample (any r) with SLSQP, feasibility from HiGHS."""
    from scipy.optimize import linprog, minimize

    if np.all(c @ q - d <= TOL_N):
        return q.copy(), True
    lp = linprog(np.zeros(q.size), A_ub=c, b_ub=d, bounds=[(None, None)] * q.size, method="highs")
    if lp.status != 0:
        return q.copy(), False
    # SLSQP's ftol bounds the objective's change absolutely: scaled to order 1 at the start, 1e-12 is what double
    # precision gives (the raw objective, ~1e4 N^2, with ftol 1e-14 stopped early on about half of the solves)
    scale = 1.0 + ((lp.x - q) ** 2).sum()
    res = minimize(lambda x: 0.5 * ((x - q) ** 2).sum() / scale, lp.x, jac=lambda x: (x - q) / scale,
                   method="SLSQP", constraints=[{"type": "ineq", "fun": lambda x: d - c @ x, "jac": lambda x: -c}],
                   options={"ftol": 1e-12, "maxiter": 200})
    x = res.x if np.all(c @ res.x - d <= 1e-6) else lp.x
    return x, True


def _chebyshev_centre(c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, bool]:
    from scipy.optimize import linprog

    r = c.shape[1]
    norm = np.linalg.norm(c, axis=1)
    lp = linprog(np.r_[np.zeros(r), -1.0], A_ub=np.column_stack([c, norm]), b_ub=d,
                 bounds=[(None, None)] * r + [(0, None)], method="highs")
    return (lp.x[:r], True) if lp.status == 0 else (np.zeros(r), False)
