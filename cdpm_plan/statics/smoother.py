"""The smooth objective's recurrence for r <= 2, vectorized: lam_k = proj_k(G_k lam_{k-1} + g_k).

The smoother is sequential by nature; it is vectorized by noting that, for a guessed active face (none, one
constraint, or a vertex) at every sample, lam_k = M_k lam_{k-1} + m_k is affine, so a window of samples is a prefix
scan of affine maps (the pull toward the reference keeps q_k affine in lam_{k-1}). The guess is verified
(feasibility and the sign of the KKT multipliers); at the first wrong sample the exact projection is computed, the
new face replaces the old guess over its run and the scan restarts there. The number of rounds is the number of
active-set changes along the path.
"""
from __future__ import annotations

import numpy as np

from .nullspace import TOL_N as _TOL_N
from .nullspace import bmv
from .projection import project


def _face_maps(c: np.ndarray, d: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Affine maps lam = A q + b (A (M, r, r), b (M, r)) projecting onto each guessed face."""
    m_s, _, r = c.shape
    rows = np.arange(m_s)
    a = np.broadcast_to(np.eye(r), (m_s, r, r)).copy()
    b = np.zeros((m_s, r))
    one = (faces[:, 0] >= 0) & (faces[:, 1] < 0)
    two = faces[:, 1] >= 0
    if one.any():
        k = rows[one]
        cj = c[k, faces[one, 0]]
        dj = d[k, faces[one, 0]]
        aa = (cj * cj).sum(-1)
        a[one] -= cj[:, :, None] * cj[:, None, :] / aa[:, None, None]
        b[one] = cj * (dj / aa)[:, None]
    if two.any():
        k = rows[two]
        mat = np.stack([c[k, faces[two, 0]], c[k, faces[two, 1]]], axis=1)
        rhs = np.stack([d[k, faces[two, 0]], d[k, faces[two, 1]]], axis=1)
        a[two] = 0.0
        b[two] = np.linalg.solve(mat, rhs[..., None])[..., 0]
    return a, b


def _scan_affine(a: np.ndarray, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """x_k = a_k x_{k-1} + b_k for k = 0..M-1 from x_{-1} = x0 (r,), as a Hillis-Steele prefix scan."""
    if a.shape[1] == 2:
        return _scan_affine_2(a, b, x0)
    a = a.copy()
    b = b.copy()
    m = a.shape[0]
    step = 1
    while step < m:
        a_prev, b_prev = a[:-step].copy(), b[:-step].copy()
        b[step:] = bmv(a[step:], b_prev) + b[step:]
        a[step:] = a[step:] @ a_prev
        step *= 2
    return np.einsum("kij,j->ki", a, x0) + b


def _scan_affine_2(a: np.ndarray, b: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """``_scan_affine`` for 2 x 2 maps, written out by components (numpy's stacked tiny matmuls are slow)."""
    a00, a01, a10, a11 = (a[:, i, j].copy() for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)))
    b0, b1 = b[:, 0].copy(), b[:, 1].copy()
    m = a.shape[0]
    step = 1
    while step < m:
        p00, p01, p10, p11, q0, q1 = (x[:-step].copy() for x in (a00, a01, a10, a11, b0, b1))
        c00, c01, c10, c11 = a00[step:], a01[step:], a10[step:], a11[step:]
        b0[step:] += c00 * q0 + c01 * q1
        b1[step:] += c10 * q0 + c11 * q1
        n00 = c00 * p00 + c01 * p10
        n01 = c00 * p01 + c01 * p11
        n10 = c10 * p00 + c11 * p10
        n11 = c10 * p01 + c11 * p11
        a00[step:], a01[step:], a10[step:], a11[step:] = n00, n01, n10, n11
        step *= 2
    return np.stack([a00 * x0[0] + a01 * x0[1] + b0, a10 * x0[0] + a11 * x0[1] + b1], axis=1)


