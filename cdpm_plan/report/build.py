"""Assemble the report of a plan folder: numbers, figures (OUTDIR/figures/*.png) and the HTML page."""
from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..verdict import FEASIBLE, MARGINAL, assess, fixed, frequency_reason
from . import analysis, figures, table2
from . import html as H
from .execution import ExecutionTrace, load_execution, tracking_stats
from .load import PlanRun, read_plan_folder
from .render import render_all

FIGURE_NAMES = ("path_3d", "top_view", "pose_velocity", "cable_quantities", "cable_sag", "positioning_error",
                "tension_margins", "execution_tensions", "execution_lengths", "execution_latency",
                "compare_errors", "compare_cables")


def _fmt(x: float | None, unit: str = "", digits: int = 4) -> str:
    if x is None or not np.isfinite(x):
        return "—"
    return f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def _label(run: PlanRun) -> str:
    o = run.plan.options
    return f"{run.folder.name} ({o.cable_model}, {o.objective})"


def _placeholder(name: str) -> str:
    return f"\x00figure:{name}\x00"


class _Figures:
    """Collects the figures of the page as (name, function, arguments, caption); `render()` draws them all (in
    parallel processes where that pays, see `render_all`) and puts each PNG, embedded, where its placeholder is;
    `commit()` writes them to OUTDIR/figures/ at once, replacing the folder, after everything else has succeeded."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.tasks: list[tuple[str, object, tuple]] = []
        self.captions: dict[str, str] = {}
        self.written: dict[str, bytes] = {}

    def add(self, name: str, fn, args: tuple, caption: str) -> str:
        """Queue figure `name` = fn(*args); returns its placeholder in the page."""
        self.tasks.append((name, fn, args))
        self.captions[name] = caption
        return _placeholder(name)

    def render(self, text: str, processes: int | None = None) -> str:
        """Draw every queued figure and return text with each placeholder replaced by its embedded figure."""
        self.written = dict(zip((t[0] for t in self.tasks), render_all(self.tasks, processes)))
        for name, png in self.written.items():
            text = text.replace(_placeholder(name), H.figure(png, self.captions[name], name))
        return text

    def commit(self) -> None:
        """Write the figures into a temporary folder beside OUTDIR/figures, then swap it in (an earlier report's
        figures that this one does not have go with the old folder)."""
        tmp = self.folder.with_name(f".{self.folder.name}.tmp-{os.getpid()}")
        old = self.folder.with_name(f".{self.folder.name}.old-{os.getpid()}")
        try:
            tmp.mkdir(parents=True, exist_ok=True)
            for name, png in self.written.items():
                (tmp / f"{name}.png").write_bytes(png)
            if self.folder.exists():
                os.rename(self.folder, old)
            os.rename(tmp, self.folder)
        except OSError as err:
            raise InputError(f"{self.folder}: cannot write the figures ({err.strerror})", file=str(self.folder)) \
                from err
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            shutil.rmtree(old, ignore_errors=True)


def _assessment(run: PlanRun, min_frequency_hz: float | None) -> tuple[str, list[dict]]:
    """The plan's verdict (FEASIBLE or MARGINAL) and its reasons: plan.json's, as the planner decided them
    (recomputed by cdpm_plan.verdict when plan.json has none); with the report's min_frequency_hz, the frequency
    reason is judged against that threshold instead of the plan's."""
    s = run.summary
    reasons = s.get("reasons")
    if s.get("verdict") in (FEASIBLE, MARGINAL) and isinstance(reasons, list) \
            and all(isinstance(r, dict) and isinstance(r.get("message"), str) for r in reasons):
        reasons = list(reasons)
    else:
        reasons = assess(run.plan)["reasons"]
    if min_frequency_hz is not None:
        reasons = [r for r in reasons if r.get("kind") != "frequency"]
        extra = frequency_reason(run.plan, min_frequency_hz)[1]
        reasons += [extra] if extra is not None else []
    return (MARGINAL if reasons else FEASIBLE), reasons


