"""Measurement files of `cdpm calibrate`: one row per static pose measured on the rig.

Columns: ``pose`` (a label); ``x_m, y_m, z_m`` the measured position of the platform frame's origin (world frame);
optionally all of ``alpha_rad, beta_rad, gamma_rad`` (the measured orientation, the trajectories' convention); for
every cable NAME ``Lcmd_NAME_m``, the length its winch was commanded; optionally ``T_NAME_N``, its load cell's
tension at the anchor. Every problem is one line naming the file, the line and the column.
"""
from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..description.robot import Robot
from ..errors import InputError

POSITION_COLUMNS = ("x_m", "y_m", "z_m")
ANGLE_COLUMNS = ("alpha_rad", "beta_rad", "gamma_rad")


@dataclass(frozen=True)
class Measurements:
    """Measured static poses: labels (N,), position_m (N, 3), angle_rad (N, 3) or None, length_cmd_m (N, n),
    tension_N (N, n) with NaN for cables without a load-cell column (None when no cable has one), the source line
    of each row (N,), the file's path and sha256; ``source``: how the data are named in outputs (default: the
    file's name)."""

    labels: tuple[str, ...]
    position_m: np.ndarray
    angle_rad: np.ndarray | None
    length_cmd_m: np.ndarray
    tension_N: np.ndarray | None
    lines: tuple[int, ...]
    path: str = ""
    sha256: str = ""
    source: str = ""

    @property
    def name(self) -> str:
        """The data's name for outputs: ``source``, else the file's name."""
        return self.source or Path(self.path).name

    @property
    def n_poses(self) -> int:
        return len(self.labels)

    @property
    def tension_cables(self) -> np.ndarray:
        """Indices of the cables with a load cell."""
        if self.tension_N is None:
            return np.zeros(0, dtype=int)
        return np.flatnonzero(np.all(np.isfinite(self.tension_N), axis=0))

    def residuals_per_pose(self, dof: int) -> int:
        """Scalar measurements per pose: 3 positions, 3 angles when measured (rigid platform), the load cells."""
        return 3 + (3 if self.angle_rad is not None and dof == 6 else 0) + int(self.tension_cables.size)

    def subset(self, rows: np.ndarray) -> "Measurements":
        rows = np.asarray(rows, dtype=int)
        return Measurements(labels=tuple(self.labels[k] for k in rows), position_m=self.position_m[rows],
                            angle_rad=None if self.angle_rad is None else self.angle_rad[rows],
                            length_cmd_m=self.length_cmd_m[rows],
                            tension_N=None if self.tension_N is None else self.tension_N[rows],
                            lines=tuple(self.lines[k] for k in rows), path=self.path, sha256=self.sha256,
                            source=self.source)

    def start_poses(self) -> np.ndarray:
        """Measured poses (N, 6) (zero angles where not measured): the fit's first Newton starts."""
        p = np.zeros((self.n_poses, 6))
        p[:, :3] = self.position_m
        if self.angle_rad is not None:
            p[:, 3:] = self.angle_rad
        return p


def expected_columns(robot: Robot) -> tuple[set[str], set[str]]:
    """(required, optional) column names of a measurement file for ``robot``."""
    required = {"pose", *POSITION_COLUMNS} | {f"Lcmd_{c}_m" for c in robot.cable_names}
    optional = set(ANGLE_COLUMNS) | {f"T_{c}_N" for c in robot.cable_names}
    return required, optional


def csv_rows(p: Path, expected: str) -> tuple[bytes, list[list[str]]]:
    """(the file's bytes, its rows) of a UTF-8 CSV file whose first row is a header; InputError naming the file
    (and line 1 with the ``expected`` columns when there is no header)."""
    try:
        raw = p.read_bytes()
    except OSError as err:
        raise InputError(f"{p}: cannot read: {err.strerror or err}", file=str(p)) from err
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise InputError(f"{p}: not UTF-8 text (byte {err.start})", file=str(p)) from err
    rows = list(csv.reader(text.splitlines()))
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise InputError(f"{p}: line 1: no header (expected {expected})", file=str(p), line=1)
    return raw, rows


def finite_cell(p: Path, line_no: int, name: str, cell: str) -> float:
    """The finite number in a CSV cell; InputError naming the file, line and column otherwise."""
    try:
        v = float(cell)
    except ValueError:
        raise InputError(f"{p}: line {line_no}, column {name}: '{cell}' is not a number", file=str(p),
                         line=line_no, column=name) from None
    if not math.isfinite(v):
        raise InputError(f"{p}: line {line_no}, column {name}: {cell} is not finite", file=str(p),
                         line=line_no, column=name)
    return v


