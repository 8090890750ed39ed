"""The geometric path q(s) through a piece's waypoints (between two stops): C2, piecewise polynomial, no overshoot.

Parameter: s is the chord length of the pose steps scaled by the velocity limits, s_i - s_{i-1} = |(q_i - q_{i-1}) /
v_max| (seconds at full speed). The polyline through the waypoints has slope d_j = (q_j - q_{j-1}) / L_j on segment
j (L_j = s_j - s_{j-1}). Every coordinate is built alike, positions (x, y, z) sharing one blend half-width and
orientations (alpha, beta, gamma) another:

- **Waypoint with a tolerance r** (passed without stopping): the corner of the polyline is replaced on
  [s_i - h, s_i + h] by the blend q(s) = l_in(s) + (d_out - d_in) h phi(tau), tau = (s - s_i) / h, with
  phi(tau) = 2 x^3 - x^4, x = (tau + 1) / 2 (phi' is the cubic smoothstep): value, slope and zero second derivative
  match the two lines at both ends. Its deviation from the polyline is (d_out - d_in) h (phi(tau) - max(tau, 0)),
  a fixed vector times a scalar whose largest magnitude is 3/16 (at tau = 0, where the path is closest to the
  waypoint), so h = min(L_in / 2, L_out / 2, r / (3/16 |d_out - d_in|)) keeps the deviation <= r (the Euclidean
  norm over the group's three coordinates; so each coordinate's too).
- **Waypoint without a tolerance** (or at a stop): the path passes through it exactly. Between its neighbours (the
  next waypoint, or the end of the next blend, which lies on the polyline) each coordinate is a quintic Hermite
  segment with zero second derivatives at both ends and end slopes m chosen per coordinate: 0 where the polyline
  reverses or stays flat on either side, else the harmonic mean of d_in, d_out capped at 1.25 min(|d_in|, |d_out|)
  (Fritsch-Butland-like); the ends of a piece take the slope of their segment. In Bernstein form the derivative of a
  segment from y0 to y1 (length L, Y = y1 - y0) has coefficients (m0 L, m0 L, 5 Y - 2 (m0 + m1) L, m1 L, m1 L); all
  have Y's sign when m0 L / Y, m1 L / Y lie in [0, 1.25] (1 at a blend's end), so the segment is monotone: every
  coordinate stays within its two end values.

So the path is C2 (continuous second derivative, bounded third), passes exactly through every waypoint without a
tolerance and within its tolerance of the others, and between two waypoints every coordinate stays within the range
of their values widened by their tolerances.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BLEND_PEAK = 3.0 / 16.0      # largest |phi(tau) - max(tau, 0)|, at tau = 0
SLOPE_CAP = 1.25             # |m| <= SLOPE_CAP min(|d_in|, |d_out|) keeps each Hermite segment monotone
_GROUPS = (slice(0, 3), slice(3, 6))


@dataclass(frozen=True)
class Path:
    """q(s) as a scipy PPoly (breakpoints ``breaks``); ``knots`` are the waypoints' s (the closest approach to a
    blended waypoint); ``half_width`` (n_waypoints, 2) the blend half-widths (positions, orientations; 0: exact)."""

    poly: object
    knots: np.ndarray
    half_width: np.ndarray

    def __call__(self, s, nu: int = 0):
        return self.poly(s, nu)

    @property
    def breaks(self) -> np.ndarray:
        return self.poly.x


def waypoint_tolerances(spec, first: int, last: int) -> np.ndarray:
    """(last - first + 1, 2) position (m) and orientation (rad) tolerances of poses first..last of spec (0 = the
    start pose, i = waypoints[i - 1]); the start's is 0."""
    return np.array([[0.0, 0.0] if j == 0 else [spec.waypoints[j - 1].tolerance_m, spec.waypoints[j - 1].tolerance_rad]
                     for j in range(first, last + 1)], dtype=float)


