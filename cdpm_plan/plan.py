"""The planner: trajectory -> required wrench -> sag-aware tension distribution -> unstrained lengths ->
winch setpoints -> verification with the exact forward-statics simulator. No file I/O, no printing."""
from __future__ import annotations

import re
import time
from typing import Callable

import numpy as np

from .description.load import MIN_RATE_HZ
from .description.robot import Robot
from .description.trajectory import TrajectorySpec
from .errors import CableModelError, InfeasiblePlanError, InputError, located
from .registry import CABLE_MODELS
from .actuators import check_actuators
from .verdict import check_min_frequency, check_min_margin
from .result import InputFile, Plan, PlanOptions, commanded_length, winch_setpoints

ProgressFn = Callable[[str, float], None]

CHUNK_SAMPLES = 20_000       # statics are solved in chunks: bounded memory, progress, smooth continuation
MAX_DURATION_S = 1e9         # a plan's times are int64 nanoseconds in plan.mcap (at most 9.2e9 s)
MIN_VERIFIED = 200           # default verification covers the path with at least this many samples
# The truth simulator starts away from the desired pose and from no planned force, so that a verified error is a
# real forward solve, not the plan read back: 5 mm and 2 mrad off on every axis.
VERIFY_START_OFFSET = np.array([0.005, -0.005, 0.005, 0.002, -0.002, 0.002])


def _check_options(robot: Robot, spec: TrajectorySpec, o: PlanOptions) -> None:
    CABLE_MODELS.get(o.cable_model)           # InputError naming the choices (key cable_model)
    if o.rate_hz is not None and not (np.isfinite(o.rate_hz) and o.rate_hz > 0):
        raise InputError(f"rate_hz {o.rate_hz:g} Hz must be positive and finite", key="rate_hz")
    if o.rate_hz is not None and o.rate_hz < MIN_RATE_HZ:
        raise InputError(f"rate_hz {o.rate_hz:g} Hz is below the {MIN_RATE_HZ:g} Hz a plan may have", key="rate_hz")
    if o.verify_every is not None and o.verify_every < 1:
        raise InputError(f"verify_every {o.verify_every} must be at least 1", key="verify_every")
    o.tension_objective()                  # the objective's name and smooth_tau_s, checked where they are defined
    check_min_margin(o.min_margin_N)
    check_min_frequency(o.min_frequency_hz)
    check_poses_in_frame(robot, spec)
    if robot.platform.type == "point":
        poses = spec.poses()
        bad = np.flatnonzero(np.any(poses[:, 3:] != 0.0, axis=1))
        if bad.size:
            where = "start" if bad[0] == 0 else f"waypoints[{bad[0] - 1}].pose"
            raise InputError(f"{spec.source}: {where} has a non-zero orientation, but robot '{robot.name}' has a "
                             f"point-mass platform (3 DOF)")


def check_poses_in_frame(robot: Robot, spec: TrajectorySpec) -> None:
    """InputError naming the first start or waypoint pose whose position is outside the robot's frame box (the
    workspace), unless the robot file says the frame is for drawing only (``frame.workspace: false``)."""
    if not robot.frame_is_workspace:
        return
    pos = spec.poses()[:, :3]
    lo, hi = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    out = np.flatnonzero(((pos < lo) | (pos > hi)).any(axis=1))
    if out.size:
        k = int(out[0])
        key = "start" if k == 0 else f"waypoints[{k - 1}].pose"
        p = ", ".join(f"{v:g}" for v in pos[k])
        raise InputError(f"{spec.source}: {key} position ({p}) m is outside the frame of robot '{robot.name}' "
                         f"(min {list(robot.frame_min_m)}, max {list(robot.frame_max_m)} m; set frame.workspace: "
                         f"false in the robot file if the frame is for drawing only)", file=spec.source, key=key)


