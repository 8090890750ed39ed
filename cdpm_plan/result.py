"""The planner's options and its result, the `Plan`: what every writer, `execute` and `report` take.

A Plan is immutable: its arrays are read-only views (writing one raises ValueError). Per-sample arrays are (n_samples,), per-cable ones (n_samples, n_cables), in SI units with the
signs of docs/conventions.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .description.robot import Robot
from .description.trajectory import TrajectorySpec
from .schema import plan_fields
from .statics.solve import SMOOTH_TAU_S



@dataclass(frozen=True)
class PlanOptions:
    """How to plan: cable model, tension objective, quasi-static or dynamic wrench, sample rate, verification."""

    cable_model: str = "exact"
    objective: str = "smooth"
    dynamic: bool = False
    rate_hz: float | None = None        # None: the trajectory file's rate
    verify_every: int | None = None     # None: enough to cover the path (at least 200 samples, or all)
    smooth_tau_s: float = SMOOTH_TAU_S  # time constant of the smooth objective's pull toward min-norm; inf: Eq. 55
    min_margin_N: float | None = None   # MARGINAL below this tension margin, N; None: verdict.default_min_margin_N
    min_frequency_hz: float | None = None   # MARGINAL when the lowest natural frequency f1 is below this, Hz

    def tension_objective(self):
        """The objective from ``registry.OBJECTIVES`` with smooth_tau_s bound (InputError for an unknown name or a
        bad time constant)."""
        from .statics.objectives import resolve

        return resolve(self.objective, self.smooth_tau_s)


@dataclass(frozen=True)
class InputFile:
    """Provenance of an input file."""

    path: str
    sha256: str


@dataclass(frozen=True)
class Plan:
    """A complete plan.

    t_s (N,) time from the start; pose, vel, acc (N, 6) the platform trajectory;
    length_m (N, n) unstrained lengths L; chord_m (N, n) D; tx_N, tz_N (N, n) each cable's pull on the platform;
    tension_platform_N, tension_anchor_N (N, n) tension magnitudes at both ends;
    winch_rad, winch_counts (N, n) drum angle and encoder counts (NaN / 0 where a cable has no winch);
    (units, resolutions and file columns of every array: cdpm_plan/schema.py)
    err_mm (N,) verified positioning error |simulated - desired position| (NaN where a sample was not verified);
    sim_pose (N, 6) the simulated equilibrium pose of the verified samples (NaN elsewhere);
    kmin_Npm, f1_hz (N,) at the verified samples (NaN elsewhere): the smallest eigenvalue of the stiffness's
    translational block and the lowest natural frequency of the platform (statics/stiffness.py);
    waypoint_times_s (n_waypoints,) arrival time at each waypoint.
    """

    robot: Robot
    trajectory: TrajectorySpec
    options: PlanOptions
    t_s: np.ndarray
    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    length_m: np.ndarray
    chord_m: np.ndarray
    tx_N: np.ndarray
    tz_N: np.ndarray
    tension_platform_N: np.ndarray
    tension_anchor_N: np.ndarray
    winch_rad: np.ndarray
    winch_counts: np.ndarray
    err_mm: np.ndarray
    waypoint_times_s: np.ndarray
    inputs: tuple[InputFile, ...] = ()
    versions: dict = field(default_factory=dict)
    wall_s: float = 0.0
    sim_pose: np.ndarray | None = None   # (N, 6) simulated equilibrium pose, NaN where not verified
    kmin_Npm: np.ndarray | None = None   # (N,) smallest translational stiffness eigenvalue, NaN where not verified
    f1_hz: np.ndarray | None = None      # (N,) lowest natural frequency (cables' own mass not modelled), NaN elsewhere
    wrap_rad: np.ndarray | None = None   # (N, n) wrap angle on each anchor's pulley (robots with pulleys)
    exit_m: np.ndarray | None = None     # (N, n, 3) exit point E of each pulley, world frame (robots with pulleys)
    created_ns: int = 0                  # creation time, ns since the Unix epoch: the log epoch of plan.mcap

    def __post_init__(self) -> None:
        for name in (*(f.name for f in plan_fields()), "waypoint_times_s"):
            value = getattr(self, name)
            if value is not None:
                view = np.asarray(value).view()
                view.flags.writeable = False
                object.__setattr__(self, name, view)

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if self.n_samples else 0.0

    @property
    def adjusting_m(self) -> np.ndarray:
        """d = L - D, the paper's adjusting length (N, n), m."""
        return self.length_m - self.chord_m

    @property
    def has_winches(self) -> bool:
        return any(c.winch is not None for c in self.robot.cables)

    def stiffness_stats(self) -> dict | None:
        """The smallest kmin_Npm and f1_hz over the verified samples with their times; None when not computed."""
        if self.f1_hz is None or self.kmin_Npm is None or not np.isfinite(self.f1_hz).any():
            return None
        out = {}
        for name, v in (("kmin_Npm", self.kmin_Npm), ("f1_hz", self.f1_hz)):
            k = int(np.nanargmin(v))
            out[name] = {"min": float(v[k]), "t_s": float(self.t_s[k])}
        out["note"] = "cables' own mass and vibration not modelled"
        return out

    def error_stats_mm(self) -> dict:
        """max, mean and 95th percentile of the verified positioning error (mm); None when nothing was verified."""
        e = self.err_mm[np.isfinite(self.err_mm)]
        if e.size == 0:
            return {"max": None, "mean": None, "p95": None, "verified_samples": 0}
        return {"max": float(e.max()), "mean": float(e.mean()), "p95": float(np.percentile(e, 95)),
                "verified_samples": int(e.size)}


def winch_setpoints(robot: Robot, length_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drum angle (rad) and encoder counts (int64) for unstrained lengths (N, n).

    The winch is commanded L_cmd = L - length_offset (the robot file's per-cable offset, 0 by default); the drum
    angle is L_cmd / r (0 rad at zero commanded length); counts = round(angle / 2 pi * counts_per_rev * gear).
    Cables without a winch get NaN and 0.
    """
    length_cmd = commanded_length(robot, length_m)
    rad = np.full(length_cmd.shape, np.nan)
    counts = np.zeros(length_cmd.shape, dtype=np.int64)
    for i, c in enumerate(robot.cables):
        if c.winch is not None:
            rad[:, i] = length_cmd[:, i] / c.winch.drum_radius_m
            counts[:, i] = np.rint(length_cmd[:, i] * c.winch.counts_per_metre()).astype(np.int64)
    return rad, counts


def commanded_length(robot: Robot, length_m: np.ndarray) -> np.ndarray:
    """The length the winches are commanded, L_cmd = L - length_offset (N, n), m, for unstrained lengths L."""
    return np.asarray(length_m, dtype=float) - robot.length_offset_m[None, :]