def geometric_stops(spec, poses: np.ndarray, stops: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """(n_waypoints + 1,) True at the waypoints where the path through poses (between the given stops) has zero
    first and second derivatives, i.e. where no coordinate may keep moving without overshooting (a corner without
    tolerance, such as a rectangle's): the platform stops there."""
    out = np.zeros(poses.shape[0], dtype=bool)
    idx = np.flatnonzero(stops)
    for first, last in zip(idx[:-1], idx[1:]):
        if last - first < 2:
            continue
        q = poses[first:last + 1]
        knots = chord_knots(q, vmax)
        path = build_path(q, knots, waypoint_tolerances(spec, first, last))
        inner = knots[1:-1]
        scale = np.abs(np.diff(q, axis=0)).max() / knots[-1]
        flat = (np.abs(path(inner, 1)).max(axis=1) <= 1e-12 * scale) & \
               (np.abs(path(inner, 2)).max(axis=1) <= 1e-12 * scale / knots[-1])
        out[first + 1:last][flat] = True
    return out


def chord_knots(q: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """s of every pose of q (n, 6): cumulative |dq / v_max|."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0) / vmax, axis=1))])


def build_path(q: np.ndarray, knots: np.ndarray, tolerance: np.ndarray) -> Path:
    """The path through q (n, 6) at knots (n,) (see the module docstring).

    tolerance (n, 2): position (m) and orientation (rad) tolerance of every pose; those of the two ends are ignored
    (the path starts and ends at them).
    """
    from scipy.interpolate import PPoly  # heavy: imported only when a path is built

    n = q.shape[0]
    L = np.diff(knots)
    d = np.diff(q, axis=0) / L[:, None]                      # (n - 1, 6) polyline slopes
    h = np.zeros((n, 6))
    if n > 2:
        jump = d[1:] - d[:-1]                                 # (n - 2, 6)
        half = 0.5 * np.minimum(L[:-1], L[1:])
        for g, group in enumerate(_GROUPS):
            r = tolerance[1:-1, g]
            size = np.linalg.norm(jump[:, group], axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                hg = np.where(size > 0, r / (BLEND_PEAK * size), np.inf)
            hg = np.where(r > 0, np.minimum(hg, half), 0.0)
            h[1:-1, group] = hg[:, None]
    # Slopes at the exact waypoints (monotone rule) and at the ends (their segment's slope).
    m = np.empty((n, 6))
    m[0], m[-1] = d[0], d[-1]
    if n > 2:
        a, b = np.abs(d[:-1]), np.abs(d[1:])
        same = (d[:-1] * d[1:]) > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            harm = np.where(same, 2.0 * a * b / (a + b), 0.0)
        m[1:-1] = np.where(same, np.sign(d[1:]) * np.minimum(harm, SLOPE_CAP * np.minimum(a, b)), 0.0)
    blended = h > 0
    # Segment j (poses j -> j + 1), the part outside the blends: [s_j + h_j, s_{j+1} - h_{j+1}].
    a0 = knots[:-1, None] + h[:-1]
    a1 = knots[1:, None] - h[1:]
    y0 = q[:-1] + d * h[:-1]
    y1 = q[1:] - d * h[1:]
    m0 = np.where(blended[:-1], d, m[:-1])
    m1 = np.where(blended[1:], d, m[1:])
    Ls = a1 - a0
    # Two blends of half the segment each leave nothing between them.
    keep = Ls > 1e-12 * L[:, None]
    seg = _hermite_coefficients(y0, m0, y1, m1, np.where(Ls > 0, Ls, 1.0))          # (n - 1, 6, 6) per coordinate, powers of (s - a0)
    pieces_coef = [seg]
    if n > 2:
        hb = h[1:-1]
        jump = d[1:] - d[:-1]
        bl = np.zeros((n - 2, 6, 6))
        with np.errstate(invalid="ignore", divide="ignore"):
            bl[:, :, 0] = q[1:-1] - d[:-1] * hb
            bl[:, :, 1] = d[:-1]
            bl[:, :, 3] = np.where(hb > 0, jump / (4.0 * hb * hb), 0.0)
            bl[:, :, 4] = np.where(hb > 0, -jump / (16.0 * hb ** 3), 0.0)
        pieces_coef.append(bl)
    # Per coordinate its own pieces; the PPoly takes the union of every coordinate's breakpoints.
    starts = np.vstack([a0] + ([knots[1:-1, None] - h[1:-1]] if n > 2 else []))
    coefs = np.concatenate(pieces_coef)                       # (P, 6 coords, 6 powers)
    valid = np.vstack([keep] + ([blended[1:-1]] if n > 2 else []))
    ends = np.vstack([a1] + ([knots[1:-1, None] + h[1:-1]] if n > 2 else []))
    breaks = np.unique(np.concatenate([starts[valid], ends[valid], knots]))
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    out = np.empty((6, breaks.size - 1, 6))                  # (power high -> low, interval, coordinate)
    for k in range(6):
        idx = np.flatnonzero(valid[:, k])
        st = starts[idx, k]
        en = ends[idx, k]
        order = np.argsort(st, kind="stable")
        idx, st, en = idx[order], st[order], en[order]
        which = np.clip(np.searchsorted(st, mids, side="right") - 1, 0, idx.size - 1)
        delta = breaks[:-1] - st[which]
        shifted = _taylor_shift(coefs[idx[which], k, :], delta)
        out[:, :, k] = shifted[:, ::-1].T
    poly = PPoly(out, breaks, extrapolate=False)
    return Path(poly=poly, knots=knots, half_width=h[:, [0, 3]])


def _hermite_coefficients(y0, m0, y1, m1, L) -> np.ndarray:
    """Quintic Hermite with zero second derivatives at both ends, as powers 0..5 of (s - a0): (..., 6); every
    argument (n_segments, 6)."""
    Lc = L
    Y = y1 - y0
    M0 = m0 * Lc
    M1 = m1 * Lc
    c = np.zeros(y0.shape + (6,))
    c[..., 0] = y0
    c[..., 1] = m0
    c[..., 3] = (10.0 * Y - 6.0 * M0 - 4.0 * M1) / Lc ** 3
    c[..., 4] = (-15.0 * Y + 8.0 * M0 + 7.0 * M1) / Lc ** 4
    c[..., 5] = (6.0 * Y - 3.0 * M0 - 3.0 * M1) / Lc ** 5
    return c


def _taylor_shift(c: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Coefficients (m, 6) of p(u + delta) from those of p(u) (powers 0..5)."""
    out = np.zeros_like(c)
    binom = np.array([[1, 0, 0, 0, 0, 0], [1, 1, 0, 0, 0, 0], [1, 2, 1, 0, 0, 0], [1, 3, 3, 1, 0, 0],
                      [1, 4, 6, 4, 1, 0], [1, 5, 10, 10, 5, 1]], dtype=float)
    pw = delta[:, None] ** np.arange(6)
    for j in range(6):                 # term c_j (u + delta)^j = sum_i C(j, i) u^i delta^(j - i)
        for i in range(j + 1):
            out[:, i] += c[:, j] * binom[j, i] * pw[:, j - i]
    return out