def _verdict_html(verdict: analysis.Verdict, word: str, reasons: list[dict]) -> str:
    """The badge and the reasons: NOT FEASIBLE (the tables fail the report's own checks), MARGINAL, FEASIBLE."""
    if not verdict.feasible:
        items = list(verdict.reasons)
        badge = '<span class="bad">NOT FEASIBLE</span>'
    else:
        items = [r["message"] for r in reasons]
        badge = f'<span class="{"warn" if word == MARGINAL else "ok"}">{H.esc(word)}</span>'
    lines = "".join(f"<li>{H.esc(m)}</li>" for m in items)
    return badge + (f" {len(items)} reason{'s' if len(items) != 1 else ''}:<ul>{lines}</ul>" if items else "")


def _summary_rows(run: PlanRun, stats: dict, worst: analysis.Worst | None, verdict: analysis.Verdict,
                  assessment: tuple[str, list[dict]] | None = None) -> list:
    plan, s = run.plan, run.summary
    robot, traj = plan.robot, plan.trajectory
    rate = s.get("rate_hz")
    inputs = {Path(f.path).name: f.sha256[:12] for f in plan.inputs}
    files = ", ".join(f"{k} (sha256 {v}…)" for k, v in inputs.items()) or "—"
    word, reasons = assessment or (_assessment(run, None) if verdict.feasible else ("NOT FEASIBLE", []))
    badge = _verdict_html(verdict, word, reasons)
    worst_txt = ("—" if worst is None else
                 f"{worst.value:.4g} N to {worst.limit}, cable {worst.cable}, t = {worst.t_s:.3f} s")
    err = ("not verified" if stats["max"] is None else
           f"{ROUND_OFF_TEXT} at every verified sample ({stats['verified_samples']}; largest {stats['max']:.2g} mm)"
           if stats["max"] < table2.ROUND_OFF_MM else
           f"max {stats['max']:.4g} mm, mean {stats['mean']:.4g} mm, p95 {stats['p95']:.4g} mm "
           f"({stats['verified_samples']} verified samples)")
    rows = [("Verdict", badge),
            ("Robot", H.esc(f"{robot.name}: {robot.n_cables} cables, {robot.platform.type} platform "
                            f"{robot.platform.mass_kg:g} kg")),
            ("Path", H.esc(f"{traj.name}: {traj.generator}, {len(traj.waypoints)} waypoints")),
            ("Cable model", H.esc(plan.options.cable_model)),
            ("Tension objective", H.esc(f"{plan.options.objective}, "
                                        f"{'dynamic' if plan.options.dynamic else 'quasi-static'} wrench")),
            ("Samples", H.esc(f"{plan.n_samples} at {_fmt(rate, 'Hz')}")),
            ("Duration", H.esc(f"{plan.duration_s:.3f} s")),
            ("Worst positioning error", H.esc(err)),
            ("Worst tension margin", H.esc(worst_txt)),
            ("Inputs", H.esc(files)),
            ("Planned by", H.esc(", ".join(f"{k} {v}" for k, v in plan.versions.items()) or "—")
             + H.esc(f"; {plan.wall_s:.2f} s wall")),
            ("Folder", H.esc(str(run.folder)))]
    return rows


def _pose_table_title(plan) -> str:
    """'Static poses of <trajectory>', and '(the paper's Table 2)' only for the bundled Table 2 path."""
    name = plan.trajectory.name
    return "Static poses (the paper's Table 2)" if name == "paper-static-poses" else f"Static poses of {name}"


def _cable_table(run: PlanRun, margins: analysis.Margins) -> str:
    plan = run.plan
    rows = []
    for i, c in enumerate(plan.robot.cables):
        d = plan.adjusting_m[:, i] * 1e3
        rows.append([H.swatch(figures.cable_color(i)) + H.esc(c.name),
                     f"{plan.length_m[:, i].min():.4f} – {plan.length_m[:, i].max():.4f}",
                     f"{d.min():.3f} – {d.max():.3f}",
                     f"{plan.tension_anchor_N[:, i].min():.2f} – {plan.tension_anchor_N[:, i].max():.2f}",
                     f"{plan.tension_platform_N[:, i].min():.2f} – {plan.tension_platform_N[:, i].max():.2f}",
                     f"{c.tension_min_N:g} – {c.tension_max_N:g}",
                     f"{margins.to_min_N[:, i].min():.3f}", f"{margins.to_max_N[:, i].min():.3f}"])
    return H.table(["cable", "L (m)", "d = L − D (mm)", "T anchor (N)", "T platform (N)", "limits (N)",
                    "least margin to min (N)", "least margin to max (N)"], rows, raw=True)


