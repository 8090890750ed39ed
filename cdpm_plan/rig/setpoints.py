"""What the rig streams: per-sample winch setpoints of every cable on one uniform time base.

Encoder zero: ``counts = round(length_m * Winch.counts_per_metre())``, i.e. count 0 is an unstrained length of
0 m and counts grow as cable is paid out. Homing on the rig sets each encoder's offset so that this holds at the
home pose (docs/plc-protocol.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.robot import Robot
from ..errors import InputError

DINT_MAX = 2**31 - 1


def _frozen(a: np.ndarray, dtype: type) -> np.ndarray:
    a = np.array(a, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Setpoints:
    """Setpoints of ``n`` cables at ``N`` samples taken every ``1 / rate_hz`` s.

    ``t_s`` (N,) s; ``length_m`` (N, n) unstrained lengths, m; ``tension_N`` (N, n) planned anchor tensions
    (feed-forward and the expected load-cell reading), N; ``counts`` (N, n) int64 encoder counts;
    ``robot_sha256`` the hash of the robot file the plan was made for. Optional, for the execution log's scene:
    ``pose`` (N, 6) the planned platform poses (m, rad) and ``epoch_ns`` the plan's log epoch (plan.mcap's log
    times are epoch_ns + t; 0 when unknown).
    """

    rate_hz: float
    t_s: np.ndarray
    cable_names: tuple[str, ...]
    length_m: np.ndarray
    tension_N: np.ndarray
    counts: np.ndarray
    robot_sha256: str
    pose: np.ndarray | None = None
    epoch_ns: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t_s", _frozen(self.t_s, float))
        object.__setattr__(self, "length_m", _frozen(self.length_m, float))
        object.__setattr__(self, "tension_N", _frozen(self.tension_N, float))
        object.__setattr__(self, "counts", _frozen(self.counts, np.int64))
        object.__setattr__(self, "cable_names", tuple(self.cable_names))
        n_samples, n_cables = self.n_samples, len(self.cable_names)
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputError(f"setpoints: rate_hz = {self.rate_hz} is not a positive number")
        if self.t_s.ndim != 1 or n_samples < 2:
            raise InputError(f"setpoints: t_s must have at least 2 samples, has shape {self.t_s.shape}")
        for name in ("length_m", "tension_N", "counts"):
            a = getattr(self, name)
            if a.shape != (n_samples, n_cables):
                raise InputError(f"setpoints: {name} has shape {a.shape}, expected ({n_samples}, {n_cables})")
        if self.pose is not None:
            object.__setattr__(self, "pose", _frozen(self.pose, float))
            if self.pose.shape != (n_samples, 6):
                raise InputError(f"setpoints: pose has shape {self.pose.shape}, expected ({n_samples}, 6)")
        for name in ("t_s", "length_m", "tension_N") + (("pose",) if self.pose is not None else ()):
            bad = np.argwhere(~np.isfinite(getattr(self, name)))
            if bad.size:
                raise InputError(f"setpoints: {name} is not finite at sample {int(bad[0][0])}")
        dt = np.diff(self.t_s)
        bad = np.flatnonzero(np.abs(dt * self.rate_hz - 1.0) > 1e-6)
        if bad.size:
            k = int(bad[0])
            raise InputError(f"setpoints: t_s step at sample {k + 1} is {dt[k]:.9g} s, expected 1/rate_hz = "
                             f"{1.0 / self.rate_hz:.9g} s")

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def n_cables(self) -> int:
        return len(self.cable_names)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])


def counts_per_metre(robot: Robot) -> np.ndarray:
    """Encoder counts per metre of every cable, (n_cables,). Raises InputError for a cable without a winch."""
    missing = [c.name for c in robot.cables if c.winch is None]
    if missing:
        raise InputError(f"{robot.source or robot.name}: cable {missing[0]} has no winch: the rig needs one per cable")
    return np.array([c.winch.counts_per_metre() for c in robot.cables])


def setpoints_from_lengths(robot: Robot, t_s: np.ndarray, length_m: np.ndarray, tension_N: np.ndarray,
                           rate_hz: float) -> Setpoints:
    """Setpoints from unstrained lengths (N, n) m and anchor tensions (N, n) N on the time base ``t_s`` (N,) s.

    Counts are ``round(length_m * counts_per_metre)`` of each cable's winch (the encoder zero of this module).
    """
    cpm = counts_per_metre(robot)
    length = np.asarray(length_m, dtype=float)
    with np.errstate(invalid="ignore"):
        raw = np.rint(length * cpm)
    if np.any(np.abs(np.nan_to_num(raw)) > DINT_MAX):
        k, i = np.argwhere(np.abs(np.nan_to_num(raw)) > DINT_MAX)[0]
        raise InputError(f"setpoints: cable {robot.cable_names[i]} at sample {k}: {length[k, i]} m is "
                         f"{raw[k, i]:.0f} counts, beyond the PLC's DINT range")
    return Setpoints(rate_hz=float(rate_hz), t_s=t_s, cable_names=robot.cable_names, length_m=length,
                     tension_N=tension_N, counts=np.nan_to_num(raw).astype(np.int64), robot_sha256=robot.sha256)


def synthetic_setpoints(robot: Robot, duration_s: float, rate_hz: float, *, amplitude_m: float = 0.05,
                        tension_N: float = 200.0, centre_m: tuple[float, float, float] = (0.0, 0.0, 1.5)) -> Setpoints:
    """A smooth stand-in plan for tests, benchmarks and dry runs of the rig (not a planned motion).

    The platform (orientation fixed) moves on a horizontal circle of radius ``amplitude_m`` about ``centre_m``
    with a speed profile ``s(t) = 10 u^3 - 15 u^4 + 6 u^5`` (u = t / duration), so that it starts and stops at
    rest; lengths are the straight chords |A_i - (P + b_i)|, tensions ``tension_N`` modulated by +-10 %.
    """
    n = max(int(round(duration_s * rate_hz)) + 1, 2)
    t = np.arange(n) / rate_hz
    u = t / t[-1]
    s = 2.0 * np.pi * (10 * u**3 - 15 * u**4 + 6 * u**5)
    p = np.asarray(centre_m, float) + amplitude_m * np.stack([np.cos(s) - 1.0, np.sin(s), 0.0 * s], axis=1)
    chords = robot.anchor_world_m[None, :, :] - (p[:, None, :] + robot.attach_platform_m[None, :, :])
    length = np.linalg.norm(chords, axis=2)
    phase = np.arange(robot.n_cables) * (2.0 * np.pi / robot.n_cables)
    tension = tension_N * (1.0 + 0.1 * np.sin(s[:, None] + phase[None, :]))
    return setpoints_from_lengths(robot, t, length, tension, rate_hz)
