"""Bounded memory: `cdpm workspace` streams its results to disk block by block, so its peak memory does not grow with
the grid; the outputs of a large grid are complete and exact; an interrupted run leaves no result.

The per-point physics is replaced by an analytic stand-in (``helpers.workspace_fake``): what is measured is the
pipeline around it (blocks, scheduler loop, CSV rows, the VTI file written in place, the tallies, the slice
figures, the summary), and every output value of the large grid is known in advance. The physics itself only ever
sees one block.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import yaml

from cdpm_plan.description.load import robot_from_document
from cdpm_plan.workspace import run as ws_run
from cdpm_plan.workspace.grid import Grid
from cdpm_plan.workspace.output import CSV_HEADER, FIELDS, FieldStore
from cdpm_plan.workspace.run import BlockTasks, WorkspaceOptions, run_workspace
from helpers import workspace_fake as fake

TESTS = Path(__file__).resolve().parents[1]
BLOCK = 2048
SMALL_STEP = 0.2           # 21 x 16 x 16 = 5,376 points, 3 blocks
LARGE_STEP = 0.0625        # 65 x 49 x 49 = 156,065 points, 77 blocks: 29 times as many
ALLOWANCE_B = 1 << 19      # the large grid's traced peak may exceed the small one's by 512 KiB at most
FIELD_BYTES = sum(np.dtype(t).itemsize for t in FIELDS.values())     # 26 bytes a point in the five fields


def _robot():
    return robot_from_document(fake.robot_document(), "fake4.yaml")


def _options(step: float, block_points: int = BLOCK) -> WorkspaceOptions:
    return WorkspaceOptions(step_m=step, workers=1, block_points=block_points)


def _traced(robot, step: float, out: Path) -> tuple[int, int]:
    """(peak of the Python allocations while the blocks are computed and written, points read back for the
    figures). Tracing stops when the blocks are done (the figures, drawn by matplotlib, would take seconds
    traced); what the figures read is counted instead."""
    peak = []

    def progress(stage: str, fraction: float) -> None:
        if stage == "writing outputs" and not peak:
            peak.append(tracemalloc.get_traced_memory()[1])
            tracemalloc.stop()

    read = []
    real_read = FieldStore.read

    def counted(self, name, start, stop):
        read.append(stop - start)
        return real_read(self, name, start, stop)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(FieldStore, "read", counted)
        tracemalloc.start()
        try:
            run_workspace(robot, _options(step), out, progress=progress)
        finally:
            tracemalloc.stop()
    return peak[0], sum(read)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("wsmem")
    robot = _robot()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ws_run, "evaluate_block", fake.evaluate_block)
        run_workspace(robot, _options(SMALL_STEP), tmp / "warm")       # imports and caches outside the trace
        small = _traced(robot, SMALL_STEP, tmp / "small")
        large = _traced(robot, LARGE_STEP, tmp / "large")
    return {"robot": robot, "small": small, "large": large, "out": tmp / "large",
            "grid": Grid.for_robot(robot, LARGE_STEP)}


def test_peak_memory_does_not_grow_with_the_grid(runs):
    """Measured: 0.79 MB small, 0.83 MB large; a version holding every block's results until the end: 0.91 and
    6.31 MB."""
    grid = runs["grid"]
    assert grid.size == 156_065 and grid.size // Grid.for_robot(runs["robot"], SMALL_STEP).size >= 29
    # the bound is far below what holding the large grid's results would take: its five output fields alone
    assert 7 * ALLOWANCE_B < grid.size * FIELD_BYTES
    (peak_small, _), (peak_large, read) = runs["small"], runs["large"]
    assert peak_large <= peak_small + ALLOWANCE_B, (peak_small, peak_large)
    # the figures read back their two slices (3 fields each), not the grid
    nx, ny, nz = grid.shape
    assert read == 3 * (nx * ny + nx * nz)


def _read_csv(path: Path) -> np.ndarray:
    with open(path, encoding="ascii") as f:
        assert f.readline() == CSV_HEADER + "\n"
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_the_large_grids_outputs_are_complete_and_exact(runs):
    out, grid = runs["out"], runs["grid"]
    pts = grid.points(0, grid.size)
    want = fake.fields_at(pts)
    assert sorted(os.listdir(out)) == ["figures", "workspace.csv", "workspace.json", "workspace.vti"]
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(".")] == []
    # CSV: one row per point in flat-index order, the lattice's positions, the fields to 9 significant digits
    csv = _read_csv(out / "workspace.csv")
    assert csv.shape == (grid.size, 8)
    np.testing.assert_allclose(csv[:, :3], pts, rtol=0, atol=1e-8)
    for j, name in enumerate(("feasible", "stable")):
        assert np.array_equal(csv[:, 3 + j], want[name])
    for j, name in enumerate(("margin_N", "kmin_Npm", "f1_hz")):
        np.testing.assert_allclose(csv[:, 5 + j], want[name], rtol=6e-9, atol=1e-12)
    # VTI, read by VTK itself: the lattice and every value exactly
    vti = fake.read_vti_with_vtk(out / "workspace.vti")
    nx, ny, nz = grid.shape
    assert vti["extent"] == [0, nx - 1, 0, ny - 1, 0, nz - 1] and vti["n_points"] == grid.size
    assert vti["origin"] == pytest.approx(list(grid.origin_m), abs=1e-12)
    assert vti["spacing"] == pytest.approx([grid.step_m] * 3, rel=1e-15)
    for name, dt in FIELDS.items():
        assert vti[name].dtype == dt and np.array_equal(vti[name], want[name].astype(dt)), name
    # the summary's counts and extremes
    s = json.loads((out / "workspace.json").read_text())
    feas, ok = want["feasible"] > 0, (want["feasible"] > 0) & (want["stable"] > 0)
    assert s["counts"] == {"points": grid.size, "feasible": int(feas.sum()), "feasible_stable": int(ok.sum()),
                           "unresolved": 0, "gap_over_1e-3_N": 0}
    assert 0 < ok.sum() < feas.sum() < grid.size
    assert s["feasible_volume_m3"] == pytest.approx(ok.sum() * grid.step_m ** 3, rel=1e-12)
    k = int(np.argmax(np.where(ok, want["margin_N"], -np.inf)))
    assert s["margin_N_max"] == {"value": pytest.approx(want["margin_N"][k], rel=1e-15), "at_m": pts[k].tolist()}
    k = int(np.argmin(np.where(ok, want["f1_hz"], np.inf)))
    assert s["f1_hz_min"]["value"] == pytest.approx(want["f1_hz"][k], rel=1e-15)
    assert s["f1_hz_min"]["at_m"] == pts[k].tolist()
    for name in s["figures"]:
        assert (out / name).stat().st_size > 10_000


def test_the_blocks_cover_the_grid_once_without_a_list_of_them():
    grid = Grid(origin_m=(0.0, 0.0, 0.0), step_m=1.0, shape=(7, 5, 3))
    tasks = BlockTasks(("robot", "exact"), grid, 16)
    assert len(tasks) == 7
    ranges = [t[2:] for t in tasks]
    assert ranges[0] == (0, 16) and ranges[-1] == (96, 105)
    assert np.array_equal(np.concatenate([np.arange(s, e) for s, e in ranges]), np.arange(grid.size))
    assert tasks[0][:2] == ("robot", "exact") and tasks[-1] == tasks[6]
    with pytest.raises(IndexError):
        tasks[7]
    # a 10^9-point grid's tasks are as small as a 10^3-point grid's
    huge = BlockTasks(("robot",), Grid((0.0, 0.0, 0.0), 0.01, (1000, 1000, 1000)), 8192)
    assert len(huge) == 122_071 and huge[122_070] == ("robot", 999_997_440, 10 ** 9)


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("existing", [False, True])
def test_an_interrupted_run_leaves_no_half_written_result(tmp_path, monkeypatch, existing):
    robot = _robot()
    out = tmp_path / "out"
    if existing:                                   # a complete result, to be replaced with force
        monkeypatch.setattr(ws_run, "evaluate_block", fake.evaluate_block)
        run_workspace(robot, _options(0.5, block_points=64), out)
        before = _files(out)
    stop = fake.Interrupt(at=5)
    monkeypatch.setattr(ws_run, "evaluate_block", stop)
    with pytest.raises(KeyboardInterrupt):
        run_workspace(robot, _options(SMALL_STEP, block_points=256), out, force=existing)
    assert stop.calls == 6                         # stopped in the middle: 5 blocks were written
    assert sorted(p.name for p in tmp_path.iterdir()) == (["out"] if existing else [])
    if existing:
        assert _files(out) == before


_CHILD = """
import resource, sys
sys.path.insert(0, {tests!r})
from helpers import workspace_fake as fake
from cdpm_plan.workspace import figures, run
run.evaluate_block = fake.evaluate_block
draw = figures.slice_figures
after_blocks = []

