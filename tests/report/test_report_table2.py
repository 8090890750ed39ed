"""The paper's Table 2 in the report: every number recomputed here from the plan's tables, the bundled data file and
the trajectory file (csv and yaml read directly, not through the report's code)."""
from __future__ import annotations

import csv
import re
from importlib import resources

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.description import load_robot
from cdpm_plan.report import build_report
from cdpm_plan.statics.simulate import simulate_equilibrium
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.wrench import required_wrench

from helpers import ROOT

ROBOT = ROOT / "robots" / "paper_prototype.yaml"
TRAJ = ROOT / "trajectories" / "paper_static_poses.yaml"
ROUND_OFF = "below 1e-6 mm (round-off)"


def _read_csv(path) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))
    head, body = rows[0], rows[1:]
    return {h: np.array([float(r[j]) if r[j] != "" else np.nan for r in body]) if h != "point"
            else [r[j] for r in body] for j, h in enumerate(head)}


def _tables(html: str, section: str) -> dict[str, list[list[str]]]:
    """The tables of one report section by the <h3> heading before each: rows of cell texts."""
    body = html.split(f'<section id="{section}">', 1)[1].split("</section>", 1)[0]
    out = {}
    for part in body.split("<h3>")[1:]:
        title, rest = part.split("</h3>", 1)
        table = rest.split("</table>", 1)[0]
        rows = [[re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", tr)]
                for tr in re.findall(r"<tr>(.*?)</tr>", table)]
        out[title] = rows
    return out


def _f2(v: float) -> str:
    text = f"{v:.2f}"
    return "0.00" if text == "-0.00" else text


@pytest.fixture(scope="module")
def table2_plan(tmp_path_factory):
    out = tmp_path_factory.mktemp("table2") / "exact"
    res = CliRunner().invoke(cli, ["plan", str(ROBOT), str(TRAJ), "-o", str(out), "--rate", "10"])
    assert res.exit_code == 0, res.output
    html = build_report(out).read_text()
    return out, html


def test_the_bundled_table2_is_the_papers():
    """Package data (read through importlib.resources), citing the paper; each printed error is |actual - desired|
    to its printed digits; the desired positions are the trajectory file's ten test positions."""
    text = resources.files("cdpm_plan").joinpath("data", "luan_thinh_2020_table2.csv").read_text()
    assert "Luan" in text and "Thinh" in text and "2020" in text and "Table 2" in text
    ref = _read_csv(resources.files("cdpm_plan").joinpath("data", "luan_thinh_2020_table2.csv"))
    d = np.column_stack([ref[f"desired_{a}_m"] for a in "xyz"])
    a = np.column_stack([ref[f"actual_{a}_m"] for a in "xyz"])
    np.testing.assert_allclose(np.linalg.norm(a - d, axis=1) * 1e3, ref["error_mm"], atol=6e-5)
    wps = yaml.safe_load(TRAJ.read_text())["waypoints"]
    np.testing.assert_allclose(d, [w["pose"][:3] for w in wps[:10]], atol=1e-12)
    assert ref["point"] == [f"P{k}" for k in range(1, 11)]


@pytest.mark.slow
def test_table2_numbers_recomputed_from_the_tables(table2_plan):
    out, html = table2_plan
    tabs = _tables(html, "table2")
    errors = tabs["Errors: position minus desired (mm)"]
    positions = tabs["Positions (m)"]
    assert [r[0] for r in errors[1:]] == [f"P{k}" for k in range(1, 11)]
    # measurement samples: the verified sample nearest the middle of each dwell (times from plan.json, dwells
    # from the trajectory file)
    import json

    summary = json.loads((out / "plan.json").read_text())
    wps = yaml.safe_load(TRAJ.read_text())["waypoints"]
    plat = _read_csv(out / "platform.csv")
    verified = np.flatnonzero(np.isfinite(plat["err_mm"]))
    samples = []
    for t_k, w in zip(summary["waypoint_times_s"][:10], wps[:10]):
        inside = verified[(plat["t_s"][verified] >= t_k - 1e-9) & (plat["t_s"][verified] <= t_k + w["dwell"] + 1e-9)]
        samples.append(int(inside[np.argmin(np.abs(plat["t_s"][inside] - (t_k + 0.5 * w["dwell"])))]))
    samples = np.array(samples)
    desired = np.array([w["pose"][:3] for w in wps[:10]])

    # the exact model (this plan): simulated = desired to round-off at every point
    sim = np.column_stack([plat[c][samples] for c in ("xs_m", "ys_m", "zs_m")])
    assert np.all(plat["err_mm"][samples] < 1e-6)
    for k, row in enumerate(errors[1:]):
        assert row[1:4] == [_f2(v) for v in (sim[k] - desired[k]) * 1e3]
        assert row[4] == ROUND_OFF
        assert positions[k + 1][2] == "(" + ", ".join(f"{v:.4f}" for v in sim[k]) + ")"

    # the paper model: its lengths for the desired poses at rest (min-norm tensions, what the smooth plan settles
    # to in a dwell), into the exact simulator
    robot = load_robot(ROBOT)
    poses = np.column_stack([desired, np.zeros((10, 3))])
    res = solve_statics(robot, poses, required_wrench(robot, poses), "paper", "min-norm")
    pred = simulate_equilibrium(robot, res.length_m, poses + 0.003, desired_poses=poses)
    assert pred.converged.all()
    d_paper = (pred.poses[:, :3] - desired) * 1e3
    for k, row in enumerate(errors[1:]):
        assert row[5:8] == [_f2(v) for v in d_paper[k]], k
        assert row[8] == _f2(np.linalg.norm(d_paper[k]))
    # the paper's model misses by tenths of a millimetre on its own prototype (the 0.15-0.57 mm)
    assert 0.1 < np.linalg.norm(d_paper, axis=1).min() and np.linalg.norm(d_paper, axis=1).max() < 1.0

    # the paper's measurements, from the bundled file
    ref = _read_csv(resources.files("cdpm_plan").joinpath("data", "luan_thinh_2020_table2.csv"))
    actual = np.column_stack([ref[f"actual_{a}_m"] for a in "xyz"])
    for k, row in enumerate(errors[1:]):
        assert row[9:12] == [_f2(v) for v in (actual[k] - desired[k]) * 1e3]
        assert row[12] == _f2(ref["error_mm"][k])

    # per-pose tension at the anchor and unstrained length of every cable, from the cable tables
    tens = tabs["Tension at the anchor per pose (N; the paper's Fig. 25)"]
    lens = tabs["Unstrained length per pose, m (change from the start, mm; the paper's Fig. 26)"]
    names = [c["name"] for c in yaml.safe_load(ROBOT.read_text())["cables"]]
    assert tens[0][1:] == names
    for j, name in enumerate(names):
        cab = _read_csv(out / f"cable_{name}.csv")
        for k in range(10):
            assert tens[k + 1][1 + j] == f"{cab['Tanchor_N'][samples[k]]:.2f}"
            assert lens[k + 1][1 + j].startswith(f"{cab['L_m'][samples[k]]:.4f} (")


@pytest.mark.slow
def test_fig22_and_the_waypoints_in_the_page(table2_plan):
    out, html = table2_plan
    # an exact plan's error is stated as round-off in the summary and Fig. 22, not plotted
    assert f"{ROUND_OFF} at every verified sample" in html
    assert "Table 2" in html and "luan_thinh_2020_table2.csv" in html


def test_table2_only_for_the_papers_points():
    from cdpm_plan.report import table2

    ref = table2.reference()
    assert table2.match(ref.desired_m[::-1], ref).tolist() == list(range(9, -1, -1))
    assert table2.match(ref.desired_m[:9], ref) is None                  # a point missing
    assert table2.match(ref.desired_m + 0.002, ref) is None              # other positions
    assert table2.match(np.zeros((0, 3)), ref) is None
