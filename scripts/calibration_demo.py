"""A synthetic "real rig" calibrated with `cdpm calibrate` (part of `make demo`).

The rig is the prototype of robots/paper_prototype.yaml with its anchors moved by up to 15 mm per axis, its winch
length offsets up to 20 mm, its cable 8 % heavier and 15 % softer than the file says. The Table 2 poses, home and
29 further poses (orientations up to 0.1 rad) are commanded with the file's exact plan and measured through the
truth simulator with a laser tracker (0.05 mm, 0.1 mrad) and load cells (1 N). `cdpm calibrate` fits the file on
30 of them and checks the 10 held out; then new poses are planned with the nominal and with the calibrated file
and commanded on the true rig: the figure shows where the platform really goes.

Writes outputs/calibration/ (measurements.csv, paper_prototype_calibrated.yaml, report.html, figures/) and
docs/figures/calibration_before_after.png (the README's figure).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "outputs" / "calibration"
ROBOT = ROOT / "robots" / "paper_prototype.yaml"
README_FIGURE = ROOT / "docs" / "figures" / "calibration_before_after.png"


def positioning_errors_mm(planner, nominal, truth, poses) -> np.ndarray:
    """Plan ``poses`` with ``planner`` (a Robot), command L - length_offset on the true rig (``nominal`` with the
    values ``truth``); returns |true - planned position| (mm)."""
    from cdpm_plan.calibrate.sensitivity import equilibria
    from cdpm_plan.result import commanded_length
    from cdpm_plan.statics import solve_statics
    from cdpm_plan.statics.wrench import required_wrench

    lengths = solve_statics(planner, poses, required_wrench(planner, poses), "exact", "centroid").length_m
    eq = equilibria(nominal, truth, commanded_length(planner, lengths), poses, derivatives=False)
    assert eq.converged.all()
    return np.linalg.norm(eq.poses[:, :3] - poses[:, :3], axis=1) * 1e3


def figure(labels, before, after, cal, truth, path: Path) -> None:
    from cdpm_plan.report.figures import _figure, _style, cable_color, to_png

    with _style():
        fig = _figure(6.6)
        ax = fig.add_subplot(2, 1, 1)
        x = np.arange(len(labels))
        ax.bar(x - 0.2, before, 0.4, color="#c62828", label=f"nominal file: max {before.max():.1f} mm")
        ax.bar(x + 0.2, after, 0.4, color="#2e7d32", label=f"calibrated file: max {after.max():.2f} mm")
        ax.set_xticks(x, labels, rotation=90, fontsize=7)
        ax.set_yscale("log")
        ax.set_ylim(top=before.max() * 30)
        ax.set_ylabel("positioning error (mm)")
        ax.set_title("Synthetic rig: new poses planned with each file, commanded on the true rig")
        ax.legend(loc="upper right", ncol=2)
        ax2 = fig.add_subplot(2, 1, 2)
        err = cal.value - cal.params.physical(cal.params.theta_of(truth))
        idx = [j for j, p in enumerate(cal.params.params) if p.group in ("anchors", "offsets")]
        for pos, j in enumerate(idx):
            p = cal.params.params[j]
            ax2.errorbar([pos], [err[j] * 1e3], yerr=[2 * cal.se[j] * 1e3], fmt="o", ms=4, capsize=2,
                         color=cable_color(p.cables[0]))
        ax2.axhline(0.0, color="#000000", lw=0.8)
        for y in (-1.0, 1.0):
            ax2.axhline(y, color="#999999", lw=0.8, ls="--")
        ax2.set_xticks(range(len(idx)), [cal.params.params[j].name for j in idx], rotation=90, fontsize=6)
        ax2.set_ylabel("fitted − true (mm)")
        mat = [f"{p.name} {100 * e / t:+.2f} %" for p, e, t in
               zip(cal.params.params, err, cal.params.physical(cal.params.theta_of(truth)))
               if p.group in ("density", "modulus")]
        ax2.set_title("Anchors and length offsets: fitted − true, ± 2 standard errors (dashed: ±1 mm); "
                      + ", ".join(mat))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(to_png(fig))


def main() -> None:
    from cdpm_plan.calibrate import synthetic as S
    from cdpm_plan.calibrate import calibrate, read_measurements, write_measurements
    from cdpm_plan.calibrate.residuals import Sigmas
    from cdpm_plan.description import load_robot

    nominal = load_robot(ROBOT)
    truth = S.true_values(nominal, S.Perturbation(anchor_m=0.015, offset_m=0.020, density_factor=1.08,
                                                  modulus_factor=0.85), seed=1)
    poses, labels = S.rig_poses(nominal, 29, seed=2, angle_rad=0.1)
    meas, _ = S.measure(nominal, truth, poses, sigma_pos_m=5e-5, sigma_rot_rad=1e-4, sigma_force_N=1.0,
                        labels=labels, seed=3)
    OUT.mkdir(parents=True, exist_ok=True)
    data = OUT / "measurements.csv"
    write_measurements(data, nominal, meas)
    calibrated = OUT / "paper_prototype_calibrated.yaml"
    cmd = [sys.executable, "-m", "cdpm_plan", "calibrate", str(ROBOT.relative_to(ROOT)),
           str(data.relative_to(ROOT)), "-o", str(calibrated.relative_to(ROOT)), "--holdout", "10",
           "--report", str(OUT.relative_to(ROOT)), "--force"]
    print("$ cdpm " + " ".join(cmd[3:]), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)
    # the same fit in-process, for the comparison with the truth (the CLI wrote the same numbers)
    cal = calibrate(nominal, read_measurements(data, nominal), holdout=10, sigmas=Sigmas())
    robot_cal = load_robot(calibrated)
    new = S.random_poses(nominal, 20, seed=12, angle_rad=0.05)
    table2 = np.zeros((10, 6))
    table2[:, :3] = S.TABLE2_POSITIONS_M
    check = np.vstack([table2, new])
    check_labels = [f"P{k + 1}" for k in range(10)] + [f"N{k + 1}" for k in range(20)]
    before = positioning_errors_mm(nominal, nominal, truth, check)
    after = positioning_errors_mm(robot_cal, nominal, truth, check)
    figure(check_labels, before, after, cal, truth, OUT / "figures" / "calibration_before_after.png")
    README_FIGURE.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(OUT / "figures" / "calibration_before_after.png", README_FIGURE)
    err = cal.value - cal.params.physical(cal.params.theta_of(truth))
    groups = np.array([p.group for p in cal.params.params])
    lengths = np.isin(groups, ("anchors", "offsets"))
    rel = np.abs(err[~lengths]) / cal.params.physical(cal.params.theta_of(truth))[~lengths]
    print(f"positioning error on the true rig, {len(check)} new poses: nominal file max {before.max():.2f} mm "
          f"(mean {before.mean():.2f}), calibrated file max {after.max():.3f} mm (mean {after.mean():.3f})")
    print(f"parameters vs truth: anchors and offsets within {np.abs(err[lengths]).max() * 1e3:.3f} mm, "
          f"density and EA within {100 * rel.max():.2f} %; fit {cal.wall_s:.2f} s")
    print(f"wrote {OUT / 'report.html'} and {README_FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as err:
        sys.exit(err.returncode)
