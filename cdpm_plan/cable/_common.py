"""Shared plumbing of the cable models: input checks, status codes, error messages, safe special functions.

Status codes are small integers per cable-sample so that batch callers (the CLI) can report each row while the
public solvers raise a single CableModelError naming the first failing index.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import CableModelError

CHUNK = 16384  # elements per block: keeps the Newton temporaries in cache

OK = 0
NAN_INPUT = 1
BAD_LENGTH = 2
BAD_WEIGHT = 3
BAD_STIFFNESS = 4
BAD_SPAN = 5
BAD_TX = 6
UNREACHABLE = 7
SLACK = 8
VERTICAL = 9
NO_CONVERGENCE = 10
EXIT_BEYOND = 11   # a pulley's exit point would lie beyond the attachment (cable/pulley.py)

# token (for CSV status columns) and the sentence used in error messages
STATUS: dict[int, tuple[str, str]] = {
    OK: ("ok", "solved"),
    NAN_INPUT: ("nan_input", "an input is NaN or infinite"),
    BAD_LENGTH: ("bad_length", "unstrained length L must be > 0"),
    BAD_WEIGHT: ("bad_weight", "weight per length w must be >= 0"),
    BAD_STIFFNESS: ("bad_stiffness", "stiffness EA must be > 0"),
    BAD_SPAN: ("bad_span", "span must be >= 0"),
    BAD_TX: ("bad_tx", "horizontal force Tx must be > 0"),
    UNREACHABLE: ("unreachable", "an inextensible cable cannot reach its chord (L <= D)"),
    SLACK: ("slack", "the cable is slack: no tension holds it in this position"),
    VERTICAL: ("vertical", "a vertical cable (span = 0) has Tx = 0: Tz is not a function of Tx"),
    NO_CONVERGENCE: ("no_convergence", "the Newton iteration did not converge"),
    EXIT_BEYOND: ("exit_beyond", "the pulley's exit point would lie beyond the attachment (no free span)"),
}

# statuses meaning "the inputs are valid but the problem has no solution" (CLI exit 3, not 2)
NO_SOLUTION = frozenset({UNREACHABLE, SLACK, VERTICAL, NO_CONVERGENCE, EXIT_BEYOND})


class CableState(NamedTuple):
    """Tz and L at a fixed end position as functions of Tx, with their derivatives (arrays of one shape).

    tz_N: vertical force on the platform (N, up); length_m: unstrained length (m);
    dtz_dtx: dTz/dTx (1); dlength_dtx: dL/dTx (m/N).
    """

    tz_N: np.ndarray
    length_m: np.ndarray
    dtz_dtx: np.ndarray
    dlength_dtx: np.ndarray


def as_float(*values: object) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """The inputs as float64 arrays (not broadcast, no copy when already float64) and their broadcast shape."""
    arrs = [np.asarray(v, dtype=float) for v in values]
    return np.broadcast_shapes(*[a.shape for a in arrs]), arrs


def flat_inputs(arrs: list[np.ndarray], shape: tuple[int, ...], idx: np.ndarray | None) -> list[np.ndarray]:
    """1-D working copies of the inputs: all elements (idx None) or the flat indices idx; a single-valued input
    stays a 1-element array that broadcasts (no full-size copy of a scalar)."""
    out = []
    for a in arrs:
        if a.size == 1:
            out.append(a.reshape(1))
        elif idx is None:
            out.append(np.broadcast_to(a, shape).ravel())
        else:
            out.append(np.broadcast_to(a, shape).ravel()[idx])
    return out


def status_from(shape: tuple[int, ...], conditions: list[tuple[int, np.ndarray]]) -> np.ndarray:
    """int8 status array: the code of the first true condition per element (OK when none holds)."""
    status = np.zeros(shape, dtype=np.int8)
    any_bad = np.zeros(shape, dtype=bool)
    for _, mask in conditions:
        any_bad |= mask
    if any_bad.any():
        for code, mask in reversed(conditions):
            status[np.broadcast_to(mask, shape)] = code
    return status


def parameter_conditions(length_m: np.ndarray | None, w_Npm: np.ndarray,
                         ea_N: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """Bad-parameter conditions in priority order (NaN first); EA = +inf is allowed."""
    conds = []
    if length_m is not None:
        conds += [(NAN_INPUT, ~np.isfinite(length_m)), (BAD_LENGTH, length_m <= 0)]
    conds += [(NAN_INPUT, ~np.isfinite(w_Npm)), (BAD_WEIGHT, w_Npm < 0),
              (NAN_INPUT, np.isnan(ea_N) | (ea_N == -np.inf)), (BAD_STIFFNESS, ea_N <= 0)]
    return conds


def run_selected(block, shape: tuple[int, ...], arrs: list[np.ndarray], select: np.ndarray,
                 n_out: int) -> list[np.ndarray]:
    """Run block over the flat elements where ``select`` (full shape) holds; outputs are NaN elsewhere.

    block(*flat_inputs) returns n_out 1-D arrays (a status output comes back as float).
    """
    everything = bool(select.all())
    if everything:
        outs = [np.empty(shape) for _ in range(n_out)]
        n = outs[0].size
        if n:
            in_chunks(block, n, flat_inputs(arrs, shape, None), [o.reshape(-1) for o in outs])
        return outs
    outs = [np.full(shape, np.nan) for _ in range(n_out)]
    idx = np.flatnonzero(select.ravel())
    if idx.size:
        res = in_chunks(block, idx.size, flat_inputs(arrs, shape, idx), [np.empty(idx.size) for _ in outs])
        for o, r in zip(outs, res):
            o.reshape(-1)[idx] = r
    return outs


def in_chunks(fun, n: int, arrays: list[np.ndarray], outs: list[np.ndarray]) -> list[np.ndarray]:
    """Apply fun to consecutive blocks of CHUNK elements of the 1-D arrays (1-element arrays broadcast),
    writing its outputs into the 1-D arrays ``outs``; returns outs."""
    for start in range(0, n, CHUNK):
        sl = slice(start, start + CHUNK)
        res = fun(*(a[sl] if a.size > 1 else a for a in arrays))
        for o, r in zip(outs, res):
            o[sl] = r
    return outs


def where_text(shape: tuple[int, ...], flat_index: int) -> tuple[str, dict[str, int]]:
    """Describe a flat index of an array of ``shape``: 'sample i, cable j' for 2-D, 'index i' for 1-D."""
    if len(shape) == 0:
        return "", {}
    idx = np.unravel_index(flat_index, shape)
    if len(shape) == 2:
        return f"sample {idx[0]}, cable {idx[1]}", {"sample": int(idx[0]), "cable": int(idx[1])}
    if len(shape) == 1:
        return f"index {idx[0]}", {"index": int(idx[0])}
    return f"index {tuple(int(i) for i in idx)}", {"index": int(flat_index)}


def raise_for_status(status: np.ndarray, what: str, values: dict[str, np.ndarray]) -> None:
    """Raise CableModelError for the first non-OK entry of ``status``; no-op when all are OK.

    values: named input arrays (same shape as status) quoted in the message at the failing index.
    """
    bad = np.flatnonzero(status != OK)
    if bad.size == 0:
        return
    i = int(bad[0])
    code = int(status.flat[i])
    place, where = where_text(status.shape, i)
    quoted = ", ".join(f"{k} = {np.broadcast_to(np.asarray(v, dtype=float), status.shape).flat[i]:.6g}"
                       for k, v in values.items())
    more = f" ({bad.size} of {status.size} failed)" if bad.size > 1 else ""
    at = f" at {place}" if place else ""
    raise CableModelError(f"{what}{at}: {STATUS[code][1]} ({quoted}){more}",
                          status=STATUS[code][0], **where)


def quiet() -> np.errstate:
    """A fresh errstate silencing numpy's warnings: invalid entries are masked by status codes instead."""
    return np.errstate(divide="ignore", invalid="ignore", over="ignore")


