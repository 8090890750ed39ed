"""Per-sample CSV tables: platform.csv and cable_<name>.csv (columns named with their units)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..result import Plan

PLATFORM_COLUMNS = ("t_s", "x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad", "err_mm",
                    "vx_mps", "vy_mps", "vz_mps", "valpha_radps", "vbeta_radps", "vgamma_radps")
SIMULATED_COLUMNS = ("xs_m", "ys_m", "zs_m", "alphas_rad", "betas_rad", "gammas_rad")
CABLE_COLUMNS = ("t_s", "L_m", "D_m", "d_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N")
WINCH_COLUMNS = ("winch_rad", "winch_counts")


def format_rows(columns: list[np.ndarray], fmts: list[str], sep: str = ",", end: str = "\n") -> str:
    """Rows of printf-formatted columns as one string: one %-formatting call for the whole table (C speed)."""
    data = np.column_stack(columns)
    if data.shape[0] == 0:
        return ""
    row = sep.join(fmts) + end
    return (row * data.shape[0]) % tuple(data.ravel().tolist())


def _write_csv(path: Path, header: tuple[str, ...], columns: list[np.ndarray], fmts: list[str]) -> None:
    text = ",".join(header) + "\n" + format_rows(columns, fmts)
    if "nan" in text:  # a value not computed (err_mm on samples not verified) is an empty field
        while ",nan," in text:  # overlapping matches need a second pass
            text = text.replace(",nan,", ",,")
        text = text.replace(",nan\n", ",\n")
    path.write_text(text)


def write_platform_table(plan: Plan, path: Path) -> None:
    """platform.csv: t_s, pose (m, rad), err_mm (empty where not verified), velocities (m/s, rad/s) and,
    when verified, the simulated equilibrium pose (xs_m ... gammas_rad, empty where not verified)."""
    cols = [plan.t_s, *plan.pose.T, plan.err_mm, *plan.vel.T]
    fmts = ["%.6f"] + ["%.9f"] * 6 + ["%.9g"] + ["%.9f"] * 6   # err_mm: significant digits, even at 1e-9 mm
    header = PLATFORM_COLUMNS
    if plan.sim_pose is not None:
        cols += list(plan.sim_pose.T)
        fmts += ["%.9f"] * 6
        header = PLATFORM_COLUMNS + SIMULATED_COLUMNS
    _write_csv(path, header, cols, fmts)


def write_cable_tables(plan: Plan, folder: Path) -> list[Path]:
    """cable_<name>.csv for every cable; returns the paths written."""
    paths = []
    d = plan.adjusting_m
    for i, cable in enumerate(plan.robot.cables):
        cols = [plan.t_s, plan.length_m[:, i], plan.chord_m[:, i], d[:, i], plan.tx_N[:, i], plan.tz_N[:, i],
                plan.tension_platform_N[:, i], plan.tension_anchor_N[:, i]]
        fmts = ["%.6f"] + ["%.9f"] * 3 + ["%.6f"] * 4
        header = CABLE_COLUMNS
        if cable.winch is not None:
            cols += [plan.winch_rad[:, i], plan.winch_counts[:, i]]
            fmts += ["%.9f", "%d"]
            header = CABLE_COLUMNS + WINCH_COLUMNS
        p = folder / f"cable_{cable.name}.csv"
        _write_csv(p, header, cols, fmts)
        paths.append(p)
    return paths


def read_table(path: Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Read one of the tables back: column name -> array (empty fields become NaN).

    InputError naming the file when a `required` column is missing or the table is malformed.
    """
    from ..errors import InputError

    try:
        text = Path(path).read_text()
    except OSError as err:
        raise InputError(f"{path}: cannot read ({err.strerror})") from err
    header, _, body = text.partition("\n")
    names = header.strip().split(",")
    missing = [w for w in required if w not in names]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    while ",," in body:   # str.replace does not overlap: ",,," needs a second pass
        body = body.replace(",,", ",nan,")
    body = body.replace(",\n", ",nan\n")
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2) if body.strip() \
            else np.zeros((0, len(names)))
    except ValueError as err:
        raise InputError(f"{path}: unreadable table ({err})") from err
    if data.shape[1] != len(names):
        raise InputError(f"{path}: {data.shape[1]} values per row for {len(names)} columns")
    return {n: data[:, k] for k, n in enumerate(names)}
