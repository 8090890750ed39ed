"""Draw the report's figures, in parallel processes where that pays.

Each figure is independent and drawing is CPU-bound Python (matplotlib), so the figures are shared among forked
worker processes, which inherit the plan (no copy, no pickling) and send back only PNG bytes; the costliest
figures go first. matplotlib is imported before forking so that no worker pays for it. Where fork is not available
(or one CPU, or one figure) they are drawn in this process, one after the other, with the same result.

A worker ignores SIGINT (Ctrl-C reaches the whole process group: the parent handles it, once, and stops the
workers) and dies silently on SIGTERM/SIGHUP; it ends when its parent goes away (the task pipe closes). A figure
whose worker failed is drawn again here, so that its error is raised as it would be without workers.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys

MAX_PROCESSES = 4
# the order in which to hand out figures: the slowest first (measured: benchmarks/bench_report.py --stages)
COST_ORDER = ("cable_quantities", "path_3d", "tension_margins", "pose_velocity", "positioning_error",
              "execution_tensions", "execution_lengths", "compare_cables", "stiffness", "top_view")

_TASKS: list = []            # set before forking; the workers read it from their copy of the parent's memory


def _draw(i: int) -> tuple[int, bytes | None]:
    from .figures import to_png

    _, fn, args = _TASKS[i]
    try:
        return i, to_png(fn(*args))
    except Exception:        # drawn again in the parent, which raises it as a serial run would
        return i, None


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if sig is not None:
            signal.signal(sig, signal.SIG_DFL)


def _warm() -> None:
    """Import matplotlib and load its fonts here, once, before forking (each worker would do it again)."""
    import mpl_toolkits.mplot3d  # noqa: F401

    from .figures import _figure, _style, to_png

    with _style():
        fig = _figure(0.5, 0.5, margins=(0.0, 0.0, 0.0, 0.0))
        fig.text(0.5, 0.5, "0.5 α (m)", fontsize=8, fontweight="bold")
        fig.text(0.5, 0.5, "t = 1 s", fontsize=10)
        to_png(fig)


def default_processes(n_tasks: int) -> int:
    """Worker processes for n_tasks figures: one per CPU up to MAX_PROCESSES and the number of figures; 1 (no
    worker) where fork is unavailable or unsafe (only Linux forks here)."""
    if not sys.platform.startswith("linux") or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(MAX_PROCESSES, os.cpu_count() or 1, n_tasks))


def render_all(tasks: list[tuple[str, object, tuple]], processes: int | None = None) -> list[bytes]:
    """PNG bytes of fn(*args) for every (name, fn, args) of tasks, in order. processes: worker processes (None:
    `default_processes`; 1: draw here)."""
    from .figures import to_png

    global _TASKS
    n = default_processes(len(tasks)) if processes is None else max(1, min(int(processes), len(tasks) or 1))
    out: list[bytes | None] = [None] * len(tasks)
    if n > 1:
        _warm()

        rank = {name: k for k, name in enumerate(COST_ORDER)}
        order = sorted(range(len(tasks)), key=lambda i: rank.get(tasks[i][0], len(rank)))
        _TASKS = list(tasks)
        try:
            with multiprocessing.get_context("fork").Pool(n, initializer=_worker_init) as pool:
                for i, png in pool.imap_unordered(_draw, order):
                    out[i] = png
        except OSError:          # cannot fork (limits): draw here
            pass
        finally:
            _TASKS = []
    for i, (_, fn, args) in enumerate(tasks):
        if out[i] is None:
            out[i] = to_png(fn(*args))
    return out   # type: ignore[return-value]
