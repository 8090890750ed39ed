"""The report's figures, one function each; every one returns a matplotlib Figure (Agg canvas, no pyplot state).

Cable i is drawn in PALETTE[i % len(PALETTE)] in every figure. Every line is decimated to at most MAX_POINTS
points (min/max per bucket, so peaks survive). Times in s, lengths in m (adjusting lengths and errors in mm),
forces in N.
"""
from __future__ import annotations

import io

import numpy as np

from ..colours import CABLE_PALETTE, cable_hex
from ..result import Plan
from .analysis import MAX_POINTS, Margins, dwell_spans, envelope, resample, signed_error, waypoint_labels
from .execution import ExecutionTrace
from .table2 import ROUND_OFF_MM
from .scene import BOX_EDGES, box_corners, cable_curves, platform_corners

# one palette for the report and plan.mcap (cdpm_plan.colours): a cable keeps its colour everywhere
PALETTE = CABLE_PALETTE
LIMIT_COLOR = "#000000"
PATH_COLOR = "#555555"     # the path: dashed mid grey; the platform box: black, solid
PLATFORM_COLOR = "#000000"
DWELL_COLOR = "#9e9e9e"
ROUND_OFF_RAD = 1e-9       # an orientation error below this (1e-6 mrad) is round-off, stated rather than plotted
FRAME_COLOR = "#6f6f6f"
STYLE = {"font.size": 10, "axes.titlesize": 11, "axes.labelsize": 10, "legend.fontsize": 9,
         "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.3}
WIDTH_IN = 11.0
DPI = 100


def cable_color(i: int) -> str:
    return cable_hex(i)


def _figure(height_in: float, width_in: float = WIDTH_IN, margins: tuple[float, float, float, float] | None = None,
            hspace: float = 0.2, wspace: float = 0.2):
    """A Figure on an Agg canvas. margins (left, right, top, bottom) in inches fix the layout (the report's plan
    figures: a layout engine measures every text by drawing the figure once more, about half the drawing time);
    without margins, the constrained layout engine places everything."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if margins is None:
        fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    else:
        left, right, top, bottom = margins
        fig = Figure(figsize=(width_in, height_in), dpi=DPI)
        fig.subplots_adjust(left=left / width_in, right=1.0 - right / width_in, top=1.0 - top / height_in,
                            bottom=bottom / height_in, hspace=hspace, wspace=wspace)
    FigureCanvasAgg(fig)
    return fig


def to_png(fig) -> bytes:
    """Render a figure to PNG bytes (with the style of the report)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _style():
    import matplotlib

    return matplotlib.rc_context(STYLE)


def _cable_legend(fig, plan_cables: tuple[str, ...], extra: list | None = None) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=cable_color(i), lw=2, label=name) for i, name in enumerate(plan_cables)]
    handles += extra or []
    ncols = len(handles) if sum(len(h.get_label()) + 6 for h in handles) < 120 else (len(handles) + 1) // 2
    if fig.get_layout_engine() is None:     # fixed margins: the legend sits in the top margin
        fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 1.0), ncols=ncols, frameon=False,
                   borderaxespad=0.2)
    else:
        fig.legend(handles=handles, loc="outside upper center", ncols=ncols, frameon=False)