def _verify(c, d, faces, q, lam, tol=_TOL_N) -> np.ndarray:
    """True where lam is the projection of q onto {C lam <= d} with the given active faces (KKT)."""
    m_s = c.shape[0]
    rows = np.arange(m_s)
    ok = np.all(bmv(c, lam) - d <= tol, axis=1)
    resid = q - lam
    one = (faces[:, 0] >= 0) & (faces[:, 1] < 0)
    two = faces[:, 1] >= 0
    none = faces[:, 0] < 0
    ok[none] &= np.all(np.abs(resid[none]) <= tol, axis=1)
    if one.any():
        cj = c[rows[one], faces[one, 0]]
        ok[one] &= (cj * resid[one]).sum(-1) >= -tol * np.sqrt((cj * cj).sum(-1))
    if two.any():
        k = rows[two]
        a1, a2, r = c[k, faces[two, 0]], c[k, faces[two, 1]], resid[two]
        # mu1 a1 + mu2 a2 = resid by Cramer's rule: a guessed vertex of two parallel faces is singular (not one)
        det = a1[:, 0] * a2[:, 1] - a2[:, 0] * a1[:, 1]
        safe = np.where(det != 0, det, 1.0)
        mu1 = (r[:, 0] * a2[:, 1] - a2[:, 0] * r[:, 1]) / safe
        mu2 = (a1[:, 0] * r[:, 1] - r[:, 0] * a1[:, 1]) / safe
        ok[two] &= (det != 0) & (mu1 >= -tol) & (mu2 >= -tol)
    return ok


def smooth_chain(c: np.ndarray, d: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray, q0: np.ndarray,
                 faces_guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """lam_k = proj_k(G_k lam_{k-1} + g_k), lam_{-1} mapped by q_0 = q0 directly (G_0 = 0, g_0 = q0).

    c (N, m, r), d (N, m): constraints; g_mat (N, r, r), g_vec (N, r): change of null-space frame between
    consecutive samples (entry 0 unused). Returns (lam (N, r), faces (N, 2), stop): stop is the first sample with an
    empty feasible set (N when there is none); lam and faces past it are zeros and -1.
    """
    n_s, _, r = c.shape
    faces = np.full((n_s, 2), -1) if faces_guess is None else faces_guess.copy()
    g_mat = g_mat.copy()
    g_vec = g_vec.copy()
    g_mat[0] = 0.0
    g_vec[0] = q0
    lam = np.zeros((n_s, r))
    start, window = 0, 1024
    x_prev = np.zeros(r)
    rounds = 0
    while start < n_s:
        rounds += 1
        if rounds > 4 * n_s + 10:        # each round fixes at least one sample: cannot happen
            raise RuntimeError("smoother did not converge")
        end = min(n_s, start + window)
        sl = slice(start, end)
        lw, q, good = _scan_window(c[sl], d[sl], g_mat[sl], g_vec[sl], faces[sl], x_prev)
        if good.all():
            lam[sl] = lw
            x_prev = lw[-1]
            start = end
            window *= 2
            continue
        bad = int(np.argmin(good))
        lam[start:start + bad] = lw[:bad]
        k = start + bad
        pk, fk, feas = project(c[k:k + 1], d[k:k + 1], q[bad:bad + 1])
        if not feas[0]:
            faces[k:] = -1
            return lam, faces, k
        lam[k] = pk[0]
        _replace_run(faces, k, fk[0])
        x_prev = pk[0]
        start = k + 1
        window = max(64, window // 2)
    return lam, faces, n_s


def _scan_window(c: np.ndarray, d: np.ndarray, g_mat: np.ndarray, g_vec: np.ndarray, faces: np.ndarray,
                 x_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One window of the scan on the guessed faces: (lam, the projected points q, lam verified (KKT))."""
    fa, fb = _face_maps(c, d, faces)
    m_a = fa @ g_mat
    m_b = bmv(fa, g_vec) + fb
    lw = _scan_affine(m_a, m_b, x_prev)
    prev = np.concatenate([x_prev[None], lw[:-1]])
    q = bmv(g_mat, prev) + g_vec
    return lw, q, _verify(c, d, faces, q, lw)


def _replace_run(faces: np.ndarray, k: int, new: np.ndarray) -> None:
    """The new face replaces the wrong guess over its whole run from sample k (also past the current window)."""
    n_s = faces.shape[0]
    old = faces[k].copy()
    stop, block = k, 1024
    while stop < n_s:
        run = np.all(faces[stop:stop + block] == old, axis=1)
        if not run.all():
            stop += int(np.argmin(run))
            break
        stop, block = stop + run.size, 2 * block
    faces[k:stop] = new
