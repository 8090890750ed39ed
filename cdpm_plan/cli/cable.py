"""`cdpm cable`: the single-cable calculator, one cable from options or a batch of cases from a CSV file.

Conventions (docs/conventions.md): span = horizontal distance anchor-attachment (m, >= 0), dz = z_attachment -
z_anchor (m), forces on the platform (Tx >= 0 toward the anchor, Tz up), Tplat/Tanchor the tension magnitudes at the
platform and anchor ends, sag_m the largest vertical distance of the cable below its chord.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import click
import numpy as np

from ..cable import NO_SOLUTION, STATUS
from ..cases import (BEYOND_ELASTIC, ELASTIC_STRAIN_LIMIT, PULLEY_COLUMNS, PULLEY_OUTPUTS, check_values, run_batch,
                     solve_cases)
from ..conventions import STANDARD_GRAVITY
from ..errors import CableModelError, InfeasiblePlanError, InputError
from ..registry import CABLE_MODELS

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


def _batch(cases: Path, output: Path | None, model: str, gravity: float) -> None:
    res = run_batch(cases, output, model, gravity)
    say = (lambda text: click.echo(text, err=True)) if output is None else click.echo
    where = "stdout" if output is None else str(output)
    beyond = f", {res.beyond_elastic} beyond the elastic limit" if res.beyond_elastic else ""
    say(f"{where}: {res.rows} rows, {res.solved} solved{beyond}, {res.failed} failed")
    if res.first_failure is not None:
        k, line, token, message = res.first_failure
        raise InfeasiblePlanError(f"{cases}: {res.failed} of {res.rows} cases failed (first: line {line}: "
                                  f"{token}: {message})", file=str(cases), line=line)


def _single(span: float, dz: float, rho: float, young: float, area: float, length: float | None,
            tx: float | None, model: str, gravity: float, as_json: bool, radius: float | None = None,
            inlet: str | None = None) -> None:
    given = {"span_m": span, "dz_m": dz, "rho_kgpm": rho, "E_Pa": young, "A_m2": area, "L_m": length, "Tx_N": tx}
    flags = {"span_m": "--span", "dz_m": "--dz", "rho_kgpm": "--rho", "E_Pa": "--E", "A_m2": "--area",
             "L_m": "--length", "Tx_N": "--tx"}
    nan = [k for k, v in given.items() if v is not None and math.isnan(v)]
    if nan:                                 # in a batch an empty (NaN) L_m or Tx_N means "not given"
        raise InputError(f"{flags[nan[0]]} = nan is not a finite number")
    problems = check_values({k: np.array([np.nan if v is None else v], dtype=float) for k, v in given.items()},
                            flags)
    if problems:
        raise InputError(problems[0])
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
    values.update({k: float(res[k][0]) for k in ("L_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N", "sag_m", "strain")})
    if r > 0:
        values.update({"R_m": r, "inlet": inlet or "below"})
        values.update({k: float(res[k][0]) for k in PULLEY_OUTPUTS})
    values["status"] = "ok" if values["strain"] <= ELASTIC_STRAIN_LIMIT else BEYOND_ELASTIC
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
@click.option("-o", "--output", type=click.Path(dir_okay=False, allow_dash=True, path_type=Path),
              help="Batch mode: results CSV (default, or -: standard output).")
def cable(span, dz, rho, young, area, length, tx, model, gravity, radius, inlet, as_json, cases, output) -> None:
    """Size one cable (L from Tx or Tx from L) or a batch of cases; prints L, Tx, Tz, both end tensions, sag and
    strain (status beyond_elastic_limit above a strain of 0.1: solved, but no real cable is linear-elastic there).

    A batch writes every row, with a status and a message for the rows it cannot solve.
    Exit status: 0 all solved, 2 invalid option or a file that is not a cases table, 3 a cable (or any row of a
    batch) invalid or without solution.
    """
    if not (gravity > 0 and math.isfinite(gravity)):
        raise click.BadParameter(f"--gravity = {gravity} must be a positive number", param_hint="--gravity")
    single = {"--span": span, "--dz": dz, "--rho": rho, "--E": young, "--area": area, "--length": length,
              "--tx": tx, "--pulley-radius": radius, "--inlet": inlet}
    if cases is not None:
        given = [k for k, v in single.items() if v is not None]
        if given:
            raise click.UsageError(f"--cases does not combine with {', '.join(given)}")
        _batch(cases, None if output is None or str(output) == "-" else output, model, gravity)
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
