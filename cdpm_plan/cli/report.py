"""`cdpm report OUTDIR [--compare OTHER_OUTDIR] [-o report.html]`"""
from __future__ import annotations

import click


@click.command()
@click.argument("outdir", type=click.Path(file_okay=False))
@click.option("--compare", "compare", type=click.Path(file_okay=False), default=None, metavar="OTHER_OUTDIR",
              help="Another plan folder to show side by side (e.g. the same path with --model paper).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Where to write the HTML page (default OUTDIR/report.html).")
@click.option("--min-frequency", "min_frequency_hz", type=float, default=None, metavar="HZ",
              help="Flag the plan when the platform's lowest natural frequency falls below HZ [default: none].")
def report(outdir: str, compare: str | None, output: str | None, min_frequency_hz: float | None) -> None:
    """Write OUTDIR/report.html (self-contained) and OUTDIR/figures/*.png for the plan in OUTDIR."""
    from ..errors import InputError
    from ..report import build_report

    if min_frequency_hz is not None and not (min_frequency_hz > 0 and min_frequency_hz < float("inf")):
        raise InputError(f"--min-frequency {min_frequency_hz:g} Hz must be positive and finite", key="min_frequency")
    path = build_report(outdir, compare=compare, output=output, min_frequency_hz=min_frequency_hz)
    click.echo(str(path))
