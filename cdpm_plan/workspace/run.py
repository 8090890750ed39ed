"""`cdpm workspace` as a library call: options, one block's evaluation (what a Dask worker runs), the whole run."""
from __future__ import annotations

import os
import shutil
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..description.robot import Robot
from ..errors import InputError
from .grid import Grid

ProgressFn = Callable[[str, float], None]
BLOCK_POINTS = 8192          # grid points per block: the unit of work sent to a worker and written to disk


@dataclass(frozen=True)
class WorkspaceOptions:
    """How to compute a workspace.

    model: cable model name; step_m: grid spacing (None: about 10^5 points over the region); region: (xmin, xmax,
    ymin, ymax, zmin, zmax) m (None: the robot's frame); orientations: (alpha, beta, gamma) rad each, a point
    counts only if every one holds; scheduler: address of a Dask scheduler (None: local); workers: local worker
    processes (None: every core; 1: in this process, no Dask); block_points: points per block.
    """

    model: str = "exact"
    step_m: float | None = None
    region: tuple[float, ...] | None = None
    orientations: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    scheduler: str | None = None
    workers: int | None = None
    block_points: int = BLOCK_POINTS


def resolve_model(robot: Robot, name: str):
    """The cable model called name, with the robot's parameters bound when the model supports it."""
    from ..cable import get_model

    model = get_model(name)
    bind = getattr(model, "for_robot", None)
    return bind(robot) if callable(bind) else model


def evaluate_block(robot: Robot, model_name: str, grid: Grid, orientations: np.ndarray, start: int, stop: int
                   ) -> dict[str, np.ndarray]:
    """The fields of grid points start .. stop - 1 (a pure function of its arguments: any worker gives the same
    arrays)."""
    from threadpoolctl import threadpool_limits

    from .evaluate import evaluate_points

    pts = grid.points(start, stop)
    with threadpool_limits(1):                # small matrices: BLAS threads only contend (and change round-off)
        r = evaluate_points(robot, resolve_model(robot, model_name), pts, orientations)
    return {"feasible": r.feasible.astype(np.uint8), "stable": (r.stable & r.feasible).astype(np.uint8),
            "margin_N": r.margin_N, "kmin_Npm": r.kmin_Npm, "f1_hz": r.f1_hz,
            "resolved": r.resolved.astype(np.uint8), "gap_N": r.gap_N}


def check_options(robot: Robot, options: WorkspaceOptions) -> tuple[Grid, np.ndarray]:
    """The grid and the orientations (n_o, 3); InputError for bad options."""
    resolve_model(robot, options.model)                      # InputError for an unknown name
    grid = Grid.for_robot(robot, options.step_m, options.region)
    orient = np.asarray(options.orientations, float).reshape(-1, 3)
    if orient.shape[0] == 0:
        orient = np.zeros((1, 3))
    if not np.all(np.isfinite(orient)):
        raise InputError("orientation angles must be finite (rad)", key="orientation")
    if robot.dof == 3 and np.any(orient != 0.0):
        raise InputError(f"robot '{robot.name}' has a point-mass platform (3 DOF): orientation must be 0,0,0",
                         key="orientation")
    if options.workers is not None and options.workers < 1:
        raise InputError(f"workers {options.workers} must be at least 1", key="workers")
    if options.block_points < 1:
        raise InputError(f"block_points {options.block_points} must be at least 1", key="block_points")
    return grid, orient


