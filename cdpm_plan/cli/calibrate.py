"""`cdpm calibrate ROBOT.yaml MEASUREMENTS.csv -o CALIBRATED.yaml [--fit ...] [--report DIR] [--holdout K]`, or
`cdpm calibrate ROBOT.yaml --log execute.mcap --tracker TRACKER.csv -o CALIBRATED.yaml ...`"""
from __future__ import annotations

from pathlib import Path

import click

# the defaults live in calibrate.residuals; repeated here so that `cdpm calibrate --help` imports no numpy
GROUPS = ("anchors", "offsets", "density", "modulus")
SIGMA_POS_M, SIGMA_ROT_RAD, SIGMA_FORCE_N = 5e-5, 1e-4, 1.0


def _groups(ctx: click.Context, param: click.Parameter, value: str) -> tuple[str, ...]:
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    bad = [n for n in names if n not in GROUPS]
    if bad or not names:
        raise click.BadParameter(f"'{value}': give a comma-separated subset of {','.join(GROUPS)}")
    return tuple(dict.fromkeys(names))


@click.command()
@click.argument("robot_file", metavar="ROBOT.yaml", type=click.Path(dir_okay=False))
@click.argument("measurements", metavar="[MEASUREMENTS.csv]", required=False, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), metavar="CALIBRATED.yaml",
              help="The calibrated robot file (the input file with the fitted values, comments kept).")
@click.option("--fit", "fit", default=",".join(GROUPS), show_default=True, callback=_groups,
              help="Parameter groups to fit.")
@click.option("--per-cable", is_flag=True, help="Fit density and EA per cable (default: shared by all cables).")
@click.option("--holdout", type=click.IntRange(min=0), default=0, show_default=True, metavar="K",
              help="Keep K poses (spread over the file) out of the fit and report their residuals.")
@click.option("--report", "report_dir", type=click.Path(file_okay=False), default=None, metavar="DIR",
              help="Write figures and a self-contained report.html into DIR.")
@click.option("--sigma-pos", type=float, default=SIGMA_POS_M, show_default=True,
              help="Position measurement standard deviation, m (laser tracker).")
@click.option("--sigma-rot", type=float, default=SIGMA_ROT_RAD, show_default=True,
              help="Orientation measurement standard deviation, rad.")
@click.option("--sigma-force", type=float, default=SIGMA_FORCE_N, show_default=True,
              help="Load-cell standard deviation, N.")
@click.option("--log", "log_file", type=click.Path(dir_okay=False), default=None, metavar="execute.mcap",
              help="Instead of MEASUREMENTS.csv: one pose per dwell of this execution log (encoder lengths and load "
                   "cells averaged over each dwell's second half) ...")
@click.option("--tracker", "tracker_file", type=click.Path(dir_okay=False), default=None, metavar="TRACKER.csv",
              help="... joined by plan time with this tracker CSV: t_s, x_m, y_m, z_m[, alpha_rad, beta_rad, "
                   "gamma_rad], t_s on the log's plan time (0 at the plan's first sample).")
@click.option("--min-dwell", "min_dwell_s", type=float, default=None, metavar="SECONDS",
              help="With --log: shortest hold of the planned lengths that counts as a dwell [default: 1.0].")
@click.option("--force", is_flag=True, help="Replace an existing CALIBRATED.yaml.")
def calibrate(robot_file: str, measurements: str | None, output: str, fit: tuple[str, ...], per_cable: bool,
              holdout: int, report_dir: str | None, sigma_pos: float, sigma_rot: float, sigma_force: float,
              log_file: str | None, tracker_file: str | None, min_dwell_s: float | None, force: bool) -> None:
    """Identify the rig's anchors, length offsets, cable density and EA from measured static poses.

    MEASUREMENTS.csv: pose, x_m, y_m, z_m [, alpha_rad, beta_rad, gamma_rad], Lcmd_<cable>_m for every cable
    [, T_<cable>_N load cells]; or, with --log and --tracker, one pose per dwell of an execution log. Parameters
    the data cannot identify are held at the file's values and named. Exit status 2 for invalid input.
    """
    from ..calibrate.api import run_calibration
    from ..errors import InputError

    if measurements is not None and (log_file or tracker_file):
        raise InputError(f"{measurements}: give either MEASUREMENTS.csv or --log and --tracker, not both",
                         file=measurements)
    if measurements is None and not (log_file and tracker_file):
        raise InputError("give MEASUREMENTS.csv, or both --log execute.mcap and --tracker TRACKER.csv")
    if min_dwell_s is not None and log_file is None:
        raise InputError("--min-dwell applies to --log only")
    if Path(output).exists() and not force:
        raise InputError(f"{output}: exists (use --force to replace it)", file=output)
    if Path(output).resolve() == Path(robot_file).resolve():
        raise InputError(f"{output}: is the input robot file; write the calibration to another file", file=output)
    summary = run_calibration(robot_file, measurements, output, fit=fit, per_cable=per_cable, holdout=holdout,
                              report_dir=report_dir, sigmas=(sigma_pos, sigma_rot, sigma_force),
                              log_file=log_file, tracker_file=tracker_file, min_dwell_s=min_dwell_s)
    click.echo(summary)
