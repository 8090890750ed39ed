"""`cdpm workspace ROBOT.yaml`"""
from __future__ import annotations

from pathlib import Path

import click


def _numbers(text: str, n: int, what: str, key: str) -> tuple[float, ...]:
    from ..errors import InputError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise InputError(f"--{key} {text!r}: expected {n} comma-separated numbers {what}", key=key)
    return values


@click.command()
@click.argument("robot_file", metavar="ROBOT.yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--outdir", type=click.Path(file_okay=False), default=None,
              help="Output folder [default: outputs/workspace_<robot name>].")
@click.option("--step", "step_m", type=float, default=None,
              help="Grid spacing, m [default: about 10^5 points over the region].")
@click.option("--region", default=None, metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX",
              help="Box of platform positions, m [default: the robot's frame].")
@click.option("--orientation", "orientations", multiple=True, metavar="ALPHA,BETA,GAMMA",
              help="Platform orientation, rad (repeatable: a point counts only if every one holds) [default 0,0,0].")
@click.option("--model", "cable_model", default="exact", show_default=True,
              help="Cable model for the tensions (see `cdpm cable --help` for the models).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler to send the blocks to, e.g. tcp://host:8786 [default: a local cluster].")
@click.option("--workers", type=int, default=None,
              help="Local worker processes [default: every core; 1: in this process, without Dask].")
@click.option("--block-points", type=int, default=None, hidden=True,
              help="Grid points per block (the unit of work of a worker).")
@click.option("--force", is_flag=True, help="Replace an existing output folder.")
def workspace(robot_file: str, outdir: str | None, step_m: float | None, region: str | None,
              orientations: tuple[str, ...], cable_model: str, scheduler: str | None, workers: int | None,
              block_points: int | None, force: bool) -> None:
    """Where ROBOT.yaml can hold its platform under its weight: feasibility, tension margin, stability, stiffness
    and lowest natural frequency on a grid, with the exact sag-aware cables.

    Writes workspace.csv, workspace.vti (ParaView), workspace.json and figures/ into the output folder,
    atomically. Exit status 2 for invalid input.
    """
    from ..description import load_robot
    from ..workspace.run import WorkspaceOptions, run_workspace
    from .progress import Progress

    robot = load_robot(robot_file)
    box = _numbers(region, 6, "xmin,xmax,ymin,ymax,zmin,zmax (m)", "region") if region is not None else None
    orient = tuple(_numbers(o, 3, "alpha,beta,gamma (rad)", "orientation") for o in orientations) \
        or ((0.0, 0.0, 0.0),)
    target = Path(outdir) if outdir else Path("outputs") / f"workspace_{robot.name}"
    options = WorkspaceOptions(model=cable_model, step_m=step_m, region=box, orientations=orient,
                               scheduler=scheduler, workers=workers,
                               **({"block_points": block_points} if block_points is not None else {}))
    bar = Progress()
    try:
        s = run_workspace(robot, options, target, force=force, progress=bar)
    finally:
        bar.close()
    c, g = s["counts"], s["grid"]
    f1 = s["f1_hz_min"]["value"]
    click.echo(f"workspace of {s['robot']}: {c['points']:,} points (step {g['step_m']:.4g} m, "
               f"{' x '.join(str(v) for v in g['shape'])}), {c['feasible_stable']:,} feasible and stable, "
               f"volume {s['feasible_volume_m3']:.4g} m^3")
    if s["margin_N_max"]["value"] is not None:
        click.echo(f"largest tension margin {s['margin_N_max']['value']:.4g} N at "
                   f"{', '.join(f'{v:.3g}' for v in s['margin_N_max']['at_m'])} m; lowest f1 {f1:.4g} Hz "
                   f"(cables' own mass and vibration not modelled)")
    click.echo(f"computed in {s['wall_s']:.1f} s; wrote {target}")
