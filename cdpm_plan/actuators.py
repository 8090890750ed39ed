"""Actuator checks of a plan, before anything moves: per winch the peak cable speed and acceleration of the
commanded length against ``max_speed``/``max_acceleration``, the drum turns against ``max_turns`` (when the robot
file gives it), the encoder counts against the PLC's signed 32-bit range, and per cable the strain T/EA against the
linear-elastic limit (docs/verdicts.md).

Speeds are the forward differences of the commanded length L_cmd = L - length_offset over the plan's own time base
(sample k to k + 1), accelerations its second differences with the rig at rest before the first and after the last
sample (the convention of ``rig.checks.check_setpoints``, so a plan passed here is not refused by ``execute`` for a
start or an end in motion). A value above its limit is a violation (``InfeasiblePlanError``); one above
``NEAR_FRACTION`` of it a near-violation, returned as a reason for a MARGINAL verdict.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .description.robot import Robot
from .errors import InfeasiblePlanError

DINT_MAX = 2**31 - 1            # the PLC's encoder setpoints are signed 32-bit integers (DINT)
NEAR_FRACTION = 0.9             # a value above this fraction of its limit is a near-violation
# Above this strain no real cable material is linear-elastic (steel yields below 1 %, aramid and UHMWPE fibres
# break at 2 to 4 %), so the elastic cable models the plan rests on no longer describe the cable.
ELASTIC_STRAIN_LIMIT = 0.10     # the limit `cdpm cable` marks rows beyond (cases.ELASTIC_STRAIN_LIMIT)
REL_TOL = 1e-9                  # round-off allowance on a limit


@dataclass(frozen=True)
class Peak:
    """The largest value of one quantity on one cable: where it occurs, its limit, and which check it is."""

    check: str          # speed | acceleration | turns | counts | strain
    cable: str
    sample: int
    t_s: float
    value: float
    limit: float | None
    unit: str

    @property
    def ratio(self) -> float | None:
        """value / limit (None without a limit)."""
        return None if self.limit is None else self.value / self.limit

    def describe(self, relation: str | None = None) -> str:
        """'cable c1: cable speed 1.2 m/s at sample 5 (t = 0.05 s) exceeds the winch's max_speed 1 m/s'; by default
        the relation is the percentage of the limit."""
        what = {"speed": "cable speed", "acceleration": "cable acceleration", "turns": "drum turns",
                "counts": "encoder counts", "strain": "strain T/EA"}[self.check]
        key = {"speed": "the winch's max_speed", "acceleration": "the winch's max_acceleration",
               "turns": "the winch's max_turns", "counts": "the PLC's signed 32-bit range",
               "strain": "the linear-elastic limit"}[self.check]
        if self.limit is None:
            return (f"cable {self.cable}: {what} {self.value:.6g}{self.unit} at sample {self.sample} "
                    f"(t = {self.t_s:.6g} s), no limit")
        if relation is None:
            relation = f"is {100.0 * self.ratio:.1f} % of"
        return (f"cable {self.cable}: {what} {self.value:.6g}{self.unit} at sample {self.sample} "
                f"(t = {self.t_s:.6g} s) {relation} {key} {self.limit:.6g}{self.unit}")

    def as_dict(self) -> dict:
        return {"check": self.check, "cable": self.cable, "sample": self.sample, "t_s": self.t_s,
                "value": self.value, "limit": self.limit}


def cable_rates(t_s: np.ndarray, length_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speed (N-1, n) m/s, forward differences from sample k to k+1, and acceleration (N, n) m/s^2, second
    differences with the rig at rest before the first and after the last sample, of lengths (N, n) on t_s (N,) s."""
    t = np.asarray(t_s, dtype=float)
    length = np.asarray(length_m, dtype=float)
    n = t.shape[0]
    if n < 2:
        return np.zeros((0,) + length.shape[1:]), np.zeros(length.shape)
    h = np.diff(t)
    speed = np.diff(length, axis=0) / h[:, None]
    # the rig at rest: speed 0 before sample 0 and after sample N-1; each acceleration over the mean spacing
    v = np.vstack([np.zeros((1, length.shape[1])), speed, np.zeros((1, length.shape[1]))])
    hh = np.concatenate([h[:1], h, h[-1:]])
    accel = np.diff(v, axis=0) / (0.5 * (hh[:-1] + hh[1:]))[:, None]
    return speed, accel


