"""`cdpm calibrate --report DIR`: figures (DIR/figures/*.png) and a self-contained DIR/report.html, in the style
of `cdpm report` (same page, CSS, palette and figure conventions)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..report import html as H
from ..report.figures import _figure, _style, cable_color, to_png
from .fit import Calibration, PoseErrors
from .identify import describe_combination

BEFORE_COLOR = "#c62828"
AFTER_COLOR = "#2e7d32"
KIND_LABELS = ("position", "orientation", "load cell")


def _unit_value(p, x: float) -> tuple[float, str]:
    """A parameter's deviation in display units: mm for lengths, % of nominal for density and EA."""
    if p.group in ("anchors", "offsets"):
        return x * 1e3, "mm"
    return 100.0 * x / p.nominal, "%"


def pose_errors_figure(cal: Calibration):
    """Per-pose position error |measured - simulated| (mm, log scale) before and after, fit and held-out poses."""
    with _style():
        fig = _figure(3.8)
        ax = fig.add_subplot(1, 1, 1)
        sets = [("fit", cal.before, cal.after)]
        if cal.holdout_before is not None:
            sets.append(("held out", cal.holdout_before, cal.holdout_after))
        labels: list[str] = []
        x0 = 0
        for name, b, a in sets:
            x = np.arange(x0, x0 + len(b.labels))
            hatch = None if name == "fit" else "//"
            ax.bar(x - 0.2, b.position_mm, 0.4, color=BEFORE_COLOR, hatch=hatch,
                   label=f"nominal file ({name})")
            ax.bar(x + 0.2, a.position_mm, 0.4, color=AFTER_COLOR, hatch=hatch,
                   label=f"calibrated ({name})")
            labels += list(b.labels)
            x0 += len(b.labels) + 1
            labels.append("")
        ticks = [i for i, lab in enumerate(labels) if lab]
        ax.set_xticks(ticks, [labels[i] for i in ticks], rotation=90, fontsize=7)
        ax.set_yscale("log")
        ax.set_ylabel("position error (mm)")
        ax.set_title("Measured − simulated platform position, per pose")
        ax.legend(loc="upper right", ncol=2)
    return fig


def parameters_figure(cal: Calibration, truth: np.ndarray | None = None):
    """Fitted deviation from nominal with one standard error for every parameter (x: held at nominal); with
    ``truth`` (k,) physical values (a synthetic rig), the true deviations as hollow squares."""
    panels = [(title, [j for j, p in enumerate(cal.params.params) if p.group in groups])
              for title, groups in (("anchors (mm)", ("anchors",)), ("length offsets (mm)", ("offsets",)),
                                    ("density and EA (% of nominal)", ("density", "modulus")))]
    panels = [(t, idx) for t, idx in panels if idx]
    with _style():
        fig = _figure(2.9 * len(panels))
        for k, (title, idx) in enumerate(panels):
            ax = fig.add_subplot(len(panels), 1, k + 1)
            for pos, j in enumerate(idx):
                p = cal.params.params[j]
                dev = _unit_value(p, cal.value[j] - cal.nominal[j])[0]
                err = _unit_value(p, cal.se[j])[0] if cal.free[j] else 0.0
                color = cable_color(p.cables[0]) if len(p.cables) == 1 else "#333333"
                ax.errorbar([pos], [dev], yerr=[err], fmt="o" if cal.free[j] else "x", color=color, capsize=3,
                            ms=5)
                if truth is not None:
                    ax.plot([pos], [_unit_value(p, truth[j] - cal.nominal[j])[0]], "s", mfc="none", color=color,
                            ms=9)
            ax.set_xticks(range(len(idx)), [cal.params.params[j].name for j in idx], rotation=90, fontsize=7)
            ax.axhline(0.0, color="#000000", lw=0.8)
            ax.set_ylabel("fitted − nominal")
            ax.set_title(title + ": fitted ± 1 standard error" + (", □ truth" if truth is not None else "")
                         + " (x: held at nominal)")
    return fig


def residuals_figure(cal: Calibration):
    """Distribution of the weighted residuals at the solution (in sigmas) against the standard normal."""
    r, kinds = cal.residuals_after, cal.residual_kinds
    with _style():
        fig = _figure(3.4)
        ax = fig.add_subplot(1, 2, 1)
        edges = np.linspace(-5, 5, 41)
        for k, name in enumerate(KIND_LABELS):
            sel = kinds == k
            if sel.any():
                ax.hist(np.clip(r[sel], -5, 5), bins=edges, density=True, histtype="step", lw=1.6,
                        label=f"{name} ({int(sel.sum())})")
        x = np.linspace(-5, 5, 200)
        ax.plot(x, np.exp(-0.5 * x * x) / np.sqrt(2 * np.pi), color="#000000", lw=1, ls="--", label="N(0, 1)")
        ax.set_xlabel("residual / stated sigma")
        ax.set_ylabel("density")
        ax.set_title("Weighted residuals after calibration")
        ax.legend()
        ax2 = fig.add_subplot(1, 2, 2)
        s = cal.ident.singular_values
        ax2.semilogy(np.arange(1, s.size + 1), s, "o-", color="#1f77b4", label="all candidate parameters")
        ax2.axhline(1.0 / cal.max_relative_se, color=BEFORE_COLOR, ls="--", label="identifiability bound")
        ax2.set_xlabel("index")
        ax2.set_ylabel("singular value")
        ax2.set_title("Singular values of the scaled Jacobian (nominal)")
        ax2.legend()
    return fig


