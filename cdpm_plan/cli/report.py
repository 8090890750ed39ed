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
@click.option("--force", is_flag=True,
              help="With --compare: draw two plans that are not comparable (other robot geometry or path), with a "
                   "banner saying so.")
def report(outdir: str, compare: str | None, output: str | None, min_frequency_hz: float | None,
           force: bool) -> None:
    """Write OUTDIR/report.html (self-contained) and OUTDIR/figures/*.png for the plan in OUTDIR.

    --compare needs a comparable plan: the same robot and trajectory files (other options), or files with the
    same robot geometry and path; otherwise exit status 2 unless --force.
    """
    from ..errors import InputError
    from ..report import build_report
    from ..report.compare import NotComparableError

    if min_frequency_hz is not None and not (min_frequency_hz > 0 and min_frequency_hz < float("inf")):
        raise InputError(f"--min-frequency {min_frequency_hz:g} Hz must be positive and finite", key="min_frequency")
    try:
        path = build_report(outdir, compare=compare, output=output, min_frequency_hz=min_frequency_hz,
                            force_compare=force)
    except NotComparableError as err:
        raise NotComparableError(f"{err.message}; --force draws them anyway", **err.where) from None
    click.echo(str(path))