def coincident(y: np.ndarray, rel_tol: float = 2e-3) -> np.ndarray:
    """For each column of y (N, n), the first earlier column it coincides with on the plot (within rel_tol of the
    data's range at every sample: one line would hide the other), else -1."""
    y = np.asarray(y, dtype=float)
    n = y.shape[1]
    out = np.full(n, -1)
    if y.shape[0] == 0 or n < 2:
        return out
    sub = y[:: max(1, y.shape[0] // 2000)]
    finite = sub[np.isfinite(sub)]
    span = float(np.ptp(finite)) if finite.size else 0.0
    tol = rel_tol * max(span, 1e-12)
    with np.errstate(invalid="ignore"):
        close = np.nanmax(np.abs(sub[:, :, None] - sub[:, None, :]), axis=0) <= tol
    for i in range(1, n):
        earlier = np.flatnonzero(close[i, :i])
        if earlier.size:
            out[i] = earlier[0]
    return out


def _plot_cables(ax, t: np.ndarray, y: np.ndarray, **kw) -> None:
    """One line per cable in its colour; a cable whose curve lies on an earlier one's is drawn dashed on top of it,
    so that both colours show (symmetric robots have such pairs)."""
    td, yd = envelope(t, y)
    same = coincident(y) if "ls" not in kw else np.full(y.shape[1], -1)
    for i in range(y.shape[1]):
        style = dict(kw)
        if same[i] >= 0:
            style.update(ls=(0, (4, 4)), lw=kw.get("lw", 1.3) + 0.4)
        ax.plot(td[:, i], yd[:, i], color=cable_color(i), **style)


def _limit_lines(ax, values: np.ndarray, label: str) -> None:
    """Horizontal lines at per-cable limits: one black line when all cables share it, else one per cable."""
    values = np.asarray(values, dtype=float)
    if np.allclose(values, values[0]):
        ax.axhline(values[0], color=LIMIT_COLOR, ls="--", lw=1.2, label=f"{label} {values[0]:g} N")
    else:
        for i, v in enumerate(values):
            ax.axhline(v, color=cable_color(i), ls="--", lw=1.0, label=label if i == 0 else None)


def _tension_limits(ax, data: list[np.ndarray], tmin: np.ndarray, tmax: np.ndarray) -> None:
    """Draw the tension limits and scale the axis to the tensions: a limit far outside the data (more than three
    times the data's own range away) stays in the legend, marked off the scale, rather than flattening the curves."""
    lo = min(float(np.nanmin(d)) for d in data)
    hi = max(float(np.nanmax(d)) for d in data)
    span = max(hi - lo, 1e-6 * max(abs(hi), 1.0))
    view_lo, view_hi = lo - 0.08 * span, hi + 0.08 * span
    for values, name in ((tmax, "tension_max"), (tmin, "tension_min")):
        v = np.asarray(values, dtype=float)
        if v.min() >= hi + 3 * span or v.max() <= lo - 3 * span:
            where = "above" if v.min() >= hi else "below"
            ax.plot([], [], color=LIMIT_COLOR, ls="--", lw=1.2,
                    label=f"{name} {v.min():g}{'' if np.allclose(v, v[0]) else '…'} N ({where}, off the scale)")
        else:
            _limit_lines(ax, v, name)
            view_lo, view_hi = min(view_lo, v.min() - 0.05 * span), max(view_hi, v.max() + 0.05 * span)
    ax.set_ylim(view_lo, view_hi)


def _legend_right(ax, **kw) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def _waypoint_lines(ax, plan: Plan, names: bool = False) -> None:
    """Shade the dwells, mark the arrival at waypoints without one (dotted), and with names=True write each
    waypoint's name (P1, P2, ...) above the axes at its arrival."""
    from matplotlib.transforms import blended_transform_factory

    from matplotlib.collections import PolyCollection

    spans = dwell_spans(plan)
    if spans:    # one collection of full-height bands (axvspan makes one patch each: slow with many dwells)
        bands = [((t0, 0.0), (t1, 0.0), (t1, 1.0), (t0, 1.0)) for t0, t1 in spans]
        ax.add_collection(PolyCollection(bands, transform=ax.get_xaxis_transform(), facecolors=DWELL_COLOR,
                                         alpha=0.18, lw=0, zorder=0, label="dwells"), autolim=False)
    times = np.asarray(plan.waypoint_times_s, dtype=float)
    starts = {round(t0, 9) for t0, _ in spans}
    moving = [float(t) for t in times if round(float(t), 9) not in starts]
    if moving:   # one collection in axes-height units: no Line2D among the data lines, no effect on the y limits
        from matplotlib.collections import LineCollection

        segs = [((t, 0.0), (t, 1.0)) for t in moving]
        ax.add_collection(LineCollection(segs, transform=ax.get_xaxis_transform(), colors="#b0b0b0",
                                         linestyles=":", lw=0.8, zorder=0), autolim=False)
    if names and times.size == len(plan.trajectory.waypoints):
        trans = blended_transform_factory(ax.transData, ax.transAxes)
        for t, label in zip(times, waypoint_labels(plan)):
            ax.text(float(t), 1.01, label, transform=trans, fontsize=7, ha="left", va="bottom", color="#444444",
                    clip_on=False)


def snapshot_samples(plan: Plan, count: int = 3) -> np.ndarray:
    """Samples at which the platform and the cables are drawn: the arrival at waypoints for a path through few of
    them, otherwise evenly spread over the duration (first sample included)."""
    n = plan.n_samples
    if n == 0:
        return np.zeros(0, dtype=int)
    times = np.asarray(plan.waypoint_times_s, dtype=float)
    if 0 < times.size <= count:
        idx = np.searchsorted(plan.t_s, times).clip(0, n - 1)
    else:
        idx = np.linspace(0, n - 1, count + 1)[:-1].round().astype(int) if n > count else np.arange(n)
    return np.unique(idx)


def _draw_box(ax, corners: np.ndarray, three_d: bool, **kw) -> None:
    """The 12 edges of a box as one line broken by NaN (one artist, not twelve)."""
    seg = np.full((3 * len(BOX_EDGES), 3), np.nan)
    seg[0::3] = corners[[a for a, _ in BOX_EDGES]]
    seg[1::3] = corners[[b for _, b in BOX_EDGES]]
    if three_d:
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], **kw)
    else:
        ax.plot(seg[:, 0], seg[:, 1], **kw)


