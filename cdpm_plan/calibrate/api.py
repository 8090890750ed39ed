"""One call for the CLI: read, calibrate, write CALIBRATED.yaml (and the report), summarise."""
from __future__ import annotations

from pathlib import Path

from ..description import load_robot
from .fit import Calibration, calibrate
from .identify import describe_combination
from .measurements import read_measurements
from .residuals import Sigmas
from .write import write_calibrated


def run_calibration(robot_file: str, measurements_file: str | None, output: str, *, fit: tuple[str, ...],
                    per_cable: bool = False, holdout: int = 0, report_dir: str | None = None,
                    sigmas: tuple[float, float, float] | Sigmas = Sigmas(), log_file: str | None = None,
                    tracker_file: str | None = None, min_dwell_s: float | None = None) -> str:
    """Calibrate ``robot_file`` on ``measurements_file``, or on the dwells of the execution log ``log_file`` joined
    with ``tracker_file`` (fromlog.py), write ``output`` (and the report); returns the summary."""
    robot = load_robot(robot_file)
    if measurements_file is None:
        from .fromlog import DEFAULT_MIN_DWELL_S, measurements_from_log

        meas = measurements_from_log(robot, log_file, tracker_file,
                                     DEFAULT_MIN_DWELL_S if min_dwell_s is None else min_dwell_s)
    else:
        meas = read_measurements(measurements_file, robot)
    sig = sigmas if isinstance(sigmas, Sigmas) else Sigmas(*sigmas)
    cal = calibrate(robot, meas, fit, per_cable=per_cable, holdout=holdout, sigmas=sig)
    write_calibrated(output, robot_file, robot, cal, meas.sha256, meas.name)
    lines = ([f"{meas.n_poses} dwells found in {Path(log_file).name}, joined with {Path(tracker_file).name}"]
             if measurements_file is None else [])
    lines += summary_lines(cal)
    if report_dir is not None:
        from .report import build_report

        path = build_report(cal, report_dir, robot.name, meas.name, meas.sha256, output)
        lines.append(f"report: {path}")
    lines.append(f"wrote {output}")
    return "\n".join(lines)


def summary_lines(cal: Calibration) -> list[str]:
    """A short text summary for the terminal."""
    out = [f"calibrated {int(cal.free.sum())} of {len(cal.params)} parameters on {cal.fit_rows.size} poses "
           f"({cal.n_residuals} residuals) in {cal.wall_s:.2f} s, chi2/dof {cal.chi2_reduced:.3g}"]
    for name, b, a in (("fit poses", cal.before, cal.after), ("held-out poses", cal.holdout_before,
                                                              cal.holdout_after)):
        if b is None:
            continue
        sb, sa = b.stats()["position_mm"], a.stats()["position_mm"]
        out.append(f"{name}: position error max {sb['max']:.4g} -> {sa['max']:.4g} mm, "
                   f"rms {sb['rms']:.4g} -> {sa['rms']:.4g} mm")
    out.append(f"{'parameter':<22}{'nominal':>14}{'fitted':>14}{'std. error':>12}")
    for p, v, nom, se, f in zip(cal.params.params, cal.value, cal.nominal, cal.se, cal.free):
        out.append(f"{p.name:<22}{nom:>14.6g}{v:>14.6g}{(f'{se:.2g}' if f else 'held'):>12} {p.unit}")
    for name, why in cal.ident.held:
        out.append(f"held at nominal: {name} ({why})")
    for sv, comp in cal.ident.combinations:
        out.append(f"weak combination (singular value {sv:.3g}): {describe_combination(comp)}")
    return out
