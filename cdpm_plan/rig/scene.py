"""The execution log's 3D scene (Foxglove): the platform where the measured lengths put it, the planned one beside.

At most SCENE_RATE_HZ times, from the cycles recorded while every PLC executed the plan: the winches' measured
(commanded) lengths plus the robot's ``length_offset`` are the unstrained lengths, and the forward-statics
simulator (statics.simulate.simulate_equilibrium, exact elastic catenaries, started from the planned pose of the
sample being executed) gives the platform's equilibrium pose and the cable forces. Those are drawn as plan.mcap
draws a plan (the cables as catenaries, the platform through /tf: io.scene.scene_messages); the planned pose at the
same plan time is a second, translucent box on ``/scene/planned``. Times are plan times: 0 is the run's start
(START written), log times are ``epoch_ns`` + t, with plan.mcap's epoch, so that Foxglove overlays plan and
execution. A time whose equilibrium does not converge is left out (no NaN is ever written).
"""
from __future__ import annotations

import json

import numpy as np

from ..description.robot import Robot

SCENE_RATE_HZ = 10.0
PLANNED_TOPIC = "/scene/planned"
PLANNED_RGBA = (0.55, 0.55, 0.55, 0.35)


def drawn_cycles(t_s: np.ndarray, rate_hz: float = SCENE_RATE_HZ) -> np.ndarray:
    """Indices of the cycles drawn: the first cycle at or after every 1 / rate_hz of plan time ``t_s`` (M,)
    (increasing, s), and the last one."""
    t = np.asarray(t_s, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=np.int64)
    ticks = np.arange(0.0, t[-1] + 1e-12, 1.0 / rate_hz)
    idx = np.searchsorted(t, ticks - 1e-9, side="left")
    return np.unique(np.append(idx[idx < t.size], t.size - 1))


def estimate_poses(robot: Robot, length_cmd_m: np.ndarray, start_pose: np.ndarray):
    """Equilibria for commanded lengths (S, n) m, Newton started from poses (S, 6): statics.simulate's
    SimulationResult (poses, tx_N, tz_N, converged) for the unstrained lengths L_cmd + length_offset."""
    from ..statics.simulate import simulate_equilibrium

    length = np.asarray(length_cmd_m, dtype=float) + np.asarray(robot.length_offset_m, dtype=float)[None, :]
    return simulate_equilibrium(robot, length, np.asarray(start_pose, dtype=float)), length


def _box(ident: str, log_ns: int, pose: np.ndarray, size: tuple, rgba: tuple) -> bytes:
    from ..io.scene import quaternions

    q = quaternions(np.asarray(pose[3:6], dtype=float))
    sec, nsec = divmod(int(log_ns), 10**9)
    stamp = {"sec": sec, "nsec": nsec}
    entity = {"timestamp": stamp, "frame_id": "world", "id": ident, "lifetime": {"sec": 0, "nsec": 0},
              "frame_locked": False, "metadata": [], "arrows": [], "spheres": [], "cylinders": [], "lines": [],
              "triangles": [], "texts": [], "models": [],
              "cubes": [{"pose": {"position": dict(zip("xyz", map(float, pose[:3]))),
                                  "orientation": dict(zip("xyzw", map(float, q)))},
                         "size": dict(zip("xyz", map(float, size))), "color": dict(zip("rgba", rgba))}]}
    return json.dumps({"deletions": [], "entities": [entity]}, separators=(",", ":")).encode()


def scene_topics() -> dict[str, tuple[str, dict]]:
    """topic -> (schema name, JSON schema) of the scene's channels."""
    from ..io.scene import topic_schemas          # plan.mcap's scene channels

    topics = dict(topic_schemas())
    topics[PLANNED_TOPIC] = topics["/scene"]
    return topics


def motion_scene(robot: Robot, t_s: np.ndarray, pose: np.ndarray, tx_N: np.ndarray, tz_N: np.ndarray,
                 length_m: np.ndarray, epoch_ns: int) -> dict[str, tuple[np.ndarray, list[bytes]]]:
    """The scene of a motion drawn at every given time (plan.mcap's drawing, io.scene.scene_messages): topic ->
    (log times ns, messages). The one place to switch when plan.mcap's scene changes."""
    from ..io.scene import scene_messages

    return scene_messages(robot, t_s, pose, tx_N, tz_N, length_m, epoch_ns=epoch_ns, rate_hz=None,
                          title="execution: platform estimated from the measured lengths")


def execution_scene(robot: Robot, t_s: np.ndarray, length_cmd_m: np.ndarray, start_pose: np.ndarray,
                    planned_pose: np.ndarray, epoch_ns: int = 0) -> dict[str, tuple[np.ndarray, list[bytes]]]:
    """The execution's scene at the drawn cycles: plan times t_s (M,) s since START, measured commanded lengths
    (M, n) m, Newton start poses (M, 6) (the planned pose of the sample being executed) and the planned poses at
    t_s (M, 6). Returns topic -> (log times ns, messages); empty when nothing was recorded."""
    idx = drawn_cycles(t_s)
    if idx.size == 0:
        return {}
    t = np.asarray(t_s, dtype=float)[idx]
    res, length = estimate_poses(robot, np.asarray(length_cmd_m)[idx], np.asarray(start_pose)[idx])
    ok = np.asarray(res.converged, dtype=bool) & np.all(np.isfinite(res.poses), axis=1)
    out = motion_scene(robot, t[ok], res.poses[ok], res.tx_N[ok], res.tz_N[ok], length[ok], epoch_ns) if ok.any() else {}
    log_ns = np.int64(epoch_ns) + np.rint(t * 1e9).astype(np.int64)
    size = tuple(robot.platform.size_m)
    planned = np.asarray(planned_pose, dtype=float)[idx]
    out[PLANNED_TOPIC] = (log_ns, [_box("planned_platform", n, p, size, PLANNED_RGBA) for n, p in zip(log_ns, planned)])
    return out


def read_scene(path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The platform positions of an execution log's scene: {"planned": (log times ns (K,), xyz (K, 3)),
    "estimated": (...)}, the estimated ones from /tf (world -> platform) or, without it, from the /scene box."""
    from ..io.mcapio.reader import stream_records

    rows: dict[str, list] = {"planned": [], "estimated": []}
    has_tf = False
    for topic, rec in stream_records(path):
        if topic == PLANNED_TOPIC:
            cube = json.loads(rec.data)["entities"][0]["cubes"][0]["pose"]["position"]
            rows["planned"].append((rec.log_time, [cube[k] for k in "xyz"]))
        elif topic == "/tf":
            tr = json.loads(rec.data)["translation"]
            rows["estimated"].append((rec.log_time, [tr[k] for k in "xyz"]))
            has_tf = True
        elif topic == "/scene" and not has_tf:
            ents = [e for e in json.loads(rec.data)["entities"] if e.get("id") == "platform" and e.get("cubes")]
            if ents:
                pos = ents[0]["cubes"][0]["pose"]["position"]
                rows["estimated"].append((rec.log_time, [pos[k] for k in "xyz"]))
    return {k: (np.array([t for t, _ in v], dtype=np.int64), np.array([x for _, x in v], dtype=float).reshape(-1, 3))
            for k, v in rows.items()}