def _waypoint_points(plan: Plan) -> tuple[np.ndarray, list[str]]:
    """Positions (k, 3) and names of the waypoints, the start as P0; waypoints at the same place (within 1 mm, e.g.
    a return to the start) share one point named by all of them ("P1, P6")."""
    pts = [np.asarray(plan.trajectory.start[:3], dtype=float)]
    names = [["P0"]]
    for w, name in zip(plan.trajectory.waypoints, waypoint_labels(plan)):
        q = np.asarray(w.pose[:3], dtype=float)
        near = [j for j, p in enumerate(pts) if np.linalg.norm(p - q) <= 1e-3]
        if near:
            if name not in names[near[0]]:
                names[near[0]].append(name)
        else:
            pts.append(q)
            names.append([name])
    return np.array(pts), [", ".join(n) for n in names]


def path_3d(plan: Plan, samples: np.ndarray | None = None):
    """The path in 3D with the frame, the anchors, the waypoints by name, and the platform and cables at a few
    instants (each instant's time written above its box)."""
    samples = snapshot_samples(plan) if samples is None else np.asarray(samples, dtype=int)
    robot = plan.robot
    curves, sagging = cable_curves(plan, samples)
    plat = platform_corners(plan, samples)
    lo, hi = np.array(robot.frame_min_m), np.array(robot.frame_max_m)
    with _style():
        fig = _figure(7.5, margins=(0.1, 0.1, 0.75, 0.1))
        ax = fig.add_subplot(projection="3d")
        _draw_box(ax, box_corners(robot.frame_min_m, robot.frame_max_m), True, color=FRAME_COLOR, lw=0.8)
        a = robot.anchor_world_m
        ax.scatter(a[:, 0], a[:, 1], a[:, 2], color=[cable_color(i) for i in range(robot.n_cables)], s=18,
                   depthshade=False)
        # a 3D line needs one index set for its three coordinates: a plain stride, not the per-axis envelope
        step = max(1, plan.n_samples // MAX_POINTS)
        p = plan.pose[::step, :3]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=PATH_COLOR, lw=1.4, ls="--", label="platform path")
        wp, names = _waypoint_points(plan)
        if len(names) > 1:
            ax.scatter(wp[:, 0], wp[:, 1], wp[:, 2], color=PATH_COLOR, s=12, marker="o", depthshade=False)
            lift = 0.03 * (hi[2] - lo[2])
            for q, name in zip(wp, names):
                ax.text(q[0], q[1], q[2] + lift, name, fontsize=8, color="#222222", ha="center", va="bottom")
        above = 0.5 * robot.platform.size_m[2] + 0.08 * (hi[2] - lo[2])
        for s in range(samples.size):
            alpha = 1.0 if s == 0 else 0.55
            for i in range(robot.n_cables):
                c = curves[s, i]
                ax.plot(c[:, 0], c[:, 1], c[:, 2], color=cable_color(i), lw=1.0, alpha=alpha)
            _draw_box(ax, plat[s], True, color=PLATFORM_COLOR, lw=1.4, alpha=alpha)
            ctr = plan.pose[samples[s], :3]
            ax.text(ctr[0], ctr[1], ctr[2] - above, f"t = {plan.t_s[samples[s]]:.1f} s", fontsize=8,
                    ha="center", va="top", color=PLATFORM_COLOR,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.75})
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(hi - lo)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        what = "elastic catenaries" if sagging else "straight chords (the planned numbers have no catenary)"
        ax.set_title(f"Path; platform and cables ({what}) at t = "
                     + ", ".join(f"{plan.t_s[k]:.1f}" for k in samples) + " s")
        from matplotlib.lines import Line2D

        _cable_legend(fig, robot.cable_names, [Line2D([], [], color=PATH_COLOR, lw=1.4, ls="--", label="path"),
                                               Line2D([], [], color=PLATFORM_COLOR, lw=1.4, label="platform")])
    return fig