def verification_indices(n_samples: int, every: int | None, must: np.ndarray) -> np.ndarray:
    """Samples to verify: every `every`-th (default: enough for >= MIN_VERIFIED samples, or all), the last one
    and the `must` ones (waypoint arrivals)."""
    if n_samples == 0:
        return np.zeros(0, dtype=np.int64)
    step = min(every, n_samples) if every is not None else max(1, n_samples // MIN_VERIFIED)
    idx = np.arange(0, n_samples, step)
    extra = np.asarray(must, dtype=np.int64)
    extra = extra[(extra >= 0) & (extra < n_samples)]
    return np.unique(np.concatenate([idx, extra, [n_samples - 1]]))


def _versions() -> dict:
    from importlib import metadata

    out = {}
    for pkg in ("cdpm", "numpy", "scipy", "ruckig", "toppra", "mcap"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def _unverifiable(err: CableModelError, source: str, robot: Robot, t_s: np.ndarray,
                  part: np.ndarray) -> InfeasiblePlanError:
    """The verification could not start at some sample of ``part`` (a cable of the planned length has no catenary
    at the start pose): the error names the file, the plan's sample, its time and the cable."""
    s, i = err.where.get("sample"), err.where.get("cable")
    if s is None or i is None:
        return InfeasiblePlanError(f"{source}: verification: {err.message}", file=source)
    k, name = int(part[int(s)]), robot.cable_names[int(i)]
    reason = re.sub(r"\((\d+) of (\d+) failed\)$", r"(\1 of \2 cable samples checked together failed)",
                    err.message.split(": ", 1)[-1])
    return InfeasiblePlanError(f"{source}: t = {t_s[k]:.6g} s (sample {k}), cable {name}: the verification's start "
                               f"pose has no catenary for the planned length: {reason}", file=source, sample=k,
                               t_s=float(t_s[k]), cable=name)


def plan(robot: Robot, spec: TrajectorySpec, options: PlanOptions = PlanOptions(),
         progress: ProgressFn | None = None) -> Plan:
    """Plan spec on robot. Raises InputError (exit 2) or InfeasiblePlanError (exit 3)."""
    from .statics.simulate import energy_hessian, simulate_equilibrium
    from .statics.stiffness import modal
    from .statics.solve import solve_statics
    from .trajectory.sag_bounds import sag_structure
    from .statics.wrench import required_wrench
    from .trajectory import generate

    t0 = time.perf_counter()
    created_ns = time.time_ns()
    report = progress or (lambda stage, fraction: None)
    _check_options(robot, spec, options)

    # linear_structure with this model, declaring its column derivative bounds where they are derived (the exact
    # catenary): toppra's tension certificate is then a bound (trajectory/certify.py).
    structure = sag_structure(robot, options.cable_model)

    report("trajectory", 0.0)
    with located(file=spec.source):
        samples = generate(spec, robot, structure_fn=structure, rate_hz=options.rate_hz)
    n = samples.n_samples
    if n and not samples.t_s[-1] <= MAX_DURATION_S:
        raise InputError(f"{spec.source}: the path lasts {samples.t_s[-1]:.3g} s, more than the {MAX_DURATION_S:g} s "
                         f"a plan may last", file=spec.source, key="waypoints")
    report("trajectory", 1.0)

    shape = (n, robot.n_cables)
    out = {k: np.empty(shape) for k in ("tx_N", "tz_N", "length_m", "chord_m", "tension_platform_N",
                                        "tension_anchor_N")}
    if robot.has_pulleys:                 # each pulley's wrap and exit point
        out.update(wrap_rad=np.empty(shape), exit_m=np.empty(shape + (3,)))
    objective = options.tension_objective()
    cont = None
    for start in range(0, n, CHUNK_SAMPLES):
        sl = slice(start, min(n, start + CHUNK_SAMPLES))
        pose, vel, acc = samples.pose[sl], samples.vel[sl], samples.acc[sl]
        wrench = required_wrench(robot, pose, vel, acc, dynamic=options.dynamic)
        res = solve_statics(robot, pose, wrench, options.cable_model, objective, t_s=samples.t_s[sl],
                            continuation=cont)
        for k in out:
            out[k][sl] = getattr(res, k)
        cont = res.continuation
        report("tensions and lengths", sl.stop / n)

    idx = verification_indices(n, options.verify_every, samples.waypoint_index)
    err_mm = np.full(n, np.nan)
    sim_pose = np.full((n, 6), np.nan)
    kmin, f1 = np.full(n, np.nan), np.full(n, np.nan)
    if idx.size:
        extra = None
        if options.dynamic:
            extra = (required_wrench(robot, samples.pose[idx], samples.vel[idx], samples.acc[idx], dynamic=True)
                     - required_wrench(robot, samples.pose[idx]))
        done = 0
        for part in np.array_split(idx, max(1, idx.size // 2000)):
            sel = np.searchsorted(idx, part)
            start_pose = samples.pose[part] + VERIFY_START_OFFSET[None, :]
            if robot.platform.type == "point":
                start_pose[:, 3:] = 0.0
            try:
                sim = simulate_equilibrium(robot, out["length_m"][part], start_pose,
                                           desired_poses=samples.pose[part],
                                           extra_wrench=None if extra is None else extra[sel])
            except CableModelError as err:
                raise _unverifiable(err, spec.source, robot, samples.t_s, part) from err
            bad = np.flatnonzero(~(sim.converged & sim.stable))
            if bad.size:
                k = int(part[bad[0]])
                why = "did not converge" if not sim.converged[bad[0]] else "is not stable (not an energy minimum)"
                raise InfeasiblePlanError(
                    f"t = {samples.t_s[k]:.6g} s (sample {k}): the platform's equilibrium for the planned lengths "
                    f"{why}", sample=k, t_s=float(samples.t_s[k]))
            err_mm[part] = sim.error_mm
            sim_pose[part] = sim.poses
            # stiffness and frequencies at the verified equilibrium (the stability check's Hessian)
            hess = energy_hessian(robot, sim.poses, sim.tx_N, sim.tz_N, out["length_m"][part],
                                  None if extra is None else extra[sel])
            mod = modal(robot, sim.poses, hess)
            kmin[part], f1[part] = mod.kmin_Npm, mod.f1_hz
            done += part.size
            report("verification", done / idx.size)

    rad, counts = winch_setpoints(robot, out["length_m"])
    check_actuators(robot, samples.t_s, commanded_length(robot, out["length_m"]), counts,
                    np.maximum(out["tension_anchor_N"], out["tension_platform_N"]))   # InfeasiblePlanError
    inputs = (InputFile(robot.source, robot.sha256), InputFile(spec.source, spec.sha256))
    return Plan(robot=robot, trajectory=spec, options=options, t_s=np.asarray(samples.t_s),
                pose=np.asarray(samples.pose), vel=np.asarray(samples.vel), acc=np.asarray(samples.acc),
                length_m=out["length_m"], chord_m=out["chord_m"], tx_N=out["tx_N"], tz_N=out["tz_N"],
                tension_platform_N=out["tension_platform_N"], tension_anchor_N=out["tension_anchor_N"],
                winch_rad=rad, winch_counts=counts, err_mm=err_mm, sim_pose=sim_pose, kmin_Npm=kmin, f1_hz=f1,
                wrap_rad=out.get("wrap_rad"), exit_m=out.get("exit_m"),
                waypoint_times_s=np.asarray(samples.waypoint_times_s), inputs=inputs, versions=_versions(),
                wall_s=time.perf_counter() - t0, created_ns=created_ns)
