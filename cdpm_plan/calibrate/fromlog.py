"""Measurements from an execution log and a tracker's CSV: `cdpm calibrate ROBOT --log execute.mcap --tracker T.csv`.

Rule (docs/calibration.md). A *dwell* of the log is a maximal run of cycles, every PLC executing the plan, where
every cable's planned (commanded) length moves slower than ``DWELL_SPEED_MPS`` (1 mm/s) between cycles, lasting at
least ``min_dwell_s`` of plan time. (Not "constant": with the default ``smooth`` objective the tensions, hence the
lengths, keep relaxing by millimetres for a second or two after the platform stops; with ``centroid`` they are
constant.) Its *settled part* is its second half (plan time): the winches and the platform have had the first half
to settle. Over the settled part the encoders' lengths (the commanded-length domain, L_true = L_cmd +
length_offset: what the winches really paid out) and the load cells are averaged; every encoder must follow its
setpoint there within ``SETTLED_TOLERANCE_M`` (0.1 mm), or the dwell is an error. The tracker's rows whose ``t_s``
falls in the settled part's plan-time span are averaged into the measured pose.

Time base: the tracker's ``t_s`` is plan time, the execution log's: seconds since the rig started the plan's first
sample (t = 0 at sample 0). The tracker CSV: ``t_s, x_m, y_m, z_m`` and optionally all of ``alpha_rad, beta_rad,
gamma_rad``, rows in non-decreasing time. Every problem is one line naming the file (and line and column).
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..description.robot import Robot
from ..errors import InputError
from .measurements import ANGLE_COLUMNS, POSITION_COLUMNS, Measurements, csv_rows, finite_cell

DWELL_SPEED_MPS = 1e-3         # planned lengths slower than this: the platform is planned still
STEP_TOLERANCE_M = 1e-6        # a step below this is still whatever its time step (float round-off)
SETTLED_TOLERANCE_M = 1e-4     # an encoder off its setpoint by more than this in the second half: not settled
DEFAULT_MIN_DWELL_S = 1.0
TRACKER_COLUMNS = ("t_s", *POSITION_COLUMNS, *ANGLE_COLUMNS)


@dataclass(frozen=True)
class Tracker:
    """A tracker's rows: t_s (N,) s plan time, position_m (N, 3), angle_rad (N, 3) or None, the line of every row
    (N,), the file's path and sha256."""

    t_s: np.ndarray
    position_m: np.ndarray
    angle_rad: np.ndarray | None
    lines: np.ndarray
    path: str
    sha256: str


@dataclass(frozen=True)
class Dwell:
    """One dwell of the log: its cycles [first, last] (the whole dwell) and the settled part's cycles
    [settled, last], with their plan times."""

    first: int
    settled: int
    last: int
    t_start_s: float
    t_settled_s: float
    t_end_s: float


def read_tracker(path: str | Path) -> Tracker:
    """Read and validate a tracker CSV (module docstring); InputError naming the file, line and column."""
    p = Path(path)
    raw, rows = csv_rows(p, "t_s, x_m, y_m, z_m")
    header = [h.strip() for h in rows[0]]
    for j, name in enumerate(header):
        if name not in TRACKER_COLUMNS:
            raise InputError(f"{p}: line 1, column {j + 1}: unknown column '{name}' (expected t_s, x_m, y_m, z_m"
                             f"[, alpha_rad, beta_rad, gamma_rad])", file=str(p), line=1, column=name)
        if header.index(name) != j:
            raise InputError(f"{p}: line 1, column {j + 1}: '{name}' is given twice", file=str(p), line=1,
                             column=name)
    for name in ("t_s", *POSITION_COLUMNS):
        if name not in header:
            raise InputError(f"{p}: line 1: missing column '{name}'", file=str(p), line=1, column=name)
    angles = [a for a in ANGLE_COLUMNS if a in header]
    if angles and len(angles) != 3:
        absent = next(a for a in ANGLE_COLUMNS if a not in header)
        raise InputError(f"{p}: line 1: missing column '{absent}' (give all three angles or none)", file=str(p),
                         line=1, column=absent)
    data: list[list[float]] = []
    lines: list[int] = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise InputError(f"{p}: line {line_no}: {len(row)} fields, the header has {len(header)}", file=str(p),
                             line=line_no)
        vals = []
        for name, cell in zip(header, row):
            vals.append(finite_cell(p, line_no, name, cell.strip()))
        if data and vals[header.index("t_s")] < data[-1][header.index("t_s")]:
            raise InputError(f"{p}: line {line_no}, column t_s: time goes back ({vals[header.index('t_s')]:g} s "
                             f"after {data[-1][header.index('t_s')]:g} s)", file=str(p), line=line_no,
                             column="t_s")
        data.append(vals)
        lines.append(line_no)
    if not data:
        raise InputError(f"{p}: line 2: no tracker rows", file=str(p), line=2)
    a = np.array(data, float)
    col = {name: a[:, j] for j, name in enumerate(header)}
    return Tracker(t_s=col["t_s"], position_m=np.column_stack([col[c] for c in POSITION_COLUMNS]),
                   angle_rad=np.column_stack([col[c] for c in ANGLE_COLUMNS]) if angles else None,
                   lines=np.array(lines), path=str(p), sha256=hashlib.sha256(raw).hexdigest())


