"""The 3D scene of a plan or an execution for Foxglove: JSON messages of Foxglove's schemas (cdpm_plan.io.foxglove).

Topics (log times: `epoch_ns` + t in ns; plan.mcap's epoch is the plan's creation time):
  /scene/static  foxglove.SceneUpdate     one message at the first time: the frame box, the anchors (spheres in
                                          the cable colours, labelled "<cable> anchor"), the path as a line, the
                                          waypoints (spheres labelled by name), the platform box in frame
                                          `platform` (frame-locked: it moves with /tf), and a legend
  /scene         foxglove.SceneUpdate     per drawn time: every cable as its elastic catenary (a chord where the
                                          numbers have no catenary) and a label "<cable> <anchor tension> N" at its
                                          middle
  /tf            foxglove.FrameTransform  per drawn time: world -> platform (the platform frame of
                                          docs/conventions.md: origin at the pose's position, R = Rz(a) Ry(b) Rx(g))
Colouring (`colour`): "cable" draws cable i in `colours.cable_rgba(i)` (the report's colours); "tension" colours
every point of every cable by its tension there, |(Tx, Tz + w s)| at unstrained length s from the platform, on
the linear scale from the smallest tension_min to the largest tension_max of the robot (`colours.tension_rgba`);
a point below its own cable's tension_min is magenta, above its tension_max red. The legend states the scale.
"""
from __future__ import annotations

import json
from typing import Sequence

import numpy as np

from ..colours import OVER_RGBA, UNDER_RGBA, cable_rgba, tension_legend, tension_rgba
from ..description.robot import Robot
from ..errors import CdpmError, InputError
from .foxglove import json_schema

SCENE_RATE_HZ = 10.0
CURVE_POINTS = 24
COLOURINGS = ("cable", "tension")
PATH_RGBA = (0.15, 0.15, 0.15, 1.0)
FRAME_RGBA = (0.6, 0.6, 0.6, 1.0)
PLATFORM_RGBA = (0.2, 0.4, 0.9, 0.6)
WAYPOINT_RGBA = (0.1, 0.1, 0.1, 1.0)
TOPICS = {"/scene/static": "foxglove.SceneUpdate", "/scene": "foxglove.SceneUpdate", "/tf": "foxglove.FrameTransform"}
_SEP = "\x1e"   # record separator: never appears in the JSON text of the messages


def topic_schemas() -> dict[str, tuple[str, dict]]:
    """topic -> (Foxglove schema name, its JSON Schema), for the MCAP channels of the scene."""
    return {topic: (name, json_schema(name)) for topic, name in TOPICS.items()}


def scene_samples(t_s: np.ndarray, rate_hz: float | None = SCENE_RATE_HZ) -> np.ndarray:
    """Indices of the samples drawn: at most rate_hz (every sample when None) and always the last one."""
    n = len(t_s)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if rate_hz is None:
        return np.arange(n)
    dt = float(np.median(np.diff(t_s))) if n > 1 else 1.0
    step = max(1, int(round(1.0 / (rate_hz * max(dt, 1e-9)))))
    return np.unique(np.append(np.arange(0, n, step), n - 1))


