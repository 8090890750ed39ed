"""Numbers the report shows: tension margins, the verdict, the static-pose table, and decimation for plotting.

Pure numpy; nothing here draws.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..result import Plan

MAX_POINTS = 5000          # points per plotted line
TENSION_TOL_N = 1e-5       # a margin above -TENSION_TOL_N is within the limits (the tables round to 1e-6 N)


@dataclass(frozen=True)
class Margins:
    """Distance of each cable's tension to its limits, (n_samples, n_cables), N; positive inside the limits.

    to_min_N = min(Tplat, Tanchor) - tension_min, to_max_N = tension_max - max(Tplat, Tanchor): the limits hold at
    both ends of every cable. margin_N = min(to_min_N, to_max_N).
    """

    to_min_N: np.ndarray
    to_max_N: np.ndarray

    @property
    def margin_N(self) -> np.ndarray:
        return np.minimum(self.to_min_N, self.to_max_N)


@dataclass(frozen=True)
class Worst:
    """Where a per-sample, per-cable quantity is smallest: value, sample, time (s), cable name, which limit."""

    value: float
    sample: int
    t_s: float
    cable: str
    limit: str


def tension_margins(plan: Plan) -> Margins:
    """Margins of every cable at every sample (see Margins; defined once in cdpm_plan.verdict.tension_margins)."""
    from ..verdict import tension_margins as margins_of

    lo, hi = margins_of(plan)
    return Margins(to_min_N=lo, to_max_N=hi)


def worst_margin(plan: Plan, margins: Margins) -> Worst | None:
    """The smallest margin over the whole plan (None for an empty plan)."""
    m = margins.margin_N
    if m.size == 0:
        return None
    k, i = np.unravel_index(int(np.argmin(m)), m.shape)
    limit = "tension_min" if margins.to_min_N[k, i] <= margins.to_max_N[k, i] else "tension_max"
    return Worst(value=float(m[k, i]), sample=int(k), t_s=float(plan.t_s[k]), cable=plan.robot.cable_names[i],
                 limit=limit)


@dataclass(frozen=True)
class Verdict:
    """feasible, and one line per reason when not."""

    feasible: bool
    reasons: tuple[str, ...]


def verdict(plan: Plan, summary: dict, worst: Worst | None) -> Verdict:
    """Feasible when the planner reported no infeasible sample, every number is finite, and every tension is within
    its limits (to TENSION_TOL_N)."""
    reasons = []
    bad = summary.get("infeasible_samples") or []
    if bad:
        reasons.append(f"the planner reported {len(bad)} infeasible sample(s)")
    arrays = {"pose": plan.pose, "L_m": plan.length_m, "D_m": plan.chord_m, "Tx_N": plan.tx_N, "Tz_N": plan.tz_N,
              "Tplat_N": plan.tension_platform_N, "Tanchor_N": plan.tension_anchor_N}
    for name, a in arrays.items():
        if a.size and not np.all(np.isfinite(a)):
            k = int(np.argwhere(~np.isfinite(a))[0][0])
            reasons.append(f"{name} is not finite at sample {k} (t = {plan.t_s[k]:.3f} s)")
    if worst is not None and worst.value < -TENSION_TOL_N:
        reasons.append(f"cable {worst.cable} is {-worst.value:.3g} N beyond {worst.limit} at t = {worst.t_s:.3f} s")
    if plan.n_samples == 0:
        reasons.append("the plan has no samples")
    return Verdict(feasible=not reasons, reasons=tuple(reasons))


@dataclass(frozen=True)
class PoseRow:
    """One line of the static-pose table (the paper's Table 2): waypoint number, desired and simulated position (m),
    positioning error at the measurement sample and its largest value over the dwell (mm); NaN where unknown;
    sample: the measurement sample (-1 when the dwell has no verified sample)."""

    index: int
    t_s: float
    desired_m: np.ndarray
    simulated_m: np.ndarray
    err_mm: float
    max_err_mm: float
    sample: int = -1

    @property
    def delta_mm(self) -> np.ndarray:
        """(3,) simulated minus desired position, mm (NaN when unknown)."""
        return (self.simulated_m - self.desired_m) * 1e3


def is_static_pose_plan(plan: Plan) -> bool:
    """True when the trajectory stops and dwells at its waypoints (the paper's static-pose test)."""
    return any(w.dwell_s > 0.0 for w in plan.trajectory.waypoints)


def static_pose_table(plan: Plan) -> list[PoseRow] | None:
    """Desired and simulated positions with errors at every waypoint that has a dwell.

    The measurement sample of a waypoint is the verified sample nearest to the middle of its dwell
    [t_k, t_k + dwell_k] (t_k its arrival time); the simulated position is plan.sim_pose's (NaN when the plan has
    none). None when the plan's waypoint times do not match the trajectory's waypoints.
    """
    wps = plan.trajectory.waypoints
    times = np.asarray(plan.waypoint_times_s, dtype=float)
    if times.shape != (len(wps),):
        return None
    verified = np.flatnonzero(np.isfinite(plan.err_mm))
    rows = []
    for k, (w, t_k) in enumerate(zip(wps, times)):
        if w.dwell_s <= 0.0:
            continue
        desired = np.array(w.pose[:3], dtype=float)
        lo, hi = np.searchsorted(plan.t_s[verified], [t_k - 1e-9, t_k + w.dwell_s + 1e-9])
        in_dwell = verified[lo:hi]
        if in_dwell.size == 0:
            rows.append(PoseRow(k + 1, float(t_k), desired, np.full(3, np.nan), np.nan, np.nan))
            continue
        j = int(in_dwell[np.argmin(np.abs(plan.t_s[in_dwell] - (t_k + 0.5 * w.dwell_s)))])
        sim = plan.sim_pose[j, :3] if plan.sim_pose is not None else np.full(3, np.nan)
        rows.append(PoseRow(k + 1, float(plan.t_s[j]), desired, np.asarray(sim, dtype=float),
                            float(plan.err_mm[j]), float(np.max(plan.err_mm[in_dwell])), j))
    return rows


def signed_error(plan: Plan) -> np.ndarray | None:
    """(N, 6) simulated minus desired pose (m, rad) at the verified samples, NaN elsewhere; None when the plan's
    tables carry the error magnitude only."""
    if plan.sim_pose is None:
        return None
    return np.asarray(plan.sim_pose, dtype=float) - np.asarray(plan.pose, dtype=float)


def waypoint_labels(plan: Plan) -> list[str]:
    """'P1'..'Pn' for the trajectory's waypoints, 'P0' for one that returns to the start pose (the paper's home)."""
    start = np.asarray(plan.trajectory.start, dtype=float)
    return ["P0" if np.allclose(w.pose, start, atol=1e-9) else f"P{k + 1}"
            for k, w in enumerate(plan.trajectory.waypoints)]


def dwell_spans(plan: Plan) -> list[tuple[float, float]]:
    """(start, end) times (s) of every dwell of the path (empty when the waypoint times do not match)."""
    times = np.asarray(plan.waypoint_times_s, dtype=float)
    wps = plan.trajectory.waypoints
    if times.shape != (len(wps),):
        return []
    return [(float(t), float(t + w.dwell_s)) for t, w in zip(times, wps) if w.dwell_s > 0.0]


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a series for plotting while keeping its extremes.

    t (N,), y (N,) or (N, n). Splits the samples into max_points // 2 buckets and keeps each bucket's minimum and
    maximum in time order, so peaks survive. Returns (t_d, y_d) with t_d (M,) or (M, n) like y (M <= max_points).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    one = y.ndim == 1
    y2 = y[:, None] if one else y
    n = t.shape[0]
    if n <= max_points:
        td = np.repeat(t[:, None], y2.shape[1], axis=1)
        return (t, y) if one else (td, y2)
    k = int(np.ceil(n / max(1, max_points // 2 - 2)))
    nb = n // k
    body = y2[: nb * k].reshape(nb, k, -1)
    base = (np.arange(nb) * k)[:, None]
    imin = base + np.argmin(body, axis=1)
    imax = base + np.argmax(body, axis=1)
    idx = np.stack([np.minimum(imin, imax), np.maximum(imin, imax)], axis=1).reshape(2 * nb, -1)
    if nb * k < n:   # the remainder and the last sample
        tail = np.arange(nb * k, n)
        rest = y2[nb * k:]
        extra = np.stack([tail[np.argmin(rest, axis=0)], tail[np.argmax(rest, axis=0)]])
        idx = np.concatenate([idx, np.sort(extra, axis=0)])
    idx = np.concatenate([idx, np.full((1, idx.shape[1]), n - 1)])
    yd = np.take_along_axis(y2, idx, axis=0)
    td = t[idx]
    return (td[:, 0], yd[:, 0]) if one else (td, yd)


def common_time(t_a: np.ndarray, t_b: np.ndarray) -> np.ndarray | None:
    """The samples of t_a within the time span of t_b (for comparing two plans); None if they do not overlap."""
    if t_a.size == 0 or t_b.size == 0:
        return None
    mask = (t_a >= t_b[0] - 1e-9) & (t_a <= t_b[-1] + 1e-9)
    return t_a[mask] if mask.any() else None


def resample(t_from: np.ndarray, y: np.ndarray, t_to: np.ndarray) -> np.ndarray:
    """Linear interpolation of y (N,) or (N, n) from t_from onto t_to."""
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        return np.interp(t_to, t_from, y)
    return np.column_stack([np.interp(t_to, t_from, y[:, i]) for i in range(y.shape[1])])
