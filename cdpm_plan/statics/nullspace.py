"""The affine parametrization of a tension distribution (the paper's Eq. 53) and the batched linear algebra under it.

Per sample the cables' wrench is affine in t_x (``structure.py``): H t_x + offset = w. With r = n - dof redundant
cables t_x = t0 + N lam, t0 the minimum-norm solution and N an orthonormal basis of H's null space (n x r), continuous
along a path. The limits t_lo <= t_x <= t_hi become 2n half-spaces C lam <= d in the null-space coordinates lam
(constraint id 2i: cable i's lower limit, 2i + 1: its upper limit). N orthonormal: distances in lam are distances in
t_x. A ``Problem`` holds one batch of these; every objective and feasible-set solver works on it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TOL_N = 1e-7           # feasibility tolerance on t_x (N): far above round-off, far below any physical force


@dataclass(frozen=True)
class Problem:
    """A batch of N distribution problems in null-space coordinates: t_x = tx0 + N lam, C lam <= d.

    tx0_N (N, n) minimum-norm solutions (N); basis (N, n, r) orthonormal null-space bases; c (N, 2n, r), d (N, 2n)
    the limits (``constraints``)."""

    tx0_N: np.ndarray
    basis: np.ndarray
    c: np.ndarray
    d: np.ndarray

    @property
    def r(self) -> int:
        """Redundancy: the dimension of the null space."""
        return self.basis.shape[2]

    @property
    def n_samples(self) -> int:
        return self.basis.shape[0]

    def lam_of(self, tx_N: np.ndarray) -> np.ndarray:
        """Null-space coordinates (N, r) of the nearest point to tx_N (N, n) on each balance plane."""
        return bmtv(self.basis, tx_N - self.tx0_N)

    def tx_of(self, lam: np.ndarray) -> np.ndarray:
        """t_x (N, n) of null-space coordinates lam (N, r) (Eq. 53)."""
        return self.tx0_N + bmv(self.basis, lam)

    def take(self, idx: np.ndarray) -> "Problem":
        """The problems of samples idx."""
        return Problem(self.tx0_N[idx], self.basis[idx], self.c[idx], self.d[idx])


def bmv(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched a_k x_k: a (N, p, q), x (N, q) -> (N, p) (matmul: einsum is ~10x slower on tiny stacks)."""
    return (a @ x[..., None])[..., 0]


