"""plan.mcap: the plan's samples as protobuf messages (Foxglove plots them), a 3D scene, the input files and provenance.

Topics (log times in integer nanoseconds from the start of the plan):
  /plan/platform  cdpm.PlatformSample   t_s, pose [x, y, z, alpha, beta, gamma], vel, acc, err_mm and sim_pose
                                        (absent where the sample was not verified)
  /plan/cables    cdpm.CableSamples     t_s and, per cable in the order of `cables` metadata: L_m, D_m, Tx_N, Tz_N,
                                        Tplat_N, Tanchor_N, winch_counts
  /scene          foxglove.SceneUpdate  frame box, platform, every cable drawn as its catenary curve (<= 10 Hz), JSON
The two sample topics are derived from cdpm_plan.schema (fields stored in MCAP, at their stored resolution); their
messages have one fixed protobuf layout, encoded and decoded by columns (cdpm_plan.io.mcapio.records).
Attachments: robot.yaml and trajectory.yaml exactly as read. Metadata `cdpm.plan`: options, hashes, versions.
This file is what `cdpm execute` streams; `read_plan_mcap` turns it back into a Plan.
"""
from __future__ import annotations

import math
import json
from dataclasses import dataclass
from pathlib import Path
import numpy as np

from ..description.robot import Robot
from ..description.trajectory import TrajectorySpec
from ..errors import InputError
from ..result import InputFile, Plan, PlanOptions
from ..schema import TIME, plan_fields, table_fields
from .fields import plan_from_fields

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


def sample_types(n_cables: int, with_optional: frozenset[str] = frozenset()):
    """The protobuf message types of /plan/platform and /plan/cables, derived from the schema: the fields stored in
    plan.mcap, always-present ones first, then those that may be absent (nullable or optional)."""
    from .mcapio.records import ProtoField, ProtoMessage

    def fields(table: str) -> list[ProtoField]:
        out = []
        for f in table_fields(table):
            if not f.in_mcap:
                continue
            count = None if (table == "platform" and f.width == 1) or f is TIME else \
                (f.width if table == "platform" else n_cables * f.width)
            out.append(ProtoField(f.key, "sfixed64" if f.dtype == "i8" else "double", count,
                                  optional=f.nullable or f.optional, description=f"{f.unit}: {f.description}"))
        return sorted(out, key=lambda p: p.optional)

    return (ProtoMessage("cdpm.PlatformSample", fields("platform"),
                         "Desired platform pose (world frame, m and rad), rates, verified error (mm)"),
            ProtoMessage("cdpm.CableSamples", fields("cable"),
                         "Per cable (order: metadata `cables`): lengths, forces, encoder counts"))


def _columns(plan: Plan, table: str, rows: slice) -> tuple[dict, dict]:
    """The stored fields of one topic for a slice of samples: message key -> values, and presence masks."""
    cols, present = {}, {}
    for f in table_fields(table):
        if not f.in_mcap:
            continue
        v = getattr(plan, f.name)
        n = rows.stop - rows.start
        if v is None:            # an absent optional field: zeros of its message width, marked absent
            cols[f.key] = np.zeros((n, f.width * (plan.robot.n_cables if table == "cable" else 1)))
            present[f.key] = np.zeros(n, dtype=bool)
            continue
        v = np.asarray(v[rows])
        if table == "cable" and f is not TIME:
            v = v.reshape(n, -1)
        cols[f.key] = v
        if f.nullable:
            present[f.key] = np.all(np.isfinite(v.reshape(n, -1)), axis=1)
    return cols, present


MCAP_BLOCK = 50_000   # samples encoded at a time: bounded memory on long plans


