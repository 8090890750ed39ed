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
from cdpm_plan.workspace.output import CSV_HEADER, FIELDS
from cdpm_plan.workspace.run import BlockTasks, WorkspaceOptions, run_workspace
from helpers import workspace_fake as fake

TESTS = Path(__file__).resolve().parents[1]
BLOCK = 2048
SMALL_STEP = 0.2           # 21 x 16 x 16 = 5,376 points, 3 blocks
LARGE_STEP = 0.05          # 81 x 61 x 61 = 301,401 points, 148 blocks: 56 times as many
ALLOWANCE_B = 1 << 20      # the large grid's traced peak may exceed the small one's by 1 MiB at most
FIELD_BYTES = sum(np.dtype(t).itemsize for t in FIELDS.values())     # 26 bytes a point in the five fields


def _robot():
    return robot_from_document(fake.robot_document(), "fake4.yaml")


def _options(step: float, **kw) -> WorkspaceOptions:
    return WorkspaceOptions(step_m=step, workers=1, block_points=BLOCK, **kw)


def _traced_peak(robot, step: float, out: Path) -> int:
    tracemalloc.start()
    try:
        run_workspace(robot, _options(step), out)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("wsmem")
    robot = _robot()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ws_run, "evaluate_block", fake.evaluate_block)
        run_workspace(robot, _options(SMALL_STEP), tmp / "warm")       # imports and caches outside the trace
        small = _traced_peak(robot, SMALL_STEP, tmp / "small")
        large = _traced_peak(robot, LARGE_STEP, tmp / "large")
    return {"robot": robot, "peak_small": small, "peak_large": large, "small": tmp / "small", "large": tmp / "large",
            "grid": Grid.for_robot(robot, LARGE_STEP)}


def test_peak_memory_does_not_grow_with_the_grid(runs):
    grid = runs["grid"]
    assert grid.size == 301_401 and grid.size // Grid.for_robot(runs["robot"], SMALL_STEP).size >= 50
    # the bound is far below what holding the large grid's results would take: its five output fields alone
    assert 4 * ALLOWANCE_B < grid.size * FIELD_BYTES
    assert runs["peak_large"] <= runs["peak_small"] + ALLOWANCE_B, (runs["peak_small"], runs["peak_large"])


def _read_csv(path: Path) -> np.ndarray:
    with open(path, encoding="ascii") as f:
        assert f.readline() == CSV_HEADER + "\n"
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_the_large_grids_outputs_are_complete_and_exact(runs):
    out, grid = runs["large"], runs["grid"]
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
from cdpm_plan.workspace import run
run.evaluate_block = fake.evaluate_block
from cdpm_plan.cli.main import main
sys.argv = ["cdpm", "workspace", {robot!r}, "--step", {step!r}, "--workers", "1", "--block-points", "2048",
            "-o", {out!r}]
try:
    main()
except SystemExit as end:
    assert not end.code, end.code
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def test_the_commands_resident_memory_does_not_grow_with_the_grid(tmp_path):
    """The whole process (Python, numpy, pyevtk, matplotlib, page mappings): its peak resident set."""
    robot_file = tmp_path / "fake4.yaml"
    robot_file.write_text(yaml.safe_dump(fake.robot_document()))
    peaks = {}
    for step in ("0.2", "0.04"):                   # 5,376 and 583,376 points
        code = _CHILD.format(tests=str(TESTS), robot=str(robot_file), step=step, out=str(tmp_path / step))
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                             env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
        assert res.returncode == 0, res.stderr
        peaks[step] = int(res.stdout.split()[-1]) * 1024          # ru_maxrss is in KiB on Linux
    n = Grid.for_robot(_robot(), 0.04).size
    assert n == 583_376
    bound = 8 << 20
    assert 2 * bound < n * FIELD_BYTES
    assert peaks["0.04"] <= peaks["0.2"] + bound, peaks