def bmtv(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Batched a_k^T x_k: a (N, p, q), x (N, p) -> (N, q)."""
    return (x[:, None, :] @ a)[:, 0, :]


def particular_and_null(h: np.ndarray, rhs: np.ndarray, ref_basis: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-norm solution t0 (N, n) of H t = rhs and an orthonormal null basis (N, n, r), r = n - rank.

    h (N, dof, n), rhs (N, dof). The basis is the orthonormalized projection of a reference basis (n, r) onto
    each null space, so it varies continuously with H; samples where that projection degenerates use an SVD.
    Returns (t0, basis, ok) with ok (N,) False where H is rank-deficient.
    """
    n_s, dof, n = h.shape
    r = n - dof
    s = h @ np.swapaxes(h, 1, 2)                                            # (N, dof, dof)
    scale = np.trace(s, axis1=1, axis2=2) / dof
    ok = np.isfinite(scale) & (scale > 0)
    if r <= 0:
        t0 = np.zeros((n_s, n))
        basis = np.zeros((n_s, n, 0))
        cond = np.linalg.cond(np.where(ok[:, None, None], h, np.eye(dof)[None])) if n == dof else None
        ok &= cond < 1e12
        hs = np.where(ok[:, None, None], h, np.eye(dof)[None])
        t0 = np.linalg.solve(hs, rhs[..., None])[..., 0]
        return t0, basis, ok
    # Reference basis: a previous basis per sample, or the exact null space of every 256th sample (any basis is
    # correct: the smoother maps lam between consecutive samples' frames).
    if ref_basis is None:
        picks = np.arange(0, n_s, 256)
        ref_basis = np.repeat(np.swapaxes(np.linalg.svd(h[picks])[2][:, dof:, :], 1, 2), 256, axis=0)[:n_s]
    ref = np.broadcast_to(ref_basis, (n_s, n, r))
    he = h @ ref                                                            # (N, dof, r)
    rhs_all = np.concatenate([he, rhs[..., None]], axis=2)
    try:
        sol = spd_solve(np.where(ok[:, None, None], s, np.eye(dof)[None]), rhs_all)
    except np.linalg.LinAlgError:
        ok &= np.linalg.cond(np.where(ok[:, None, None], s, np.eye(dof)[None])) < 1e14
        sol = np.linalg.solve(np.where(ok[:, None, None], s, np.eye(dof)[None]), rhs_all)
    pe = ref - np.swapaxes(h, 1, 2) @ sol[..., :r]                          # (N, n, r)
    t0 = bmtv(h, sol[..., r])
    if r == 2:     # Gram-Schmidt in closed form
        g11 = (pe[..., 0] ** 2).sum(-1)
        g12 = (pe[..., 0] * pe[..., 1]).sum(-1)
        g22 = (pe[..., 1] ** 2).sum(-1)
        half = 0.5 * (g11 + g22)
        eig_min = half - np.sqrt(np.maximum(half * half - (g11 * g22 - g12 * g12), 0.0))
        good = ok & (eig_min > 0.05)
        e1 = pe[..., 0] / np.sqrt(np.where(good, g11, 1.0))[:, None]
        v2 = pe[..., 1] - e1 * (e1 * pe[..., 1]).sum(-1)[:, None]
        e2 = v2 / np.sqrt(np.maximum((v2 * v2).sum(-1), 1e-300))[:, None]
        basis = np.stack([e1, e2], axis=2)
    else:
        gram = np.swapaxes(pe, 1, 2) @ pe
        eig = np.linalg.eigvalsh(gram)
        good = ok & (eig[:, 0] > 0.05)
        chol = np.linalg.cholesky(np.where(good[:, None, None], gram, np.eye(r)[None]))
        basis = np.swapaxes(np.linalg.solve(chol, np.swapaxes(pe, 1, 2)), 1, 2)   # pe L^-T
    bad = np.flatnonzero(~good & ok)
    if bad.size:
        vt = np.linalg.svd(h[bad])[2]
        basis[bad] = np.swapaxes(vt[:, dof:, :], 1, 2)
    # rank check: t0 solves the system, and H H^T is not numerically singular
    res = np.abs(bmv(h, t0) - rhs).max(axis=1)
    ok &= res <= 1e-8 * (1.0 + np.abs(rhs).max(axis=1))
    if bad.size:
        sv = np.linalg.svd(h[bad], compute_uv=False)
        ok[bad] &= sv[:, -1] > 1e-10 * sv[:, 0]
    return t0, basis, ok


def spd_solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a x = b for symmetric positive definite a (N, m, m), b (N, m, p) by a Cholesky factorization written
    out over the m x m entries and vectorized over N (LAPACK's batched solve spends ~1 us per small matrix in
    overhead). Rows whose pivots are not positive (not SPD to round-off) go to ``numpy.linalg.solve``."""
    n_s, m, _ = a.shape
    col = [[None] * m for _ in range(m)]            # lower factor L[i][j] (N,)
    good = np.ones(n_s, dtype=bool)
    for j in range(m):
        diag = a[:, j, j] - sum(col[j][k] * col[j][k] for k in range(j)) if j else a[:, j, j].copy()
        good &= diag > 1e-14 * np.abs(a[:, j, j]).clip(1e-300)
        ljj = np.sqrt(np.where(good, diag, 1.0))
        col[j][j] = ljj
        for i in range(j + 1, m):
            v = a[:, i, j] - sum(col[i][k] * col[j][k] for k in range(j)) if j else a[:, i, j]
            col[i][j] = v / ljj
    y = [None] * m
    for i in range(m):                               # L y = b
        v = b[:, i] - sum(col[i][k][:, None] * y[k] for k in range(i)) if i else b[:, i]
        y[i] = v / col[i][i][:, None]
    x = [None] * m
    for i in reversed(range(m)):                     # L^T x = y
        v = y[i] - sum(col[k][i][:, None] * x[k] for k in range(i + 1, m)) if i < m - 1 else y[i]
        x[i] = v / col[i][i][:, None]
    out = np.stack(x, axis=1)
    if not good.all():
        bad = np.flatnonzero(~good)
        out[bad] = np.linalg.solve(a[bad], b[bad])
    return out


def constraints(tx0: np.ndarray, basis: np.ndarray, tx_lo: np.ndarray, tx_hi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The limits as C lam <= d: C (N, 2n, r), d (N, 2n); rows 2i (lower limit of cable i) and 2i + 1 (upper)."""
    n_s, n, r = basis.shape
    c = np.empty((n_s, n, 2, r))
    c[:, :, 0] = -basis
    c[:, :, 1] = basis
    d = np.stack([tx0 - tx_lo, tx_hi - tx0], axis=2)
    return c.reshape(n_s, 2 * n, r), d.reshape(n_s, 2 * n)