ROUND_OFF_TEXT = "below 1e-6 mm (round-off)"


def _mm(v: float) -> str:
    """A signed distance in mm at 0.01 mm (never -0.00)."""
    return "—" if not np.isfinite(v) else fixed(float(v))


def _norm_mm(v: float) -> str:
    """An error magnitude in mm at 0.01 mm, or the round-off wording below table2.ROUND_OFF_MM."""
    if not np.isfinite(v):
        return "—"
    return ROUND_OFF_TEXT if v < table2.ROUND_OFF_MM else fixed(float(v))


def _xyz(v: np.ndarray, digits: int = 4) -> str:
    return "—" if not np.all(np.isfinite(v)) else "(" + ", ".join(fixed(float(x), digits) for x in v) + ")"


def _pose_table(rows: list[analysis.PoseRow], labels: list[str], has_sim: bool) -> str:
    body = []
    for r in rows:
        d = r.delta_mm
        body.append([labels[r.index - 1], f"{r.t_s:.2f}", _xyz(r.desired_m, 2), _xyz(r.simulated_m),
                     *(_mm(x) for x in d), _norm_mm(r.err_mm), _norm_mm(r.max_err_mm)])
    out = H.table(["waypoint", "t (s)", "desired position (m)", "simulated position (m)", "Δx (mm)", "Δy (mm)",
                   "Δz (mm)", "|Δ| (mm)", "max |Δ| in dwell (mm)"], body)
    if not has_sim:
        out += H.note("This plan's tables carry the error magnitude only: simulated positions appear when "
                      "platform.csv has the columns xs_m, ys_m, zs_m.")
    return out


def _stat_mm(v: np.ndarray) -> str:
    """'max X mm, mean Y mm' of error magnitudes (mm), or the round-off wording."""
    if not np.isfinite(v).any():
        return "—"
    hi, mean = float(np.nanmax(v)), float(np.nanmean(v))
    return ROUND_OFF_TEXT if hi < table2.ROUND_OFF_MM else f"max {fixed(hi)} mm, mean {fixed(mean)} mm"


