"""`cdpm validate FILE...`"""
from __future__ import annotations

import click

from ..description import validate_files
from ..errors import ValidationError


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-q", "--quiet", is_flag=True, help="Print problems only.")
def validate(files: tuple[str, ...], quiet: bool) -> None:
    """Check robot and trajectory FILES (told apart by their keys); exit 2 on any problem."""
    ok, problems = validate_files(list(files))
    if not quiet:
        for line in ok:
            click.echo(line)
    if problems:
        raise ValidationError(problems)
