"""Trajectory generators: durations on the bundled paths and generation time of a 10-minute path at 1 kHz.

Run: .venv/bin/python benchmarks/bench_trajectory.py   (prints the tables; numbers go to docs/performance.md)
     --timing: only the 10-minute tables; --fast: only the fast-limits one (wall and CPU time, samples checked
     exactly by the tension certificate's fallback, the load average before and after).
"""
from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
import cdpm_plan.trajectory.time_optimal as to
from cdpm_plan.trajectory.sag_bounds import sag_structure
from cdpm_plan.trajectory import generate

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = {"paper_sim.yaml": "cogiro_sim.yaml", "paper_static_poses.yaml": "paper_prototype.yaml"}


def _variants(spec: TrajectorySpec):
    free = tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints)
    yield "quintic, file durations", dataclasses.replace(spec, generator="quintic"), False
    yield "quintic, shortest", dataclasses.replace(spec, generator="quintic", waypoints=free), False
    for stop in (True, False):
        tag = "stop" if stop else "pass"
        yield f"ruckig, {tag}", dataclasses.replace(spec, generator="ruckig", waypoints=free,
                                                    stop_at_waypoints=stop), False
        for tension in (False, True):
            yield (f"toppra, {tag}, {'tension' if tension else 'no tension'}",
                   dataclasses.replace(spec, generator="toppra", waypoints=free, stop_at_waypoints=stop), tension)


def durations_table() -> None:
    print("Durations of the bundled paths (s); 'fast' = acceleration and jerk limits x 60, velocity x 3")
    print(f"{'path':<34} {'variant':<32} {'duration_s':>10} {'gen_s':>7}")
    for name, robot_file in BUNDLED.items():
        robot = load_robot(ROOT / "robots" / robot_file)
        spec = load_trajectory(ROOT / "trajectories" / name)
        fast = dataclasses.replace(spec, limits=Limits(
            velocity=tuple(3 * np.asarray(spec.limits.velocity)),
            acceleration=tuple(60 * np.asarray(spec.limits.acceleration)),
            jerk=tuple(60 * np.asarray(spec.limits.jerk))))
        for label, base in ((name, spec), (name + " fast", fast)):
            for variant, sp, tension in _variants(base):
                t0 = time.perf_counter()
                try:
                    s = generate(sp, robot=robot if tension else None)
                    out = f"{s.duration_s:10.2f}"
                except Exception as err:  # noqa: BLE001 - a benchmark reports, e.g. the infeasible rounded rectangle
                    out = f"{type(err).__name__:>10}"
                print(f"{label:<34} {variant:<32} {out} {time.perf_counter() - t0:7.3f}")


def long_path(minutes: float = 10.0, seed: int = 0, fast: bool = False) -> TrajectorySpec:
    """Random waypoints in cogiro_sim's central workspace, enough for `minutes` of quintic motion.
    fast: limits 3 m/s, 12 m/s^2 on the positions (the tension limits then bind on downward moves)."""
    rng = np.random.default_rng(seed)
    centre = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    half = np.array([4.0, 3.0, 1.0, 0.1, 0.1, 0.1])
    limits = Limits(velocity=(0.5, 0.5, 0.5, 0.2, 0.2, 0.2), acceleration=(0.5, 0.5, 0.5, 0.2, 0.2, 0.2),
                    jerk=(2.0, 2.0, 2.0, 1.0, 1.0, 1.0))
    if fast:
        limits = Limits(velocity=(3.0, 3.0, 3.0, 0.5, 0.5, 0.5), acceleration=(12.0, 12.0, 12.0, 2.0, 2.0, 2.0),
                        jerk=(50.0, 50.0, 50.0, 10.0, 10.0, 10.0))
    wps, total = [], 0.0
    prev = centre
    while total < minutes * 60.0:
        p = centre + half * rng.uniform(-1, 1, 6)
        d = np.abs(p - prev)
        T = max(float(np.max(15 * d / (8 * np.asarray(limits.velocity)))),
                float(np.max(np.sqrt(10 * d / (np.sqrt(3) * np.asarray(limits.acceleration))))),
                float(np.max(np.cbrt(60 * d / np.asarray(limits.jerk)))), 1.0) * 1.05
        wps.append(Waypoint(pose=tuple(p), duration_s=T))
        total += T
        prev = p
    return TrajectorySpec(name="long", generator="quintic", rate_hz=1000.0, start=tuple(centre),
                          waypoints=tuple(wps), limits=limits)