def sinhc(x: np.ndarray) -> np.ndarray:
    """sinh(x)/x, equal to 1 at x = 0 (accurate everywhere: sinh is accurate for small arguments)."""
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.sinh(safe) / safe)


def asinhc(x: np.ndarray) -> np.ndarray:
    """asinh(x)/x, equal to 1 at x = 0."""
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.arcsinh(safe) / safe)


def dsinhc(x: np.ndarray, sinhc_x: np.ndarray, cosh_x: np.ndarray) -> np.ndarray:
    """d/dx [sinh(x)/x] = (cosh x - sinh(x)/x)/x, by its Taylor series where that difference cancels."""
    small = np.abs(x) < 0.1
    safe = np.where(small, 1.0, x)
    x2 = x * x
    series = x * (1.0 / 3.0 + x2 * (1.0 / 30.0 + x2 * (1.0 / 840.0 + x2 / 45360.0)))
    return np.where(small, series, (cosh_x - sinhc_x) / safe)


def newton_bracketed(fun, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, params: tuple[np.ndarray, ...],
                     rtol: float, max_iter: int, geometric: bool, n_plain: int = 0,
                     ftol: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized safeguarded Newton for decreasing scalar functions, one root per element (1-D arrays).

    fun(x, *params) -> (R, dR/dx). The bracket [lo, hi] (R(lo) > 0 > R(hi)) shrinks with every evaluation; a Newton
    step that leaves it, or a non-negative slope, is replaced by a bisection (geometric when ``geometric``, for
    positive unknowns spanning decades). Converged elements (|step| <= rtol |x|) leave the working set so that the
    few slow ones do not cost a full sweep. The first ``n_plain`` steps are plain Newton steps (kept only inside
    [lo, hi]), cheaper when the start is good. |R| <= ftol (the rounding level of R) also counts as converged.
    Returns (x, converged).
    """
    x = np.array(x0, dtype=float)
    for _ in range(n_plain):
        r, dr = fun(x, *params)
        xn = x - r / dr
        x = np.where((xn > lo) & (xn < hi), xn, x)
    converged = np.zeros(x.shape, dtype=bool)
    wid = np.arange(x.size)
    xw, low, high, pw = x.copy(), lo.copy(), hi.copy(), params
    ftw = np.broadcast_to(np.asarray(ftol, dtype=float), x.shape)
    done = np.zeros(x.shape, dtype=bool)
    for _ in range(max_iter):
        r, dr = fun(xw, *pw)
        pos = r > 0
        low = np.where(pos, np.maximum(low, xw), low)
        high = np.where(pos, high, np.minimum(high, xw))
        step = r / dr
        xn = xw - step
        conv = (np.abs(step) <= rtol * np.abs(xw)) | (np.abs(r) <= ftw)
        bad = ~((xn > low) & (xn < high) & (dr < 0))
        if geometric:
            fallback = np.where(np.isfinite(high), np.sqrt(low * high), 4.0 * np.maximum(xw, low))
        else:
            fallback = 0.5 * (low + high)
        # a step from a point already at the rounding level of R is taken only if it stays in the bracket
        xw = np.where(conv, np.where(bad, xw, xn), np.where(bad, fallback, xn))
        done |= conv
        n_left = int(np.count_nonzero(~done))
        if n_left == 0:
            x[wid] = xw
            converged[wid] = True
            return x, converged
        if n_left < 0.75 * xw.size:
            x[wid[done]] = xw[done]
            converged[wid[done]] = True
            keep = ~done
            wid, xw, low, high, done, ftw = wid[keep], xw[keep], low[keep], high[keep], done[keep], ftw[keep]
            pw = tuple(p[keep] for p in pw)
    x[wid] = xw
    converged[wid] = done
    return x, converged
