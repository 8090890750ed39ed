"""Outputs of a plan: tables, plan.json and plan.mcap, written atomically and read back."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cdpm_plan.errors import InputError
from cdpm_plan.io.mcap_log import read_plan_mcap
from cdpm_plan.io.outdir import atomic_folder
from cdpm_plan.io.tables import read_table
from cdpm_plan.io.write import write_plan_outputs
from cdpm_plan.result import Plan, winch_setpoints
from cdpm_plan.schema import by_column, by_name, plan_fields, quantize

from helpers import ROOT
from helpers.plans import synthetic_plan


def test_tables_plan_json_and_mcap_round_trip(tmp_path):
    plan = synthetic_plan()
    out = tmp_path / "run"
    summary = write_plan_outputs(plan, out)
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["platform.csv", "plan.mcap", "plan.json"] + [f"cable_c{i}.csv" for i in range(1, 9)])
    assert not list(tmp_path.glob(".run.tmp-*"))

    plat = read_table(out / "platform.csv")
    assert list(plat)[:8] == ["t_s", "x_m", "y_m", "z_m", "alpha_rad", "beta_rad", "gamma_rad", "err_mm"]
    np.testing.assert_allclose(plat["x_m"], plan.pose[:, 0], atol=1e-9)
    assert np.isnan(plat["err_mm"][1]) and plat["err_mm"][0] == pytest.approx(plan.err_mm[0], abs=1e-6)
    lines = (out / "platform.csv").read_text().splitlines()
    assert lines[2].split(",")[7] == ""   # not verified: empty, never "nan"

    c3 = read_table(out / "cable_c3.csv")
    assert list(c3) == ["t_s", "L_m", "L_cmd_m", "D_m", "d_m", "Tx_N", "Tz_N", "Tplat_N", "Tanchor_N", "winch_rad",
                        "winch_counts"]
    np.testing.assert_array_equal(c3["L_cmd_m"], c3["L_m"])      # length_offset 0
    np.testing.assert_allclose(c3["d_m"], c3["L_m"] - c3["D_m"], atol=2e-9)
    # three values each rounded to the stored resolution: within 1.5 units of it
    res_N = 10.0 ** -by_column("Tplat_N").decimals
    np.testing.assert_allclose(c3["Tplat_N"], np.hypot(c3["Tx_N"], c3["Tz_N"]), rtol=0, atol=1.5 * res_N)
    np.testing.assert_array_equal(c3["t_s"], plat["t_s"])
    cpm = plan.robot.cables[2].winch.counts_per_metre()
    np.testing.assert_allclose(c3["winch_counts"], np.rint(c3["L_m"] * cpm), atol=1.0)

    js = json.loads((out / "plan.json").read_text())
    assert js == summary
    for key in ("model", "objective", "samples", "duration_s", "inputs", "positioning_error_mm", "tension_N",
                "infeasible_samples", "versions", "wall_s"):
        assert key in js
    assert js["samples"] == 50 and js["inputs"][0]["sha256"] == plan.robot.sha256
    assert js["positioning_error_mm"]["max"] == pytest.approx(np.nanmax(plan.err_mm))

    back = read_plan_mcap(out / "plan.mcap")
    assert back.robot.cable_names == plan.robot.cable_names and back.robot.sha256 == plan.robot.sha256
    assert back.trajectory.name == plan.trajectory.name
    # counts are those of the lengths as stored (1e-8 m, a 24th of a count): at most one count off the planner's
    np.testing.assert_array_equal(back.winch_counts, winch_setpoints(plan.robot, back.length_m)[1])
    assert np.max(np.abs(back.winch_counts - plan.winch_counts)) <= 1
    for name in ("t_s", "pose", "length_m", "tx_N", "tz_N", "tension_anchor_N"):
        tol = 0.5 * 10.0 ** -by_name(name).decimals     # stored at the schema's resolution
        np.testing.assert_allclose(getattr(back, name), getattr(plan, name), rtol=0, atol=tol, err_msg=name)
    np.testing.assert_array_equal(np.isnan(back.err_mm), np.isnan(plan.err_mm))


def test_mcap_is_readable_with_the_mcap_library(tmp_path):
    from mcap.reader import make_reader

    plan = synthetic_plan(30)
    write_plan_outputs(plan, tmp_path / "r")
    with open(tmp_path / "r" / "plan.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic for c in summary.channels.values()}
        schemas = {s.name for s in summary.schemas.values()}
        counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
        names = {a.name for a in reader.iter_attachments()}
        scene = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/scene"])]
    assert topics == {"/plan/platform", "/plan/cables", "/scene", "/scene/static", "/tf"}
    assert "foxglove.SceneUpdate" in schemas
    assert counts["/plan/platform"] == 30 and counts["/plan/cables"] == 30
    assert names == {"robot.yaml", "trajectory.yaml"}
    assert len(scene) >= 2
    assert [e["id"] for e in scene[0]["entities"]] == ["cables", "cable_labels"]


def test_existing_result_needs_force(tmp_path):
    plan = synthetic_plan(10)
    write_plan_outputs(plan, tmp_path / "r")
    with pytest.raises(InputError, match="already exists; use --force"):
        write_plan_outputs(plan, tmp_path / "r")
    write_plan_outputs(plan, tmp_path / "r", force=True)
    assert (tmp_path / "r" / "plan.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_interrupted_write_leaves_nothing(tmp_path, exc):
    with pytest.raises(type(exc)):
        with atomic_folder(tmp_path / "out") as tmp:
            (tmp / "platform.csv").write_text("partial")
            raise exc
    assert list(tmp_path.iterdir()) == []


def test_corrupt_mcap_is_input_error(tmp_path):
    bad = tmp_path / "plan.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(InputError, match="plan.mcap: not a"):
        read_plan_mcap(bad)
    with pytest.raises(InputError, match="no such file"):
        read_plan_mcap(tmp_path / "missing.mcap")


def _assert_same_plan(back: Plan, expected: Plan, how: str) -> None:
    """Every array field of the Plan, exactly (NaN where NaN), and the same dtype."""
    for f in plan_fields():
        a, b = getattr(back, f.name), getattr(expected, f.name)
        if b is None:
            assert a is None, (how, f.name)
            continue
        assert a is not None, (how, f.name)
        assert a.shape == b.shape and a.dtype == b.dtype, (how, f.name, a.shape, b.shape, a.dtype, b.dtype)
        np.testing.assert_array_equal(a, b, err_msg=f"{how}: {f.name}")
    np.testing.assert_array_equal(back.waypoint_times_s, expected.waypoint_times_s)
    assert back.options == expected.options and back.inputs == expected.inputs


@pytest.mark.parametrize("with_sim", [True, False])
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_round_trip_is_lossless_for_every_field(tmp_path, fmt, with_sim):
    """plan -> files -> Plan gives back every array at its stored resolution, bit for bit, from the tables
    (CSV or Parquet, as the report reads them) and from plan.mcap (as execute reads it)."""
    from dataclasses import replace

    from cdpm_plan.io.mcap_log import read_plan_header
    from cdpm_plan.io.tables import read_plan_tables
    from cdpm_plan.report.load import read_plan_folder

    plan = synthetic_plan(300)
    if not with_sim:
        plan = replace(plan, sim_pose=None)
    write_plan_outputs(plan, tmp_path / "r", table_format=fmt)
    assert (tmp_path / "r" / f"platform.{fmt}").is_file()
    expected = quantize(plan)
    assert not np.array_equal(expected.acc, np.full_like(expected.acc, np.nan), equal_nan=True)
    _assert_same_plan(read_plan_mcap(tmp_path / "r" / "plan.mcap"), expected, "plan.mcap")
    _assert_same_plan(read_plan_tables(tmp_path / "r", read_plan_header(tmp_path / "r" / "plan.mcap")), expected,
                      fmt)
    _assert_same_plan(read_plan_folder(tmp_path / "r").plan, expected, "report loader")
    # the stored resolution is what the schema says, and quantizing twice changes nothing
    _assert_same_plan(quantize(expected), expected, "quantize twice")
    assert np.max(np.abs(expected.length_m - plan.length_m)) <= 0.5e-8


def test_plan_arrays_are_read_only():
    plan = synthetic_plan(10)
    with pytest.raises(ValueError, match="read-only"):
        plan.length_m[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        plan.err_mm[0] = 0.0
    for f in plan_fields():
        value = getattr(plan, f.name)
        assert value is None or not value.flags.writeable, f.name


def test_negative_zero_is_written_as_zero(tmp_path):
    from dataclasses import replace

    plan = synthetic_plan(20)
    tiny = np.array(plan.vel)
    tiny[:, 5] = -1e-13            # rounds to -0 at 1e-9
    write_plan_outputs(replace(plan, vel=tiny), tmp_path / "r")
    for p in (tmp_path / "r").glob("*.csv"):
        assert "-0," not in p.read_text() and "-0\n" not in p.read_text(), p.name
    assert read_table(tmp_path / "r" / "platform.csv")["vgamma_radps"].tolist() == [0.0] * 20


def test_plan_mcap_decodes_with_the_protobuf_support_of_mcap(tmp_path):
    """An independent decoder (mcap-protobuf-support builds the message classes from the FileDescriptorSet, as
    Foxglove does) reads the sample topics as written: field names, values, absent err_mm where not verified."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    plan = quantize(synthetic_plan(40))
    write_plan_outputs(plan, tmp_path / "r")
    with open(tmp_path / "r" / "plan.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        plat, cab = [], []
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/plan/platform", "/plan/cables"]):
            (plat if channel.topic == "/plan/platform" else cab).append(msg)
    assert len(plat) == len(cab) == 40
    for k in (0, 1, 7):
        assert plat[k].t_s == plan.t_s[k] and list(plat[k].pose) == plan.pose[k].tolist()
        assert list(plat[k].acc) == plan.acc[k].tolist()
        assert plat[k].HasField("err_mm") == bool(np.isfinite(plan.err_mm[k]))
        if np.isfinite(plan.err_mm[k]):
            assert plat[k].err_mm == plan.err_mm[k] and list(plat[k].sim_pose) == plan.sim_pose[k].tolist()
        else:
            assert len(plat[k].sim_pose) == 0
        assert list(cab[k].L_m) == plan.length_m[k].tolist()
        assert list(cab[k].winch_counts) == plan.winch_counts[k].tolist()
        assert list(cab[k].Tanchor_N) == plan.tension_anchor_N[k].tolist()


def test_every_plan_attribute_has_its_schema_field():
    """The schema and the Plan agree: each Plan array is a field of the schema, and each field names a Plan array."""
    import dataclasses

    arrays = {f.name for f in dataclasses.fields(Plan)} - {"robot", "trajectory", "options", "inputs", "versions",
                                                           "wall_s", "created_ns", "waypoint_times_s"}
    assert arrays == {f.name for f in plan_fields()}


def test_table_formats_come_from_the_writers_registry(tmp_path):
    from cdpm_plan.io.writers import table_formats
    from cdpm_plan.registry import WRITERS

    assert set(table_formats()) == {"csv", "parquet"} and {"mcap", "json"} <= set(WRITERS.names())


def test_docs_list_every_schema_column():
    from cdpm_plan.schema import FIELDS

    text = (ROOT / "docs" / "outputs.md").read_text()
    for f in FIELDS:
        for c in f.columns:
            assert f"`{c}" in text or f" {c}," in text or f" {c}`" in text, c
