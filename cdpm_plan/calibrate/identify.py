"""Which parameters the data identify: singular values, inseparable combinations, standard errors.

The Jacobian J (M, k) is that of the sigma-weighted residuals with respect to theta, the parameters in units of a
plausible deviation (parameters.SCALES). (J^T J)^-1 is then the covariance of theta under the stated measurement
noise, and a parameter is *identified* when its standard error is at most ``max_relative_se`` of its scale
(default 0.5: 5 mm for an anchor or an offset, 5 % for a density or an EA; holding a parameter that the
data do determine, if only roughly, biases the others by its whole deviation). Selection:

1. rank: QR with column pivoting orders the columns by how much each adds to the ones before it; columns whose
   pivot |R_jj| falls below max(1 / max_relative_se, rcond |R_11|) are held (numerically or statistically
   redundant);
2. backward elimination: among the rest, while the largest standard error of the joint fit exceeds the bound,
   that parameter is held and the covariance recomputed.

Held parameters stay at their nominal values. The singular vectors of J whose singular value is below
1 / max_relative_se name the combinations that the data cannot separate (for example an anchor moved along its
cable and that cable's length offset, with positions only).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_RELATIVE_SE = 0.5
RCOND = 1e-10
COMBINATION_MIN_WEIGHT = 0.25   # components of a singular vector shown in a combination


@dataclass(frozen=True)
class Identifiability:
    """free (k,) bool: identified; singular_values (min(M, k),) descending; combinations: for each weak singular
    vector, (singular value, [(weight, parameter name), ...]) with the largest weights first; held: names of the
    held parameters with the reason ('redundant' or 'standard error ... of its scale')."""

    free: np.ndarray
    singular_values: np.ndarray
    combinations: tuple[tuple[float, tuple[tuple[float, str], ...]], ...]
    held: tuple[tuple[str, str], ...]


def standard_errors(jac: np.ndarray) -> np.ndarray:
    """Standard errors (k,) of theta from the weighted Jacobian (M, k): sqrt(diag((J^T J)^-1)), via SVD."""
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    with np.errstate(divide="ignore"):
        inv = np.where(s > RCOND * s[0], 1.0 / s, np.inf)
    return np.sqrt(np.einsum("ij,i->j", vt**2, inv**2))


def covariance(jac: np.ndarray) -> np.ndarray:
    """(J^T J)^-1 (k, k) of a full-rank weighted Jacobian."""
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    return (vt.T / s**2) @ vt


def identify(jac: np.ndarray, names: tuple[str, ...], max_relative_se: float = MAX_RELATIVE_SE) -> Identifiability:
    """Split the parameters into identified and held ones from the weighted, scaled Jacobian (M, k)."""
    from scipy.linalg import qr

    k = jac.shape[1]
    limit = 1.0 / max_relative_se
    _, r, piv = qr(jac, mode="economic", pivoting=True)
    d = np.abs(np.diag(r))
    rank = int(np.sum(d >= max(limit, RCOND * (d[0] if d.size else 0.0))))
    free = np.zeros(k, dtype=bool)
    free[piv[:rank]] = True
    held = [(names[j], "redundant: not separable from the parameters before it")
            for j in piv[rank:]]
    while free.any():
        idx = np.flatnonzero(free)
        se = standard_errors(jac[:, idx])
        worst = int(np.argmax(se))
        if se[worst] <= max_relative_se:
            break
        free[idx[worst]] = False
        held.append((names[idx[worst]], f"standard error {se[worst]:.2g} of its scale "
                                        f"(> {max_relative_se:g})"))
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    combos = []
    for sv, v in zip(s, vt):
        if sv >= limit:
            continue
        order = np.argsort(-np.abs(v))
        comp = tuple((float(v[j]), names[j]) for j in order if abs(v[j]) >= COMBINATION_MIN_WEIGHT)
        combos.append((float(sv), comp))
    return Identifiability(free=free, singular_values=s, combinations=tuple(combos), held=tuple(held))


def describe_combination(comp: tuple[tuple[float, str], ...]) -> str:
    """'0.71 c1.anchor_z - 0.70 c1.length_offset'."""
    out = ""
    for i, (w, name) in enumerate(comp):
        sign = "-" if w < 0 else ("+" if i else "")
        out += (f" {sign} " if i else sign) + f"{abs(w):.2f} {name}"
    return out.strip()