def _peak(check: str, values: np.ndarray, limit: np.ndarray, names, t_s: np.ndarray, unit: str,
          cols: np.ndarray) -> list[Peak]:
    """The peak of |values| (M, n) per cable in ``cols``."""
    out = []
    if values.shape[0] == 0:
        return out
    a = np.abs(values)
    k = np.argmax(a, axis=0)
    for i in cols:
        lim = float(limit[i])
        out.append(Peak(check, names[i], int(k[i]), float(t_s[k[i]]), float(a[k[i], i]),
                        lim if np.isfinite(lim) else None, unit))
    return out


def actuator_peaks(robot: Robot, t_s: np.ndarray, length_cmd_m: np.ndarray, counts: np.ndarray,
                   tension_N: np.ndarray) -> list[Peak]:
    """Per winch the peak speed, acceleration, drum turns and encoder counts, per cable the peak strain.

    ``length_cmd_m`` (N, n) the commanded lengths, m; ``counts`` (N, n) the encoder setpoints; ``tension_N`` (N, n)
    the largest tension along each cable (of both ends), N.
    """
    names = robot.cable_names
    t = np.asarray(t_s, dtype=float)
    winches = [c.winch for c in robot.cables]
    cols = np.array([i for i, w in enumerate(winches) if w is not None], dtype=int)
    peaks: list[Peak] = []
    if cols.size:
        def lim(attr: str) -> np.ndarray:
            return np.array([np.inf if w is None or getattr(w, attr, None) is None else float(getattr(w, attr))
                             for w in winches])

        speed, accel = cable_rates(t, length_cmd_m)
        peaks += _peak("speed", speed, lim("max_speed_mps"), names, t, " m/s", cols)
        peaks += _peak("acceleration", accel, lim("max_acceleration_mps2"), names, t, " m/s^2", cols)
        radius = np.array([w.drum_radius_m if w is not None else 1.0 for w in winches])
        turns = np.asarray(length_cmd_m, dtype=float) / (2.0 * np.pi * radius[None, :])
        peaks += _peak("turns", turns, lim("max_turns"), names, t, "", cols)
        peaks += _peak("counts", np.asarray(counts, dtype=float), np.full(len(names), float(DINT_MAX)), names, t,
                       "", cols)
    strain = np.asarray(tension_N, dtype=float) / robot.stiffness_N[None, :]
    strain_limit = np.array([ELASTIC_STRAIN_LIMIT if c.max_strain is None else c.max_strain for c in robot.cables])
    peaks += _peak("strain", strain, strain_limit, names, t, "",
                   np.arange(len(names)))
    return peaks


def violations(peaks: list[Peak]) -> list[Peak]:
    """The peaks above their limit (beyond round-off)."""
    return [p for p in peaks if p.limit is not None and p.value > p.limit * (1.0 + REL_TOL)]


def near_violations(peaks: list[Peak], fraction: float = NEAR_FRACTION) -> list[Peak]:
    """The peaks within their limit but above ``fraction`` of it."""
    return [p for p in peaks if p.limit is not None and fraction * p.limit < p.value <= p.limit * (1.0 + REL_TOL)]


def plan_peaks(plan) -> list[Peak]:
    """``actuator_peaks`` of a Plan: its commanded lengths, encoder counts and larger end tension."""
    from .result import commanded_length

    return actuator_peaks(plan.robot, plan.t_s, commanded_length(plan.robot, plan.length_m), plan.winch_counts,
                          np.maximum(plan.tension_anchor_N, plan.tension_platform_N))


def check_actuators(robot: Robot, t_s: np.ndarray, length_cmd_m: np.ndarray, counts: np.ndarray,
                    tension_N: np.ndarray) -> list[Peak]:
    """Raise InfeasiblePlanError at the first (worst-ratio) violated limit; return the near-violations."""
    peaks = actuator_peaks(robot, t_s, length_cmd_m, counts, tension_N)
    bad = violations(peaks)
    if bad:
        p = max(bad, key=lambda q: q.ratio)
        raise InfeasiblePlanError(p.describe("exceeds"),
                                  cable=p.cable, sample=p.sample, t_s=p.t_s)
    return near_violations(peaks)
