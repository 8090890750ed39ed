"""`cdpm report OUTDIR [--compare OTHER_OUTDIR] [-o report.html]`"""
from __future__ import annotations

import click


@click.command()
@click.argument("outdir", type=click.Path(file_okay=False))
@click.option("--compare", "compare", type=click.Path(file_okay=False), default=None, metavar="OTHER_OUTDIR",
              help="Another plan folder to show side by side (e.g. the same path with --model paper).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="Where to write the HTML page (default OUTDIR/report.html).")
def report(outdir: str, compare: str | None, output: str | None) -> None:
    """Write OUTDIR/report.html (self-contained) and OUTDIR/figures/*.png for the plan in OUTDIR."""
    from ..report import build_report

    path = build_report(outdir, compare=compare, output=output)
    click.echo(str(path))
