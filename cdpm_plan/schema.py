"""The fields of a plan, written once: name, unit, shape, dtype, stored resolution, description and where each is
stored. Everything that writes or reads a plan derives from `FIELDS`: the table headers and their number formats,
plan.mcap's message schemas (protobuf and its JSON description), plan.json's column list, both readers (tables and
plan.mcap) and the report's loader.

Shapes: a field of the platform table is (N,) with one column or (N, k) with k columns; a field of the cable
tables is (N, n_cables) with one column per table, or (N, n_cables, k) with k columns per table. Values are stored
rounded to the field's resolution (`decimals` after the point, or `digits` significant digits), so that what is
read back is exactly what `quantize` gives: the round trip plan -> files -> Plan is lossless at that resolution.

Adding a column is one `Field` here (and an optional `np.ndarray | None = None` attribute of the same name on
`Plan`): the writers, readers, MCAP schemas and docs table follow (docs/extending.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

POSE_SUFFIX = ("x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad")


@dataclass(frozen=True)
class Field:
    """One per-sample quantity of a plan.

    name: the Plan attribute (None for a column computed from others, such as d_m);
    table: "platform" or "cable"; columns: the table column(s), one per component;
    unit: SI unit of the values (per column when the components differ, joined by ", ");
    dtype: "f8" or "i8"; decimals / digits: stored resolution (10**-decimals, or significant digits);
    optional: the Plan attribute may be None (then the columns are not written);
    nullable: NaN means "not computed at this sample": an empty CSV field, an absent protobuf field;
    winch_only: written only in the tables of cables with a winch (elsewhere read back as `fill`);
    in_mcap: stored in plan.mcap (otherwise plan.mcap's reader derives it with `derive`);
    derive: computes the field from a Plan-like namespace (robot and the other fields): `quantize` recomputes it
        from the stored values (so that counts are round(L_m counts_per_metre) of the L_m written), and a reader
        derives it where its format does not store it;
    mcap_key: the field's key in the MCAP message (default: the column name for one column, else the name).
    """

    name: str | None
    table: str
    columns: tuple[str, ...]
    unit: str
    description: str
    dtype: str = "f8"
    decimals: int | None = 9
    digits: int | None = None
    optional: bool = False
    nullable: bool = False
    winch_only: bool = False
    in_mcap: bool = True
    derive: Callable | None = None
    fill: float = np.nan
    mcap_key: str | None = None

    @property
    def key(self) -> str:
        """The field's key in plan.mcap messages."""
        if self.mcap_key:
            return self.mcap_key
        return self.columns[0] if len(self.columns) == 1 else str(self.name)

    @property
    def width(self) -> int:
        return len(self.columns)

    @property
    def resolution(self) -> str:
        """The stored resolution, in words (docs)."""
        if self.dtype == "i8":
            return "exact"
        if self.digits is not None:
            return f"{self.digits} significant digits"
        return f"1e-{self.decimals} {self.unit.split(', ')[0]}"

    def shape(self, n_samples: int, n_cables: int) -> tuple[int, ...]:
        """The shape of the Plan array."""
        head = (n_samples,) if self.table == "platform" else (n_samples, n_cables)
        return head if self.width == 1 else head + (self.width,)


def _rates(order: int) -> tuple[str, ...]:
    unit = {1: ("mps", "radps"), 2: ("mps2", "radps2")}[order]
    letter = "v" if order == 1 else "a"
    return tuple(f"{letter}{p.split('_')[0]}_{unit[0] if k < 3 else unit[1]}" for k, p in enumerate(POSE_SUFFIX))


def _adjusting(p) -> np.ndarray:
    return p.length_m - p.chord_m


def _commanded(p) -> np.ndarray:
    from .result import commanded_length

    return commanded_length(p.robot, p.length_m)


def _winch_rad(p) -> np.ndarray:
    from .result import winch_setpoints

    return winch_setpoints(p.robot, p.length_m)[0]


def _winch_counts(p) -> np.ndarray:
    from .result import winch_setpoints

    return winch_setpoints(p.robot, p.length_m)[1]


TIME = Field("t_s", "platform", ("t_s",), "s", "time from the start of the plan (every table starts with it)")

FIELDS: tuple[Field, ...] = (
    TIME,
    Field("pose", "platform", POSE_SUFFIX, "m, rad", "desired pose of the platform (position of the platform frame's "
          "origin, Euler angles R = Rz(alpha) Ry(beta) Rx(gamma))"),
    Field("err_mm", "platform", ("err_mm",), "mm", "verified positioning error |simulated - desired position|; "
          "empty where the sample was not verified", decimals=None, digits=9, nullable=True),
    Field("vel", "platform", _rates(1), "m/s, rad/s", "pose rates (time derivative of the pose)"),
    Field("acc", "platform", _rates(2), "m/s², rad/s²", "second time derivative of the pose"),
    Field("sim_pose", "platform", ("xs_m", "ys_m", "zs_m", "alphas_rad", "betas_rad", "gammas_rad"), "m, rad",
          "the truth simulator's equilibrium pose for the planned lengths; empty where not verified",
          optional=True, nullable=True),
    Field("kmin_Npm", "platform", ("kmin_Npm",), "N/m", "smallest eigenvalue of the translational block of the "
          "platform's stiffness K (the energy Hessian at the verified equilibrium, lengths fixed); empty where not "
          "verified", decimals=None, digits=9, optional=True, nullable=True),
    Field("f1_hz", "platform", ("f1_hz",), "Hz", "lowest natural frequency of the platform on the cables' "
          "quasi-static stiffness (the cables' own mass and vibration are not modelled); empty where not verified",
          decimals=None, digits=9, optional=True, nullable=True),
    Field("length_m", "cable", ("L_m",), "m", "unstrained length to pay out (the sag-aware inverse kinematics)",
          decimals=8),
    Field(None, "cable", ("L_cmd_m",), "m", "length commanded to the winch, L - length_offset (the robot file's "
          "per-cable offset, default 0); the winch angle and counts are computed from it", decimals=8, in_mcap=False,
          derive=_commanded),
    Field("chord_m", "cable", ("D_m",), "m", "chord |AB| from the anchor to the attachment (with a pulley: |EB| from "
          "its exit point E)", decimals=8),
    Field(None, "cable", ("d_m",), "m", "adjusting length L - D (the paper's d; negative when stretch exceeds sag)",
          decimals=8, in_mcap=False, derive=_adjusting),
    Field("tx_N", "cable", ("Tx_N",), "N", "the cable's horizontal pull on the platform, toward the anchor (>= 0)",
          decimals=5),
    Field("tz_N", "cable", ("Tz_N",), "N", "the cable's vertical pull on the platform (up +)", decimals=5),
    Field("tension_platform_N", "cable", ("Tplat_N",), "N", "tension magnitude at the platform", decimals=5),
    Field("tension_anchor_N", "cable", ("Tanchor_N",), "N",
          "tension magnitude at the anchor (what a load cell at the winch reads; with a pulley: at its exit point, "
          "= along the wrap)", decimals=5),
    Field("wrap_rad", "cable", ("wrap_rad",), "rad", "wrap angle on the anchor's swivel pulley (robots with pulleys; "
          "0 for a cable without one)", decimals=9, optional=True),
    Field("exit_m", "cable", ("ex_m", "ey_m", "ez_m"), "m", "exit point E where the cable leaves its pulley, world "
          "frame (robots with pulleys; the anchor for a cable without one)", decimals=9, optional=True),
    Field("winch_rad", "cable", ("winch_rad",), "rad", "drum angle L_cmd / r (cables with a winch)", decimals=8,
          winch_only=True, in_mcap=False, derive=_winch_rad),
    Field("winch_counts", "cable", ("winch_counts",), "counts",
          "encoder counts round(L_cmd counts_per_metre) (cables with a winch; 0 in plan.mcap elsewhere)", dtype="i8",
          decimals=None, winch_only=True, fill=0, derive=_winch_counts),
)
"""Every field, in table column order. Length resolution 1e-8 m: a 24th of the finest bundled encoder count
(0.24 um: paper_prototype, 131072 counts/rev x 10 on a 50 mm drum); tensions 1e-5 N, far below any load cell;
poses 1e-9 m and rad as the trajectory is given; err_mm 9 significant digits (an exact plan's 1e-9 mm must not
read as 0)."""


def table_fields(table: str) -> tuple[Field, ...]:
    """The fields of one table ("platform" or "cable"), in column order (t_s first)."""
    return tuple(f for f in FIELDS if f.table == table or f is TIME)


def by_name(name: str) -> Field:
    """The field of a Plan attribute."""
    for f in FIELDS:
        if f.name == name:
            return f
    raise KeyError(name)


def by_column(column: str) -> Field:
    """The field a table column belongs to."""
    for f in FIELDS:
        if column in f.columns:
            return f
    raise KeyError(column)


def plan_fields() -> tuple[Field, ...]:
    """The fields that are Plan attributes."""
    return tuple(f for f in FIELDS if f.name is not None)


def quantize_values(field: Field, values: np.ndarray) -> np.ndarray:
    """values rounded to the field's stored resolution; NaN kept; -0 written as 0."""
    x = np.asarray(values)
    if field.dtype == "i8":
        return x.astype(np.int64)
    x = np.asarray(x, dtype=float)          # no copy of a float array: the results below are new arrays
    if field.digits is None:
        out = np.round(x, field.decimals)
        out += 0.0                           # -0 -> 0, in place (a second 600,000 x 8 copy cost 10 % of it)
        return out
    out = x + 0.0
    ok = np.isfinite(x) & (x != 0)
    v = x[ok]
    k = field.digits - 1 - np.floor(np.log10(np.abs(v))).astype(np.int64)   # decimals for `digits` significant
    p = 10.0 ** np.abs(k)
    out[ok] = np.where(k >= 0, np.rint(v * p) / p, np.rint(v / p) * p) + 0.0
    return out


def quantize(plan):
    """The Plan with every field at its stored resolution: what writing it and reading it back gives, exactly."""
    from dataclasses import replace

    arrays = {}
    for f in plan_fields():
        v = getattr(plan, f.name)
        if v is None or f.derive is not None:
            continue
        arrays[f.name] = quantize_values(f, v)
    q = replace(plan, **arrays)
    derived = {f.name: quantize_values(f, f.derive(q)) for f in plan_fields() if f.derive is not None}
    return replace(q, **derived) if derived else q


def columns_summary() -> dict[str, dict[str, str]]:
    """For plan.json: table -> column -> unit."""
    out: dict[str, dict[str, str]] = {}
    for table in ("platform", "cable"):
        cols: dict[str, str] = {}
        for f in table_fields(table):
            units = f.unit.split(", ")
            for k, c in enumerate(f.columns):
                cols[c] = units[0] if len(units) == 1 else units[0 if k < 3 else 1]
        out[table] = cols
    return out
