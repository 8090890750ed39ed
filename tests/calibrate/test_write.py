"""CALIBRATED.yaml keeps the input file's text and comments, holds exactly the fitted values, validates, plans
(winch setpoints from L_cmd = L - length_offset), and `cdpm calibrate --report` writes a self-contained page."""
from __future__ import annotations

import re

import numpy as np
import pytest

from cdpm_plan.calibrate import calibrate, write_measurements
from cdpm_plan.calibrate import synthetic as S
from cdpm_plan.calibrate.write import write_calibrated
from cdpm_plan.description import load_robot

from helpers import PROTO, ROOT
from helpers.cli import invoke


def _variant(tmp_path):
    """The prototype with cable c1 in flow style, c2 with a length offset and c3 with its own density."""
    text = PROTO.read_text()
    c1 = re.search(r"  - name: c1\n(    .*\n)+?(?=  - name: c2)", text).group(0)
    flow = ("  - {name: c1, anchor: [1.4, 3, 3], attachment: [0.15, -0.15, -0.25], winch: {drum_radius: 0.05, "
            "counts_per_rev: 131072, gear_ratio: 10.0, plc: plc1, axis: 0}}   # flow style\n")
    text = text.replace(c1, flow)
    text = text.replace("    anchor: [1.5, 2.9, 3]\n", "    anchor: [1.5, 2.9, 3]\n    length_offset: 0.005   # m\n")
    text = text.replace("    anchor: [-1.4, 3, 3]\n", "    anchor: [-1.4, 3, 3]\n    linear_density: 0.1\n")
    path = tmp_path / "variant.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("per_cable", [False, True])
def test_calibrated_file_keeps_the_text_and_holds_the_fit(tmp_path, per_cable):
    src = _variant(tmp_path)
    robot = load_robot(src)
    truth = S.true_values(robot, seed=3)
    poses, labels = S.rig_poses(robot, 9, seed=4, angle_rad=0.05)
    meas, _ = S.measure(robot, truth, poses, sigma_rot_rad=1e-4, labels=labels)
    if not per_cable:
        with pytest.raises(Exception, match="different linear_density"):
            calibrate(robot, meas, ("anchors", "offsets", "density", "modulus"))
        fit = ("anchors", "offsets", "modulus")
    else:
        fit = ("anchors", "offsets", "density", "modulus")
    cal = calibrate(robot, meas, fit, per_cable=per_cable)
    out = write_calibrated(tmp_path / "cal.yaml", src, robot, cal, "ab" * 32, "meas.csv")
    text = (tmp_path / "cal.yaml").read_text()
    # every line of the input file is still there, except the values that were replaced
    kept = [ln for ln in src.read_text().splitlines()
            if not re.search(r"anchor:|length_offset|linear_density:|youngs_modulus:|name: c1,", ln)]
    body = text.splitlines()
    assert all(ln in body for ln in kept)
    assert "# flow style" in text and "# m\n" in text
    header = [ln for ln in body if ln.startswith("# ")][:6]
    assert "cdpm calibrate, 20" in header[0] and "sha256 " + "ab" * 32 in header[1] and fit[0] in header[2]
    assert any("fit poses: position error max" in ln for ln in header)
    v = cal.values
    np.testing.assert_allclose(out.anchor_world_m, v.anchor_m, rtol=0, atol=1e-11)
    np.testing.assert_allclose(out.length_offset_m, v.offset_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose([c.linear_density_kgpm for c in out.cables], v.rho_kgpm, rtol=1e-11)
    np.testing.assert_allclose(out.stiffness_N, v.ea_N, rtol=1e-11)
    if per_cable:                   # EA differs per cable: written into each cable, the default left alone
        assert text.count("youngs_modulus:") == robot.n_cables + 1
    else:                           # one EA for all: the `cable:` default is replaced, nothing added
        assert text.count("youngs_modulus:") == 1


def test_cli_end_to_end_plans_with_the_calibrated_file(tmp_path, proto, rig):
    _, meas, _, _ = rig
    data = tmp_path / "meas.csv"
    write_measurements(data, proto, meas)
    out, rep = tmp_path / "cal.yaml", tmp_path / "report"
    res = invoke("calibrate", PROTO, data, "-o", out, "--holdout", "6", "--report", rep)
    assert res.exit_code == 0, res.output
    assert "held-out poses: position error max" in res.output and f"wrote {out}" in res.output
    html = (rep / "report.html").read_text()
    assert "data:image/png;base64," in html and "http://" not in html and "https://" not in html
    for name in ("calibration_errors", "calibration_parameters", "calibration_residuals"):
        assert (rep / "figures" / f"{name}.png").stat().st_size > 1000
    cal = load_robot(out)
    assert np.abs(cal.length_offset_m).max() > 1e-3
    # the calibrated file plans; the winches are commanded L - length_offset
    plan_dir = tmp_path / "plan"
    res = invoke("plan", out, ROOT / "trajectories" / "paper_static_poses.yaml", "-o", plan_dir)
    assert res.exit_code == 0, res.output
    import csv

    with open(plan_dir / "cable_c1.csv") as fh:
        rows = list(csv.DictReader(fh))
    c1 = cal.cables[0]
    for row in rows[:: max(1, len(rows) // 20)]:
        l_cmd = float(row["L_cmd_m"])
        assert l_cmd == pytest.approx(float(row["L_m"]) - c1.length_offset_m, abs=1.5e-8)
        cpm = c1.winch.counts_per_metre()
        assert int(row["winch_counts"]) == round((float(row["L_m"]) - c1.length_offset_m) * cpm)
        assert abs(l_cmd * cpm - int(row["winch_counts"])) <= 0.5 + 1e-8 * cpm     # L_cmd_m written to 1e-8 m
        assert float(row["winch_rad"]) == pytest.approx(l_cmd / c1.winch.drum_radius_m, abs=1e-8)
