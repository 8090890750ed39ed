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
from dataclasses import dataclass
from pathlib import Path
import numpy as np

from ..errors import InputError
from ..description.robot import Robot
from ..description.trajectory import TrajectorySpec
from ..result import InputFile, Plan, PlanOptions, winch_setpoints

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


_SEP = "\x1e"   # record separator: never appears in the JSON text of numbers


def _split(text: str) -> list[bytes]:
    return [m.encode() for m in text.split(_SEP)[:-1]]


def _platform_messages(plan: Plan) -> list[bytes]:
    n = plan.n_samples
    sim = plan.sim_pose if plan.sim_pose is not None else np.full((n, 6), np.nan)
    verified = np.isfinite(plan.err_mm)
    with_pose = verified & np.all(np.isfinite(sim), axis=1)
    head = '{"t_s":%.9f,"pose":[%.12g,%.12g,%.12g,%.12g,%.12g,%.12g],"vel":[%.9g,%.9g,%.9g,%.9g,%.9g,%.9g],'
    rows = np.column_stack([plan.t_s, plan.pose, plan.vel])
    out = np.empty(n, dtype=object)
    for sel, tail, extra in (
            (~verified, '"err_mm":null,"sim_pose":null}', None),
            (verified & ~with_pose, '"err_mm":%.9g,"sim_pose":null}', [plan.err_mm]),
            (with_pose, '"err_mm":%.9g,"sim_pose":[%.12g,%.12g,%.12g,%.12g,%.12g,%.12g]}', [plan.err_mm, *sim.T])):
        idx = np.flatnonzero(sel)
        if idx.size:
            cols = rows[idx] if extra is None else np.column_stack([rows[idx], *(e[idx] for e in extra)])
            out[idx] = _split((head + tail + _SEP) * idx.size % tuple(cols.ravel().tolist()))
    return list(out)


def _cable_messages(plan: Plan) -> list[bytes]:
    n = plan.robot.n_cables

    def arr(fmt: str) -> str:
        return "[" + ",".join([fmt] * n) + "]"

    # lengths to 1e-9 m (0.001 um), forces to 1e-6 N: far below any winch's or load cell's resolution
    template = ('{"t_s":%.9f,"L_m":' + arr("%.9f") + ',"D_m":' + arr("%.9f") + ',"Tx_N":' + arr("%.6f")
                + ',"Tz_N":' + arr("%.6f") + ',"Tplat_N":' + arr("%.6f") + ',"Tanchor_N":' + arr("%.6f")
                + ',"winch_counts":' + arr("%d") + '}' + _SEP)
    values = np.column_stack([plan.t_s, plan.length_m, plan.chord_m, plan.tx_N, plan.tz_N,
                              plan.tension_platform_N, plan.tension_anchor_N, plan.winch_counts])
    return _split(template * plan.n_samples % tuple(values.ravel().tolist()))


