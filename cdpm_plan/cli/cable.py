"""`cdpm cable`: the single-cable calculator, one cable from options or a batch of cases from a CSV file.

Conventions (docs/conventions.md): span = horizontal distance anchor-attachment (m, >= 0), dz = z_attachment -
z_anchor (m), forces on the platform (Tx >= 0 toward the anchor, Tz up), Tplat/Tanchor the tension magnitudes at the
platform and anchor ends, sag_m the largest vertical distance of the cable below its chord.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import click
import numpy as np

from ..cable import NO_SOLUTION, STATUS, get_model
from ..conventions import STANDARD_GRAVITY
from ..errors import CableModelError, InfeasiblePlanError, InputError
from ..registry import CABLE_MODELS

INPUT_COLUMNS = ("span_m", "dz_m", "rho_kgpm", "E_Pa", "A_m2", "L_m", "Tx_N")
OUTPUT_COLUMNS = INPUT_COLUMNS + ("Tz_N", "Tplat_N", "Tanchor_N", "sag_m", "status")
PULLEY_COLUMNS = ("R_m", "inlet")                  # optional batch columns: a swivel pulley at the anchor
PULLEY_OUTPUTS = ("wrap_rad", "ex_m", "ez_m")      # its wrap and exit point (the anchor at the origin)


def solve_cases(model_name: str, span_m, dz_m, w_Npm, ea_N, length_m, tx_N,
                gravity_mps2: float = STANDARD_GRAVITY, radius_m=None, sign=None) -> dict[str, np.ndarray]:
    """Solve cables given either L (where length_m is finite) or Tx (where tx_N is finite), 1-D arrays.

    Returns arrays L_m, Tx_N, Tz_N, Tplat_N, Tanchor_N, sag_m (NaN where unsolved) and status (int8 codes).
    The model (a registered name) is taken at gravity_mps2 (m/s^2), as the planner takes it at the robot's g.
    radius_m, sign (1-D, optional): a swivel pulley at the anchor (radius 0: none; sign +1 inlet below, -1 above);
    then also wrap_rad, ex_m, ez_m (the exit point, anchor at the origin), L counts from the anchor and Tanchor is
    the tension at the exit point.
    """
    if radius_m is not None and np.any(np.asarray(radius_m, float) > 0):
        from ._cable_pulley import solve_pulley_cases
        return solve_pulley_cases(model_name, span_m, dz_m, w_Npm, ea_N, length_m, tx_N, gravity_mps2, radius_m,
                                  sign)
    model = get_model(model_name).with_gravity(gravity_mps2)
    span, dz, w, ea, length, tx = (np.asarray(v, dtype=float) for v in (span_m, dz_m, w_Npm, ea_N, length_m, tx_N))
    n = span.size
    out_l, out_tx, out_tz = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    status = np.zeros(n, dtype=np.int8)
    by_length = np.isfinite(length)
    if by_length.any():
        i = np.flatnonzero(by_length)
        t, z, s = model.tx_from_length(length[i], span[i], dz[i], w[i], ea[i])
        out_l[i], out_tx[i], out_tz[i], status[i] = length[i], t, z, s
    if (~by_length).any():
        i = np.flatnonzero(~by_length)
        state, s = model.tz_and_length_status(tx[i], span[i], dz[i], w[i], ea[i])
        out_l[i], out_tx[i], out_tz[i], status[i] = state.length_m, tx[i], state.tz_N, s
    ok = status == 0
    sag = np.full(n, np.nan)
    if ok.any():
        sag[ok] = model.sag_m(out_tx[ok], out_tz[ok], out_l[ok], span[ok], dz[ok], w[ok], ea[ok])
    bad = ~ok
    for a in (out_l, out_tx, out_tz):
        a[bad] = np.nan
    out_l[bad & by_length] = length[bad & by_length]
    out_tx[bad & ~by_length] = tx[bad & ~by_length]
    return {"L_m": out_l, "Tx_N": out_tx, "Tz_N": out_tz, "Tplat_N": np.hypot(out_tx, out_tz),
            "Tanchor_N": np.hypot(out_tx, out_tz + w * out_l), "sag_m": sag, "status": status}


def _check_number(name: str, value: float, where: str, label: str | None = None) -> None:
    """Raise InputError unless ``value`` is allowed for column ``name`` (shown as ``label``)."""
    rules = {"span_m": (lambda v: v >= 0, "must be >= 0"), "rho_kgpm": (lambda v: v >= 0, "must be >= 0"),
             "E_Pa": (lambda v: v > 0, "must be > 0"), "A_m2": (lambda v: v > 0, "must be > 0"),
             "L_m": (lambda v: v > 0, "must be > 0"), "Tx_N": (lambda v: v > 0, "must be > 0")}
    label = label or name
    if math.isnan(value) or (math.isinf(value) and name != "E_Pa"):
        raise InputError(f"{where}{label} = {value} is not a finite number", key=name)
    rule = rules.get(name)
    if rule and not rule[0](value):
        raise InputError(f"{where}{label} = {value:g} {rule[1]}", key=name)


def _read_cases(path: Path) -> tuple[list[list[str]], dict[str, np.ndarray]]:
    """Parse CASES.csv: rows as text (for echoing) and float columns (NaN for the empty L_m or Tx_N)."""
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"{path}: cannot read: {err}", path=str(path)) from err
    if not rows:
        raise InputError(f"{path}: empty file, expected the header {','.join(INPUT_COLUMNS)}", path=str(path))
    header = [h.strip() for h in rows[0]]
    pulleys = [c for c in PULLEY_COLUMNS if c in header]
    if sorted(header) != sorted(INPUT_COLUMNS + tuple(pulleys)) or len(pulleys) == 1:
        missing = [c for c in INPUT_COLUMNS + (PULLEY_COLUMNS if pulleys else ()) if c not in header]
        extra = [c for c in header if c not in INPUT_COLUMNS + PULLEY_COLUMNS]
        raise InputError(f"{path}:1: header must be {','.join(INPUT_COLUMNS)} (and optionally "
                         f"{','.join(PULLEY_COLUMNS)}) (missing: {', '.join(missing) or '-'};"
                         f" unknown: {', '.join(extra) or '-'})", path=str(path))
    order = [header.index(c) for c in INPUT_COLUMNS]
    body = [r for r in rows[1:] if any(cell.strip() for cell in r)]
    line_of = [k + 2 for k, r in enumerate(rows[1:]) if any(cell.strip() for cell in r)]
    cols = {c: np.empty(len(body)) for c in INPUT_COLUMNS}
    text_rows = []
    for k, (row, line) in enumerate(zip(body, line_of)):
        where = f"{path}:{line}: "
        if len(row) != len(header):
            raise InputError(f"{where}expected {len(header)} fields, found {len(row)}", path=str(path))
        cells = [row[j].strip() for j in order]
        text_rows.append(cells)
        for name, cell in zip(INPUT_COLUMNS, cells):
            if cell == "" and name in ("L_m", "Tx_N"):
                cols[name][k] = np.nan
                continue
            try:
                value = float(cell)
            except ValueError:
                raise InputError(f"{where}{name} = {cell!r} is not a number", path=str(path), key=name) from None
            _check_number(name, value, where)
            cols[name][k] = value
        if (cells[5] == "") == (cells[6] == ""):
            raise InputError(f"{where}give exactly one of L_m and Tx_N (the other empty)", path=str(path))
        if pulleys:
            radius, inlet = (row[header.index(c)].strip() for c in PULLEY_COLUMNS)
            cols.setdefault("R_m", np.zeros(len(body)))[k], cols.setdefault("sign", np.ones(len(body)))[k] = \
                _pulley(radius, inlet, where)
            text_rows[-1] += [radius, inlet]
    return text_rows, cols


def _pulley(radius: str, inlet: str, where: str, labels: tuple[str, str] = PULLEY_COLUMNS) -> tuple[float, float]:
    """(R_m, sign) of a batch row's or the options' pulley: empty radius = none; radius > 0, finite; inlet
    below (sign +1, the default) or above (-1)."""
    if radius == "":
        if inlet:
            raise InputError(f"{where}{labels[1]} = {inlet!r} without {labels[0]}", key=labels[1])
        return 0.0, 1.0
    try:
        value = float(radius)
    except ValueError:
        raise InputError(f"{where}{labels[0]} = {radius!r} is not a number", key=labels[0]) from None
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{where}{labels[0]} = {radius} must be a positive finite number", key=labels[0])
    if inlet not in ("", "below", "above"):
        raise InputError(f"{where}{labels[1]} = {inlet!r} is not one of below, above", key=labels[1])
    return value, -1.0 if inlet == "above" else 1.0


def _fmt(v: float) -> str:
    return "" if not np.isfinite(v) else f"{v:.12g}"


def _batch(cases: Path, output: Path, model: str, gravity: float) -> None:
    text_rows, cols = _read_cases(cases)
    w = cols["rho_kgpm"] * gravity
    ea = cols["E_Pa"] * cols["A_m2"]
    res = solve_cases(model, cols["span_m"], cols["dz_m"], w, ea, cols["L_m"], cols["Tx_N"], gravity,
                      cols.get("R_m"), cols.get("sign"))
    tokens = {code: STATUS[code][0] for code in STATUS}
    pulleys = "R_m" in cols
    lines = [",".join(OUTPUT_COLUMNS + ((PULLEY_COLUMNS + PULLEY_OUTPUTS) if pulleys else ()))]
    computed = [res[k].tolist() for k in ("L_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N", "sag_m")]
    extra = [res[k].tolist() if k in res else [0.0] * len(text_rows) for k in PULLEY_OUTPUTS] if pulleys else []
    status = res["status"].tolist()
    for k, cells in enumerate(text_rows):
        ok = status[k] == 0
        l_txt = cells[5] or (_fmt(computed[0][k]) if ok else "")
        tx_txt = cells[6] or (_fmt(computed[1][k]) if ok else "")
        rest = [_fmt(c[k]) if ok else "" for c in computed[2:]]
        more = cells[7:9] + [_fmt(c[k]) if ok else "" for c in extra] if pulleys else []
        lines.append(",".join(cells[:5] + [l_txt, tx_txt] + rest + [tokens[status[k]]] + more))
    try:
        output.write_text("\n".join(lines) + "\n")
    except OSError as err:
        raise InputError(f"{output}: cannot write: {err}", path=str(output)) from err
    n_bad = sum(1 for s in status if s != 0)
    click.echo(f"{output}: {len(status)} rows, {len(status) - n_bad} solved, {n_bad} without solution")
    if n_bad:
        first = next(k for k, s in enumerate(status) if s != 0)
        raise InfeasiblePlanError(f"{cases}: {n_bad} of {len(status)} cases have no solution (first: case {first + 1}:"
                                  f" {STATUS[status[first]][1]})", path=str(cases))


def _single(span: float, dz: float, rho: float, young: float, area: float, length: float | None,
            tx: float | None, model: str, gravity: float, as_json: bool, radius: float | None = None,
            inlet: str | None = None) -> None:
    for name, label, value in (("span_m", "--span", span), ("dz_m", "--dz", dz), ("rho_kgpm", "--rho", rho),
                               ("E_Pa", "--E", young), ("A_m2", "--area", area), ("L_m", "--length", length),
                               ("Tx_N", "--tx", tx)):
        if value is not None:
            _check_number(name, value, "", label)
    w, ea = rho * gravity, young * area
    r, sign = _pulley("" if radius is None else repr(radius), inlet or "", "", ("--pulley-radius", "--inlet"))
    res = solve_cases(model, [span], [dz], [w], [ea], [np.nan if length is None else length],
                      [np.nan if tx is None else tx], gravity, [r], [sign])
    code = int(res["status"][0])
    if code != 0:
        msg = f"cable ({model}): {STATUS[code][1]} (span = {span:g} m, dz = {dz:g} m, " + \
              (f"L = {length:g} m)" if length is not None else f"Tx = {tx:g} N)")
        raise (InfeasiblePlanError if code in NO_SOLUTION else CableModelError)(msg)
    values = {"model": model, "span_m": span, "dz_m": dz, "w_Npm": w, "EA_N": ea}
    values.update({k: float(res[k][0]) for k in ("L_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N", "sag_m")})
    if r > 0:
        values.update({"R_m": r, "inlet": inlet or "below"})
        values.update({k: float(res[k][0]) for k in PULLEY_OUTPUTS})
    values["status"] = "ok"
    if as_json:   # strict JSON: an inextensible cable's EA_N = inf becomes null
        click.echo(json.dumps({k: None if isinstance(v, float) and not math.isfinite(v) else v
                               for k, v in values.items()}, allow_nan=False))
        return
    for key, value in values.items():
        click.echo(f"{key:<10} {value if isinstance(value, str) else _fmt(value) or f'{value:g}'}")


@click.command()
@click.option("--span", type=float, help="Horizontal distance anchor-attachment (m, >= 0).")
@click.option("--dz", type=float, help="z_attachment - z_anchor (m; negative when the platform hangs below).")
@click.option("--rho", type=float, help="Linear density (kg/m).")
@click.option("--E", "young", type=float, help="Young's modulus (Pa; inf for an inextensible cable).")
@click.option("--area", type=float, help="Cross-section (m^2).")
@click.option("--length", type=float, help="Unstrained length L (m): solve for the forces.")
@click.option("--tx", type=float, help="Horizontal force Tx on the platform (N): solve for L and Tz.")
@click.option("--model", type=click.Choice(CABLE_MODELS.names()), default="exact", show_default=True,
              help="Cable model.")
@click.option("--gravity", type=float, default=STANDARD_GRAVITY, show_default=True, help="g (m/s^2).")
@click.option("--pulley-radius", "radius", type=float,
              help="A swivel pulley at the anchor: wheel radius (m, to the cable's centreline); L counts from the "
                   "anchor, where the cable first touches the wheel.")
@click.option("--inlet", type=click.Choice(["below", "above"]),
              help="Where the cable reaches the pulley from (with --pulley-radius; default below).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (single mode).")
@click.option("--cases", type=click.Path(dir_okay=False, path_type=Path),
              help="Batch mode: CSV with columns span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N (one of L_m, Tx_N empty) "
                   "and optionally R_m,inlet (a pulley; empty R_m: none).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), help="Batch mode: results CSV.")
def cable(span, dz, rho, young, area, length, tx, model, gravity, radius, inlet, as_json, cases, output) -> None:
    """Size one cable (L from Tx or Tx from L) or a batch of cases; prints L, Tx, Tz, both end tensions, sag.

    Exit status: 0 all solved, 2 invalid input or file, 3 a cable (or any case) without solution.
    """
    if not (gravity > 0 and math.isfinite(gravity)):
        raise click.BadParameter(f"--gravity = {gravity} must be a positive number", param_hint="--gravity")
    single = {"--span": span, "--dz": dz, "--rho": rho, "--E": young, "--area": area, "--length": length,
              "--tx": tx, "--pulley-radius": radius, "--inlet": inlet}
    if cases is not None:
        given = [k for k, v in single.items() if v is not None]
        if given:
            raise click.UsageError(f"--cases does not combine with {', '.join(given)}")
        if output is None:
            raise click.UsageError("--cases needs -o RESULTS.csv")
        _batch(cases, output, model, gravity)
        return
    if output is not None:
        raise click.UsageError("-o is for batch mode (--cases)")
    missing = [k for k in ("--span", "--dz", "--rho", "--E", "--area") if single[k] is None]
    if missing:
        raise click.UsageError(f"missing {', '.join(missing)} (or use --cases)")
    if (length is None) == (tx is None):
        raise click.UsageError("give exactly one of --length and --tx")
    if inlet is not None and radius is None:
        raise InputError("--inlet needs --pulley-radius", key="inlet")
    _single(span, dz, rho, young, area, length, tx, model, gravity, as_json, radius, inlet)
