"""The workspace's slice figures: a horizontal and a vertical slice of margin and feasibility, with the frame and
the anchors drawn, at the layers the summary names; `cdpm report OUT` embeds them."""
from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from cdpm_plan.description.load import robot_from_document
from cdpm_plan.workspace import run as ws_run
from cdpm_plan.workspace.grid import Grid
from cdpm_plan.workspace.run import WorkspaceOptions, run_workspace
from helpers import workspace_fake as fake


def _busiest(counts: np.ndarray) -> int:
    best = np.flatnonzero(counts == counts.max())
    return int(best[np.argmin(np.abs(best - 0.5 * (counts.size - 1)))])


@pytest.fixture
def drawn(tmp_path, monkeypatch):
    figures = []
    save = Figure.savefig

    def keep(self, *args, **kwargs):
        figures.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    monkeypatch.setattr(ws_run, "evaluate_block", fake.evaluate_block)
    robot = robot_from_document(fake.robot_document(), "fake4.yaml")
    summary = run_workspace(robot, WorkspaceOptions(step_m=0.2, workers=1, block_points=300), tmp_path / "out")
    return robot, summary, figures, tmp_path / "out"


def test_slices_with_the_frame_and_the_anchors(drawn):
    robot, s, figures, out = drawn
    assert len(figures) == 2
    grid = Grid.for_robot(robot, 0.2)
    want = fake.fields_at(grid.points(0, grid.size))
    nx, ny, nz = grid.shape
    feas = want["feasible"].reshape(nz, ny, nx)
    stable = want["stable"].reshape(nz, ny, nx)
    ok = (feas > 0) & (stable > 0)
    # the layer and the row with the most feasible-and-stable points (ties: the one nearest the middle)
    iz, iy = (_busiest(ok.sum(axis=axes)) for axes in ((1, 2), (0, 2)))
    assert s["slices"]["z_m"] == pytest.approx(grid.origin_m[2] + iz * grid.step_m)
    assert s["slices"]["y_m"] == pytest.approx(grid.origin_m[1] + iy * grid.step_m)
    fmin, fmax = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    anchors = robot.anchor_world_m
    for fig, j, plane in ((figures[0], 1, (feas[iz], stable[iz])), (figures[1], 2, (feas[:, iy], stable[:, iy]))):
        titled = {ax.get_title().split(",")[0]: ax for ax in fig.axes if ax.get_title()}
        margin_ax, class_ax = titled["tension margin"], titled["feasibility"]
        level = s["slices"]["z_m" if j == 1 else "y_m"]
        assert margin_ax.get_title().endswith(f"{'zy'[j - 1]} = {level:.3g} m")
        for ax in (margin_ax, class_ax):
            frames = [p for p in ax.patches if isinstance(p, Rectangle) and not p.get_fill()]
            assert len(frames) == 1
            assert frames[0].get_xy() == pytest.approx((fmin[0], fmin[j]))
            assert frames[0].get_width() == pytest.approx(fmax[0] - fmin[0])
            assert frames[0].get_height() == pytest.approx(fmax[j] - fmin[j])
            marks = [ln for ln in ax.lines if ln.get_marker() == "^"]
            assert len(marks) == 1
            np.testing.assert_allclose(marks[0].get_xdata(), anchors[:, 0])
            np.testing.assert_allclose(marks[0].get_ydata(), anchors[:, j])
            assert sorted(t.get_text() for t in ax.texts) == sorted(robot.cable_names)
        # the images are the slices' fields: the margin where feasible, the three classes
        margin_img = np.ma.getdata(margin_ax.images[0].get_array())
        f, st = plane
        assert np.array_equal(np.isfinite(margin_img), f > 0)
        classes = np.asarray(class_ax.images[0].get_array())
        assert np.array_equal(classes, np.where(f == 0, 0, np.where(st > 0, 2, 1)))
    for name in s["figures"]:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_report_embeds_both_slices(drawn):
    from click.testing import CliRunner

    from cdpm_plan.cli.main import cli

    out = drawn[3]
    res = CliRunner().invoke(cli, ["report", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    page = (out / "report.html").read_text()
    assert page.count("data:image/png;base64") == 2
    s = json.loads((out / "workspace.json").read_text())
    assert f"z = {s['slices']['z_m']:.3g} m" in page and f"y = {s['slices']['y_m']:.3g} m" in page
    assert "not modelled" in page
