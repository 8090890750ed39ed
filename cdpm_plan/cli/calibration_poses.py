"""`cdpm calibration-poses ROBOT.yaml -n 30 -o POSES.yaml`: D-optimal static poses to measure (calibrate/design.py)."""
from __future__ import annotations

import click

from .calibrate import SIGMA_FORCE_N, SIGMA_POS_M, SIGMA_ROT_RAD


@click.command("calibration-poses")
@click.argument("robot_file", metavar="ROBOT.yaml", type=click.Path(dir_okay=False))
@click.option("-n", "--poses", "n_poses", type=click.IntRange(min=1), default=30, show_default=True,
              help="Poses to choose.")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), metavar="POSES.yaml",
              help="A trajectory file visiting the chosen poses with a dwell at each (for cdpm plan).")
@click.option("--candidates", type=click.IntRange(min=1), default=600, show_default=True,
              help="Random candidate poses to choose from.")
@click.option("--seed", type=int, default=11, show_default=True, help="Seed of the candidates' draw.")
@click.option("--margin", "margin_m", type=float, default=0.3, show_default=True,
              help="Candidates inside the frame shrunk by this much, m.")
@click.option("--max-angle", "angle_rad", type=float, default=0.1, show_default=True,
              help="Candidates' angles up to this, rad.")
@click.option("--tension-margin", "tension_margin_N", type=float, default=40.0, show_default=True,
              help="Candidates where the plan holds every cable this far above tension_min, N.")
@click.option("--dwell", "dwell_s", type=float, default=3.0, show_default=True, help="Dwell at each pose, s.")
@click.option("--orientation", is_flag=True, help="The orientation will be measured too (a 6-DOF probe).")
@click.option("--no-load-cells", is_flag=True, help="No load cells will be read.")
@click.option("--force", is_flag=True, help="Replace an existing POSES.yaml.")
def calibration_poses(robot_file: str, n_poses: int, output: str, candidates: int, seed: int, margin_m: float,
                      angle_rad: float, tension_margin_N: float, dwell_s: float, orientation: bool,
                      no_load_cells: bool, force: bool) -> None:
    """Choose the static poses that determine a rig's anchors, offsets, density and EA best (D-optimal among
    random candidates, at the file's values) and write them as a trajectory with dwells, in a short order.

    Plan it (--objective centroid keeps the lengths constant in the dwells), run it with cdpm execute while a
    tracker records, then cdpm calibrate ROBOT.yaml --log execute.mcap --tracker TRACKER.csv. Exit status 2 for
    invalid input, 3 if too few feasible candidates are found.
    """
    import math
    import os
    from pathlib import Path

    import numpy as np

    from ..calibrate.design import candidate_poses, d_optimal, pose_jacobians, tour, trajectory_text
    from ..calibrate.identify import standard_errors
    from ..calibrate.parameters import GROUPS, ParameterSet
    from ..calibrate.residuals import Sigmas
    from ..description import load_robot
    from ..errors import InputError

    for name, v, lo in (("margin", margin_m, 0.0), ("max-angle", angle_rad, 0.0), ("tension-margin",
                                                                                  tension_margin_N, 0.0)):
        if not (math.isfinite(v) and v >= lo):
            raise InputError(f"--{name} {v}: must be a finite number >= {lo:g}")
    if not (math.isfinite(dwell_s) and dwell_s > 0):
        raise InputError(f"--dwell {dwell_s}: must be a positive number of seconds")
    if n_poses > candidates:
        raise InputError(f"-n {n_poses}: more poses than --candidates {candidates}")
    out = Path(output)
    if out.exists() and not force:
        raise InputError(f"{output}: exists (use --force to replace it)", file=output)
    robot = load_robot(robot_file)
    cand = candidate_poses(robot, candidates, seed=seed, margin_m=margin_m, angle_rad=angle_rad,
                           tension_margin_N=tension_margin_N)
    sig = Sigmas(SIGMA_POS_M, SIGMA_ROT_RAD, SIGMA_FORCE_N)
    jac = pose_jacobians(robot, cand, sigmas=sig, orientation=orientation, load_cells=not no_load_cells)
    chosen = d_optimal(jac, n_poses)
    params = ParameterSet(robot, GROUPS)
    scale = np.array([p.scale for p in params.params])
    k = jac.shape[-1]
    se = standard_errors(jac[chosen].reshape(-1, k)) * scale
    se_rand = standard_errors(jac[:n_poses].reshape(-1, k)) * scale
    groups = np.array([p.group for p in params.params])

    def figures(e: np.ndarray) -> str:
        parts = []
        for g, unit, f in (("anchors", "mm", 1e3), ("offsets", "mm", 1e3), ("density", "%", None),
                           ("modulus", "%", None)):
            sel = groups == g
            if not sel.any():
                continue
            v = e[sel].max() * (f if f else 100.0 / np.array([p.nominal for p in params.params])[sel].min())
            parts.append(f"{g} {v:.3g} {unit}" if math.isfinite(v) else f"{g} not determined")
        return ", ".join(parts)

    centre = 0.5 * (np.asarray(robot.frame_min_m, float) + np.asarray(robot.frame_max_m, float))
    start = np.zeros(6)
    start[:3] = centre
    order = chosen[tour(cand[chosen], centre)]
    measured = "positions" + (", orientation" if orientation else "") + ("" if no_load_cells else ", load cells")
    header = [f"cdpm calibration-poses: {n_poses} D-optimal poses of {candidates} candidates (seed {seed}) for "
              f"{robot.name}, {measured} measured",
              f"predicted largest standard errors: {figures(se)} (the first {n_poses} candidates: "
              f"{figures(se_rand)})",
              "plan with --objective centroid (constant lengths in the dwells); moves between poses are not checked"]
    text = trajectory_text(robot, cand[order], start, dwell_s, header)
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(text)
    os.replace(tmp, out)
    click.echo(f"chose {n_poses} of {candidates} candidate poses ({measured} measured)")
    click.echo(f"predicted largest standard errors: {figures(se)}")
    click.echo(f"the first {n_poses} candidates would give: {figures(se_rand)}")
    click.echo(f"wrote {output}")
