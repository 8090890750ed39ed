"""plan.mcap: the plan's samples as protobuf messages (Foxglove plots them), a 3D scene, the input files and provenance.

Log times are integer nanoseconds since the Unix epoch: the plan's creation time (metadata `log_epoch_ns` and
`created_utc`, the same in plan.json) plus the sample's t_s, so Foxglove shows when the plan was made.
Topics:
  /plan/platform  cdpm.PlatformSample   t_s, pose [x, y, z, alpha, beta, gamma], vel, acc, err_mm and sim_pose
                                        (absent where the sample was not verified)
  /plan/cables    cdpm.CableSamples     t_s and, per cable in the order of `cables` metadata: L_m, D_m, Tx_N, Tz_N,
                                        Tplat_N, Tanchor_N, winch_counts
  /scene/static, /scene, /tf            the 3D scene (<= 10 Hz), Foxglove's JSON schemas: cdpm_plan.io.scene
The two sample topics are derived from cdpm_plan.schema (fields stored in MCAP, at their stored resolution); their
messages have one fixed protobuf layout, encoded and decoded by columns (cdpm_plan.io.mcapio.records).
Attachments: robot.yaml and trajectory.yaml exactly as read. Metadata `cdpm.plan`: options, hashes, versions,
the log epoch and the scene's colouring (`scene_colour`). This file is what `cdpm execute` streams;
`read_plan_mcap` turns it back into a Plan.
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

def _ns(t_s: np.ndarray) -> np.ndarray:
    return np.rint(np.asarray(t_s) * 1e9).astype(np.int64)


def plan_scene(plan: Plan, colour: str = "cable") -> dict[str, tuple[np.ndarray, list[bytes]]]:
    """The scene topics of a plan (cdpm_plan.io.scene) on the plan's log epoch, its waypoints named as in the
    report: P0 the start (a waypoint back at the start is not drawn again), P1, P2, ..."""
    from ..report.analysis import waypoint_labels
    from .scene import scene_messages

    waypoints = [("P0", list(plan.trajectory.start[:3]))]
    waypoints += [(name, list(w.pose[:3])) for w, name in zip(plan.trajectory.waypoints, waypoint_labels(plan))
                  if name != "P0"]
    return scene_messages(plan.robot, plan.t_s, plan.pose, plan.tx_N, plan.tz_N, plan.length_m,
                          epoch_ns=plan.created_ns, colour=colour, waypoints=waypoints,
                          tension_anchor_N=plan.tension_anchor_N,
                          title=f"{plan.robot.name} / {plan.trajectory.name} ({plan.options.cable_model} model)")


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
                    progress=None, scene_colour: str = "cable") -> None:
    """Write plan.mcap (see the module docstring) from a plan at its stored resolution (`schema.quantize`).
    progress(fraction), when given, is called as the samples are written; scene_colour: "cable" or "tension"
    (cdpm_plan.io.scene)."""
    from .mcapio.records import JsonMessage
    from .mcapio.writer import McapWriter
    from .scene import topic_schemas

    platform_t, cable_t = sample_types(plan.robot.n_cables)
    t_ns = np.int64(plan.created_ns) + _ns(plan.t_s)
    topics = {"/plan/platform": platform_t, "/plan/cables": cable_t,
              **{topic: JsonMessage(name, {k: v for k, v in schema.items() if k != "title"})
                 for topic, (name, schema) in topic_schemas().items()}}
    scene = plan_scene(plan, scene_colour)      # before writing: a bad option leaves no file behind
    with McapWriter(path, topics) as w:
        n = plan.n_samples
        for start in range(0, n, MCAP_BLOCK):
            rows = slice(start, min(n, start + MCAP_BLOCK))
            msgs = [mtype.encode_many(*_columns(plan, table, rows))
                    for mtype, table in ((platform_t, "platform"), (cable_t, "cable"))]
            w.add_rows(["/plan/platform", "/plan/cables"], msgs, t_ns[rows])
            if progress is not None:
                progress(rows.stop / n)
        for topic, (times, msgs) in scene.items():
            w.add_many(topic, msgs, times.tolist())
        w.attach("robot.yaml", "application/yaml", robot_yaml)
        w.attach("trajectory.yaml", "application/yaml", trajectory_yaml)
        w.metadata("cdpm.plan", {**_metadata(plan), "scene_colour": scene_colour})


def created_utc(ns: int) -> str:
    """ns since the Unix epoch as ISO 8601 UTC text with microseconds, e.g. 2026-12-15T10:42:43.123456Z."""
    from datetime import datetime, timezone

    when = datetime.fromtimestamp(int(ns) // 10**9, tz=timezone.utc).replace(microsecond=int(ns) % 10**9 // 1000)
    return when.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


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
            "wall_s": repr(float(plan.wall_s)),
            "log_epoch_ns": str(int(plan.created_ns)), "created_utc": created_utc(plan.created_ns)}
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
    created_ns: int = 0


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
                          wall_s=float(meta.get("wall_s", "0") or 0),
                          created_ns=int(meta.get("log_epoch_ns", "0") or 0))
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