def anchor_label_groups(xy: np.ndarray, tol: float) -> list[list[int]]:
    """Cables whose anchors coincide in a 2D view (within tol, m), grouped in cable order: one label per group."""
    groups: list[list[int]] = []
    for i, q in enumerate(np.asarray(xy, dtype=float)):
        for g in groups:
            if np.linalg.norm(xy[g[0]] - q) <= tol:
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def top_view(plan: Plan, samples: np.ndarray | None = None):
    """The path seen from above (x-y) with the frame, anchors, waypoints by name, platform and cables at a few
    instants. Anchors seen on top of each other get one label listing every cable there, in the cables' colours,
    set outward from the frame's centre."""
    samples = snapshot_samples(plan) if samples is None else np.asarray(samples, dtype=int)
    robot = plan.robot
    curves, _ = cable_curves(plan, samples, n_points=2)
    plat = platform_corners(plan, samples)
    lo, hi = np.array(robot.frame_min_m), np.array(robot.frame_max_m)
    aspect = (hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-9)
    with _style():
        fig = _figure(min(9.0, max(4.0, 7.0 * aspect)) + 0.8, 8.0, margins=(0.75, 0.25, 0.45, 0.55))
        ax = fig.add_subplot()
        from matplotlib.patches import Rectangle

        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, ec=FRAME_COLOR, lw=1.0))
        step = max(1, plan.n_samples // MAX_POINTS)
        p = plan.pose[::step, :3]
        ax.plot(p[:, 0], p[:, 1], color=PATH_COLOR, lw=1.4, ls="--", zorder=3)
        wp, names = _waypoint_points(plan)
        if len(names) > 1:
            ax.plot(wp[:, 0], wp[:, 1], "o", color=PATH_COLOR, ms=4, zorder=4)
            for q, name in zip(wp, names):
                ax.annotate(name, q[:2], textcoords="offset points", xytext=(4, -10), fontsize=8, color="#222222",
                            zorder=6)
        elif plan.n_samples:
            ax.plot(*plan.pose[0, :2], "o", color=PATH_COLOR, ms=5, zorder=4)
        for s in range(samples.size):
            alpha = 1.0 if s == 0 else 0.5
            for i in range(robot.n_cables):
                c = curves[s, i]
                ax.plot(c[:, 0], c[:, 1], color=cable_color(i), lw=1.0, alpha=alpha)
            _draw_box(ax, plat[s], False, color=PLATFORM_COLOR, lw=1.0)
        a = robot.anchor_world_m
        ax.scatter(a[:, 0], a[:, 1], color=[cable_color(i) for i in range(robot.n_cables)], s=25, zorder=5)
        centre = 0.5 * (lo[:2] + hi[:2])
        span = max(hi[0] - lo[0], hi[1] - lo[1])
        for group in anchor_label_groups(a[:, :2], 0.05 * span):
            out = np.sign(a[group[0], :2] - centre)
            out[out == 0] = 1.0
            for k, i in enumerate(group):      # stacked outward, one line per cable
                ax.annotate(robot.cable_names[i], a[i, :2], textcoords="offset points",
                            xytext=(6 * out[0], out[1] * (6 + 10 * k)), fontsize=8, color=cable_color(i),
                            ha="left" if out[0] > 0 else "right", va="bottom" if out[1] > 0 else "top",
                            fontweight="bold", zorder=6)
        ax.set_aspect("equal")
        pad = 0.12 * span
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title("Top view: path (dashed) through the waypoints, platform and cables at t = "
                     + ", ".join(f"{plan.t_s[k]:.1f}" for k in samples) + " s")
    return fig


def pose_velocity(plan: Plan):
    """Platform position and orientation, and their velocities, against time (the paper's Fig. 18-19); the
    orientation panels are left out when the orientation stays constant."""
    t = plan.t_s
    rotates = plan.robot.dof == 6 and plan.n_samples > 0 and bool(
        np.ptp(plan.pose[:, 3:], axis=0).max() > 1e-9 or np.nanmax(np.abs(plan.vel[:, 3:]), initial=0.0) > 1e-9)
    colors = ("#1f3b73", "#c0392b", "#27ae60")
    with _style():
        fig = _figure(7.0 if rotates else 6.0, margins=(0.8, 0.95, 0.6, 0.5), hspace=0.15, wspace=0.5)
        axes = fig.subplots(2, 2 if rotates else 1, sharex=True, squeeze=False)
        blocks = [(0, plan.pose[:, :3], ("x", "y", "z"), "position (m)"),
                  (1, plan.vel[:, :3], ("vx", "vy", "vz"), "velocity (m/s)")]
        if rotates:
            blocks += [(2, plan.pose[:, 3:], ("α", "β", "γ"), "orientation (rad)"),
                       (3, plan.vel[:, 3:], ("α̇", "β̇", "γ̇"), "Euler-angle rate (rad/s)")]
        for k, y, names, label in blocks:
            ax = axes[k % 2, k // 2]
            td, yd = envelope(t, y)
            for j in range(3):
                ax.plot(td[:, j], yd[:, j], color=colors[j], label=names[j])
            if k == 1:
                ts, ss = envelope(t, np.linalg.norm(y, axis=1))
                ax.plot(ts, ss, color="#555555", ls="--", lw=1.0, label="|v|")
            _waypoint_lines(ax, plan, names=k % 2 == 0)
            ax.set_ylabel(label)
            _legend_right(ax)
        for ax in axes[-1]:
            ax.set_xlabel("time (s)")
        const = "" if rotates else (", orientation constant at ("
                                    + ", ".join(f"{a:.3g}" for a in (plan.pose[0, 3:] if plan.n_samples else [0] * 3))
                                    + ") rad")
        fig.suptitle(f"Platform trajectory (shaded: dwells; dotted: arrival at waypoints){const}")
    return fig


def cable_quantities(plan: Plan):
    """Per cable: unstrained length L, adjusting length d = L - D, Tx, Tz and the tension magnitudes at both ends
    with the tension limits (the paper's Fig. 20-21)."""
    t = plan.t_s
    robot = plan.robot
    with _style():
        fig = _figure(10.0, margins=(0.8, 0.2, 0.75, 0.5), hspace=0.12, wspace=0.22)
        axes = fig.subplots(3, 2, sharex=True)
        panels = [(axes[0, 0], plan.length_m, "unstrained length L (m)"),
                  (axes[0, 1], plan.adjusting_m * 1e3, "adjusting length d = L − D (mm)"),
                  (axes[1, 0], plan.tx_N, "Tx, horizontal pull (N)"),
                  (axes[1, 1], plan.tz_N, "Tz, vertical pull, up + (N)"),
                  (axes[2, 0], plan.tension_anchor_N, "tension at the anchor (N)"),
                  (axes[2, 1], plan.tension_platform_N, "tension at the platform (N)")]
        for k, (ax, y, label) in enumerate(panels):
            _plot_cables(ax, t, y)
            _waypoint_lines(ax, plan, names=k < 2)
            ax.set_ylabel(label)
        both = [plan.tension_anchor_N, plan.tension_platform_N]
        for ax in (axes[2, 0], axes[2, 1]):
            _tension_limits(ax, both, robot.tension_min_N, robot.tension_max_N)
            ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
            ax.set_xlabel("time (s)")
        axes[1, 1].axhline(0.0, color="#444444", lw=0.8)
        from matplotlib.lines import Line2D

        _cable_legend(fig, robot.cable_names, [Line2D([], [], color=LIMIT_COLOR, ls="--", label="tension limits")])
    return fig


def positioning_error(plan: Plan, stats: dict):
    """Signed positioning error along the path (the paper's Fig. 22): simulated minus desired x, y, z (mm) and,
    for a platform that has one, orientation (mrad), at the verified samples. Errors below ROUND_OFF_MM (and
    ROUND_OFF_RAD) are floating-point round-off: the panel says so instead of plotting them. A plan whose tables
    hold the error magnitude only gets |Δ|."""
    ok = np.isfinite(plan.err_mm)
    delta = signed_error(plan)
    rotates = plan.robot.dof == 6 and delta is not None
    colors = ("#1f3b73", "#c0392b", "#27ae60")
    with _style():
        fig = _figure(5.6 if rotates else 4.0, margins=(0.8, 2.3, 0.55, 0.5), hspace=0.15)
        axes = fig.subplots(2 if rotates else 1, 1, sharex=True, squeeze=False)[:, 0]
        ax = axes[0]
        n_ok = int(ok.sum())
        marker = "." if n_ok <= 400 else None
        if not ok.any():
            ax.text(0.5, 0.5, "no sample was verified", transform=ax.transAxes, ha="center")
        elif stats.get("max") is not None and stats["max"] < ROUND_OFF_MM:
            ax.text(0.5, 0.5, "below 1e-6 mm (round-off) at all {n_ok} verified samples\n"
                    f"(largest {stats['max']:.2g} mm): not plotted", transform=ax.transAxes, ha="center",
                    va="center", fontsize=11)
            ax.set_ylim(-1, 1)
        elif delta is None:
            t, e = envelope(plan.t_s[ok], plan.err_mm[ok])
            ax.plot(t, e, color="#1f3b73", marker=marker, ms=3, label=f"|Δ|, verified samples ({n_ok})")
            ax.set_ylim(bottom=0)
        else:
            t, d = envelope(plan.t_s[ok], delta[ok, :3] * 1e3)
            for j, name in enumerate(("Δx", "Δy", "Δz")):
                ax.plot(t[:, j], d[:, j], color=colors[j], marker=marker, ms=3, label=name)
            ts, es = envelope(plan.t_s[ok], plan.err_mm[ok])
            ax.plot(ts, es, color="#555555", ls="--", lw=1.0, label="|Δ|")
        if ok.any() and stats.get("max") is not None and stats["max"] >= ROUND_OFF_MM:
            ax.axhline(0.0, color="#444444", lw=0.8)
            ax.plot([], [], " ", label=f"max {stats['max']:.3g} mm, mean {stats['mean']:.3g} mm\n"
                                       f"p95 {stats['p95']:.3g} mm ({n_ok} verified)")
            _legend_right(ax)
        ax.set_ylabel("position error (mm)")
        ax.set_title("Positioning error: simulated − desired position (truth simulator; shaded: dwells)", pad=14)
        if rotates:
            ax2 = axes[1]
            rot = delta[ok, 3:]
            if not ok.any():
                pass
            elif np.nanmax(np.abs(rot)) < ROUND_OFF_RAD:
                ax2.text(0.5, 0.5, "below 1e-6 mrad (round-off): not plotted",
                         transform=ax2.transAxes, ha="center", va="center", fontsize=11)
                ax2.set_ylim(-1, 1)
            else:
                t, d = envelope(plan.t_s[ok], rot * 1e3)
                for j, name in enumerate(("Δα", "Δβ", "Δγ")):
                    ax2.plot(t[:, j], d[:, j], color=colors[j], marker=marker, ms=3, label=name)
                ax2.axhline(0.0, color="#444444", lw=0.8)
                _legend_right(ax2)
            ax2.set_ylabel("orientation error (mrad)")
        for a_ in axes:
            _waypoint_lines(a_, plan, names=a_ is axes[0])
            a_.set_xlim(plan.t_s[0] if plan.n_samples else 0, plan.t_s[-1] if plan.n_samples else 1)
        axes[-1].set_xlabel("time (s)")
    return fig


def stiffness(plan: Plan, min_frequency_hz: float | None = None):
    """Lowest natural frequency and smallest translational stiffness at the verified samples, against time."""
    ok = np.isfinite(plan.f1_hz) & np.isfinite(plan.kmin_Npm)
    with _style():
        fig = _figure(5.0, margins=(0.8, 2.3, 0.45, 0.5), hspace=0.15)
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        marker = "." if ok.sum() <= 400 else None
        ax1.plot(plan.t_s[ok], plan.f1_hz[ok], color="#1f3b73", marker=marker, ms=3,
                 label=f"f1, verified samples ({int(ok.sum())})")
        if min_frequency_hz is not None:
            ax1.axhline(min_frequency_hz, color="#c0392b", ls="--", lw=1.0,
                        label=f"--min-frequency {min_frequency_hz:g} Hz")
        _legend_right(ax1)
        ax1.set_ylabel("f1 (Hz)")
        ax1.set_ylim(bottom=0)
        ax1.set_title("Lowest natural frequency of the platform (the cables' own mass and vibration not modelled)")
        ax2.plot(plan.t_s[ok], plan.kmin_Npm[ok], color="#27ae60", marker=marker, ms=3)
        ax2.set_ylabel("kmin (N/m)")
        ax2.set_xlabel("time (s)")
        ax2.set_ylim(bottom=0)
        for ax in (ax1, ax2):
            _waypoint_lines(ax, plan)
            ax.set_xlim(plan.t_s[0] if plan.n_samples else 0, plan.t_s[-1] if plan.n_samples else 1)
    return fig


def tension_margins(plan: Plan, margins: Margins):
    """Distance of every cable's tension to its lower and upper limits over the path."""
    with _style():
        fig = _figure(6.5, margins=(0.8, 1.9, 0.95, 0.5), hspace=0.12)
        axes = fig.subplots(2, 1, sharex=True)
        for ax, y, label in ((axes[0], margins.to_min_N, "margin to tension_min (N)"),
                             (axes[1], margins.to_max_N, "margin to tension_max (N)")):
            _plot_cables(ax, plan.t_s, y)
            _waypoint_lines(ax, plan, names=ax is axes[0])
            ax.axhline(0.0, color="#c0392b", lw=1.2, ls="--", label="limit")
            k, i = np.unravel_index(int(np.argmin(y)), y.shape) if y.size else (0, 0)
            if y.size:
                ax.plot(plan.t_s[k], y[k, i], "v", color=cable_color(i), ms=9, mec="k",
                        label=f"least: {y[k, i]:.4g} N\n{plan.robot.cable_names[i]}, t = {plan.t_s[k]:.2f} s")
            ax.set_ylabel(label)
            _legend_right(ax)
        axes[1].set_xlabel("time (s)")
        axes[0].set_title("Tension margins (both cable ends; below zero: a limit is violated)", pad=14)
        _cable_legend(fig, plan.robot.cable_names)
    return fig


def cable_sag(plan: Plan, sample: int):
    """Each cable's sag: its distance below the chord along the chord, at one sample (mm)."""
    curves, sagging = cable_curves(plan, np.array([sample]), n_points=64)
    c = curves[0]                                                       # (n, P, 3)
    a, b = c[:, -1:, :], c[:, :1, :]
    chord = a - b
    length = np.linalg.norm(chord, axis=-1)
    unit = chord / np.where(length > 0, length, 1.0)[..., None]
    rel = c - b
    along = np.einsum("npk,nqk->np", rel, unit)
    perp = rel - along[..., None] * unit
    dist = np.linalg.norm(perp, axis=-1) * np.sign(-perp[..., 2] + 1e-300)
    with _style():
        fig = _figure(4.2, margins=(0.8, 0.9, 0.4, 0.55))
        ax = fig.add_subplot()
        for i in range(plan.robot.n_cables):
            ax.plot(along[i], dist[i] * 1e3, color=cable_color(i), label=plan.robot.cable_names[i])
        ax.set_xlabel("distance along the chord from the attachment (m)")
        ax.set_ylabel("sag below the chord (mm)")
        ax.set_title(f"Cable shapes at t = {plan.t_s[sample]:.2f} s"
                     + ("" if sagging else " (straight chords: cable model not available)"))
        _legend_right(ax)
    return fig


def execution_tensions(trace: ExecutionTrace):
    """Load-cell tracking error per cable: measured − planned anchor tension (N) (the paper's Fig. 25 as an
    error)."""
    return _execution_errors(trace, trace.measured_tension_N - trace.planned_tension_N, "measured − planned (N)",
                             "Load cells: tension error, measured − planned")


def execution_lengths(trace: ExecutionTrace):
    """Encoder tracking error per cable: measured − planned unstrained length (mm) (the paper's Fig. 26 as an
    error)."""
    return _execution_errors(trace, (trace.measured_length_m - trace.planned_length_m) * 1e3,
                             "measured − planned (mm)", "Encoders: length error, measured − planned")


def _execution_errors(trace: ExecutionTrace, error: np.ndarray, ylabel: str, title: str):
    """Small multiples of a per-cable error (M, n) against plan time, what was recorded only; a failed run's end
    marked."""
    n = len(trace.cable_names)
    rows = (n + 1) // 2
    failed = trace.outcome != "done" and trace.end_t_s is not None
    with _style():
        fig = _figure(1.9 * rows + 1.0)
        axes = np.atleast_2d(fig.subplots(rows, 2, sharex=True, squeeze=False))
        for i, name in enumerate(trace.cable_names):
            ax = axes[i // 2, i % 2]
            t, y = envelope(trace.t_s[:, i], error[:, i])
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.plot(t, y, color=cable_color(i), lw=1.2, label=name)
            if failed:
                ax.axvline(trace.end_t_s, color="#c0392b", ls="--", lw=0.9,
                           label=f"{(trace.outcome or 'cut short')}: last recorded {trace.end_t_s:.2f} s")
            ax.set_ylabel(ylabel)
            ax.legend(loc="upper right", ncols=2, fontsize=8)
        for j in range(n, rows * 2):
            axes[j // 2, j % 2].set_visible(False)
        for ax in axes[-1]:
            ax.set_xlabel("plan time (s)")
        fig.suptitle(title)
    return fig


def execution_latency(trace: ExecutionTrace):
    """Per-cycle streaming latency against time and its distribution (ms)."""
    ok = np.isfinite(trace.latency_s)
    lat = trace.latency_s[ok] * 1e3
    with _style():
        fig = _figure(3.8)
        ax1, ax2 = fig.subplots(1, 2, width_ratios=(2, 1))
        if lat.size:
            t, y = envelope(trace.cycle_t_s[ok], lat)
            ax1.plot(t, y, color="#1f3b73", lw=0.8)
            ax2.hist(lat, bins=60, color="#1f3b73")
            for q, ls in ((50, "-"), (99, "--")):
                v = float(np.percentile(lat, q))
                ax2.axvline(v, color="#c0392b", ls=ls, label=f"p{q} {v:.3g} ms")
            ax2.legend(loc="upper right")
        ax1.set_xlabel("plan time (s)")
        ax1.set_ylabel("cycle latency (ms)")
        ax2.set_xlabel("cycle latency (ms)")
        ax2.set_ylabel("cycles")
        ax2.set_yscale("log")
        fig.suptitle("Streaming latency per cycle")
    return fig


def compare_errors(a: Plan, b: Plan, labels: tuple[str, str]):
    """Positioning errors of two plans against time (logarithmic when they differ by orders of magnitude)."""
    with _style():
        fig = _figure(4.0)
        ax = fig.add_subplot()
        positive = []
        for plan, label, color in ((a, labels[0], "#1f3b73"), (b, labels[1], "#c0392b")):
            ok = np.isfinite(plan.err_mm)
            if ok.any():
                t, e = envelope(plan.t_s[ok], plan.err_mm[ok])
                ax.plot(t, e, color=color, label=f"{label}\nmax {np.max(plan.err_mm[ok]):.4g} mm")
                positive.append(plan.err_mm[ok][plan.err_mm[ok] > 0])
        pos = np.concatenate(positive) if positive else np.zeros(0)
        if pos.size and pos.max() > 30 * pos.min():
            ax.set_yscale("log")
            ax.set_ylim(bottom=0.5 * pos.min())
            scale = " (logarithmic scale)"
        else:
            ax.set_ylim(bottom=0)
            scale = ""
        ax.set_xlabel("time (s)")
        ax.set_ylabel("positioning error (mm)")
        ax.set_title(f"Positioning error of both plans{scale}")
        _legend_right(ax)
    return fig


def compare_time_base(a: Plan, b: Plan) -> np.ndarray:
    """The times at which two plans are differenced: the samples of the coarser plan that lie within the other's
    span (interpolating the finer plan onto them adds no interpolation error from the coarse one)."""
    fine, coarse = (a, b) if a.n_samples >= b.n_samples else (b, a)
    t = coarse.t_s
    return t[(t >= fine.t_s[0] - 1e-9) & (t <= fine.t_s[-1] + 1e-9)]


def compare_cables(a: Plan, b: Plan, labels: tuple[str, str]):
    """Two plans' unstrained lengths and anchor tensions, and their differences B − A."""
    tc = compare_time_base(a, b)
    dl = (resample(b.t_s, b.length_m, tc) - resample(a.t_s, a.length_m, tc)) * 1e3
    dt = resample(b.t_s, b.tension_anchor_N, tc) - resample(a.t_s, a.tension_anchor_N, tc)
    with _style():
        fig = _figure(8.0)
        axes = fig.subplots(2, 2, sharex=True)
        _plot_cables(axes[0, 0], a.t_s, a.length_m)
        _plot_cables(axes[0, 0], b.t_s, b.length_m, ls="--")
        axes[0, 0].set_ylabel("unstrained length L (m)")
        _plot_cables(axes[0, 1], tc, dl)
        axes[0, 1].set_ylabel("ΔL = L(B) − L(A) (mm)")
        _plot_cables(axes[1, 0], a.t_s, a.tension_anchor_N)
        _plot_cables(axes[1, 0], b.t_s, b.tension_anchor_N, ls="--")
        _tension_limits(axes[1, 0], [a.tension_anchor_N, b.tension_anchor_N], a.robot.tension_min_N,
                        a.robot.tension_max_N)
        axes[1, 0].set_ylabel("tension at the anchor (N)")
        axes[1, 0].legend(loc="best", fontsize=8)
        _plot_cables(axes[1, 1], tc, dt)
        axes[1, 1].set_ylabel("ΔT = T(B) − T(A) at the anchor (N)")
        for ax in axes[1]:
            ax.set_xlabel("time (s)")
        from matplotlib.lines import Line2D

        _cable_legend(fig, a.robot.cable_names, [Line2D([], [], color="k", label=f"solid A: {labels[0]}"),
                                                 Line2D([], [], color="k", ls="--", label=f"dashed B: {labels[1]}")])
    return fig
