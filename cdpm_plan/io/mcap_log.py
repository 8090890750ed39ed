"""plan.mcap: the plan as JSON messages (Foxglove plots them), a 3D scene, the input files and provenance.

Topics (log times in integer nanoseconds from the start of the plan):
  /plan/platform  cdpm.PlatformSample   t_s, pose [x, y, z, alpha, beta, gamma], vel, err_mm (null if not verified)
  /plan/cables    cdpm.CableSamples     t_s and, per cable in the order of `cables` metadata: L_m, D_m, Tx_N, Tz_N,
                                        Tplat_N, Tanchor_N, winch_counts
  /scene          foxglove.SceneUpdate  frame box, platform, every cable drawn as its catenary curve (<= 10 Hz)
Attachments: robot.yaml and trajectory.yaml exactly as read. Metadata `cdpm.plan`: options, hashes, versions.
This file is what `cdpm execute` streams; `read_plan_mcap` turns it back into a Plan.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError
from ..result import InputFile, Plan, PlanOptions

PLATFORM_SCHEMA = {
    "title": "cdpm.PlatformSample",
    "description": "Desired platform pose (world frame, m and rad) and verified positioning error (mm)",
    "type": "object",
    "properties": {
        "t_s": {"type": "number"},
        "pose": {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6},
        "vel": {"type": "array", "items": {"type": "number"}, "minItems": 6, "maxItems": 6},
        "err_mm": {"type": ["number", "null"]},
        "sim_pose": {"type": ["array", "null"], "items": {"type": "number"}},
    },
}
_ARR = {"type": "array", "items": {"type": "number"}}
CABLE_SCHEMA = {
    "title": "cdpm.CableSamples",
    "description": "Per cable (order: metadata `cables`): unstrained length L_m, chord D_m, pull on the platform "
                   "Tx_N (horizontal, toward the anchor) and Tz_N (up), tensions at platform and anchor, counts",
    "type": "object",
    "properties": {"t_s": {"type": "number"}, "L_m": _ARR, "D_m": _ARR, "Tx_N": _ARR, "Tz_N": _ARR,
                   "Tplat_N": _ARR, "Tanchor_N": _ARR, "winch_counts": {"type": "array", "items": {"type": "integer"}}},
}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_TIME = {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}}
SCENE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": _TIME,
            "frame_locked": {"type": "boolean"}, "metadata": {"type": "array"},
            "cubes": {"type": "array", "items": {"type": "object", "properties": {
                "pose": _POSE, "size": _VEC3, "color": _COLOR}}},
            "lines": {"type": "array", "items": {"type": "object", "properties": {
                "type": {"type": "integer"}, "pose": _POSE, "thickness": {"type": "number"},
                "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": _VEC3},
                "color": _COLOR, "colors": {"type": "array"}, "indices": {"type": "array"}}}},
            "arrows": {"type": "array"}, "spheres": {"type": "array"}, "cylinders": {"type": "array"},
            "triangles": {"type": "array"}, "texts": {"type": "array"}, "models": {"type": "array"},
        }}},
    },
}

SCENE_RATE_HZ = 10.0
CURVE_POINTS = 24


def _ns(t_s: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t_s) * 1e9).astype(np.int64)


def _num(x: float) -> str:
    return repr(float(x))


def _platform_messages(plan: Plan) -> list[bytes]:
    rows = np.column_stack([plan.t_s, plan.pose, plan.vel]).tolist()
    sim = plan.sim_pose.tolist() if plan.sim_pose is not None else [None] * plan.n_samples
    out = []
    for row, e, s in zip(rows, plan.err_mm.tolist(), sim):
        verified = e == e
        e_txt = repr(e) if verified else "null"
        s_txt = "[%r,%r,%r,%r,%r,%r]" % tuple(s) if verified and s is not None else "null"
        out.append(('{"t_s":%r,"pose":[%r,%r,%r,%r,%r,%r],"vel":[%r,%r,%r,%r,%r,%r],"err_mm":%s,"sim_pose":%s}'
                    % (*row, e_txt, s_txt)).encode())
    return out


def _cable_messages(plan: Plan) -> list[bytes]:
    n = plan.robot.n_cables
    arr = "[" + ",".join(["%r"] * n) + "]"
    ints = "[" + ",".join(["%d"] * n) + "]"
    template = ('{"t_s":%r,"L_m":' + arr + ',"D_m":' + arr + ',"Tx_N":' + arr + ',"Tz_N":' + arr
                + ',"Tplat_N":' + arr + ',"Tanchor_N":' + arr + ',"winch_counts":' + ints + '}')
    floats = np.column_stack([plan.t_s, plan.length_m, plan.chord_m, plan.tx_N, plan.tz_N,
                              plan.tension_platform_N, plan.tension_anchor_N]).tolist()
    counts = plan.winch_counts.tolist()
    return [(template % (*f, *c)).encode() for f, c in zip(floats, counts)]


def _quaternion(angles: np.ndarray) -> dict:
    """Unit quaternion of R = Rz(a) Ry(b) Rx(g)."""
    a, b, g = (0.5 * float(v) for v in angles)
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    return {"w": ca * cb * cg + sa * sb * sg, "x": ca * cb * sg - sa * sb * cg,
            "y": ca * sb * cg + sa * cb * sg, "z": sa * cb * cg - ca * sb * sg}


def _p(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


_IDENTITY = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def _entity(t_ns: int, ident: str, cubes=(), lines=()) -> dict:
    return {"timestamp": {"sec": int(t_ns // 10**9), "nsec": int(t_ns % 10**9)}, "frame_id": "world", "id": ident,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [], "arrows": [],
            "cubes": list(cubes), "spheres": [], "cylinders": [], "lines": list(lines), "triangles": [],
            "texts": [], "models": []}


def _frame_lines(plan: Plan) -> dict:
    lo, hi = np.array(plan.robot.frame_min_m), np.array(plan.robot.frame_max_m)
    corners = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    edges = [0, 1, 1, 3, 3, 2, 2, 0, 4, 5, 5, 7, 7, 6, 6, 4, 0, 4, 1, 5, 2, 6, 3, 7]
    return {"type": 2, "pose": _IDENTITY, "thickness": 2.0, "scale_invariant": True,
            "points": [_p(corners[k]) for k in edges], "color": {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0},
            "colors": [], "indices": []}


CurveFn = Callable[[Plan, int], np.ndarray]


def _scene_messages(plan: Plan, curves: CurveFn | None) -> tuple[np.ndarray, list[bytes]]:
    """Scene updates at <= SCENE_RATE_HZ; curves(plan, k) gives (n_cables, n_points, 3) world points at sample k."""
    if plan.n_samples == 0:
        return np.zeros(0, dtype=np.int64), []
    step = max(1, int(round((1.0 / SCENE_RATE_HZ) / max(np.median(np.diff(plan.t_s)), 1e-9)))) \
        if plan.n_samples > 1 else 1
    idx = np.unique(np.append(np.arange(0, plan.n_samples, step), plan.n_samples - 1))
    size = plan.robot.platform.size_m
    frame = _frame_lines(plan)
    out = []
    for k in idx:
        t_ns = int(_ns(plan.t_s[k]))
        pose = plan.pose[k]
        platform = {"pose": {"position": _p(pose[:3]), "orientation": _quaternion(pose[3:])},
                    "size": _p(size), "color": {"r": 0.2, "g": 0.4, "b": 0.9, "a": 0.8}}
        lines = [frame]
        if curves is not None:
            pts = curves(plan, int(k))
            for i in range(plan.robot.n_cables):
                lines.append({"type": 0, "pose": _IDENTITY, "thickness": 2.0, "scale_invariant": True,
                              "points": [_p(q) for q in pts[i]], "color": {"r": 0.9, "g": 0.3, "b": 0.1, "a": 1.0},
                              "colors": [], "indices": []})
        update = {"deletions": [], "entities": [_entity(t_ns, "frame", lines=[lines[0]]),
                                                _entity(t_ns, "platform", cubes=[platform]),
                                                _entity(t_ns, "cables", lines=lines[1:])]}
        out.append(json.dumps(update, separators=(",", ":")).encode())
    return _ns(plan.t_s[idx]), out


def write_plan_mcap(plan: Plan, path: Path, robot_yaml: bytes, trajectory_yaml: bytes,
                    curves: CurveFn | None = None) -> None:
    """Write plan.mcap (see the module docstring)."""
    from mcap.writer import CompressionType, Writer

    t_ns = _ns(plan.t_s)
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="cdpm")
        channels = {}
        for topic, schema in (("/plan/platform", PLATFORM_SCHEMA), ("/plan/cables", CABLE_SCHEMA),
                              ("/scene", SCENE_SCHEMA)):
            sid = w.register_schema(name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode())
            channels[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        for topic, msgs, times in (("/plan/platform", _platform_messages(plan), t_ns),
                                   ("/plan/cables", _cable_messages(plan), t_ns)):
            ch = channels[topic]
            for seq, (m, t) in enumerate(zip(msgs, times.tolist())):
                w.add_message(channel_id=ch, log_time=t, data=m, publish_time=t, sequence=seq)
        scene_t, scene_msgs = _scene_messages(plan, curves)
        for seq, (m, t) in enumerate(zip(scene_msgs, scene_t.tolist())):
            w.add_message(channel_id=channels["/scene"], log_time=t, data=m, publish_time=t, sequence=seq)
        w.add_attachment(create_time=0, log_time=0, name="robot.yaml", media_type="application/yaml",
                         data=robot_yaml)
        w.add_attachment(create_time=0, log_time=0, name="trajectory.yaml", media_type="application/yaml",
                         data=trajectory_yaml)
        w.add_metadata("cdpm.plan", _metadata(plan))
        w.finish()


def _metadata(plan: Plan) -> dict[str, str]:
    o = plan.options
    meta = {"format": "cdpm.plan/1", "model": o.cable_model, "objective": o.objective,
            "wrench": "dynamic" if o.dynamic else "quasi-static", "rate_hz": "" if o.rate_hz is None else repr(o.rate_hz),
            "verify_every": "" if o.verify_every is None else str(o.verify_every),
            "robot_name": plan.robot.name, "robot_sha256": plan.robot.sha256,
            "trajectory_name": plan.trajectory.name, "trajectory_sha256": plan.trajectory.sha256,
            "cables": ",".join(plan.robot.cable_names), "samples": str(plan.n_samples),
            "waypoint_times_s": json.dumps([float(t) for t in plan.waypoint_times_s]),
            "inputs": json.dumps([{"path": f.path, "sha256": f.sha256} for f in plan.inputs]),
            "wall_s": repr(float(plan.wall_s))}
    meta.update({f"version.{k}": str(v) for k, v in plan.versions.items()})
    return meta


def read_plan_mcap(path: str | Path) -> Plan:
    """Read a plan.mcap back into a Plan (robot and trajectory rebuilt from the attachments). InputError if unusable."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from ..description import robot_from_document, trajectory_from_document
    from ..description.load import _UniqueKeyLoader
    import yaml

    path = Path(path)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {}
            for m in reader.iter_metadata():
                if m.name == "cdpm.plan":
                    meta = dict(m.metadata)
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            plat, cab = [], []
            for _, channel, message in reader.iter_messages(topics=["/plan/platform", "/plan/cables"]):
                (plat if channel.topic == "/plan/platform" else cab).append(message.data)
    except FileNotFoundError as err:
        raise InputError(f"{path}: no such file") from err
    except (McapError, OSError, ValueError, EOFError) as err:
        raise InputError(f"{path}: not a readable MCAP file ({err})") from err
    if meta.get("format") != "cdpm.plan/1":
        raise InputError(f"{path}: not a cdpm plan (no `cdpm.plan` metadata of format cdpm.plan/1)")
    for name in ("robot.yaml", "trajectory.yaml"):
        if name not in attachments:
            raise InputError(f"{path}: attachment {name} is missing")
    robot = robot_from_document(yaml.load(attachments["robot.yaml"].decode(), Loader=_UniqueKeyLoader),  # noqa: S506
                                f"{path}:robot.yaml", meta.get("robot_sha256", ""))
    traj = trajectory_from_document(yaml.load(attachments["trajectory.yaml"].decode(),  # noqa: S506
                                              Loader=_UniqueKeyLoader),
                                    f"{path}:trajectory.yaml", meta.get("trajectory_sha256", ""))
    try:
        p = [json.loads(b) for b in plat]
        c = [json.loads(b) for b in cab]
    except ValueError as err:
        raise InputError(f"{path}: corrupt message ({err})") from err
    if len(p) != len(c):
        raise InputError(f"{path}: {len(p)} platform samples but {len(c)} cable samples")
    n = robot.n_cables

    def col(key: str, dtype=float) -> np.ndarray:
        a = np.array([m[key] for m in c], dtype=dtype)
        return a.reshape(len(c), n)

    err_mm = np.array([np.nan if m["err_mm"] is None else m["err_mm"] for m in p], dtype=float)
    sim_pose = np.array([[np.nan] * 6 if m.get("sim_pose") is None else m["sim_pose"] for m in p],
                        dtype=float).reshape(len(p), 6)
    options = PlanOptions(cable_model=meta["model"], objective=meta["objective"],
                          dynamic=meta.get("wrench") == "dynamic",
                          rate_hz=float(meta["rate_hz"]) if meta.get("rate_hz") else None,
                          verify_every=int(meta["verify_every"]) if meta.get("verify_every") else None)
    length = col("L_m")
    rad = np.full(length.shape, np.nan)
    for i, cable in enumerate(robot.cables):
        if cable.winch is not None:
            rad[:, i] = length[:, i] / cable.winch.drum_radius_m
    return Plan(robot=robot, trajectory=traj, options=options,
                t_s=np.array([m["t_s"] for m in p], dtype=float),
                pose=np.array([m["pose"] for m in p], dtype=float).reshape(len(p), 6),
                vel=np.array([m["vel"] for m in p], dtype=float).reshape(len(p), 6),
                acc=np.full((len(p), 6), np.nan),
                length_m=length, chord_m=col("D_m"), tx_N=col("Tx_N"), tz_N=col("Tz_N"),
                tension_platform_N=col("Tplat_N"), tension_anchor_N=col("Tanchor_N"),
                winch_rad=rad, winch_counts=col("winch_counts", np.int64), err_mm=err_mm,
                waypoint_times_s=np.array(json.loads(meta.get("waypoint_times_s", "[]")), dtype=float),
                inputs=tuple(InputFile(**d) for d in json.loads(meta.get("inputs", "[]"))),
                versions={k[len("version."):]: v for k, v in meta.items() if k.startswith("version.")},
                wall_s=float(meta.get("wall_s", "0") or 0), sim_pose=sim_pose)