def _stats_rows(name: str, b: PoseErrors, a: PoseErrors) -> list[list[str]]:
    rows = []
    sb, sa = b.stats(), a.stats()
    for key, unit in (("position_mm", "mm"), ("angle_mrad", "mrad"), ("tension_N", "N")):
        if sb[key] is None:
            continue
        rows.append([f"{name}: {key.split('_')[0]}", f"{sb[key]['max']:.4g} {unit}", f"{sb[key]['rms']:.4g} {unit}",
                     f"{sa[key]['max']:.4g} {unit}", f"{sa[key]['rms']:.4g} {unit}"])
    return rows


def build_report(cal: Calibration, outdir: str | Path, robot_name: str, data_name: str, data_sha256: str,
                 output_name: str, truth: np.ndarray | None = None) -> Path:
    """Write outdir/figures/*.png and outdir/report.html; returns the HTML path."""
    outdir = Path(outdir)
    figdir = outdir / "figures"
    try:
        figdir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"{figdir}: cannot create ({err.strerror})", file=str(figdir)) from err
    figs = []
    for name, build, caption in (
            ("calibration_errors", pose_errors_figure,
             "Position error of every pose with the nominal robot file and with the calibrated one "
             "(hatched: poses held out of the fit)."),
            ("calibration_parameters", lambda c: parameters_figure(c, truth),
             "Fitted parameters relative to the robot file, with one standard error (stated sigmas)."),
            ("calibration_residuals", residuals_figure,
             "Left: weighted residuals after the fit (N(0, 1) if the model and the sigmas are right). Right: "
             "singular values of the weighted Jacobian; below the bound the data cannot separate a combination.")):
        png = to_png(build(cal))
        try:
            (figdir / f"{name}.png").write_bytes(png)
        except OSError as err:
            raise InputError(f"{figdir / name}.png: cannot write ({err.strerror})", file=str(figdir)) from err
        figs.append(H.figure(png, caption, name))
    summary = H.key_values([
        ("Robot", robot_name), ("Measurements", f"{data_name} (sha256 {data_sha256[:12]}…)"),
        ("Poses", f"{cal.fit_rows.size} fitted, {cal.holdout_rows.size} held out; {cal.n_residuals} residuals"),
        ("Fitted set", f"{', '.join(cal.params.groups)}{' (per cable)' if cal.params.per_cable else ''}: "
                       f"{int(cal.free.sum())} of {len(cal.params)} parameters identified"),
        ("Sigmas", f"position {cal.sigmas.pos_m * 1e3:g} mm, orientation {cal.sigmas.rot_rad:g} rad, "
                   f"load cells {cal.sigmas.force_N:g} N"),
        ("Fit", f"chi²/dof {cal.chi2_reduced:.3g}, {cal.nfev} evaluations, {cal.wall_s:.2f} s; {cal.message}"),
        ("Output", output_name)])
    rows = _stats_rows("fit", cal.before, cal.after)
    if cal.holdout_before is not None:
        rows += _stats_rows("held out", cal.holdout_before, cal.holdout_after)
    stats = H.table(["poses", "nominal max", "nominal rms", "calibrated max", "calibrated rms"], rows)
    prow = []
    for p, val, nom, se, free in zip(cal.params.params, cal.value, cal.nominal, cal.se, cal.free):
        dev, unit = _unit_value(p, val - nom)
        prow.append([p.name, f"{nom:.9g} {p.unit}", f"{val:.9g} {p.unit}", f"{dev:+.4g} {unit}",
                     f"{_unit_value(p, se)[0]:.2g} {unit}" if free else "held"])
    ptable = H.table(["parameter", "nominal", "fitted", "change", "std. error"], prow)
    held = "".join(f"<li>{H.esc(n)}: {H.esc(why)}</li>" for n, why in cal.ident.held) or "<li>none</li>"
    combos = "".join(f"<li>singular value {sv:.3g}: {H.esc(describe_combination(c))}</li>"
                     for sv, c in cal.ident.combinations) or "<li>none</li>"
    sections = [("summary", "Summary", summary + stats + figs[0]),
                ("parameters", "Parameters", ptable + figs[1]),
                ("identifiability", "Identifiability",
                 H.note("Held at their nominal values (not fitted):") + f"<ul>{held}</ul>"
                 + H.note("Weak combinations (unit = the parameters' scales: 10 mm, 10 %):") + f"<ul>{combos}</ul>"
                 + figs[2])]
    text = H.page(f"Calibration of {robot_name}", f"cdpm calibrate on {data_name}", sections)
    target = outdir / "report.html"
    fd, tmp = tempfile.mkstemp(prefix=".report.", dir=str(outdir))
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, target)
    except OSError as err:
        raise InputError(f"{target}: cannot write ({err.strerror})", file=str(target)) from err
    finally:
        Path(tmp).unlink(missing_ok=True)
    return target