def _table2_section(run: PlanRun, rows: list[analysis.PoseRow], labels: list[str]) -> str | None:
    """The paper's Table 2 beside the plan: simulated positions of the exact and the paper model and the paper's
    measured ones, with Δx/Δy/Δz and |Δ| (mm); None unless the path's static poses are the paper's ten points."""
    plan = run.plan
    ref = table2.reference()
    found = [r for r in rows if r.sample >= 0]
    idx = table2.match(np.array([r.desired_m for r in found]).reshape(-1, 3), ref)
    if idx is None:
        return None
    picked = [found[i] for i in idx]
    samples = np.array([r.sample for r in picked])
    own = plan.options.cable_model
    sims = {}
    for model in ("exact", "paper"):
        if model == own and plan.sim_pose is not None:
            sims[model] = np.asarray(plan.sim_pose[samples], dtype=float)
        else:
            sims[model] = table2.predict(plan, samples, model)
    desired = np.array([r.desired_m for r in picked])
    deltas = {m: (p[:, :3] - desired) * 1e3 for m, p in sims.items()}
    deltas["measured"] = ref.delta_mm
    # |Δ|: the plan's own err_mm (9 significant digits; its stored poses are rounded to 1e-9 m = 1e-6 mm), the
    # other model's unrounded prediction, the paper's printed error
    norms = {m: np.linalg.norm(d, axis=1) for m, d in deltas.items()}
    if own in sims and plan.sim_pose is not None:
        norms[own] = np.array([r.err_mm for r in picked])
    norms["measured"] = ref.error_mm
    pos_rows, err_rows = [], []
    for k, r in enumerate(picked):
        pos_rows.append([ref.points[k], _xyz(desired[k], 2), _xyz(sims["exact"][k, :3]),
                         _xyz(sims["paper"][k, :3]), _xyz(ref.actual_m[k], 3)])
        cells = [ref.points[k]]
        for m in ("exact", "paper", "measured"):
            d = deltas[m][k]
            cells += [*(_mm(x) for x in d), _norm_mm(float(norms[m][k]))]
        err_rows.append(cells)
    names = ("exact model", "paper model", "measured (paper)")
    body = H.note(f"The {len(picked)} test positions of Luan & Thinh 2020, Table 2, at the measurement sample of "
                  "each dwell (the verified sample nearest its middle). Simulated: the exact forward-statics "
                  "simulator's equilibrium with each model's unstrained lengths for the desired pose: this "
                  f"plan's for its own model ({own}); the other model solved at the same poses at rest (tensions "
                  "by the plan's objective; min-norm for the smooth tracker, which settles to it in a dwell). For "
                  "the paper model that is the paper's own prediction error; the measured column is the "
                  f"prototype's (cdpm_plan/data/{table2.DATA_FILE}).")
    body += "<h3>Positions (m)</h3>" + H.table(["point", "desired", f"simulated, {names[0]}",
                                                 f"simulated, {names[1]}", "measured (paper)"], pos_rows)
    head = ["point"] + [f"{h} {n}" for n in names for h in ("Δx", "Δy", "Δz", "|Δ|")]
    body += "<h3>Errors: position minus desired (mm)</h3>" + H.table(head, err_rows)
    summary = [(n, H.esc(_stat_mm(norms[m]))) for n, m in zip(names, ("exact", "paper", "measured"))]
    body += H.key_values(summary, raw_values=True)
    body += _per_pose_cables(plan, picked, [ref.points[k] for k in range(len(picked))])
    return body


def _per_pose_cables(plan, rows: list[analysis.PoseRow], names: list[str]) -> str:
    """Per pose and cable: tension at the anchor (what a load cell on the winch reads, the paper's Fig. 25) and
    the unstrained length with its change from the start (Fig. 26), at the measurement sample."""
    samples = np.array([r.sample for r in rows])
    cables = plan.robot.cable_names
    head = ["point"] + [H.swatch(figures.cable_color(i)) + H.esc(c) for i, c in enumerate(cables)]
    t_rows = [[H.esc(n)] + [f"{plan.tension_anchor_N[j, i]:.2f}" for i in range(len(cables))]
              for n, j in zip(names, samples)]
    l_rows = [[H.esc(n)] + [f"{plan.length_m[j, i]:.4f} ({fixed(1e3 * (plan.length_m[j, i] - plan.length_m[0, i]), 1)})"
                            for i in range(len(cables))] for n, j in zip(names, samples)]
    return ("<h3>Tension at the anchor per pose (N; the paper's Fig. 25)</h3>" + _raw_head_table(head, t_rows)
            + "<h3>Unstrained length per pose, m (change from the start, mm; the paper's Fig. 26)</h3>"
            + _raw_head_table(head, l_rows))