def find_dwells(t_s: np.ndarray, planned_m: np.ndarray, min_dwell_s: float) -> list[Dwell]:
    """Dwells of cycles with plan times t_s (N,) and planned lengths (N, n): runs of cycles where every step of
    every cable's planned length is below DWELL_SPEED_MPS x its plan-time step (or STEP_TOLERANCE_M), at least
    min_dwell_s long (module docstring)."""
    if t_s.size < 2:
        return []
    step = np.abs(np.diff(planned_m, axis=0)).max(axis=1)
    still = step <= DWELL_SPEED_MPS * np.maximum(np.diff(t_s), 0.0) + STEP_TOLERANCE_M   # interval k -> k+1
    edges = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    out: list[Dwell] = []
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):   # intervals a..b-1: cycles a..b
        if t_s[b] - t_s[a] < min_dwell_s:
            continue
        settled = a + int(np.searchsorted(t_s[a:b + 1], 0.5 * (t_s[a] + t_s[b])))
        out.append(Dwell(int(a), settled, int(b), float(t_s[a]), float(t_s[settled]), float(t_s[b])))
    return out


def measurements_from_log(robot: Robot, log_path: str | Path, tracker_path: str | Path,
                          min_dwell_s: float = DEFAULT_MIN_DWELL_S) -> Measurements:
    """Measurements, one row per dwell of the execution log ``log_path`` (of ``robot``'s cables), joined by plan
    time with the tracker CSV ``tracker_path`` (module docstring). InputError (exit 2) for a log without dwells, a
    dwell that did not settle, a dwell the tracker does not cover, a log of other cables."""
    from ..rig.log import read_execution_log

    if not (math.isfinite(min_dwell_s) and min_dwell_s > 0):
        raise InputError(f"min_dwell_s = {min_dwell_s} must be a positive number of seconds", key="min_dwell_s")
    lp = str(log_path)
    log = read_execution_log(log_path)
    if tuple(log.cable_names) != tuple(robot.cable_names):
        raise InputError(f"{lp}: its cables ({', '.join(log.cable_names) or 'none'}) are not the robot's "
                         f"({', '.join(robot.cable_names)})", file=lp)
    run = np.zeros(0, bool)
    if log.sample.size:
        run = np.all(log.sample >= 0, axis=1) & np.all(np.isfinite(log.t_s), axis=1)
    rows = np.flatnonzero(run)
    t = log.t_s[rows].mean(axis=1) if rows.size else np.zeros(0)
    dwells = find_dwells(t, log.length_planned_m[rows], min_dwell_s) if rows.size else []
    if not dwells:
        raise InputError(f"{lp}: no dwell of at least {min_dwell_s:g} s in {t.size} executing cycles "
                         f"(the plan never held its lengths that long)", file=lp)
    tracker = read_tracker(tracker_path)
    tp = tracker.path
    labels, pos, ang, lcmd, ten, lines = [], [], [], [], [], []
    for k, d in enumerate(dwells):
        cyc = rows[d.settled:d.last + 1]
        enc = log.length_measured_m[cyc]
        lag = np.abs(enc - log.length_planned_m[cyc]).max(axis=0)
        if lag.max() > SETTLED_TOLERANCE_M:
            c = int(np.argmax(lag))
            raise InputError(f"{lp}: dwell {k + 1} (t = {d.t_start_s:.3f}..{d.t_end_s:.3f} s): cable "
                             f"{robot.cable_names[c]}'s encoder is {lag[c] * 1e3:.3g} mm off its setpoint in the "
                             f"dwell's second half (more than {SETTLED_TOLERANCE_M * 1e3:g} mm): the winch did not "
                             f"settle", file=lp, t_s=d.t_settled_s, cable=robot.cable_names[c])
        inside = np.flatnonzero((tracker.t_s >= d.t_settled_s) & (tracker.t_s <= d.t_end_s))
        if inside.size == 0:
            before = np.flatnonzero(tracker.t_s < d.t_settled_s)
            line = int(tracker.lines[before[-1]] if before.size else tracker.lines[0])
            span = f"{tracker.t_s[0]:g}..{tracker.t_s[-1]:g} s"
            raise InputError(f"{tp}: line {line}, column t_s: no tracker row in the settled part of dwell {k + 1} "
                             f"of {Path(lp).name} (t = {d.t_settled_s:.3f}..{d.t_end_s:.3f} s plan time; the "
                             f"tracker covers {span})", file=tp, line=line, column="t_s", t_s=d.t_settled_s)
        labels.append(f"D{k + 1}@{d.t_settled_s:.2f}s")
        pos.append(tracker.position_m[inside].mean(axis=0))
        if tracker.angle_rad is not None:
            a = tracker.angle_rad[inside]
            a0 = a[0]
            ang.append(a0 + np.mean(np.angle(np.exp(1j * (a - a0))), axis=0))   # about the first: no wrap at pi
        lcmd.append(enc.mean(axis=0))
        ten.append(_nanmean(log.tension_measured_N[cyc]))
        lines.append(int(tracker.lines[inside[0]]))
    tension = np.array(ten)
    has = np.isfinite(tension).all(axis=0)
    tension[:, ~has] = np.nan
    log_sha = hashlib.sha256(Path(log_path).read_bytes()).hexdigest()
    return Measurements(labels=tuple(labels), position_m=np.array(pos),
                        angle_rad=np.array(ang) if tracker.angle_rad is not None else None,
                        length_cmd_m=np.array(lcmd), tension_N=tension if has.any() else None,
                        lines=tuple(lines), path=tp, sha256=tracker.sha256,
                        source=f"{Path(lp).name} sha256 {log_sha} + {Path(tp).name}")


def _nanmean(a: np.ndarray) -> np.ndarray:
    """Column means over the finite entries (NaN for a column without any)."""
    ok = np.isfinite(a)
    count = ok.sum(axis=0)
    total = np.where(ok, a, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)
