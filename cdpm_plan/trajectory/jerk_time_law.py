"""Bounded jerk for toppra's output: toppra's time law s(t), smoothed by a moving average, then checked and slowed.

toppra's time law has constant s_ddot per grid cell, so the platform's acceleration jumps at every grid point
(unbounded jerk). With jerk limits, the path parameter follows instead the moving average of toppra's
s(t) over a window of width T_f (the FIR-filter construction of a jerk-limited profile: a box filter of width a/j
turns a bang-coast-bang acceleration into the double-S profile):

    sigma(t) = (1/T_f) integral_{t - T_f}^{t} s(tau) d tau      (s = 0 before the start, s = L after the end)

so that sigma' = (s(t) - s(t - T_f)) / T_f, sigma'' = (s'(t) - s'(t - T_f)) / T_f and
sigma''' = (s''(t) - s''(t - T_f)) / T_f: sigma is monotone, C2 in time, rests at both ends, and its third
derivative is bounded by (max s'' - min s'') / T_f. The motion takes T + T_f. The platform's jerk
q''' sigma'^3 + 3 q'' sigma' sigma'' + q' sigma''' is then bounded on the C2 path (path.py); T_f starts at
max over axes of A_k / j_k, with A_k the largest |q'_k s''| of toppra's law (the double-S width); where the
jerk still exceeds its limit (an acceleration that reverses at once, a bend of the path) the window is widened by
the cube of the excess (up to 3 times), and beyond that the piece is slowed.

The window moves the platform at a mean of toppra's velocities, which can exceed the limits where they vary fast.
Every sample is therefore checked (velocity, acceleration, jerk, their finite differences, and the tensions exactly
per sample) and the whole piece slowed uniformly by k >= 1 until it keeps them: velocity / k, acceleration / k^2,
jerk / k^3, and the dynamic part of the required wrench / k^2 (time_optimal.py), exactly at the same path point.
"""
from __future__ import annotations

import numpy as np

_NEWTON = 4         # Newton steps for the arrival times, from the sample grid (quadratic convergence)


class SmoothedLaw:
    """The moving average of toppra's time law of one piece (grid, s_dot at the grid, time at the grid)."""

    def __init__(self, grid: np.ndarray, sd: np.ndarray, t_grid: np.ndarray, width_s: float) -> None:
        self.grid, self.sd, self.tg = grid, sd, t_grid
        ds = np.diff(grid)
        self.sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        h = np.diff(t_grid)
        # S(t) = integral_0^t s: its value at every grid time.
        inc = grid[:-1] * h + sd[:-1] * h ** 2 / 2.0 + self.sdd * h ** 3 / 6.0
        self.S = np.concatenate([[0.0], np.cumsum(inc)])
        self.T = float(t_grid[-1])
        self.L = float(grid[-1])
        self.width = float(width_s)

    @property
    def duration_s(self) -> float:
        return self.T + self.width

    def _raw(self, t: np.ndarray):
        """toppra's s, s_dot, s_ddot and the integral S of s at times t (any real t: rest outside [0, T])."""
        tc = np.clip(t, 0.0, self.T)
        i = np.clip(np.searchsorted(self.tg, tc, side="right") - 1, 0, len(self.sdd) - 1)
        dt = tc - self.tg[i]
        u = self.sdd[i]
        s = np.minimum(self.grid[i] + dt * (self.sd[i] + 0.5 * u * dt), self.grid[i + 1])
        sd = np.maximum(self.sd[i] + u * dt, 0.0)
        S = self.S[i] + dt * (self.grid[i] + dt * (self.sd[i] / 2.0 + dt * u / 6.0))
        inside = (t >= 0.0) & (t < self.T)
        S = np.where(t < 0.0, 0.0, np.where(t >= self.T, self.S[-1] + self.L * (t - self.T), S))
        s = np.where(t < 0.0, 0.0, np.where(t >= self.T, self.L, s))
        return s, np.where(inside, sd, 0.0), np.where(inside, u, 0.0), S

    def at(self, t: np.ndarray):
        """sigma and its first three time derivatives at times t (s, from the start of the piece)."""
        w = self.width
        s1, v1, a1, S1 = self._raw(t)
        s0, v0, a0, S0 = self._raw(t - w)
        sigma = np.clip((S1 - S0) / w, 0.0, self.L)
        return sigma, (s1 - s0) / w, (v1 - v0) / w, (a1 - a0) / w

    def times_at(self, s_values: np.ndarray, t_near: np.ndarray) -> np.ndarray:
        """The times at which sigma reaches s_values: interpolated on the times t_near (increasing, covering the
        law), then Newton steps where sigma moves (sigma is non-decreasing; it rests only at the ends)."""
        sig = self.at(t_near)[0]
        t = np.interp(s_values, sig, t_near)
        for _ in range(_NEWTON):
            val, rate = self.at(t)[:2]
            step = np.where(rate > 0, (val - s_values) / np.where(rate > 0, rate, 1.0), 0.0)
            t = np.clip(t - step, 0.0, self.duration_s)
        t[s_values <= 0.0] = 0.0
        t[s_values >= self.L] = self.duration_s
        return t


def initial_width(path, grid: np.ndarray, sd: np.ndarray, jerk: np.ndarray, acc: np.ndarray) -> float:
    """T_f = max over axes of A_k / j_k (s), A_k = max |q'_k s_ddot| of toppra's law on the grid, at most
    a_k + max |q''_k| s_dot^2 (what the acceleration limit allows it; a tiny grid cell's s_ddot is ill-conditioned)."""
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * np.diff(grid))
    q1 = np.abs(path(grid, 1))
    A = np.maximum(q1[:-1] * np.abs(sdd)[:, None], q1[1:] * np.abs(sdd)[:, None]).max(axis=0)
    A = np.minimum(A, acc + (np.abs(path(grid, 2)) * (sd * sd)[:, None]).max(axis=0))
    return max(float((A / jerk).max()), 1e-6)


def motion(path, law: SmoothedLaw, t: np.ndarray, k: float):
    """Pose, velocity, acceleration and jerk (n, 6) at times t of the law slowed by k (time = k * law time)."""
    sig, d1, d2, d3 = law.at(t / k)
    d1, d2, d3 = d1 / k, d2 / (k * k), d3 / k ** 3
    q = path(sig)
    q1, q2, q3 = path(sig, 1), path(sig, 2), path(sig, 3)
    vel = q1 * d1[:, None]
    acc = q2 * (d1 * d1)[:, None] + q1 * d2[:, None]
    jerk = q3 * (d1 ** 3)[:, None] + 3.0 * q2 * (d1 * d2)[:, None] + q1 * d3[:, None]
    return q, vel, acc, jerk


def jerk_slowdown(acc: np.ndarray, jerk: np.ndarray, jmax: np.ndarray, rate_hz: float) -> float:
    """Smallest uniform slow-down (>= 1) that brings the samples' jerk and the finite differences of their
    acceleration within jmax, at the same scaling (jerk / k^3)."""
    r = float((np.abs(jerk) / jmax).max()) if jerk.size else 0.0
    if acc.shape[0] > 1:
        r = max(r, float((np.abs(np.diff(acc, axis=0)) * rate_hz / jmax).max()))
    return max(1.0, np.cbrt(r))