def _raw_head_table(head: list[str], rows: list[list[str]]) -> str:
    """A table whose header cells hold markup built here (cable swatches)."""
    th = "".join(f'<th class="k">{h}</th>' if j == 0 else f"<th>{h}</th>" for j, h in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td class="k">{c}</td>' if j == 0 else f"<td>{c}</td>"
                                    for j, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def _plan_numbers(run: PlanRun, min_frequency_hz: float | None = None) -> dict:
    """Error statistics, margins, the worst margin, the report's own checks (verdict) and the plan's verdict word
    with its reasons (assessment)."""
    plan = run.plan
    margins = analysis.tension_margins(plan)
    worst = analysis.worst_margin(plan, margins)
    verdict = analysis.verdict(plan, run.summary, worst)
    assessment = _assessment(run, min_frequency_hz) if verdict.feasible else ("NOT FEASIBLE", [])
    return {"stats": plan.error_stats_mm(), "margins": margins, "worst": worst, "verdict": verdict,
            "assessment": assessment}


def _plan_sections(run: PlanRun, info: dict, figs: _Figures) -> list:
    plan = run.plan
    stats, margins, worst, verdict = info["stats"], info["margins"], info["worst"], info["verdict"]
    sections = [("summary", "Summary", H.key_values(_summary_rows(run, stats, worst, verdict, info["assessment"]),
                                                    raw_values=True))]

    samples = figures.snapshot_samples(plan)
    body = figs.add("path_3d", figures.path_3d, (plan, samples),
                    "Path of the platform in the frame, with the platform box and every cable at a few instants "
                    "(the first instant drawn solid). Dots: the anchors.")
    body += figs.add("top_view", figures.top_view, (plan, samples), "The same seen from above (x–y plane).")
    if plan.n_samples:
        # mid-span sag of a shallow cable ~ w D^2 / (8 Tx): draw the sample where it is largest
        with np.errstate(divide="ignore", invalid="ignore"):
            sag = plan.robot.weight_per_length_Npm * plan.chord_m**2 / (8.0 * plan.tx_N)
        k = int(np.argmax(np.nanmax(np.where(np.isfinite(sag), sag, -np.inf), axis=1)))
        body += figs.add("cable_sag", figures.cable_sag, (plan, k),
                         "Each cable's distance below its straight chord, at the sample where the largest sag "
                         "(about w·D²/(8·Tx)) is expected.")
    sections.append(("path", "Path", body))
    sections.append(("motion", "Platform motion", figs.add(
        "pose_velocity", figures.pose_velocity, (plan,),
        "Position, orientation and their rates against time (the paper's Fig. 18–19).")))
    body = figs.add("cable_quantities", figures.cable_quantities, (plan,),
                    "Per cable: unstrained length L, adjusting length d = L − D, the cable's pull on the platform "
                    "(Tx toward the anchor, Tz up) and the tension magnitudes at both ends with the tension limits "
                    "(the paper's Fig. 20–21).")
    body += _cable_table(run, margins)
    sections.append(("cables", "Cables", body))

    err_rows = [("verified samples", str(stats["verified_samples"])), ("max", _fmt(stats["max"], "mm")),
                ("mean", _fmt(stats["mean"], "mm")), ("95th percentile", _fmt(stats["p95"], "mm"))]
    body = figs.add("positioning_error", figures.positioning_error, (plan, stats if stats["max"] is not None else {}),
                    "Positioning error: distance between the pose the truth simulator reaches with the planned "
                    "cable lengths and the desired pose (the paper's Fig. 22).")
    body += H.key_values([(k, H.esc(v)) for k, v in err_rows], raw_values=True)
    if analysis.is_static_pose_plan(plan):
        rows = analysis.static_pose_table(plan)
        if rows is None:
            body += H.note("Static-pose table left out: the plan's waypoint times do not match the trajectory's "
                           f"{len(plan.trajectory.waypoints)} waypoints.")
        else:
            labels = analysis.waypoint_labels(plan)
            body += f"<h3>{H.esc(_pose_table_title(plan))}</h3>" + _pose_table(rows, labels,
                                                                                plan.sim_pose is not None)
            t2 = _table2_section(run, rows, labels)
            if t2 is not None:
                sections.append(("error", "Positioning error", body))
                sections.append(("table2", "The paper's Table 2: exact model, paper model, measured", t2))
                body = None
    if body is not None:
        sections.append(("error", "Positioning error", body))

    body = figs.add("tension_margins", figures.tension_margins, (plan, margins),
                    "Distance of each cable's tension to its limits; the limits hold at both ends of the cable "
                    "(min(Tplat, Tanchor) − tension_min and tension_max − max(Tplat, Tanchor)).")
    sections.append(("margins", "Tension margins", body))
    return sections


def _frequency_threshold(run: PlanRun, min_frequency_hz: float | None) -> float | None:
    """The f1 threshold the report judges by: the report's own (`cdpm report --min-frequency`), else the plan's
    (plan.json's verdict_details.frequency.threshold_hz, from `cdpm plan --min-frequency`)."""
    if min_frequency_hz is not None:
        return min_frequency_hz
    details = run.summary.get("verdict_details")
    freq = details.get("frequency") if isinstance(details, dict) else None
    hz = freq.get("threshold_hz") if isinstance(freq, dict) else None
    ok = isinstance(hz, (int, float)) and not isinstance(hz, bool) and np.isfinite(hz) and hz > 0
    return float(hz) if ok else None


def _stiffness_section(run: PlanRun, figs: _Figures, min_frequency_hz: float | None) -> str | None:
    """Stiffness and lowest natural frequency along the path; None when the plan has none."""
    plan = run.plan
    st = plan.stiffness_stats()
    if st is None:
        return None
    f1, km = st["f1_hz"], st["kmin_Npm"]
    body = ""
    if min_frequency_hz is not None:
        low = np.isfinite(plan.f1_hz) & (plan.f1_hz < min_frequency_hz)
        if low.any():
            body += (f'<p><span class="bad">f1 below {min_frequency_hz:g} Hz</span> at {int(low.sum())} verified '
                     f'samples, lowest {f1["min"]:.4g} Hz at t = {f1["t_s"]:.4g} s</p>')
        else:
            body += f'<p><span class="ok">f1 above {min_frequency_hz:g} Hz</span> at every verified sample</p>'
    body += figs.add("stiffness", figures.stiffness, (plan, min_frequency_hz),
                     "Lowest natural frequency f1 of the platform and smallest eigenvalue kmin of the translational "
                     "stiffness, at the verified equilibria (energy Hessian with the lengths fixed, with the "
                     "platform's mass and inertia). The cables' own mass and vibration are not modelled.")
    body += H.key_values([("lowest f1", f"{f1['min']:.4g} Hz at t = {f1['t_s']:.4g} s"),
                          ("smallest kmin", f"{km['min']:.4g} N/m at t = {km['t_s']:.4g} s")])
    return body


def _execution_section(trace: ExecutionTrace, figs: _Figures) -> str:
    st = tracking_stats(trace)
    body = figs.add("execution_tensions", figures.execution_tensions, (trace,),
                    "Load cells' reading minus the planned anchor tension, per cable (the paper's Fig. 25 as a "
                    "tracking error); only what was recorded while every PLC executed the plan.")
    body += figs.add("execution_lengths", figures.execution_lengths, (trace,),
                     "Encoders' unstrained length minus the planned one, per cable (the paper's Fig. 26 as a "
                     "tracking error); only what was recorded while every PLC executed the plan.")
    rows = [[H.swatch(figures.cable_color(i)) + H.esc(c), f"{st['length_mm'][c]:.3f}", f"{st['tension_N'][c]:.3f}"]
            for i, c in enumerate(trace.cable_names)]
    body += H.table(["cable", "max |measured − planned| length (mm)", "max |measured − planned| tension (N)"],
                    rows, raw=True)
    run = _run_figures(trace.summary)
    if st["latency_ms"] is not None:
        body += figs.add("execution_latency", figures.execution_latency, (trace,),
                         "Streaming latency per cycle, over the cycles with every PLC executing (the slowest "
                         "PLC's write of the cycle).")
        lat = st["latency_ms"]
        rows = [("latency p50 / p99 / max, plotted cycles", H.esc(f"{lat['p50']:.3g} / {lat['p99']:.3g} / "
                                                                   f"{lat['max']:.3g} ms"))]
        if run is not None and run["latency"] is not None:
            rows.insert(0, ("latency p50 / p99 / max, the whole run (as `cdpm execute` printed)",
                            H.esc(run["latency"])))
        body += H.key_values(rows, raw_values=True)
    extra = [("outcome", H.esc(f"{trace.outcome or 'unknown (log cut short)'}"
                               + (f": {trace.message}" if trace.message else "")))]
    if run is not None and run["cycles"] is not None:
        extra.append(("PC cycles (as `cdpm execute` printed)", H.esc(str(run["cycles"]))))
    extra.append(("cycles plotted", H.esc(f"{trace.t_s.shape[0]} (every PLC executing the plan; the cycles "
                                          "before the first PLC started and after the last one finished are not)")))
    if trace.underruns is not None:
        extra.append(("buffer underruns", H.esc(str(trace.underruns))))
    extra.append(("events", "<br>".join(H.esc(e) for e in trace.events) or "none"))
    body += H.key_values(extra, raw_values=True)
    return body


def _run_figures(summary: dict | None) -> dict | None:
    """The execution's own figures from the log's /rig/summary, the numbers `cdpm execute` printed (one
    definition: the streamer's): PC cycles, and latency p50/p99/max over every PLC write of the run (ms)."""
    if not isinstance(summary, dict):
        return None
    cycles = summary.get("cycles")
    lat = [summary.get(k) for k in ("latency_p50_s", "latency_p99_s", "latency_max_s")]
    ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in lat)
    return {"cycles": cycles if isinstance(cycles, int) and not isinstance(cycles, bool) else None,
            "latency": " / ".join(f"{1e3 * v:.2f}" for v in lat) + " ms" if ok else None}


