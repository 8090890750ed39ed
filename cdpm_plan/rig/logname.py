"""Names of execution logs: one per run by default, and runs that moved nothing kept apart.

``default_log_path(folder)`` is ``folder/execute-<UTC time>.mcap`` (a new name per run, never an existing file).
A run that moved nothing (no START reached a PLC) is renamed ``<stem>-nothing-moved.mcap`` when its log closes, so
it never replaces another log and ``latest_log`` (what ``cdpm report OUTDIR`` shows) skips it.
"""
from __future__ import annotations

import time
from pathlib import Path

NOTHING_MOVED = "-nothing-moved"


def default_log_path(folder: str | Path, now_s: float | None = None) -> Path:
    """``folder/execute-YYYYMMDDTHHMMSSZ.mcap`` at UTC time ``now_s`` (default now), made unique with ``-2``, ``-3``."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(time.time() if now_s is None else now_s))
    folder = Path(folder)
    path, i = folder / f"execute-{stamp}.mcap", 1
    while path.exists() or nothing_moved_path(path).exists():
        i += 1
        path = folder / f"execute-{stamp}-{i}.mcap"
    return path


def nothing_moved_path(path: str | Path) -> Path:
    """Where the log of a run that moved nothing goes instead of ``path`` (never over an existing file)."""
    path = Path(path)
    out, i = path.with_name(f"{path.stem}{NOTHING_MOVED}{path.suffix}"), 1
    while out.exists():
        i += 1
        out = path.with_name(f"{path.stem}{NOTHING_MOVED}-{i}{path.suffix}")
    return out


def latest_log(folder: str | Path) -> Path | None:
    """The newest execution log of ``folder`` that moved the rig (``execute*.mcap``, by modification time)."""
    logs = [p for p in Path(folder).glob("execute*.mcap") if NOTHING_MOVED not in p.stem and p.is_file()]
    return max(logs, key=lambda p: (p.stat().st_mtime, p.name)) if logs else None