def probe(*args):
    # the resident set when every block is computed and written (the figures come next)
    status = open("/proc/self/status").read()
    after_blocks.append(int(status.split("VmRSS:")[1].split()[0]))
    return draw(*args)

figures.slice_figures = probe
from cdpm_plan.cli.main import main
sys.argv = ["cdpm", "workspace", {robot!r}, "--step", {step!r}, "--workers", "1", "--block-points", "2048",
            "-o", {out!r}]
try:
    main()
except SystemExit as end:
    assert not end.code, end.code
print(after_blocks[0], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


@pytest.mark.slow
def test_the_commands_resident_memory_does_not_grow_with_the_grid(tmp_path):
    """The whole process (Python, numpy, pyevtk, matplotlib, mapped pages): its resident set when the blocks are
    done, and its peak. Measured (load 10): 45.5 MB after the blocks and 98.9 MB peak for both grids (within
    0.4 MB); a version holding every block's results until the end: +19.6 MB after the blocks, +20 MB peak."""
    robot_file = tmp_path / "fake4.yaml"
    robot_file.write_text(yaml.safe_dump(fake.robot_document()))
    rss = {}
    for step in ("0.2", "0.04"):                   # 5,376 and 583,376 points
        code = _CHILD.format(tests=str(TESTS), robot=str(robot_file), step=step, out=str(tmp_path / step))
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                             env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
        assert res.returncode == 0, res.stderr
        rss[step] = [int(v) * 1024 for v in res.stdout.split()[-2:]]     # KiB on Linux
    n = Grid.for_robot(_robot(), 0.04).size
    assert n == 583_376
    bound = 4 << 20
    assert 3 * bound < n * FIELD_BYTES
    assert rss["0.04"][0] <= rss["0.2"][0] + bound, rss             # after the blocks
    assert rss["0.04"][1] <= rss["0.2"][1] + bound, rss             # the peak