def _failed_execution(trace) -> str:
    """The top of the report of an execution that faulted, was aborted or was cut short: how it ended (the
    one-line fault names the PLC, the cause and the sample), and the last plan time every PLC reported."""
    last = (f"{np.nanmax(trace.t_s[-1]):.3f} s" if trace.t_s.size and np.isfinite(trace.t_s[-1]).any()
            else "none (no cycle with every PLC executing)")
    rows = [("outcome", f'<span class="bad">{H.esc((trace.outcome or "unknown: log cut short").upper())}</span>'),
            ("fault", H.esc(trace.message or "-")),
            ("last plan time recorded with every PLC executing", H.esc(last))]
    return H.key_values(rows, raw_values=True) + H.note("The plots and tables below hold what was recorded up "
                                                        "to the end of the run.")


def _compare_section(a: PlanRun, b: PlanRun, info_a: dict, info_b: dict, figs: _Figures, comp=None) -> str:
    from .compare import cable_differences

    la, lb = _label(a), _label(b)

    def row(name: str, fa, fb) -> list[str]:
        return [name, fa, fb]

    def summary(run: PlanRun, info: dict) -> dict:
        s, w = info["stats"], info["worst"]
        return {"robot": run.plan.robot.name, "path": run.plan.trajectory.name, "model": run.plan.options.cable_model,
                "objective": run.plan.options.objective, "samples": str(run.plan.n_samples),
                "duration": f"{run.plan.duration_s:.3f} s", "max error": _fmt(s["max"], "mm"),
                "mean error": _fmt(s["mean"], "mm"), "p95 error": _fmt(s["p95"], "mm"),
                "worst margin": "—" if w is None else f"{w.value:.4g} N ({w.cable}, {w.limit})",
                "verdict": info["assessment"][0]}

    sa, sb = summary(a, info_a), summary(b, info_b)
    body = ""
    if comp is not None and not comp.ok:
        body += _not_comparable_banner(comp)
    elif comp is not None:
        body += H.note(f"Comparable: {comp.how}.")
    body += H.table(["", f"A: {la}", f"B: {lb}"], [row(k, sa[k], sb[k]) for k in sa])
    body += figs.add("compare_errors", figures.compare_errors, (a.plan, b.plan, (f"A: {la}", f"B: {lb}")),
                     "Positioning errors of both plans.")
    if a.plan.robot.cable_names != b.plan.robot.cable_names:
        return body + H.note("The two plans have different cables: lengths and tensions are not compared.")
    if analysis.common_time(a.plan.t_s, b.plan.t_s) is None:
        return body + H.note("The two plans do not overlap in time: lengths and tensions are not compared.")
    body += figs.add("compare_cables", figures.compare_cables, (a.plan, b.plan, (la, lb)),
                     "Unstrained lengths and anchor tensions of A (solid) and B (dashed), and their differences "
                     "B − A at the samples of the coarser plan.")
    diffs = cable_differences(a.plan, b.plan)
    body += H.table(["cable", "max |ΔL| (mm)", "at t (s)", "max |ΔT| at the anchor (N)", "at t (s)"],
                    [[d.cable, f"{d.max_dL_mm:.4f}", f"{d.t_dL_s:.3f}", f"{d.max_dT_N:.4f}", f"{d.t_dT_s:.3f}"]
                     for d in diffs])
    body += H.note("Largest differences B − A per cable, at the samples of the coarser plan (the finer one "
                   "interpolated linearly).")
    return body