def read_measurements(path: str | Path, robot: Robot) -> Measurements:
    """Read and validate a measurement CSV for ``robot``; InputError (one line, file, line, column) otherwise."""
    p = Path(path)
    raw, rows = csv_rows(p, "columns pose, x_m, y_m, z_m, Lcmd_<cable>_m ...")
    header = [h.strip() for h in rows[0]]
    required, optional = expected_columns(robot)
    seen: set[str] = set()
    for j, name in enumerate(header):
        col = j + 1
        if name in seen:
            raise InputError(f"{p}: line 1, column {col}: '{name}' is given twice", file=str(p), line=1,
                             column=name)
        seen.add(name)
        if name not in required | optional:
            raise InputError(f"{p}: line 1, column {col}: unknown column '{name}' "
                             f"(cables: {', '.join(robot.cable_names)})", file=str(p), line=1, column=name)
    missing = sorted(required - seen)
    if missing:
        raise InputError(f"{p}: line 1: missing column '{missing[0]}'", file=str(p), line=1, column=missing[0])
    angles = [a for a in ANGLE_COLUMNS if a in seen]
    if angles and len(angles) != 3:
        absent = [a for a in ANGLE_COLUMNS if a not in seen][0]
        raise InputError(f"{p}: line 1: missing column '{absent}' (give all three angles or none)", file=str(p),
                         line=1, column=absent)
    numeric = [h for h in header if h != "pose"]
    values: dict[str, list[float]] = {h: [] for h in numeric}
    labels: list[str] = []
    lines: list[int] = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise InputError(f"{p}: line {line_no}: {len(row)} fields, the header has {len(header)}",
                             file=str(p), line=line_no)
        for name, cell in zip(header, row):
            cell = cell.strip()
            if name == "pose":
                if not cell:
                    raise InputError(f"{p}: line {line_no}, column pose: empty label", file=str(p), line=line_no,
                                     column="pose")
                labels.append(cell)
                continue
            v = finite_cell(p, line_no, name, cell)
            if name.startswith("Lcmd_") and v <= 0:
                raise InputError(f"{p}: line {line_no}, column {name}: commanded length {v:g} m must be positive",
                                 file=str(p), line=line_no, column=name)
            if name.startswith("T_") and v < 0:
                raise InputError(f"{p}: line {line_no}, column {name}: tension {v:g} N must not be negative",
                                 file=str(p), line=line_no, column=name)
            values[name].append(v)
        lines.append(line_no)
    if not labels:
        raise InputError(f"{p}: line 2: no measurement rows", file=str(p), line=2)
    dup = {lab for lab in labels if labels.count(lab) > 1}
    if dup:
        k = next(i for i, lab in enumerate(labels) if lab in dup and labels.index(lab) != i)
        raise InputError(f"{p}: line {lines[k]}, column pose: label '{labels[k]}' is used twice", file=str(p),
                         line=lines[k], column="pose")
    names = robot.cable_names
    tension = None
    if any(f"T_{c}_N" in seen for c in names):
        tension = np.column_stack([values[f"T_{c}_N"] if f"T_{c}_N" in seen else np.full(len(labels), np.nan)
                                   for c in names])
    return Measurements(labels=tuple(labels), position_m=np.column_stack([values[c] for c in POSITION_COLUMNS]),
                        angle_rad=np.column_stack([values[a] for a in ANGLE_COLUMNS]) if angles else None,
                        length_cmd_m=np.column_stack([values[f"Lcmd_{c}_m"] for c in names]),
                        tension_N=tension, lines=tuple(lines), path=str(p), sha256=hashlib.sha256(raw).hexdigest())


def write_measurements(path: str | Path, robot: Robot, meas: Measurements) -> None:
    """Write measurements as a CSV that ``read_measurements`` reads back (positions to 1e-9 m)."""
    header = ["pose", *POSITION_COLUMNS]
    cols: list[np.ndarray] = [*meas.position_m.T]
    fmts = ["%.9f"] * 3
    if meas.angle_rad is not None:
        header += list(ANGLE_COLUMNS)
        cols += list(meas.angle_rad.T)
        fmts += ["%.9f"] * 3
    header += [f"Lcmd_{c}_m" for c in robot.cable_names]
    cols += list(meas.length_cmd_m.T)
    fmts += ["%.9f"] * robot.n_cables
    for i in meas.tension_cables:
        header.append(f"T_{robot.cable_names[i]}_N")
        cols.append(meas.tension_N[:, i])
        fmts.append("%.4f")
    out = [",".join(header)]
    data = np.column_stack(cols)
    for lab, row in zip(meas.labels, data):
        out.append(",".join([lab] + [f % v for f, v in zip(fmts, row)]))
    Path(path).write_text("\n".join(out) + "\n")
