"""`cdpm workspace`'s options as issue 18 states them: the default step (about 10^5 points), the region, repeatable
orientations (a point counts only if every one holds), the cable model, the default output folder, and what
workspace.json records."""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.workspace import run as ws_run
from cdpm_plan.workspace.grid import Grid
from cdpm_plan.workspace.output import CSV_HEADER
from cdpm_plan.workspace.run import WorkspaceOptions, check_options, evaluate_block, run_workspace
from helpers.paths import COGIRO, ROBOTS, bundled_robot
from helpers.workspace_fake import read_vti_with_vtk

SMALL = ["--step", "1.0", "--region", "-7,7,-5,5,0.5,5.5", "--workers", "1"]      # 15 x 11 x 6 = 990 points


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def read_csv(path: Path) -> np.ndarray:
    assert path.read_text().splitlines()[0] == CSV_HEADER
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.mark.parametrize("name", sorted(p.stem for p in ROBOTS.glob("*.yaml")))
def test_default_step_gives_about_1e5_points_over_the_frame(name):
    robot = bundled_robot(name)
    grid, _ = check_options(robot, WorkspaceOptions())
    assert 0.98e5 <= grid.size <= 1.02e5, grid
    assert grid.step_m == float(f"{grid.step_m:.3g}")
    # the frame is covered: the grid lies in it, less than a step from each face
    lo, hi = np.asarray(grid.origin_m), np.asarray(grid.to_dict()["max_m"])
    assert np.all(lo >= np.asarray(robot.frame_min_m) - 1e-9) and np.all(hi <= np.asarray(robot.frame_max_m) + 1e-9)
    assert np.all(lo - np.asarray(robot.frame_min_m) < grid.step_m)
    assert np.all(np.asarray(robot.frame_max_m) - hi < grid.step_m)


@pytest.mark.parametrize("region,low,high", [
    ((-7, 7, -5, 5, 2.0, 2.05), 0.8e5, 1.2e5),     # a thin slab: two layers (the first guess gave 165,000 points)
    ((-7, 7, 0, 0, 0, 6), 0.98e5, 1.02e5),         # a vertical plane
    ((-7, 7, -0.1, 0.1, 1, 1.2), 0.9e5, 1.1e5),    # a thin bar
])
def test_default_step_for_thin_regions(region, low, high):
    grid = Grid.for_robot(bundled_robot("cogiro_sim"), None, region)
    assert low <= grid.size <= high, grid


def test_the_region_is_honoured_and_the_grid_centred_in_it():
    region = (-3.0, 2.0, -1.0, 1.5, 0.5, 4.2)
    grid = Grid.for_robot(bundled_robot("cogiro_sim"), 0.3, region)
    pts = grid.points(0, grid.size)
    lo, hi = np.array(region[0::2]), np.array(region[1::2])
    assert np.all(pts >= lo - 1e-12) and np.all(pts <= hi + 1e-12)
    first, last = pts.min(axis=0), pts.max(axis=0)
    np.testing.assert_allclose(first - lo, hi - last, atol=1e-12)          # the same gap at both faces
    assert np.all(first - lo < grid.step_m / 2 + 1e-12)
    assert grid.shape == (17, 9, 13)
    np.testing.assert_allclose(np.diff(np.unique(pts[:, 0])), 0.3, atol=1e-12)


