"""Write every output of a plan into OUTDIR, atomically.

The plan is brought to its stored resolution once (`schema.quantize`), so that every file holds the same numbers
and reading any of them back gives that plan exactly. plan.mcap and plan.json are written by a forked child
process while this process writes the tables: the two take about the same CPU time on long plans (the CSV
formatting about 2/3 of the writing, plan.mcap and the summary the rest) and the machine has more than one
core. Where fork is not available they run one after the other.

The child ignores SIGINT (the terminal sends Ctrl-C to the whole process group: the parent handles it, once) and
dies silently on SIGTERM/SIGHUP; it stops by itself if its parent goes away. The parent stops the child and
removes the temporary folder on any error or signal (see `cdpm_plan.io.signals`).
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import signal
from pathlib import Path
from typing import Callable

from ..errors import CdpmError, InputError
from ..registry import WRITERS
from ..result import Plan
from ..schema import quantize
from .outdir import atomic_folder

PARALLEL_MIN_SAMPLES = 20_000   # below this, a second process costs more than it saves


def _source_bytes(path: str, sha256: str, what: str) -> bytes:
    try:
        data = Path(path).read_bytes()
    except OSError as err:
        raise InputError(f"{path}: cannot read the {what} file again to attach it: {err.strerror}",
                         file=str(path)) from err
    if sha256 and hashlib.sha256(data).hexdigest() != sha256:
        raise InputError(f"{path}: the {what} file changed while planning; plan again", file=str(path))
    return data


def _mcap_child(plan: Plan, folder: Path, robot_yaml: bytes, traj_yaml: bytes, done, parent: int,
                scene_colour: str = "cable") -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)

    def progress(fraction: float) -> None:
        if os.getppid() != parent:        # the parent is gone: nobody will rename the result
            os._exit(1)
        done.value = fraction

    WRITERS.get("mcap").write(plan, folder, progress, robot_yaml=robot_yaml, trajectory_yaml=traj_yaml,
                              scene_colour=scene_colour)
    WRITERS.get("json").write(plan, folder)     # here too: the tables take longer than plan.mcap


def write_plan_outputs(plan: Plan, outdir: Path, force: bool = False, table_format: str = "csv",
                       progress: Callable[[str, float], None] | None = None, scene_colour: str = "cable") -> dict:
    """The tables (platform and cable_<name>, in table_format), plan.mcap and plan.json into OUTDIR; returns the
    plan.json content. progress(stage, fraction) as the files are written; scene_colour: plan.mcap's scene
    colouring, "cable" or "tension" (cdpm_plan.io.scene)."""
    from .scene import COLOURINGS
    from .summary import plan_summary

    if scene_colour not in COLOURINGS:
        raise InputError(f"scene colour {scene_colour!r}: one of {', '.join(COLOURINGS)}", key="scene_colour")
    tables = WRITERS.get(table_format)
    robot_yaml = _source_bytes(plan.robot.source, plan.robot.sha256, "robot")
    traj_yaml = _source_bytes(plan.trajectory.source, plan.trajectory.sha256, "trajectory")
    plan = quantize(plan)
    report = progress or (lambda stage, fraction: None)
    with atomic_folder(Path(outdir), force=force) as tmp:
        child = None
        if plan.n_samples >= PARALLEL_MIN_SAMPLES and "fork" in multiprocessing.get_all_start_methods() \
                and (os.cpu_count() or 1) > 1:
            ctx = multiprocessing.get_context("fork")
            done = ctx.Value("d", 0.0, lock=False)
            child = ctx.Process(target=_mcap_child, args=(plan, tmp, robot_yaml, traj_yaml, done, os.getpid(), scene_colour),
                                daemon=True)
            child.start()
            share = 0.5
        else:
            done, share = None, 0.7
        try:
            def tables_progress(f: float) -> None:
                report("writing outputs", share * f + (1 - share) * (done.value if done is not None else 0.0))

            tables.write(plan, tmp, tables_progress)
            if child is None:
                summary = plan_summary(plan)       # once: written to plan.json and returned
                WRITERS.get("json").write(plan, tmp, summary=summary)
                WRITERS.get("mcap").write(plan, tmp, lambda f: report("writing outputs", share + (1 - share) * f),
                                          robot_yaml=robot_yaml, trajectory_yaml=traj_yaml, scene_colour=scene_colour)
            else:
                while child.is_alive():
                    report("writing outputs", share + (1 - share) * done.value)
                    child.join(0.1)
                if child.exitcode != 0:
                    raise CdpmError(f"{outdir}: writing plan.mcap failed (exit status {child.exitcode})")
                summary = json.loads((tmp / "plan.json").read_text())    # what the child wrote
            report("writing outputs", 1.0)
        finally:
            if child is not None and child.is_alive():
                child.terminate()
                child.join()
    return summary