def log_times_ns(t_s: np.ndarray, epoch_ns: int) -> np.ndarray:
    """Log times (int64 ns since the Unix epoch) of times t_s (s) counted from epoch_ns."""
    return np.int64(epoch_ns) + np.rint(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


def quaternions(angles: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w) of R = Rz(a) Ry(b) Rx(g) for angles (..., 3) (a, b, g) in rad."""
    h = 0.5 * np.asarray(angles, dtype=float)
    ca, sa = np.cos(h[..., 0]), np.sin(h[..., 0])
    cb, sb = np.cos(h[..., 1]), np.sin(h[..., 1])
    cg, sg = np.cos(h[..., 2]), np.sin(h[..., 2])
    return np.stack([ca * cb * sg - sa * sb * cg, ca * sb * cg + sa * cb * sg, sa * cb * cg - ca * sb * sg,
                     ca * cb * cg + sa * sb * sg], axis=-1)


# ------------------------------------------------------------------------------------------ JSON text pieces
def _lit(text: str) -> str:
    """A JSON string literal safe inside a %-template."""
    return json.dumps(str(text)).replace("%", "%%")


def _num(v: float) -> str:
    return repr(float(v))


def _xyz(v, fmt: str | None = None) -> str:
    parts = [fmt] * 3 if fmt else [_num(c) for c in v]
    return '{"x":%s,"y":%s,"z":%s}' % tuple(parts)


def _rgba(c, fmt: str | None = None) -> str:
    parts = [fmt] * 4 if fmt else ["%.4g" % float(x) for x in c]
    return '{"r":%s,"g":%s,"b":%s,"a":%s}' % tuple(parts)


_IDENTITY_Q = '{"x":0,"y":0,"z":0,"w":1}'
_IDENTITY = '{"position":{"x":0,"y":0,"z":0},"orientation":' + _IDENTITY_Q + '}'
_STAMP = '{"sec":%d,"nsec":%d}'


def _at(position: str) -> str:
    return '{"position":' + position + ',"orientation":' + _IDENTITY_Q + '}'


def _entity(ident: str, frame: str, *, locked: bool = False, **prims: list[str]) -> str:
    """A foxglove.SceneEntity with %-placeholders for its timestamp (sec, nsec); prims: kind -> primitives."""
    kinds = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")
    body = ",".join('"%s":[%s]' % (k, ",".join(prims.get(k, []))) for k in kinds)
    return ('{"timestamp":' + _STAMP + ',"frame_id":' + _lit(frame) + ',"id":' + _lit(ident)
            + ',"lifetime":{"sec":0,"nsec":0},"frame_locked":' + ("true" if locked else "false")
            + ',"metadata":[],' + body + '}')


def _line(kind: int, points: str, color: str, colors: str = "", thickness: float = 2.0) -> str:
    return ('{"type":%d,"pose":%s,"thickness":%s,"scale_invariant":true,"points":[%s],"color":%s,"colors":[%s],'
            '"indices":[]}' % (kind, _IDENTITY, _num(thickness), points, color, colors))


def _text(position: str, text: str, color: str, size: float = 14.0) -> str:
    return ('{"pose":' + _at(position) + ',"billboard":true,"font_size":' + _num(size)
            + ',"scale_invariant":true,"color":' + color + ',"text":' + text + '}')


def _sphere(position, diameter: float, color) -> str:
    return ('{"pose":' + _at(_xyz(position)) + ',"size":' + _xyz([diameter] * 3) + ',"color":' + _rgba(color) + '}')


def _update(entities: Sequence[str]) -> str:
    return '{"deletions":[],"entities":[' + ",".join(entities) + ']}'


def _fill(template: str, values: np.ndarray) -> list[bytes]:
    """template (one message, %-placeholders) filled once per row of values: the encoded messages."""
    if len(values) == 0:
        return []
    text = (template + _SEP) * len(values) % tuple(np.asarray(values, dtype=object).ravel().tolist())
    return [m.encode() for m in text.split(_SEP)[:-1]]


# ------------------------------------------------------------------------------------------------ the scene
def _curves(robot: Robot, pose, tx, tz, length) -> tuple[np.ndarray, np.ndarray]:
    """Cable points (S, n, P, 3) and the unstrained length hanging freely (S, n) (from B to A, or to E)."""
    from ..statics.geometry import cable_curves, cable_geometry

    hanging = length
    if robot.has_pulleys:
        from ..cable.pulley import hanging_length

        hanging = hanging_length(tx, tz, length, robot.weight_per_length_Npm, robot.stiffness_N,
                                 robot.pulley_radius_m, robot.pulley_sign)
    try:
        pts = cable_curves(robot, pose, tx, tz, length, CURVE_POINTS)
    except CdpmError:      # numbers without a catenary (an approximate model's slack cable): chords for all
        pts = np.full(tx.shape + (CURVE_POINTS, 3), np.nan)
    bad = ~np.all(np.isfinite(pts), axis=(-1, -2))
    if bad.any():
        geo = cable_geometry(robot, pose)
        s = np.linspace(0.0, 1.0, CURVE_POINTS)[:, None]
        chord = geo.attach_world_m[..., None, :] + s * (robot.anchor_world_m[None] - geo.attach_world_m)[..., None, :]
        pts = np.where(bad[..., None, None], chord, pts)
    return pts, np.asarray(hanging, dtype=float)


def point_tensions(robot: Robot, tx_N: np.ndarray, tz_N: np.ndarray, hanging_m: np.ndarray,
                   n_points: int = CURVE_POINTS) -> np.ndarray:
    """Tension (N) at n_points equally spaced in unstrained length from the platform (first) to the anchor end
    (last) of every cable: |(Tx, Tz + w s)| (the cable's weight w s below the point adds to the vertical pull)."""
    s = np.asarray(hanging_m)[..., None] * np.linspace(0.0, 1.0, n_points)
    w = np.asarray(robot.weight_per_length_Npm)[:, None]
    return np.hypot(np.asarray(tx_N)[..., None], np.asarray(tz_N)[..., None] + w * s)


def tension_scale(robot: Robot) -> tuple[float, float]:
    """The tension colour scale's ends (N): the smallest tension_min and the largest tension_max of the robot."""
    return float(np.min(robot.tension_min_N)), float(np.max(robot.tension_max_N))


def point_colours(robot: Robot, tension_N: np.ndarray) -> np.ndarray:
    """RGBA (..., n, P, 4) of point tensions (..., n, P) on the robot's scale; beyond a cable's own limits:
    UNDER_RGBA / OVER_RGBA."""
    lo, hi = tension_scale(robot)
    out = tension_rgba(tension_N, lo, hi)
    tmin = np.asarray(robot.tension_min_N)[:, None]
    tmax = np.asarray(robot.tension_max_N)[:, None]
    with np.errstate(invalid="ignore"):
        out[~(tension_N >= tmin)] = UNDER_RGBA
        out[tension_N > tmax] = OVER_RGBA
    return out


def static_scene(robot: Robot, path_xyz: np.ndarray, waypoints: Sequence[tuple[str, Sequence[float]]],
                 log_ns: int, colour: str = "cable", title: str = "") -> bytes:
    """The /scene/static message: frame, anchors, path (points (N, 3), m), waypoints ((name, xyz) pairs), the
    platform box in frame `platform`, and the legend (title, the colouring and its scale)."""
    if colour not in COLOURINGS:
        raise InputError(f"scene colour {colour!r}: one of {', '.join(COLOURINGS)}", key="scene_colour")
    lo, hi = np.asarray(robot.frame_min_m, dtype=float), np.asarray(robot.frame_max_m, dtype=float)
    corners = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    edges = [0, 1, 1, 3, 3, 2, 2, 0, 4, 5, 5, 7, 7, 6, 6, 4, 0, 4, 1, 5, 2, 6, 3, 7]
    frame = _line(2, ",".join(_xyz(corners[k]) for k in edges), _rgba(FRAME_RGBA), thickness=1.0)
    size = float(np.max(hi - lo)) if np.all(np.isfinite(hi - lo)) else 1.0
    anchors = robot.anchor_world_m
    a_spheres = [_sphere(anchors[i], 0.012 * size, cable_rgba(i)) for i in range(robot.n_cables)]
    a_texts = [_text(_xyz(anchors[i] + [0, 0, 0.02 * size]), _lit(f"{name} anchor"), _rgba(cable_rgba(i)), 12)
               for i, name in enumerate(robot.cable_names)]
    path = np.asarray(path_xyz, dtype=float).reshape(-1, 3)
    path_line = _line(0, ",".join(_xyz(p) for p in path), _rgba(PATH_RGBA), thickness=2.0) if len(path) > 1 else None
    wp_spheres = [_sphere(xyz, 0.008 * size, WAYPOINT_RGBA) for _, xyz in waypoints]
    wp_texts = [_text(_xyz(np.asarray(xyz, dtype=float) + [0, 0, 0.015 * size]), _lit(name), _rgba(WAYPOINT_RGBA),
                      13) for name, xyz in waypoints]
    half = np.asarray(robot.platform.size_m, dtype=float)
    platform = '{"pose":' + _IDENTITY + ',"size":' + _xyz(half) + ',"color":' + _rgba(PLATFORM_RGBA) + '}'
    legend = _legend(robot, colour, title, hi + [0.0, 0.0, 0.05 * size], 0.045 * size)
    entities = [_entity("frame", "world", lines=[frame]),
                _entity("anchors", "world", spheres=a_spheres, texts=a_texts),
                _entity("path", "world", lines=[path_line] if path_line else []),
                _entity("waypoints", "world", spheres=wp_spheres, texts=wp_texts),
                _entity("platform", "platform", locked=True, cubes=[platform],
                        texts=[_text(_xyz([0.0, 0.0, 0.5 * half[2] + 0.01 * size]), '"platform"',
                                     _rgba(PLATFORM_RGBA[:3] + (1.0,)), 12)]),
                _entity("legend", "world", texts=legend)]
    stamp = (int(log_ns) // 10**9, int(log_ns) % 10**9)
    return (_update(entities) % (stamp * len(entities))).encode()


def _legend(robot: Robot, colour: str, title: str, top: np.ndarray, step: float) -> list[str]:
    black = _rgba((0.0, 0.0, 0.0, 1.0))
    rows = [(title, black)] if title else []
    if colour == "cable":
        rows.append(("cables coloured by cable (scene colour: cable)", black))
    else:
        lo, hi = tension_scale(robot)
        rows.append((f"cables coloured by tension, linear {lo:g} N to {hi:g} N (scene colour: tension)", black))
        rows += [(f"{v:.4g} N", _rgba(c)) for v, c in reversed(tension_legend(lo, hi, 5))]
        rows += [("below the cable's tension_min", _rgba(UNDER_RGBA)), ("above the cable's tension_max",
                                                                         _rgba(OVER_RGBA))]
    return [_text(_xyz(top - [0.0, 0.0, k * step]), _lit(text), color, 13) for k, (text, color) in enumerate(rows)]


def cable_scene(robot: Robot, pose: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray, length_m: np.ndarray,
                log_ns: np.ndarray, colour: str = "cable", tension_anchor_N: np.ndarray | None = None) -> list[bytes]:
    """The /scene messages, one per row: pose (S, 6); tx_N, tz_N, length_m (S, n) the cable's pull on the platform
    and unstrained length; log_ns (S,) log times. Labels give the anchor-end tension (tension_anchor_N, (S, n);
    computed from the forces when None)."""
    if colour not in COLOURINGS:
        raise InputError(f"scene colour {colour!r}: one of {', '.join(COLOURINGS)}", key="scene_colour")
    pose, tx, tz, length = (np.asarray(a, dtype=float) for a in (pose, tx_N, tz_N, length_m))
    if pose.shape[0] == 0:
        return []
    if not np.all(np.isfinite(pose)):
        raise InputError("scene: a pose is not finite", sample=int(np.flatnonzero(~np.isfinite(pose).all(1))[0]))
    n, S = robot.n_cables, pose.shape[0]
    pts, hanging = _curves(robot, pose, tx, tz, length)                         # (S, n, P, 3)
    tension = point_tensions(robot, tx, tz, hanging)                            # (S, n, P)
    t_label = tension[..., -1] if tension_anchor_N is None else np.asarray(tension_anchor_N, dtype=float)
    mid = pts[:, :, CURVE_POINTS // 2]
    point = _xyz(None, "%.6g")
    lines, texts = [], []
    for i, name in enumerate(robot.cable_names):
        colours = ""
        if colour == "tension":
            colours = ",".join([_rgba(None, "%.3g")] * CURVE_POINTS)
        lines.append(_line(0, ",".join([point] * CURVE_POINTS), _rgba(cable_rgba(i)), colours))
        texts.append(_text(point, _lit(name)[:-1] + ' %.1f N"', _rgba(cable_rgba(i)), 12))
    template = _update([_entity("cables", "world", lines=lines), _entity("cable_labels", "world", texts=texts)])
    sec, nsec = np.asarray(log_ns) // 10**9, np.asarray(log_ns) % 10**9
    stamp = np.column_stack([sec, nsec]).astype(object)
    if colour == "tension":
        rgba = point_colours(robot, tension)                                    # (S, n, P, 4)
        per_line = np.concatenate([pts.reshape(S, n, -1), rgba.reshape(S, n, -1)], axis=2).reshape(S, -1)
    else:
        per_line = pts.reshape(S, -1)
    label = np.concatenate([mid, np.nan_to_num(t_label, nan=0.0)[..., None]], axis=2).reshape(S, -1)
    values = np.concatenate([stamp, per_line.astype(object), stamp, label.astype(object)], axis=1)
    return _fill(template, values)


def frame_transforms(pose: np.ndarray, log_ns: np.ndarray) -> list[bytes]:
    """/tf messages world -> platform, one per pose (S, 6) at log times log_ns (S,)."""
    pose = np.asarray(pose, dtype=float)
    template = ('{"timestamp":' + _STAMP + ',"parent_frame_id":"world","child_frame_id":"platform",'
                '"translation":' + _xyz(None, "%.9g") + ',"rotation":{"x":%.12g,"y":%.12g,"z":%.12g,"w":%.12g}}')
    sec, nsec = np.asarray(log_ns) // 10**9, np.asarray(log_ns) % 10**9
    values = np.column_stack([np.column_stack([sec, nsec]).astype(object), pose[:, :3].astype(object),
                              quaternions(pose[:, 3:6]).astype(object)])
    return _fill(template, values)


def scene_messages(robot: Robot, t_s: np.ndarray, pose: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray,
                   length_m: np.ndarray, *, epoch_ns: int, colour: str = "cable",
                   waypoints: Sequence[tuple[str, Sequence[float]]] = (), tension_anchor_N: np.ndarray | None = None,
                   rate_hz: float | None = SCENE_RATE_HZ, title: str = "",
                   static: bool = True) -> dict[str, tuple[np.ndarray, list[bytes]]]:
    """The scene of a motion (module docstring): topic -> (log times ns, encoded messages). t_s (N,) s from
    epoch_ns (ns since the Unix epoch); pose (N, 6); tx_N, tz_N, length_m (N, n). Drawn at most rate_hz (None:
    every sample). static=False leaves out /scene/static (for a log that writes it once, e.g. sample by sample)."""
    idx = scene_samples(np.asarray(t_s, dtype=float), rate_hz)
    log_ns = log_times_ns(np.asarray(t_s, dtype=float)[idx], epoch_ns)
    pose = np.asarray(pose, dtype=float)
    out: dict[str, tuple[np.ndarray, list[bytes]]] = {}
    if static and idx.size:
        out["/scene/static"] = (log_ns[:1], [static_scene(robot, pose[idx, :3], waypoints, int(log_ns[0]), colour,
                                                          title)])
    t_anchor = None if tension_anchor_N is None else np.asarray(tension_anchor_N)[idx]
    out["/scene"] = (log_ns, cable_scene(robot, pose[idx], np.asarray(tx_N)[idx], np.asarray(tz_N)[idx],
                                         np.asarray(length_m)[idx], log_ns, colour, t_anchor))
    out["/tf"] = (log_ns, frame_transforms(pose[idx], log_ns))
    return out
