"""`cdpm report --compare`: only comparable plans (or --force, with a banner); the per-cable difference table
recomputed from the two folders' tables."""
from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from cdpm_plan.io.tables import read_table
from cdpm_plan.report.compare import NotComparableError, cable_differences, comparability, require_comparable

from helpers.cli import assert_no_traceback, invoke
from helpers.report_synthetic import make_plan


@pytest.fixture(scope="module")
def plans():
    a = make_plan(rate_hz=5.0)
    return a, make_plan(rate_hz=5.0, model="paper")


def test_same_files_are_comparable_whatever_the_options(plans):
    a, b = plans
    c = comparability(a, b)
    assert c.ok and c.how == "same robot and trajectory files" and c.problems == ()


def test_same_geometry_and_path_from_other_files_is_comparable(plans):
    a, _ = plans
    heavier = replace(a.robot, sha256="other",
                      cables=tuple(replace(c, linear_density_kgpm=2 * c.linear_density_kgpm) for c in a.robot.cables))
    c = comparability(a, replace(a, robot=heavier, trajectory=replace(a.trajectory, sha256="other too")))
    assert c.ok and c.how == "same robot geometry and path, different robot and trajectory files"


def test_moved_anchor_or_other_path_is_not_comparable(plans):
    a, _ = plans
    cables = list(a.robot.cables)
    x, y, z = cables[2].anchor_m
    cables[2] = replace(cables[2], anchor_m=(x, y, z + 0.012))
    moved = replace(a, robot=replace(a.robot, sha256="moved", cables=tuple(cables)))
    c = comparability(a, moved)
    assert not c.ok and c.problems == ("anchor of c3 12 mm apart",)
    wps = list(a.trajectory.waypoints)
    wps[1] = replace(wps[1], pose=tuple(np.add(wps[1].pose, [0.0, 0.5, 0, 0, 0, 0])))
    other_path = replace(a, trajectory=replace(a.trajectory, sha256="p", waypoints=tuple(wps)))
    c = comparability(a, other_path)
    assert not c.ok and c.problems == ("different paths (waypoint P2 differs by 0.5)",)
    with pytest.raises(NotComparableError, match=r"^A \(paper-prototype, .*\) and B .* are not comparable: "
                                                 r"different paths"):
        require_comparable(a, other_path, "A", "B")
    assert not require_comparable(a, other_path, "A", "B", force=True).ok


def test_cable_differences_are_the_largest_per_cable(plans):
    a, b = plans
    d = cable_differences(a, b)
    # same time base (same rate): the differences are plain sample-by-sample ones
    dl = np.abs(b.length_m - a.length_m) * 1e3
    dt = np.abs(b.tension_anchor_N - a.tension_anchor_N)
    assert [x.cable for x in d] == list(a.robot.cable_names)
    np.testing.assert_allclose([x.max_dL_mm for x in d], dl.max(axis=0))
    np.testing.assert_allclose([x.max_dT_N for x in d], dt.max(axis=0))
    np.testing.assert_allclose([x.t_dL_s for x in d], a.t_s[dl.argmax(axis=0)])
    assert cable_differences(a, replace(a, robot=replace(a.robot, cables=a.robot.cables[:4]))) == []


def test_unrelated_plans_are_refused_in_one_line(static_dir, sim_dirs):
    res = invoke("report", static_dir, "--compare", sim_dirs[0], "-o", static_dir.parent / "refused.html",
                 catch_exceptions=True)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), res.output
    assert "are not comparable" in lines[0] and "--force draws them anyway" in lines[0]
    assert "paper-prototype" in lines[0] and "cogiro" in lines[0]
    assert_no_traceback(res.output)
    assert not (static_dir.parent / "refused.html").exists()


def _table_rows(text: str) -> dict[str, list[float]]:
    head = text.index("max |ΔL| (mm)")
    body = text[head:text.index("</table>", head)]
    rows = re.findall(r'<tr><td class="k">([^<]+)</td><td>([^<]+)</td><td>([^<]+)</td><td>([^<]+)</td>'
                      r'<td>([^<]+)</td></tr>', body)
    return {r[0]: [float(v) for v in r[1:]] for r in rows}


@pytest.mark.slow
def test_comparable_plans_get_the_difference_table_from_their_tables(sim_dirs):
    a_dir, b_dir, a, b = sim_dirs
    out = a_dir.parent / "cmp-table.html"
    res = invoke("report", a_dir, "--compare", b_dir, "-o", out)
    assert res.exit_code == 0, res.output
    text = out.read_text()
    assert "NOT COMPARABLE" not in text and "Comparable: same robot and trajectory files." in text
    rows = _table_rows(text)
    pa, pb = read_table(a_dir / "platform.csv"), read_table(b_dir / "platform.csv")
    fine, coarse = (a_dir, b_dir) if len(pa["t_s"]) >= len(pb["t_s"]) else (b_dir, a_dir)
    t_f, t_c = read_table(fine / "platform.csv")["t_s"], read_table(coarse / "platform.csv")["t_s"]
    assert list(rows) == list(a.robot.cable_names)
    for name in a.robot.cable_names:
        cf, cc = read_table(fine / f"cable_{name}.csv"), read_table(coarse / f"cable_{name}.csv")
        dl = np.abs(np.interp(t_c, t_f, cf["L_m"]) - cc["L_m"]) * 1e3
        dt = np.abs(np.interp(t_c, t_f, cf["Tanchor_N"]) - cc["Tanchor_N"])
        got = rows[name]
        assert got[0] == pytest.approx(dl.max(), abs=6e-5) and got[2] == pytest.approx(dt.max(), abs=6e-5)
        assert got[1] == pytest.approx(t_c[dl.argmax()], abs=6e-4)
        assert got[3] == pytest.approx(t_c[dt.argmax()], abs=6e-4)


@pytest.mark.slow
def test_force_draws_unrelated_plans_under_a_banner(static_dir, sim_dirs):
    out = static_dir.parent / "forced.html"
    res = invoke("report", static_dir, "--compare", sim_dirs[0], "--force", "-o", out)
    assert res.exit_code == 0, res.output
    text = out.read_text()
    top = text.index('<section id="not-comparable">')
    assert top < text.index('<section id="compare">')
    assert text.index("<section") == top                       # the first section of the page
    assert "NOT COMPARABLE" in text[top:] and "different cables" not in text
    assert "anchor of c" in text and "different paths" in text
