"""The output folder is written atomically: into a temporary folder beside it, renamed at the end.

A failed or interrupted run (Ctrl-C included) leaves no result and no temporary folder; an existing result is
replaced only with force=True.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from pathlib import Path
from typing import Iterator

from ..errors import InputError


def check_target(outdir: Path, force: bool) -> None:
    """Refuse early when OUTDIR exists and force is not given."""
    if outdir.exists() and not force:
        raise InputError(f"{outdir}: already exists; use --force to replace it")
    if outdir.exists() and not outdir.is_dir():
        raise InputError(f"{outdir}: exists and is not a folder")


@contextlib.contextmanager
def atomic_folder(outdir: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder; on success it becomes OUTDIR, on any error or interrupt it is removed."""
    outdir = Path(outdir)
    check_target(outdir, force)
    tmp = outdir.parent / f".{outdir.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        outdir.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
    except OSError as err:
        raise InputError(f"{outdir}: cannot create the output folder ({err.strerror or err})") from err
    try:
        yield tmp
        check_target(outdir, force)
        old = None
        if outdir.exists():
            old = outdir.parent / f".{outdir.name}.old-{uuid.uuid4().hex[:8]}"
            os.rename(outdir, old)
        os.rename(tmp, outdir)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