def _ten_minutes(spec: TrajectorySpec, minutes: float) -> TrajectorySpec:
    """The first waypoints of spec whose motion lasts at least `minutes` at 1 kHz."""
    s = generate(spec, rate_hz=1000.0)
    n = int(np.searchsorted(s.waypoint_times_s, minutes * 60.0)) + 1
    return dataclasses.replace(spec, waypoints=spec.waypoints[:n])


def timing_table(minutes: float = 10.0, repeat: int = 3, fast: bool = False) -> None:
    spec = long_path(2 * minutes, fast=fast)
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    free = tuple(dataclasses.replace(w, duration_s=None) for w in spec.waypoints)
    # toppra respects jerk limits when given (a smoothed time law, every sample's tensions checked exactly): the
    # certificate's figures are for toppra's own law, without them; one case with them.
    no_jerk = dataclasses.replace(spec.limits, jerk=None)
    toppra_spec = _ten_minutes(dataclasses.replace(spec, generator="toppra", waypoints=free, limits=no_jerk), minutes)
    toppra_jerk = dataclasses.replace(toppra_spec, limits=spec.limits)
    cases = [("quintic, file durations", _ten_minutes(spec, minutes), None),
             ("ruckig, stop", _ten_minutes(dataclasses.replace(spec, generator="ruckig", waypoints=free), minutes),
              None),
             ("ruckig, pass", _ten_minutes(dataclasses.replace(spec, generator="ruckig", waypoints=free,
                                                               stop_at_waypoints=False), minutes), None),
             ("toppra, stop, no tension", toppra_spec, None),
             ("toppra, stop, tension", toppra_spec, robot),
             ("toppra, stop, tension, sag", toppra_spec, "exact"),
             ("toppra, stop, jerk, no tension", toppra_jerk, None),
             ("toppra, stop, jerk, tension", toppra_jerk, robot)]
    print(f"\n{minutes:g}-minute paths at 1 kHz: random waypoints in cogiro_sim's workspace (best of {repeat})")
    print("'tension': straight cables; 'sag': the planner's structure (linear_structure, exact catenary); "
          "exact: samples checked exactly (not certified per grid cell)")
    print(f"load average before: {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)")
    print(f"{'generator':<28} {'waypoints':>9} {'samples':>9} {'duration_s':>10} {'gen_s':>7} {'cpu_s':>7} "
          f"{'Msamples/s':>10} {'exact':>7} {'exact %':>7}")
    for label, sp, rb in cases:
        best, cpu, s = np.inf, np.inf, None
        fn = None
        if isinstance(rb, str):
            model, rb = rb, robot
            fn = sag_structure(robot, model)        # the planner's: linear_structure with its derivative bounds
        for _ in range(repeat):
            exact = _count_exact()
            t0, c0 = time.perf_counter(), time.process_time()
            s = generate(sp, robot=rb, structure_fn=fn)
            best = min(best, time.perf_counter() - t0)
            cpu = min(cpu, time.process_time() - c0)
            n_exact = exact.stop()
        print(f"{label:<28} {len(sp.waypoints):>9} {s.n_samples:>9} {s.duration_s:>10.1f} {best:>7.2f} {cpu:>7.2f} "
              f"{s.n_samples / best / 1e6:>10.2f} {n_exact:>7} {100.0 * n_exact / s.n_samples:>7.2f}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


class _count_exact:
    """Counts the samples toppra's tension check treats exactly (wraps time_optimal._exact_tension_need)."""

    def __init__(self) -> None:
        self.n = 0
        self.orig = to._exact_tension_need

        def spy(*args):
            self.n += args[-1].size
            return self.orig(*args)

        to._exact_tension_need = spy

    def stop(self) -> int:
        to._exact_tension_need = self.orig
        return self.n


if __name__ == "__main__":
    import sys
    if "--fast" in sys.argv:              # only the fast-limits table (tension limits binding on much of the path)
        timing_table(repeat=1, fast=True)
        raise SystemExit
    if "--timing" not in sys.argv:
        durations_table()
    timing_table()
    timing_table(repeat=1, fast=True)
