"""The report's numbers and drawing rules: decimation, tension margins, colours, units, geometry of the drawings."""
from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpm_plan.report import analysis, figures, scene
from helpers.report_synthetic import make_plan


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 30000), m=st.integers(4, 400), cols=st.integers(1, 3), seed=st.integers(0, 2**16))
def test_envelope_keeps_every_bucket_extreme(n, m, cols, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.1, 1.0, n))
    y = rng.normal(size=(n, cols)).cumsum(axis=0)
    td, yd = analysis.envelope(t, y, max_points=m)
    assert td.shape == yd.shape and td.shape[1] == cols
    assert td.shape[0] <= max(n, m)
    for j in range(cols):
        assert np.all(np.diff(td[:, j]) >= 0)                       # in time order
        idx = np.searchsorted(t, td[:, j])
        np.testing.assert_array_equal(y[idx, j], yd[:, j])         # real samples, not averages
        assert yd[:, j].max() == y[:, j].max() and yd[:, j].min() == y[:, j].min()
        assert td[-1, j] == t[-1] and td[0, j] <= t[max(0, n // max(1, m // 2 - 2) - 1)]
    if n > m:   # every bucket's own min and max survive (brute force over the same buckets)
        k = int(np.ceil(n / max(1, m // 2 - 2)))
        for b in range(0, n, k):
            seg = y[b:b + k, 0]
            kept = yd[(td[:, 0] >= t[b]) & (td[:, 0] <= t[min(b + k, n) - 1]), 0]
            assert seg.max() in kept and seg.min() in kept


def test_envelope_of_one_series_is_one_dimensional():
    t = np.arange(100000) * 1e-3
    y = np.sin(t)
    td, yd = analysis.envelope(t, y)
    assert td.ndim == 1 and yd.shape == td.shape and td.size <= analysis.MAX_POINTS
    assert yd.max() == y.max()


def test_margins_at_both_cable_ends():
    """A cable anchored below the platform has its smaller tension at the anchor; one above, at the platform."""
    plan = make_plan(rate_hz=2.0)
    robot = plan.robot
    n = plan.n_samples
    tplat = np.full((n, 8), 100.0)
    tanch = np.full((n, 8), 100.0)
    tanch[:, 0] = 12.0                       # lower tension at the anchor end: 2 N above tension_min (10 N)
    tplat[5, 1] = robot.tension_max_N[1] - 0.25
    p = replace(plan, tension_platform_N=tplat, tension_anchor_N=tanch)
    m = analysis.tension_margins(p)
    np.testing.assert_allclose(m.to_min_N[:, 0], 2.0)
    assert m.to_max_N[5, 1] == pytest.approx(0.25)
    w = analysis.worst_margin(p, m)
    assert (w.cable, w.limit, w.sample) == ("c2", "tension_max", 5) and w.value == pytest.approx(0.25)
    v = analysis.verdict(p, {"infeasible_samples": []}, w)
    assert v.feasible
    v = analysis.verdict(p, {"infeasible_samples": [{"t_s": 1.0}]}, w)
    assert not v.feasible and "1 infeasible" in v.reasons[0]
    bad = tplat.copy()
    bad[7, 4] = np.nan
    v = analysis.verdict(replace(p, tension_platform_N=bad), {}, w)
    assert not v.feasible and "Tplat_N is not finite at sample 7" in v.reasons[0]


def test_static_pose_table_needs_matching_waypoint_times():
    plan = make_plan(rate_hz=5.0)
    assert analysis.is_static_pose_plan(plan)
    assert analysis.static_pose_table(replace(plan, waypoint_times_s=np.array([1.0]))) is None
    rows = analysis.static_pose_table(replace(plan, sim_pose=None))
    assert len(rows) == 10 and all(np.isnan(r.simulated_m).all() for r in rows)
    from cdpm_plan.report.build import _pose_table

    assert "xs_m, ys_m, zs_m" in _pose_table(rows, analysis.waypoint_labels(plan), False)    # says why the simulated positions are missing
    # the error shown is that of a verified sample within the dwell, the largest over the dwell bounds it
    for r in rows:
        assert np.isfinite(r.err_mm) and r.err_mm <= r.max_err_mm
    sim = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=5.0)
    assert not analysis.is_static_pose_plan(sim)


def test_scene_geometry():
    plan = make_plan(rate_hz=2.0)
    samples = np.array([0, plan.n_samples // 2])
    curves, sagging = scene.cable_curves(plan, samples, n_points=5)
    assert curves.shape == (2, 8, 5, 3)
    from cdpm_plan.statics.geometry import cable_geometry

    geo = cable_geometry(plan.robot, plan.pose[samples])
    np.testing.assert_allclose(curves[:, :, 0], geo.attach_world_m, atol=1e-9)       # starts at the attachment
    np.testing.assert_allclose(curves[:, :, -1], np.broadcast_to(plan.robot.anchor_world_m, (2, 8, 3)),
                               atol=1e-6 if sagging else 1e-9)                        # ends at the anchor
    c = scene.platform_corners(plan, np.array([0]))[0]
    np.testing.assert_allclose(c.mean(axis=0), plan.pose[0, :3])
    np.testing.assert_allclose(np.ptp(c, axis=0), plan.robot.platform.size_m)         # zero orientation
    # each box edge joins corners that differ in exactly one coordinate
    for a, b in scene.BOX_EDGES:
        assert bin(a ^ b).count("1") == 1


def _figures_of(plan):
    m = analysis.tension_margins(plan)
    stats = plan.error_stats_mm()
    return {"path_3d": figures.path_3d(plan), "top_view": figures.top_view(plan),
            "pose_velocity": figures.pose_velocity(plan), "cable_quantities": figures.cable_quantities(plan),
            "positioning_error": figures.positioning_error(plan, stats), "tension_margins": figures.tension_margins(plan, m),
            "cable_sag": figures.cable_sag(plan, 0),
            "compare_errors": figures.compare_errors(plan, plan, ("A", "B")),
            "compare_cables": figures.compare_cables(plan, plan, ("A", "B"))}


UNIT = re.compile(r"\((m|mm|mrad|s|N|m/s|rad|rad/s)\)$")


def test_every_axis_has_units_and_cables_keep_their_colour():
    plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=20.0)
    for name, fig in _figures_of(plan).items():
        for ax in fig.axes:
            if not ax.get_visible():
                continue
            xlabel = ax.get_xlabel() or next((s.get_xlabel() for s in ax.get_shared_x_axes().get_siblings(ax)
                                              if s.get_xlabel()), "")    # shared time axis, labelled below
            labels = [xlabel, ax.get_ylabel()] + ([ax.get_zlabel()] if hasattr(ax, "get_zlabel") else [])
            for lab in labels:
                assert UNIT.search(lab), f"{name}: axis label {lab!r} has no unit"
        # the figure-level cable legend (where there is one) gives cable i the palette's colour i
        for leg in fig.legends:
            for text, handle in zip(leg.get_texts(), leg.legend_handles):
                if text.get_text() in plan.robot.cable_names:
                    i = plan.robot.cable_names.index(text.get_text())
                    assert handle.get_color() == figures.PALETTE[i], (name, text.get_text())
    # the per-cable data lines are drawn in the same colours: 8 cables, 8 colours, in order
    fig = figures.cable_quantities(plan)
    colours = [ln.get_color() for ln in fig.axes[0].get_lines()]
    assert colours == list(figures.PALETTE[:8])


def test_long_plans_are_decimated_for_plotting():
    plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", n_samples=60000, rate_hz=1000.0)
    for name, fig in _figures_of(plan).items():
        for ax in fig.axes:
            for ln in ax.get_lines():
                assert len(ln.get_xdata()) <= analysis.MAX_POINTS, (name, ln.get_label())


def test_tension_limits_are_drawn_or_said_off_scale():
    plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=10.0)
    fig = figures.cable_quantities(plan)
    ax = fig.axes[4]                      # tension at the anchor
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(lab.startswith("tension_min 10 N") for lab in labels)                  # near the data: drawn
    assert any("tension_max" in lab and "off the scale" in lab for lab in labels)     # 1000 N: said, not drawn
    lo, hi = ax.get_ylim()
    assert lo <= 10.0 and hi < 1000.0


def test_fig22_plots_the_signed_error_per_axis():
    """Δx, Δy, Δz are simulated − desired at the verified samples (the synthetic plan moves the simulated pose along
    (2, -1, 2)/3 by err_mm); an error below 1e-6 mm is stated, not plotted."""
    plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=10.0, err_scale_mm=5.0)
    fig = figures.positioning_error(plan, plan.error_stats_mm())
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    ok = np.isfinite(plan.err_mm)
    for j, name in enumerate(("Δx", "Δy", "Δz")):
        np.testing.assert_allclose(lines[name].get_xdata(), plan.t_s[ok])
        expect = (plan.sim_pose[ok, j] - plan.pose[ok, j]) * 1e3
        np.testing.assert_allclose(lines[name].get_ydata(), expect, atol=1e-9)
        np.testing.assert_allclose(expect, plan.err_mm[ok] * np.array([2, -1, 2])[j] / 3, rtol=1e-6, atol=1e-9)
    assert fig.axes[1].get_ylabel() == "orientation error (mrad)"
    tiny = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=10.0, err_scale_mm=1e-8)
    fig = figures.positioning_error(tiny, tiny.error_stats_mm())
    assert not [ln for ln in fig.axes[0].get_lines() if len(ln.get_xdata()) > 1]
    assert any("below 1e-6 mm (round-off)" in t.get_text() for t in fig.axes[0].texts)


def test_waypoints_are_named_and_dwells_shaded(static_plan):
    names = analysis.waypoint_labels(static_plan)
    assert names == [f"P{k}" for k in range(1, 11)] + ["P0"]          # the return home is the start, P0
    spans = analysis.dwell_spans(static_plan)
    assert len(spans) == 10 and all(b - a == pytest.approx(5.0) for a, b in spans)
    for fig in (figures.path_3d(static_plan), figures.top_view(static_plan)):
        texts = {t.get_text() for ax in fig.axes for t in ax.texts}
        assert {f"P{k}" for k in range(11)} <= texts
    fig = figures.pose_velocity(static_plan)
    for ax in fig.axes:
        bands = [c for c in ax.collections if c.get_label() == "dwells"]
        assert len(bands) == 1
        xs = sorted((float(p.vertices[:, 0].min()), float(p.vertices[:, 0].max())) for p in bands[0].get_paths())
        np.testing.assert_allclose(xs, spans)
    assert {f"P{k}" for k in range(1, 11)} <= {t.get_text() for t in fig.axes[0].texts}


def test_coincident_cables_stay_visible():
    t = np.linspace(0, 1, 500)
    y = np.column_stack([np.sin(t), np.cos(t), np.sin(t) + 1e-5, np.cos(t) + 0.5])
    assert figures.coincident(y).tolist() == [-1, -1, 0, -1]
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    figures._plot_cables(ax, t, y)
    styles = [ln.get_linestyle() for ln in ax.get_lines()]
    assert styles[0] == "-" and styles[2] != "-" and styles[3] == "-"
    assert [ln.get_color() for ln in ax.get_lines()] == list(figures.PALETTE[:4])


def test_anchors_seen_on_top_of_each_other_share_a_label():
    xy = np.array([[0.0, 0.0], [0.0, 0.001], [1.0, 0.0], [0.0, 0.0]])
    assert figures.anchor_label_groups(xy, 0.01) == [[0, 1, 3], [2]]
    plan = make_plan("ipanema_sim.yaml", "paper_sim.yaml", rate_hz=5.0)
    fig = figures.top_view(plan)
    ax = fig.axes[0]
    labels = [t for t in ax.texts if t.get_text() in plan.robot.cable_names]
    assert sorted(t.get_text() for t in labels) == sorted(plan.robot.cable_names)
    # no two cable labels at the same place on the page
    pos = {(round(t.xy[0], 6), round(t.xy[1], 6), t.xyann) for t in labels}
    assert len(pos) == len(labels)


def test_waypoints_at_the_same_place_share_a_label():
    plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=2.0)       # P6 = P1 = (5, 0, 1.5), P7 = start
    texts = [t.get_text() for t in figures.top_view(plan).axes[0].texts]
    assert "P1, P6" in texts and "P1" not in texts and "P6" not in texts and texts.count("P0") == 1