def _quaternions(angles: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w) of R = Rz(a) Ry(b) Rx(g) for angles (..., 3)."""
    h = 0.5 * np.asarray(angles, dtype=float)
    ca, sa = np.cos(h[..., 0]), np.sin(h[..., 0])
    cb, sb = np.cos(h[..., 1]), np.sin(h[..., 1])
    cg, sg = np.cos(h[..., 2]), np.sin(h[..., 2])
    return np.stack([ca * cb * sg - sa * sb * cg, ca * sb * cg + sa * cb * sg, sa * cb * cg - ca * sb * sg,
                     ca * cb * cg + sa * sb * sg], axis=-1)


def _vec(v) -> str:
    return '{"x":%s,"y":%s,"z":%s}' % tuple(v)


_IDENTITY = '{"position":{"x":0,"y":0,"z":0},"orientation":{"x":0,"y":0,"z":0,"w":1}}'
_EMPTY = '"metadata":[],"arrows":[],"spheres":[],"cylinders":[],"triangles":[],"texts":[],"models":[]'


def _entity(ident: str, cubes: str, lines: str) -> str:
    """One foxglove.SceneEntity as JSON text with %-placeholders for its timestamp (sec, nsec)."""
    return ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"world","id":"' + ident + '","lifetime":{"sec":0,"nsec":0},'
            '"frame_locked":false,' + _EMPTY + ',"cubes":[' + cubes + '],"lines":[' + lines + ']}')


def _line(kind: int, points: str, rgba: tuple[float, float, float, float]) -> str:
    return ('{"type":%d,"pose":%s,"thickness":2.0,"scale_invariant":true,"points":[%s],'
            '"color":{"r":%g,"g":%g,"b":%g,"a":%g},"colors":[],"indices":[]}' % (kind, _IDENTITY, points, *rgba))


def _frame_line(plan: Plan) -> str:
    lo, hi = np.array(plan.robot.frame_min_m), np.array(plan.robot.frame_max_m)
    corners = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    edges = [0, 1, 1, 3, 3, 2, 2, 0, 4, 5, 5, 7, 7, 6, 6, 4, 0, 4, 1, 5, 2, 6, 3, 7]
    return _line(2, ",".join(_vec("%r" % float(c) for c in corners[k]) for k in edges), (0.6, 0.6, 0.6, 1.0))


def scene_samples(plan: Plan) -> np.ndarray:
    """Indices of the samples drawn in /scene: at most SCENE_RATE_HZ, and the last one."""
    if plan.n_samples == 0:
        return np.zeros(0, dtype=np.int64)
    dt = float(np.median(np.diff(plan.t_s))) if plan.n_samples > 1 else 1.0
    step = max(1, int(round(1.0 / (SCENE_RATE_HZ * max(dt, 1e-9)))))
    return np.unique(np.append(np.arange(0, plan.n_samples, step), plan.n_samples - 1))


def _scene_messages(plan: Plan) -> tuple[np.ndarray, list[bytes]]:
    """foxglove.SceneUpdate messages: the frame, the platform box and every cable as its elastic catenary."""
    from ..statics.geometry import cable_curves

    idx = scene_samples(plan)
    if idx.size == 0:
        return idx, []
    n = plan.robot.n_cables
    pts = cable_curves(plan.robot, plan.pose[idx], plan.tx_N[idx], plan.tz_N[idx], plan.length_m[idx],
                       CURVE_POINTS)                                           # (S, n, P, 3)
    point = _vec(["%.6g"] * 3)
    cable = _line(0, ",".join([point] * CURVE_POINTS), (0.9, 0.3, 0.1, 1.0))
    platform = ('{"pose":{"position":' + _vec(["%.9g"] * 3) + ',"orientation":{"x":%.9g,"y":%.9g,"z":%.9g,'
                '"w":%.9g}},"size":' + _vec("%r" % float(v) for v in plan.robot.platform.size_m)
                + ',"color":{"r":0.2,"g":0.4,"b":0.9,"a":0.8}}')
    template = ('{"deletions":[],"entities":[' + _entity("frame", "", _frame_line(plan)) + ","
                + _entity("platform", platform, "") + "," + _entity("cables", "", ",".join([cable] * n)) + "]}"
                + _SEP)
    t_ns = _ns(plan.t_s[idx])
    sec, nsec = t_ns // 10**9, t_ns % 10**9
    stamp = np.column_stack([sec, nsec])
    values = np.column_stack([stamp, stamp, plan.pose[idx, :3], _quaternions(plan.pose[idx, 3:]), stamp,
                              pts.reshape(idx.size, -1)])
    return t_ns, _split(template * idx.size % tuple(values.ravel().tolist()))


def write_plan_mcap(plan: Plan, path: Path, robot_yaml: bytes, trajectory_yaml: bytes) -> None:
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
        scene_t, scene_msgs = _scene_messages(plan)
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
            "smooth_tau_s": repr(float(o.smooth_tau_s)),
            "robot_name": plan.robot.name, "robot_sha256": plan.robot.sha256,
            "trajectory_name": plan.trajectory.name, "trajectory_sha256": plan.trajectory.sha256,
            "cables": ",".join(plan.robot.cable_names), "samples": str(plan.n_samples),
            "waypoint_times_s": json.dumps([float(t) for t in plan.waypoint_times_s]),
            "inputs": json.dumps([{"path": f.path, "sha256": f.sha256} for f in plan.inputs]),
            "wall_s": repr(float(plan.wall_s))}
    meta.update({f"version.{k}": str(v) for k, v in plan.versions.items()})
    return meta


def _parse_attachment(path: Path, attachments: dict, name: str, build, sha256: str):
    from ..description.load import parse_yaml

    if name not in attachments:
        raise InputError(f"{path}: attachment {name} is missing", file=str(path))
    doc = parse_yaml(attachments[name], f"{path}:{name}")
    return build(doc, f"{path}:{name}", sha256)


def _options(path: Path, meta: dict) -> PlanOptions:
    try:
        return PlanOptions(cable_model=meta["model"], objective=meta["objective"],
                           dynamic=meta.get("wrench") == "dynamic",
                           rate_hz=float(meta["rate_hz"]) if meta.get("rate_hz") else None,
                           verify_every=int(meta["verify_every"]) if meta.get("verify_every") else None,
                           smooth_tau_s=float(meta.get("smooth_tau_s", "0.5")))
    except (KeyError, ValueError) as err:
        raise InputError(f"{path}: corrupt `cdpm.plan` metadata ({err})") from err


@dataclass(frozen=True)
class PlanHeader:
    """What plan.mcap says about a plan besides its samples: the robot, trajectory, options and provenance."""

    robot: Robot
    trajectory: TrajectorySpec
    options: PlanOptions
    waypoint_times_s: np.ndarray
    inputs: tuple[InputFile, ...]
    versions: dict
    wall_s: float


def _open_error(path: Path, err: Exception) -> InputError:
    if isinstance(err, FileNotFoundError):
        return InputError(f"{path}: no such file")
    detail = str(err) or f"{type(err).__name__}: the file is empty or truncated"
    return InputError(f"{path}: not a readable MCAP file ({detail})")


def _header(path: Path, meta: dict, attachments: dict) -> PlanHeader:
    from ..description import robot_from_document, trajectory_from_document

    if meta.get("format") != "cdpm.plan/1":
        raise InputError(f"{path}: not a cdpm plan (no `cdpm.plan` metadata of format cdpm.plan/1)")
    robot = _parse_attachment(path, attachments, "robot.yaml", robot_from_document, meta.get("robot_sha256", ""))
    traj = _parse_attachment(path, attachments, "trajectory.yaml", trajectory_from_document,
                             meta.get("trajectory_sha256", ""))
    try:
        return PlanHeader(robot=robot, trajectory=traj, options=_options(path, meta),
                          waypoint_times_s=np.array(json.loads(meta.get("waypoint_times_s", "[]")), dtype=float),
                          inputs=tuple(InputFile(**d) for d in json.loads(meta.get("inputs", "[]"))),
                          versions={k[len("version."):]: v for k, v in meta.items() if k.startswith("version.")},
                          wall_s=float(meta.get("wall_s", "0") or 0))
    except (ValueError, TypeError) as err:
        raise InputError(f"{path}: corrupt `cdpm.plan` metadata ({err})") from err


def _read_header(path: Path, reader) -> PlanHeader:
    meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}.get("cdpm.plan", {})
    return _header(path, meta, {a.name: a.data for a in reader.iter_attachments()})


def read_plan_header(path: str | Path) -> PlanHeader:
    """The robot, trajectory, options and provenance of a plan.mcap, read without decoding its messages."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    try:
        with open(path, "rb") as f:
            return _read_header(path, make_reader(f))
    except (McapError, OSError, ValueError, EOFError, KeyError) as err:
        raise _open_error(path, err) from err