def write_plan_mcap(plan: Plan, path: Path, robot_yaml: bytes, trajectory_yaml: bytes,
                    progress=None) -> None:
    """Write plan.mcap (see the module docstring) from a plan at its stored resolution (`schema.quantize`).
    progress(fraction), when given, is called as the samples are written."""
    from .mcapio.records import JsonMessage
    from .mcapio.writer import McapWriter

    platform_t, cable_t = sample_types(plan.robot.n_cables)
    t_ns = _ns(plan.t_s)
    topics = {"/plan/platform": platform_t, "/plan/cables": cable_t,
              "/scene": JsonMessage("foxglove.SceneUpdate", {k: v for k, v in SCENE_SCHEMA.items() if k != "title"})}
    with McapWriter(path, topics) as w:
        n = plan.n_samples
        for start in range(0, n, MCAP_BLOCK):
            rows = slice(start, min(n, start + MCAP_BLOCK))
            msgs = [mtype.encode_many(*_columns(plan, table, rows))
                    for mtype, table in ((platform_t, "platform"), (cable_t, "cable"))]
            w.add_rows(["/plan/platform", "/plan/cables"], msgs, t_ns[rows])
            if progress is not None:
                progress(rows.stop / n)
        scene_t, scene_msgs = _scene_messages(plan)
        w.add_many("/scene", scene_msgs, scene_t.tolist())
        w.attach("robot.yaml", "application/yaml", robot_yaml)
        w.attach("trajectory.yaml", "application/yaml", trajectory_yaml)
        w.metadata("cdpm.plan", _metadata(plan))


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
        options = PlanOptions(cable_model=meta["model"], objective=meta["objective"],
                              dynamic=meta.get("wrench") == "dynamic",
                              rate_hz=float(meta["rate_hz"]) if meta.get("rate_hz") else None,
                              verify_every=int(meta["verify_every"]) if meta.get("verify_every") else None,
                              smooth_tau_s=float(meta.get("smooth_tau_s", "0.5")))
    except (KeyError, ValueError) as err:
        raise InputError(f"{path}: corrupt `cdpm.plan` metadata ({err})") from err
    if options.rate_hz is not None and not (math.isfinite(options.rate_hz) and options.rate_hz > 0):
        raise InputError(f"{path}: corrupt `cdpm.plan` metadata: rate_hz = {options.rate_hz} is not a positive "
                         f"number", file=str(path), key="rate_hz")
    return options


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


def _read_header(reader) -> PlanHeader:
    return _header(reader.path, reader.metadata().get("cdpm.plan", {}), reader.attachments())


def read_plan_header(path: str | Path) -> PlanHeader:
    """The robot, trajectory, options and provenance of a plan.mcap, read without decoding its messages."""
    from .mcapio.reader import McapReader

    with McapReader(path) as reader:
        return _read_header(reader)


def read_plan_mcap(path: str | Path) -> Plan:
    """Read a plan.mcap back into a Plan (robot and trajectory rebuilt from the attachments), every field as
    written (fields plan.mcap does not store are derived). InputError naming the file if it is unusable."""
    from .mcapio.reader import McapReader

    path = Path(path)
    with McapReader(path) as reader:
        head = _read_header(reader)
        got = reader.messages(["/plan/platform", "/plan/cables"])
    robot = head.robot
    (plat, t_plat), (cab, t_cab) = got["/plan/platform"], got["/plan/cables"]
    if len(plat) != len(cab):
        raise InputError(f"{path}: {len(plat)} platform samples but {len(cab)} cable samples", file=str(path))
    platform_t, cable_t = sample_types(robot.n_cables)
    try:
        p, p_here = platform_t.decode_many(plat)
        c, c_here = cable_t.decode_many(cab)
    except ValueError as err:
        raise InputError(f"{path}: corrupt message ({err})", file=str(path)) from err
    order_p, order_c = np.argsort(t_plat, kind="stable"), np.argsort(t_cab, kind="stable")
    if not np.array_equal(np.asarray(t_plat)[order_p], np.asarray(t_cab)[order_c]):
        raise InputError(f"{path}: the platform and cable messages have different time bases", file=str(path))
    n_s, n = len(plat), robot.n_cables
    arrays: dict[str, np.ndarray | None] = {}
    for f in plan_fields():
        if not f.in_mcap:
            continue
        src, present, order = (p, p_here, order_p) if f.table == "platform" else (c, c_here, order_c)
        v = np.asarray(src[f.key])[order]
        if f.nullable or f.optional:
            here = present[f.key][order]
            if f.optional and not here.any():
                arrays[f.name] = None
                continue
            v = np.where(here.reshape(-1, *([1] * (v.ndim - 1))), v, np.nan)
        arrays[f.name] = v.reshape(f.shape(n_s, n))
    return plan_from_fields(head, arrays)