class BlockTasks(Sequence):
    """The blocks' arguments (*common, start, stop), made when asked for: nothing per block is held for the whole
    grid (a 10^9-point grid has 10^5 blocks)."""

    def __init__(self, common: tuple, grid: Grid, block_points: int) -> None:
        self.common, self.size, self.block_points = common, grid.size, block_points

    def __len__(self) -> int:
        return -(-self.size // self.block_points)

    def block(self, i: int) -> tuple[int, int]:
        """Flat index range [start, stop) of block i."""
        start = i * self.block_points
        return start, min(self.size, start + self.block_points)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        return (*self.common, *self.block(i))


def _versions() -> dict:
    from importlib import metadata

    out = {}
    for pkg in ("cdpm", "numpy", "scipy", "numba", "dask", "distributed", "pyevtk", "matplotlib"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


class _Tally:
    """Counts and extremes over the blocks, and the feasible count per z layer and y row (for the slices)."""

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.n = {"points": 0, "feasible": 0, "feasible_stable": 0, "unresolved": 0, "gap_over_1e-3_N": 0}
        self.per_z = np.zeros(grid.shape[2], dtype=np.int64)
        self.per_y = np.zeros(grid.shape[1], dtype=np.int64)
        self.best = (-np.inf, None)
        self.f1_min = (np.inf, None)
        self.gap_max = 0.0

    def add(self, start: int, stop: int, f: dict[str, np.ndarray]) -> None:
        pts = self.grid.points(start, stop)
        feas = f["feasible"].astype(bool)
        ok = feas & f["stable"].astype(bool)
        self.n["points"] += stop - start
        self.n["feasible"] += int(feas.sum())
        self.n["feasible_stable"] += int(ok.sum())
        self.n["unresolved"] += int((f["resolved"] == 0).sum())
        nx, ny, _ = self.grid.shape
        idx = np.arange(start, stop)
        np.add.at(self.per_z, idx // (nx * ny), ok)
        np.add.at(self.per_y, (idx // nx) % ny, ok)
        if ok.any():
            k = int(np.argmax(np.where(ok, f["margin_N"], -np.inf)))
            if f["margin_N"][k] > self.best[0]:
                self.best = (float(f["margin_N"][k]), pts[k].tolist())
            k = int(np.argmin(np.where(ok, f["f1_hz"], np.inf)))
            if f["f1_hz"][k] < self.f1_min[0]:
                self.f1_min = (float(f["f1_hz"][k]), pts[k].tolist())
        if f["gap_N"].size:
            self.gap_max = max(self.gap_max, float(f["gap_N"].max()))
            self.n["gap_over_1e-3_N"] += int((f["gap_N"] > 1e-3).sum())


def _busiest(counts: np.ndarray) -> int:
    """The index with the most feasible points; ties go to the one nearest the middle."""
    if counts.size == 0:
        return 0
    mid = 0.5 * (counts.size - 1)
    best = np.flatnonzero(counts == counts.max())
    return int(best[np.argmin(np.abs(best - mid))])


def _check_disk(grid: Grid, target: Path) -> None:
    from .output import estimated_bytes

    need = estimated_bytes(grid)
    parent = target.absolute().parent
    while not parent.exists() and parent != parent.parent:    # the folder that will hold the new ones
        parent = parent.parent
    free = shutil.disk_usage(parent).free
    if need > free:
        raise InputError(f"the grid's {grid.size:,} points need about {need / 1e9:.3g} GB of outputs, but "
                         f"{parent} has {free / 1e9:.3g} GB free (use a larger step or a smaller region)",
                         key="step")


def run_workspace(robot: Robot, options: WorkspaceOptions, outdir: str | Path, force: bool = False,
                  progress: ProgressFn | None = None) -> dict:
    """Compute the workspace and write OUTDIR/ (workspace.csv, workspace.vti, workspace.json, figures/),
    atomically. Returns the summary (workspace.json's content)."""
    from ..io.outdir import atomic_folder, check_target
    from .figures import slice_figures
    from .output import CSV_HEADER, FieldStore, format_rows, write_json
    from .schedule import run_blocks

    t0 = time.perf_counter()
    report = progress or (lambda stage, fraction: None)
    grid, orient = check_options(robot, options)
    target = Path(outdir)
    check_target(target, force)
    _check_disk(grid, target)
    tasks = BlockTasks((robot, options.model, grid, orient), grid, options.block_points)
    tally = _Tally(grid)
    with atomic_folder(target, force) as tmp:
        store = FieldStore(tmp / "workspace", grid)
        try:
            with open(tmp / "workspace.csv", "w", encoding="ascii", newline="\n") as csv:
                csv.write(CSV_HEADER + "\n")
                for i, fields in run_blocks(evaluate_block, tasks, options.scheduler, options.workers):
                    s, e = tasks.block(i)
                    csv.write(format_rows(grid.points(s, e), fields))
                    store.write(s, e, fields)
                    tally.add(s, e, fields)
                    report("grid points", (i + 1) / len(tasks))
            assert tally.n["points"] == grid.size, (tally.n["points"], grid.size)
            report("writing outputs", 0.0)
            (tmp / "figures").mkdir()
            iz, iy = _busiest(tally.per_z), _busiest(tally.per_y)
            figures = slice_figures(robot, grid, store, iz, iy, tmp / "figures")
            store.close()
        finally:
            store.abandon()
        summary = {
            "robot": robot.name, "robot_file": robot.source, "robot_sha256": robot.sha256,
            "grid": grid.to_dict(),
            "counts": tally.n,
            "feasible_volume_m3": tally.n["feasible_stable"] * grid.cell_volume_m3,
            "feasible_volume_note": "grid points that are feasible and stable at every orientation, times step^3",
            "margin_N_max": {"value": tally.best[0] if tally.best[1] is not None else None, "at_m": tally.best[1]},
            "f1_hz_min": {"value": tally.f1_min[0] if tally.f1_min[1] is not None else None,
                          "at_m": tally.f1_min[1],
                          "note": "cables' own mass and vibration not modelled"},
            "margin_optimality_gap_N_max": tally.gap_max,
            "options": {**asdict(options), "orientations": orient.tolist(), "step_m": grid.step_m},
            "slices": {"z_m": grid.origin_m[2] + iz * grid.step_m, "y_m": grid.origin_m[1] + iy * grid.step_m},
            "figures": figures,
            "versions": _versions(),
            "wall_s": time.perf_counter() - t0,
            "cpu_count": os.cpu_count(),
        }
        write_json(tmp / "workspace.json", summary)
    report("writing outputs", 1.0)
    return summary