def read_plan_mcap(path: str | Path) -> Plan:
    """Read a plan.mcap back into a Plan (robot and trajectory rebuilt from the attachments). InputError if unusable.

    Messages are read in file order (the writer wrote them in time order) and decoded as one JSON document: about
    ten times faster than one decode per message in time order.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            head = _read_header(path, reader)
            plat, cab = [], []
            for _, channel, message in reader.iter_messages(topics=["/plan/platform", "/plan/cables"],
                                                            log_time_order=False):
                (plat if channel.topic == "/plan/platform" else cab).append(message.data)
    except (McapError, OSError, ValueError, EOFError, KeyError) as err:
        raise _open_error(path, err) from err
    robot = head.robot
    if len(plat) != len(cab):
        raise InputError(f"{path}: {len(plat)} platform samples but {len(cab)} cable samples")
    try:
        p = json.loads(b"[" + b",".join(plat) + b"]")
        c = json.loads(b"[" + b",".join(cab) + b"]")
        t_plat = np.array([m["t_s"] for m in p], dtype=float)
        t_cab = np.array([m["t_s"] for m in c], dtype=float)
        order_p, order_c = np.argsort(t_plat, kind="stable"), np.argsort(t_cab, kind="stable")
        p = [p[k] for k in order_p]
        c = [c[k] for k in order_c]
        n = robot.n_cables
        n_s = len(p)

        def col(key: str, dtype=float) -> np.ndarray:
            return np.array([m[key] for m in c], dtype=dtype).reshape(n_s, n)

        err_mm = np.array([np.nan if m["err_mm"] is None else m["err_mm"] for m in p], dtype=float)
        sim_pose = np.array([[np.nan] * 6 if m.get("sim_pose") is None else m["sim_pose"] for m in p],
                            dtype=float).reshape(n_s, 6)
        pose = np.array([m["pose"] for m in p], dtype=float).reshape(n_s, 6)
        vel = np.array([m["vel"] for m in p], dtype=float).reshape(n_s, 6)
        length = col("L_m")
        arrays = dict(chord_m=col("D_m"), tx_N=col("Tx_N"), tz_N=col("Tz_N"), tension_platform_N=col("Tplat_N"),
                      tension_anchor_N=col("Tanchor_N"), winch_counts=col("winch_counts", np.int64))
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: corrupt message ({err})") from err
    if not np.array_equal(t_plat[order_p], t_cab[order_c]):
        raise InputError(f"{path}: the platform and cable messages have different time bases")
    rad = winch_setpoints(robot, length)[0]
    return Plan(robot=robot, trajectory=head.trajectory, options=head.options, t_s=t_plat[order_p], pose=pose,
                vel=vel, acc=np.full((n_s, 6), np.nan), length_m=length, winch_rad=rad, err_mm=err_mm,
                waypoint_times_s=head.waypoint_times_s, inputs=head.inputs, versions=head.versions,
                wall_s=head.wall_s, sim_pose=sim_pose, **arrays)