def _not_comparable_banner(comp) -> str:
    return (f'<p><span class="bad">NOT COMPARABLE</span> drawn anyway (force): {H.esc("; ".join(comp.problems))}. '
            "Differences below mix different robots or paths and mean nothing physical; B's tension limits are "
            "not drawn.</p>")


def build_report(outdir: str | Path, compare: str | Path | None = None, output: str | Path | None = None,
                 min_frequency_hz: float | None = None, processes: int | None = None,
                 force_compare: bool = False) -> Path:
    """Write OUTDIR/figures/*.png and the self-contained HTML report (OUTDIR/report.html, or `output`).

    compare: another plan folder shown side by side. When OUTDIR holds an execution log (the newest execute*.mcap
    of a run that moved), the execution is reported too. min_frequency_hz: flag the plan when its lowest natural
    frequency falls below it. processes: worker processes drawing the figures (None: one per CPU, up to 4; 1: all
    in this process). Returns the path of the HTML file. InputError when a folder holds no readable plan;
    NotComparableError (report/compare.py) when the two plans are not comparable, unless force_compare (then the
    page says so in a banner at its top).
    """
    outdir = Path(outdir)
    if (outdir / "workspace.json").is_file() and not (outdir / "plan.mcap").is_file():
        from ..workspace.report import build_workspace_report
        return build_workspace_report(outdir, output)
    # read and check everything first, then draw (in memory), then write: a failure leaves nothing behind
    run = read_plan_folder(outdir)
    other = read_plan_folder(compare) if compare is not None else None
    comp = None
    if other is not None:
        from .compare import require_comparable

        comp = require_comparable(run.plan, other.plan, str(outdir), str(compare), force_compare)
    from ..rig.logname import latest_log

    log_path = latest_log(outdir)              # the newest execute*.mcap of a run that moved the rig
    trace = load_execution(log_path, run.plan) if log_path is not None else None
    figs = _Figures(outdir / "figures")
    info = _plan_numbers(run, min_frequency_hz)
    sections = _plan_sections(run, info, figs)
    stiff = _stiffness_section(run, figs, _frequency_threshold(run, min_frequency_hz))
    if stiff is not None:
        sections.append(("stiffness", "Stiffness and natural frequency", stiff))
    if trace is not None:
        sections.append(("execution", "Execution", _execution_section(trace, figs)))
        if trace.outcome != "done":             # a failed or aborted execution says so first
            sections.insert(0, ("execution-outcome", "Execution did not complete", _failed_execution(trace)))
    if other is not None:
        sections.append(("compare", "Comparison", _compare_section(run, other, info, _plan_numbers(other), figs,
                                                                   comp)))
        if not comp.ok:
            sections.insert(0, ("not-comparable", "Compared with a plan that is not comparable",
                                _not_comparable_banner(comp)))

    plan = run.plan
    title = f"cdpm plan: {plan.trajectory.name} on {plan.robot.name}"
    subtitle = (f"model {plan.options.cable_model}, objective {plan.options.objective}; "
                f"{info['assessment'][0]}")
    if trace is not None and trace.outcome != "done":
        subtitle += f"; EXECUTION {(trace.outcome or 'cut short').upper()}"
    header = f'<div class="verdict">Verdict: {_verdict_html(info["verdict"], *info["assessment"])}</div>'
    text = figs.render(H.page(title, subtitle, sections, header), processes)
    target = Path(output) if output is not None else outdir / "report.html"
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    figs.commit()
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as err:
        raise InputError(f"{target}: cannot write the report ({err.strerror})") from err
    finally:
        with contextlib.suppress(OSError):   # e.g. the folder does not exist: nothing to remove
            tmp.unlink(missing_ok=True)
    return target