@pytest.fixture(scope="module")
def oriented(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("orient")
    runs = {"a": ["--orientation", "0,0.25,0"], "b": ["--orientation", "0,0,0.3"],
            "ab": ["--orientation", "0,0.25,0", "--orientation", "0,0,0.3"]}
    out = {}
    for key, extra in runs.items():
        res = invoke("workspace", COGIRO, *SMALL, *extra, "-o", tmp / key)
        assert res.exit_code == 0, res.output
        out[key] = (read_csv(tmp / key / "workspace.csv"), tmp / key)
    return out


def test_a_point_counts_only_if_every_orientation_holds(oriented):
    a, b, ab = (oriented[k][0] for k in ("a", "b", "ab"))
    fa, fb = a[:, 3] > 0, b[:, 3] > 0
    assert np.any(fa & ~fb) and np.any(fb & ~fa)                  # the two orientations differ somewhere
    assert np.array_equal(ab[:, 3] > 0, fa & fb)
    assert np.array_equal(ab[:, 4] > 0, (a[:, 4] > 0) & (b[:, 4] > 0))
    for j in (5, 6, 7):                                           # margin_N, kmin_Npm, f1_hz: the smaller
        np.testing.assert_allclose(ab[:, j], np.minimum(a[:, j], b[:, j]), rtol=1e-8, atol=1e-9)
    s = json.loads((oriented["ab"][1] / "workspace.json").read_text())
    assert s["options"]["orientations"] == [[0.0, 0.25, 0.0], [0.0, 0.0, 0.3]]
    assert s["counts"]["feasible"] == int((fa & fb).sum())


def test_the_vti_of_a_real_run_reads_back_in_vtk(oriented):
    csv, folder = oriented["ab"]
    vti = read_vti_with_vtk(folder / "workspace.vti")
    assert vti["n_points"] == csv.shape[0] and vti["scalars"] == "margin_N"
    for j, name in enumerate(("feasible", "stable", "margin_N", "kmin_Npm", "f1_hz")):
        np.testing.assert_allclose(vti[name], csv[:, 3 + j], rtol=6e-9, atol=1e-12)
    np.testing.assert_allclose(np.asarray(vti["origin"]), csv[0, :3], atol=1e-8)


def test_the_cable_model_option_is_used_and_recorded(tmp_path):
    res = invoke("workspace", COGIRO, *SMALL, "--model", "parabolic", "-o", tmp_path / "par")
    assert res.exit_code == 0, res.output
    csv = read_csv(tmp_path / "par" / "workspace.csv")
    s = json.loads((tmp_path / "par" / "workspace.json").read_text())
    assert s["options"]["model"] == "parabolic"
    robot = bundled_robot("cogiro_sim")
    grid, orient = check_options(robot, WorkspaceOptions(step_m=1.0, region=(-7, 7, -5, 5, 0.5, 5.5)))
    par = evaluate_block(robot, "parabolic", grid, orient, 0, grid.size)
    exact = evaluate_block(robot, "exact", grid, orient, 0, grid.size)
    np.testing.assert_allclose(csv[:, 5], par["margin_N"], rtol=6e-9, atol=1e-9)
    ok = (par["resolved"] > 0) & (exact["resolved"] > 0)
    assert np.abs(par["margin_N"][ok] - exact["margin_N"][ok]).max() > 0.1      # the model matters


def test_default_output_folder_is_named_after_the_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = invoke("workspace", COGIRO, "--step", "2.5", "--workers", "1")
    assert res.exit_code == 0, res.output
    assert (tmp_path / "outputs" / "workspace_cogiro-sim" / "workspace.json").is_file()


def test_the_summary_records_grid_counts_volume_options_versions_and_wall_time(tmp_path, monkeypatch):
    from helpers import workspace_fake as fake
    from cdpm_plan.description.load import robot_from_document

    monkeypatch.setattr(ws_run, "evaluate_block", fake.evaluate_block)
    robot = robot_from_document(fake.robot_document(), "fake4.yaml")
    opts = WorkspaceOptions(step_m=0.25, region=(-1.0, 1.0, -1.0, 1.0, 0.5, 2.5), workers=1)
    t0 = time.perf_counter()
    returned = run_workspace(robot, opts, tmp_path / "out")
    wall = time.perf_counter() - t0
    s = json.loads((tmp_path / "out" / "workspace.json").read_text())
    assert s == json.loads(json.dumps(returned))
    assert s["grid"] == {"origin_m": [-1.0, -1.0, 0.5], "step_m": 0.25, "shape": [9, 9, 9], "points": 729,
                         "max_m": [1.0, 1.0, 2.5]}
    want = fake.fields_at(Grid.for_robot(robot, 0.25, opts.region).points(0, 729))
    ok = int(((want["feasible"] > 0) & (want["stable"] > 0)).sum())
    assert s["counts"]["points"] == 729 and s["counts"]["feasible"] == int(want["feasible"].sum())
    assert s["counts"]["feasible_stable"] == ok > 0
    assert s["feasible_volume_m3"] == pytest.approx(ok * 0.25 ** 3)
    assert s["options"] == {"model": "exact", "step_m": 0.25, "region": [-1.0, 1.0, -1.0, 1.0, 0.5, 2.5],
                            "orientations": [[0.0, 0.0, 0.0]], "scheduler": None, "workers": 1,
                            "block_points": ws_run.BLOCK_POINTS}
    for pkg in ("cdpm", "numpy", "scipy", "dask", "distributed", "pyevtk", "matplotlib"):
        assert s["versions"][pkg], pkg
    assert 0 < s["wall_s"] <= wall and math.isfinite(s["wall_s"])
    assert "not modelled" in s["f1_hz_min"]["note"]
    assert s["robot_sha256"] == robot.sha256 and s["figures"] == ["figures/workspace_xy.png",
                                                                  "figures/workspace_xz.png"]


def test_disk_space_is_checked_where_the_folder_will_be(tmp_path, monkeypatch):
    seen = []
    real = ws_run.shutil.disk_usage

    def usage(path):
        seen.append(Path(path))
        return real(path)

    monkeypatch.setattr(ws_run.shutil, "disk_usage", usage)
    monkeypatch.chdir("/")
    res = invoke("workspace", COGIRO, "--step", "0.002", "-o", tmp_path / "a" / "b" / "out")
    assert res.exit_code == 2 and "free" in res.output
    assert seen == [tmp_path]                  # the nearest existing folder, not the current one


def test_without_a_scheduler_a_local_cluster_of_processes_uses_every_core(monkeypatch):
    import os

    import distributed

    from cdpm_plan.workspace import schedule

    made = {}

    class Stop(Exception):
        pass

    def cluster(**kwargs):
        made.update(kwargs)
        raise Stop

    monkeypatch.setattr(distributed, "LocalCluster", cluster)
    monkeypatch.setattr(schedule, "local_workers", lambda: 2)       # as on a 2-core machine
    with pytest.raises(Stop):
        list(schedule.run_blocks(len, [("a",), ("b",)]))
    assert made["n_workers"] == 2 and made["threads_per_worker"] == 1 and made["processes"] is True
    assert made["host"] == "127.0.0.1"
    monkeypatch.undo()
    assert schedule.local_workers() == len(os.sched_getaffinity(0))
    # one worker: this process alone, no cluster
    assert list(schedule.run_blocks(len, [("a",), ("bc",)], workers=1)) == [(0, 1), (1, 2)]
