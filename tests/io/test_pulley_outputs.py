"""A plan of the robot with swivel pulleys: `cdpm plan` writes wrap_rad and the exit point (ex_m, ey_m, ez_m) in
every cable table, D_m is |B - E| and Tanchor_N the tension at E, and plan -> files -> Plan is lossless for them."""
from __future__ import annotations

import numpy as np
import pytest
from helpers import bundled_robot, bundled_trajectory
from helpers.cli import invoke
from helpers.paths import ROBOTS, TRAJECTORIES

from cdpm_plan.io.mcap_log import read_plan_header, read_plan_mcap
from cdpm_plan.io.tables import read_plan_tables, read_table
from cdpm_plan.io.write import write_plan_outputs
from cdpm_plan.plan import plan
from cdpm_plan.result import PlanOptions
from cdpm_plan.schema import plan_fields, quantize
from cdpm_plan.statics.geometry import cable_geometry


@pytest.fixture(scope="module")
def pulley_plan():
    return plan(bundled_robot("paper_prototype_pulleys"), bundled_trajectory("paper_static_poses"),
                PlanOptions(cable_model="exact", rate_hz=5.0))


def test_pulley_columns_and_their_meaning(pulley_plan, tmp_path):
    p = pulley_plan
    write_plan_outputs(p, tmp_path / "out")
    c1 = read_table(tmp_path / "out" / "cable_c1.csv")
    assert list(c1)[9:13] == ["wrap_rad", "ex_m", "ey_m", "ez_m"]     # after Tanchor_N
    np.testing.assert_allclose(c1["wrap_rad"], p.wrap_rad[:, 0], atol=1e-9)
    # E on the wheel, D = |B - E|, d = L - D, the exact plan verified with the pulley simulator
    geo = cable_geometry(p.robot, p.pose)
    e = np.stack([c1["ex_m"], c1["ey_m"], c1["ez_m"]], axis=-1)
    np.testing.assert_allclose(c1["D_m"], np.linalg.norm(geo.attach_world_m[:, 0] - e, axis=-1), atol=3e-8)
    np.testing.assert_allclose(c1["d_m"], c1["L_m"] - c1["D_m"], atol=2e-8)
    centre = p.robot.anchor_world_m[0] - 0.04 * geo.horizontal[:, 0]
    np.testing.assert_allclose(np.linalg.norm(e - centre, axis=-1), 0.04, atol=2e-9)
    assert np.nanmax(p.err_mm) < 1e-6
    assert np.all((p.wrap_rad > np.pi / 2) & (p.wrap_rad < np.pi))       # inlet below, cables going down


def test_pulley_plan_round_trip_is_lossless(pulley_plan, tmp_path):
    write_plan_outputs(pulley_plan, tmp_path / "r")
    expected = quantize(pulley_plan)
    for back, how in ((read_plan_mcap(tmp_path / "r" / "plan.mcap"), "plan.mcap"),
                      (read_plan_tables(tmp_path / "r", read_plan_header(tmp_path / "r" / "plan.mcap")), "tables")):
        for f in plan_fields():
            a, b = getattr(back, f.name), getattr(expected, f.name)
            assert (a is None) == (b is None), (how, f.name)
            if b is not None:
                np.testing.assert_array_equal(a, b, err_msg=f"{how}: {f.name}")


def test_fixed_anchor_plans_have_no_pulley_columns(tmp_path):
    res = invoke("plan", ROBOTS / "paper_prototype.yaml", TRAJECTORIES / "paper_static_poses.yaml", "--rate", "5",
                 "-o", tmp_path / "fixed")
    assert res.exit_code == 0, res.output
    assert "wrap_rad" not in read_table(tmp_path / "fixed" / "cable_c1.csv")
    res = invoke("plan", ROBOTS / "paper_prototype_pulleys.yaml", TRAJECTORIES / "paper_static_poses.yaml",
                 "--rate", "5", "-o", tmp_path / "pulleys")
    assert res.exit_code == 0, res.output
    assert "wrap_rad" in read_table(tmp_path / "pulleys" / "cable_c8.csv")
