"""`cdpm plan ROBOT PATH`"""
from __future__ import annotations

import time
from pathlib import Path

import click

from ..io.scene import COLOURINGS
from ..io.writers import table_formats
from ..registry import CABLE_MODELS, OBJECTIVES
from ..statics.solve import SMOOTH_TAU_S
from ..verdict import summary_lines


@click.command()
@click.argument("robot_file", metavar="ROBOT.yaml", type=click.Path(dir_okay=False))
@click.argument("path_file", metavar="PATH.yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default=None,
              help="Output folder [default: outputs/<trajectory name>].")
@click.option("--model", "cable_model", type=click.Choice(CABLE_MODELS.names()), default="exact",
              show_default=True,
              help="Cable model for the tensions and lengths.")
@click.option("--objective", type=click.Choice(OBJECTIVES.names()), default="smooth", show_default=True,
              help="Which feasible tension distribution to choose.")
@click.option("--quasi-static/--dynamic", "quasi_static", default=True, show_default=True,
              help="Drop (quasi-static, the paper's choice) or keep the platform's inertial terms.")
@click.option("--rate", "rate_hz", type=float, default=None, help="Sample rate, Hz [default: the file's].")
@click.option("--verify-every", type=int, default=None,
              help="Verify every N-th sample with the exact simulator [default: >= 200 samples, or all].")
@click.option("--smooth-tau", "smooth_tau_s", type=float, default=SMOOTH_TAU_S, show_default=True,
              help="Time constant (s) of the smooth objective's pull toward the min-norm tensions; "
                   "inf: the paper's Eq. 55 (nearest to the previous sample only).")
@click.option("--format", "table_format", type=click.Choice(table_formats()), default="csv", show_default=True,
              help="Format of the per-sample tables (plan.mcap and plan.json are always written).")
@click.option("--workspace", "workspace_dir", type=click.Path(file_okay=False), default=None, metavar="WS_OUT",
              help="A `cdpm workspace` folder of the same robot: warn when the path passes within one grid step "
                   "of its boundary.")
@click.option("--min-margin", "min_margin_N", type=float, default=None,
              help="Tension margin (N) below which the plan is MARGINAL [default: 1 % of each cable's range].")
@click.option("--min-frequency", "min_frequency_hz", type=float, default=None, metavar="HZ",
              help="Lowest natural frequency (Hz) below which the plan is MARGINAL [default: not checked].")
@click.option("--scene-colour", "scene_colour", type=click.Choice(COLOURINGS), default="cable", show_default=True,
              help="plan.mcap's 3D scene: each cable in its report colour, or coloured by its tension along it "
                   "(linear from the robot's lowest tension_min to its highest tension_max, shown in the scene's "
                   "legend; magenta below a cable's minimum, red above its maximum).")
@click.option("--force", is_flag=True, help="Replace an existing output folder.")
def plan(robot_file: str, path_file: str, outdir: str | None, cable_model: str, objective: str,
         quasi_static: bool, rate_hz: float | None, verify_every: int | None, smooth_tau_s: float,
         table_format: str, workspace_dir: str | None, min_margin_N: float | None, min_frequency_hz: float | None,
         scene_colour: str,
         force: bool) -> None:
    """Plan PATH.yaml on ROBOT.yaml: tensions, unstrained lengths and winch setpoints, verified.

    Writes platform.csv, cable_<name>.csv (or .parquet), plan.mcap and plan.json into the output folder,
    atomically.
    Exit status 2 for invalid input, 3 for an infeasible plan (no result is written).
    """
    from ..description import load_robot, load_trajectory
    from ..io.outdir import check_target
    from ..io.write import write_plan_outputs
    from ..plan import plan as run_plan
    from ..result import PlanOptions
    from .progress import Progress

    robot = load_robot(robot_file)
    spec = load_trajectory(path_file)
    target = Path(outdir) if outdir else Path("outputs") / spec.name
    check_target(target, force)
    options = PlanOptions(cable_model=cable_model, objective=objective, dynamic=not quasi_static,
                          rate_hz=rate_hz, verify_every=verify_every, smooth_tau_s=smooth_tau_s,
                          min_margin_N=min_margin_N, min_frequency_hz=min_frequency_hz)
    if workspace_dir is not None:
        from ..workspace.pathcheck import load_workspace_mask
        load_workspace_mask(workspace_dir, robot)           # a bad folder fails before planning
    bar = Progress()
    try:
        result = run_plan(robot, spec, options, progress=bar)
        check = None
        if workspace_dir is not None:
            from ..workspace.pathcheck import check_path
            check = check_path(robot, result.t_s, result.pose[:, :3], workspace_dir)
        bar("writing outputs", 0.0)
        t_write = time.perf_counter()
        summary = write_plan_outputs(result, target, force=force, table_format=table_format, progress=bar,
                                     scene_colour=scene_colour)
        write_s = time.perf_counter() - t_write
        if check is not None:
            summary = _add_to_summary(target, "workspace_check", check)
    finally:
        bar.close()
    click.echo(format_summary(summary, target, write_s))
    if check is not None:
        from ..workspace.pathcheck import warning_line
        line = warning_line(check)
        if line:
            click.echo(line, err=True)


def _add_to_summary(target: Path, key: str, value: dict) -> dict:
    """plan.json with one more entry, replaced atomically."""
    import json
    import os

    path = target / "plan.json"
    summary = json.loads(path.read_text())
    summary[key] = value
    tmp = path.with_name(f".plan.json.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)
    return summary


def _fixed(v: float, digits: int = 2) -> str:
    """v with ``digits`` decimals, never a negative zero (-0.001 shows as 0.00)."""
    text = f"{v:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _margin(m: dict, name: str) -> str:
    """'12.30 N (cable c3, t = 4.5 s)': the smallest margin to a limit, where it is."""
    if m.get(name) is None:
        return "-"
    at = f" (cable {m[name + '_cable']}, t = {m[name + '_t_s']:.6g} s)" if name + "_cable" in m else ""
    return f"{_fixed(m[name])} N{at}"


def format_summary(s: dict, target: Path, write_s: float | None = None) -> str:
    """A short table for the terminal."""
    e = s["positioning_error_mm"]
    err = "not verified" if e["max"] is None else \
        f"max {e['max']:.4g} mm, mean {e['mean']:.4g} mm, p95 {e['p95']:.4g} mm ({e['verified_samples']} samples)"
    lines = [f"plan {s['trajectory']} on {s['robot']}: {s['samples']} samples, {s['duration_s']:.2f} s, "
             f"model {s['model']}, objective {s['objective']}, {s['wrench']}",
             f"positioning error: {err}",
             f"{'cable':<8}{'Tanchor min N':>14}{'Tanchor max N':>14}"]
    for name, t in s["tension_N"].items():
        lines.append(f"{name:<8}{t['min']:>14.2f}{t['max']:>14.2f}")
    m = s["tension_margin_N"]
    lines.append(f"tension margin: {_margin(m, 'to_min')} to min, {_margin(m, 'to_max')} to max; "
                 f"planned in {s['wall_s']:.2f} s")
    lines += summary_lines(s)              # verdict, smallest margin (cable, time), reasons
    lines.append(f"wrote {target}" + ("" if write_s is None else f" in {write_s:.2f} s"))
    return "\n".join(lines)
