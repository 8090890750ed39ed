"""plan.mcap's 3D scene: Foxglove's schemas, the report's colours, the tension scale, labels, the frame tree and the
log epoch, each checked against Foxglove's own definitions or recomputed independently."""
from __future__ import annotations

import json
from dataclasses import replace
from datetime import datetime, timezone

import numpy as np
import pytest

pytest.importorskip("foxglove_schemas_protobuf", reason="pip install foxglove-schemas-protobuf (in .[test])")

from cdpm_plan.colours import OVER_RGBA, UNDER_RGBA, cable_hex, cable_rgba, hex_to_rgba, tension_rgba
from cdpm_plan.conventions import rotation_matrix
from cdpm_plan.io import scene
from cdpm_plan.io.foxglove import FIELDS, json_schema
from cdpm_plan.io.write import write_plan_outputs
from cdpm_plan.report.figures import cable_color
from cdpm_plan.statics.geometry import cable_geometry

from helpers.foxglove_check import check_message, descriptor
from helpers.report_synthetic import make_plan

EPOCH_NS = 1_781_000_000_123_456_789          # 2026-06-09 UTC, with nanoseconds


@pytest.fixture(scope="module")
def plan():
    return replace(make_plan(rate_hz=20.0, n_samples=200), created_ns=EPOCH_NS)


def _read(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        msgs: dict[str, list] = {}
        for _, channel, m in reader.iter_messages():
            msgs.setdefault(channel.topic, []).append((m.log_time, m.data))
        meta = {r.name: r.metadata for r in reader.iter_metadata()}
    return schemas, msgs, meta


@pytest.fixture(scope="module", params=["cable", "tension"])
def written(request, tmp_path_factory, plan):
    out = tmp_path_factory.mktemp("scene") / request.param
    write_plan_outputs(plan, out, scene_colour=request.param)
    return request.param, out, *_read(out / "plan.mcap")


_PROTO_KIND = {1: "double", 8: "bool", 9: "string", 12: "bytes", 7: "uint32", 13: "uint32"}


def _kind(fd) -> str:
    if fd.type == 11:
        full = fd.message_type.full_name
        kind = {"google.protobuf.Timestamp": "time", "google.protobuf.Duration": "duration"}.get(full, full)
    elif fd.type == 14:
        kind = "enum:" + ",".join(v.name for v in sorted(fd.enum_type.values, key=lambda v: v.number))
    else:
        kind = _PROTO_KIND[fd.type]
    return kind + ("[]" if fd.is_repeated else "")


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_field_table_is_foxgloves_definition(name):
    assert FIELDS[name] == [(fd.name, _kind(fd)) for fd in descriptor(name).fields]


def test_the_check_refuses_incomplete_or_mistyped_messages():
    good = {"timestamp": {"sec": 1, "nsec": 2}, "parent_frame_id": "world", "child_frame_id": "platform",
            "translation": {"x": 0, "y": 0, "z": 1.5}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}}
    d = descriptor("foxglove.FrameTransform")
    check_message(d, good)
    for bad in ({k: v for k, v in good.items() if k != "rotation"}, {**good, "extra": 1},
                {**good, "translation": {"x": 0, "y": 0, "z": "1.5"}}, {**good, "timestamp": {"sec": 1, "nsec": -1}},
                {**good, "timestamp": {"seconds": 1, "nanos": 0}}, {**good, "child_frame_id": None}):
        with pytest.raises(AssertionError):
            check_message(d, bad)
    line = {"type": 3, "pose": {"position": {"x": 0, "y": 0, "z": 0}, "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
            "thickness": 1.0, "scale_invariant": True, "points": [], "color": {"r": 0, "g": 0, "b": 0, "a": 1},
            "colors": [], "indices": []}
    with pytest.raises(AssertionError, match="enum"):          # LineType has 0, 1, 2 only
        check_message(descriptor("foxglove.LinePrimitive"), line)


def test_every_scene_message_validates_against_foxglove(written):
    colour, out, schemas, msgs, meta = written
    assert set(scene.TOPICS) <= set(msgs)
    for topic, name in scene.TOPICS.items():
        assert schemas[topic].name == name and schemas[topic].encoding == "jsonschema"
        stored = json.loads(schemas[topic].data)
        assert stored == json_schema(name)
        d = descriptor(name)
        for k, (_, data) in enumerate(msgs[topic]):
            check_message(d, json.loads(data), f"{topic}[{k}]")
    assert meta["cdpm.plan"]["scene_colour"] == colour


def test_log_times_start_at_the_plans_creation(written, plan):
    _, out, _, msgs, meta = written
    head = meta["cdpm.plan"]
    assert int(head["log_epoch_ns"]) == EPOCH_NS
    when = datetime.strptime(head["created_utc"], "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=timezone.utc)
    assert abs(when.timestamp() - EPOCH_NS / 1e9) < 1e-6
    js = json.loads((out / "plan.json").read_text())
    assert js["log_epoch_ns"] == EPOCH_NS and js["created_utc"] == head["created_utc"]
    t_plat = np.array([t for t, _ in msgs["/plan/platform"]])
    np.testing.assert_array_equal(t_plat, EPOCH_NS + np.rint(plan.t_s * 1e9).astype(np.int64))
    for t, data in msgs["/tf"]:
        stamp = json.loads(data)["timestamp"]
        assert stamp["sec"] * 10**9 + stamp["nsec"] == t
    assert msgs["/scene/static"][0][0] == EPOCH_NS + int(round(plan.t_s[0] * 1e9))


def test_frame_transform_is_the_platform_pose(written, plan):
    _, _, _, msgs, _ = written
    idx = scene.scene_samples(plan.t_s)
    assert len(msgs["/tf"]) == idx.size == len(msgs["/scene"])
    for k, (_, data) in zip(idx, msgs["/tf"]):
        m = json.loads(data)
        assert (m["parent_frame_id"], m["child_frame_id"]) == ("world", "platform")
        p = [m["translation"][a] for a in "xyz"]
        np.testing.assert_allclose(p, plan.pose[k, :3], atol=1e-8)
        x, y, z, w = (m["rotation"][a] for a in "xyzw")
        # rotation matrix of the unit quaternion, against the conventions' Rz Ry Rx
        q = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(q, rotation_matrix(plan.pose[k:k + 1, 3:6])[0], atol=1e-10)


def test_quaternions_match_the_rotation_convention():
    rng = np.random.default_rng(1)
    ang = rng.uniform(-1.2, 1.2, (20, 3))
    q = scene.quaternions(ang)
    x, y, z, w = q.T
    r = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                  np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                  np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)
    np.testing.assert_allclose(r, rotation_matrix(ang), atol=1e-12)


def _entity(message: dict, ident: str) -> dict:
    (e,) = [e for e in message["entities"] if e["id"] == ident]
    return e


def _rgba(c: dict) -> tuple:
    return (c["r"], c["g"], c["b"], c["a"])


def test_cables_are_catenaries_in_the_reports_colours_with_tension_labels(written, plan):
    colour, _, _, msgs, _ = written
    idx = scene.scene_samples(plan.t_s)
    geo = cable_geometry(plan.robot, plan.pose[idx])
    for j, (k, (_, data)) in enumerate(zip(idx, msgs["/scene"])):
        m = json.loads(data)
        lines = _entity(m, "cables")["lines"]
        texts = _entity(m, "cable_labels")["texts"]
        assert len(lines) == len(texts) == plan.robot.n_cables
        for i, (line, text) in enumerate(zip(lines, texts)):
            pts = np.array([[p[a] for a in "xyz"] for p in line["points"]])
            # the curve runs from the attachment B to the anchor A (the plan's catenary closes; 1e-6 relative text)
            np.testing.assert_allclose(pts[0], geo.attach_world_m[j, i], atol=1e-5)
            np.testing.assert_allclose(pts[-1], plan.robot.anchor_world_m[i], atol=1e-5)
            assert np.all(pts[1:-1, 2] <= np.maximum(pts[0, 2], pts[-1, 2]) + 1e-9)
            assert _rgba(line["color"]) == pytest.approx(cable_rgba(i), abs=1e-4)
            assert cable_hex(i) == cable_color(i)                     # the report draws cable i in the same colour
            name, value, unit = text["text"].split()
            assert name == plan.robot.cable_names[i] and unit == "N"
            assert float(value) == pytest.approx(plan.tension_anchor_N[k, i], abs=0.051)
            assert _rgba(text["color"]) == pytest.approx(cable_rgba(i), abs=1e-4)
            if colour == "cable":
                assert line["colors"] == []
            else:
                assert len(line["colors"]) == len(line["points"])


def test_tension_colours_follow_the_tension_along_each_cable(tmp_path, plan):
    write_plan_outputs(plan, tmp_path / "t", scene_colour="tension")
    msgs = _read(tmp_path / "t" / "plan.mcap")[1]
    lo, hi = float(plan.robot.tension_min_N.min()), float(plan.robot.tension_max_N.max())
    idx = scene.scene_samples(plan.t_s)
    for k, (_, data) in zip(idx, msgs["/scene"]):
        for i, line in enumerate(_entity(json.loads(data), "cables")["lines"]):
            got = np.array([_rgba(c) for c in line["colors"]])
            # end colours: the plan's tension at the platform and at the anchor on the stated linear scale
            for end, t in ((0, plan.tension_platform_N[k, i]), (-1, plan.tension_anchor_N[k, i])):
                np.testing.assert_allclose(got[end], tension_rgba(t, lo, hi), atol=2e-3)


def test_point_tensions_are_the_plans_end_tensions(plan):
    from cdpm_plan.cable.catenary import curve

    t = scene.point_tensions(plan.robot, plan.tx_N, plan.tz_N, plan.length_m)
    np.testing.assert_allclose(t[..., 0], plan.tension_platform_N, rtol=1e-9)
    np.testing.assert_allclose(t[..., -1], plan.tension_anchor_N, rtol=1e-9)
    # the tension's slope along the cable is the weight's component along it: dT/ds = w * sin(angle), from the
    # curve's own geometry (finite differences of the drawn points)
    k, i = 3, 2
    hz = curve(plan.tx_N[k, i], plan.tz_N[k, i], plan.length_m[k, i], plan.robot.weight_per_length_Npm[i],
               plan.robot.stiffness_N[i], scene.CURVE_POINTS)
    ds = plan.length_m[k, i] / (scene.CURVE_POINTS - 1)
    d = np.diff(hz, axis=0)
    sin = d[:, 1] / np.hypot(d[:, 0], d[:, 1])
    slope = np.diff(t[k, i]) / ds
    np.testing.assert_allclose(slope, plan.robot.weight_per_length_Npm[i] * sin, rtol=0.05, atol=1e-3)


def test_point_colours_flag_each_cables_own_limits(plan):
    robot = plan.robot
    tmin, tmax = robot.tension_min_N, robot.tension_max_N
    t = np.stack([tmin - 1.0, 0.5 * (tmin + tmax), tmax + 1.0], axis=-1)[None]     # (1, n, 3)
    c = scene.point_colours(robot, t)
    assert np.all(c[0, :, 0] == UNDER_RGBA) and np.all(c[0, :, 2] == OVER_RGBA)
    lo, hi = scene.tension_scale(robot)
    np.testing.assert_allclose(c[0, :, 1], tension_rgba(0.5 * (tmin + tmax), lo, hi))


def test_static_scene_has_anchors_path_waypoints_platform_and_legend(written, plan):
    colour, _, _, msgs, _ = written
    (_, data), = msgs["/scene/static"]
    m = json.loads(data)
    anchors = _entity(m, "anchors")
    pos = np.array([[s["pose"]["position"][a] for a in "xyz"] for s in anchors["spheres"]])
    np.testing.assert_allclose(pos, plan.robot.anchor_world_m)
    assert [t["text"] for t in anchors["texts"]] == [f"{n} anchor" for n in plan.robot.cable_names]
    np.testing.assert_allclose([_rgba(s["color"]) for s in anchors["spheres"]],
                               [hex_to_rgba(cable_color(i)) for i in range(plan.robot.n_cables)], atol=1e-4)
    path = np.array([[p[a] for a in "xyz"] for p in _entity(m, "path")["lines"][0]["points"]])
    np.testing.assert_allclose(path, plan.pose[scene.scene_samples(plan.t_s), :3], rtol=0, atol=5.1e-10)  # stored at 1e-9 m
    wp = _entity(m, "waypoints")
    # named as in the report: P0 the start, P1.. the waypoints, one back at the start not drawn twice
    poses = plan.trajectory.poses()[:, :3]
    back = np.all(np.abs(poses[1:] - poses[0]) < 1e-9, axis=1)
    assert back.any()                                   # paper_static_poses returns home
    want = ["P0"] + [f"P{k + 1}" for k in range(len(back)) if not back[k]]
    assert [t["text"] for t in wp["texts"]] == want
    wpos = np.array([[s["pose"]["position"][a] for a in "xyz"] for s in wp["spheres"]])
    np.testing.assert_allclose(wpos, np.vstack([poses[:1], poses[1:][~back]]))
    platform = _entity(m, "platform")
    assert platform["frame_id"] == "platform" and platform["frame_locked"] is True
    size = platform["cubes"][0]["size"]
    assert [size[a] for a in "xyz"] == pytest.approx(list(plan.robot.platform.size_m))
    legend = [t["text"] for t in _entity(m, "legend")["texts"]]
    if colour == "tension":
        lo, hi = scene.tension_scale(plan.robot)
        assert any(f"linear {lo:g} N to {hi:g} N" in t for t in legend)
        assert f"{hi:.4g} N" in legend and f"{lo:.4g} N" in legend
    else:
        assert any("coloured by cable" in t for t in legend)


def test_scene_messages_for_a_log_sample_by_sample(plan):
    """What an execution log calls: every sample drawn (rate None), no static part, on its own epoch."""
    got = scene.scene_messages(plan.robot, plan.t_s[:3], plan.pose[:3], plan.tx_N[:3], plan.tz_N[:3],
                               plan.length_m[:3], epoch_ns=5 * 10**9, rate_hz=None, static=False)
    assert set(got) == {"/scene", "/tf"}
    times, messages = got["/scene"]
    np.testing.assert_array_equal(times, 5 * 10**9 + np.rint(plan.t_s[:3] * 1e9).astype(np.int64))
    for data in messages:
        check_message(descriptor("foxglove.SceneUpdate"), json.loads(data))


def test_unknown_scene_colour_is_an_input_error(plan, tmp_path):
    from cdpm_plan.errors import InputError

    with pytest.raises(InputError, match="scene colour 'rainbow'"):
        write_plan_outputs(plan, tmp_path / "x", scene_colour="rainbow")
    assert not (tmp_path / "x").exists()


def test_cable_names_are_escaped_in_the_json(plan):
    robot = plan.robot
    odd = replace(robot, cables=tuple(replace(c, name=f'c"{k}%s\\') for k, c in enumerate(robot.cables)))
    got = scene.scene_messages(odd, plan.t_s[:2], plan.pose[:2], plan.tx_N[:2], plan.tz_N[:2], plan.length_m[:2],
                               epoch_ns=0, waypoints=[("start", [0, 0, 1])])
    labels = [t["text"] for t in _entity(json.loads(got["/scene"][1][0]), "cable_labels")["texts"]]
    assert labels[0].startswith('c"0%s\\ ')
    anchors = [t["text"] for t in _entity(json.loads(got["/scene/static"][1][0]), "anchors")["texts"]]
    assert anchors[1] == 'c"1%s\\ anchor'


def test_plan_cli_scene_colour_and_creation_time(tmp_path):
    """`cdpm plan --scene-colour tension`: a real plan whose scene validates, stamped with the time it was made."""
    import time

    from helpers import ROOT
    from helpers.cli import invoke

    t0 = time.time_ns()
    res = invoke("plan", ROOT / "robots" / "paper_prototype.yaml", ROOT / "trajectories" / "prototype_hop.yaml",
                 "--rate", "10", "--scene-colour", "tension", "-o", tmp_path / "hop")
    assert res.exit_code == 0, res.output
    _, msgs, meta = _read(tmp_path / "hop" / "plan.mcap")
    head = meta["cdpm.plan"]
    assert head["scene_colour"] == "tension"
    assert t0 <= int(head["log_epoch_ns"]) <= time.time_ns()
    assert msgs["/plan/platform"][0][0] == int(head["log_epoch_ns"])
    for topic, name in scene.TOPICS.items():
        for data in (d for _, d in msgs[topic]):
            check_message(descriptor(name), json.loads(data), topic)
    bad = invoke("plan", ROOT / "robots" / "paper_prototype.yaml", ROOT / "trajectories" / "prototype_hop.yaml",
                 "--scene-colour", "rainbow", "-o", tmp_path / "x")
    assert bad.exit_code == 2 and not (tmp_path / "x").exists()
