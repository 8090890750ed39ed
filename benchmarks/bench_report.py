"""`cdpm report` speed: the bundled plans, and long synthetic plans against their length.

Usage: python benchmarks/bench_report.py [--bundled] [--mcap] [--stages] [--repeat K] [N ...]
  --bundled   plan the bundled robot/trajectory pairs (at their own rate) and time the report of each
  N ...       synthetic plans of N samples (tests/helpers/report_synthetic.py: one rest-to-rest circle, 8 exact
              elastic catenaries, 1 kHz) written with the real writers; default 60000 600000 without --bundled
  --mcap      also time read_plan_mcap (decodes every message of plan.mcap)
  --stages    print where the report's time goes (reading, numbers, each figure, page)
  --repeat K  time each report K times and print the fastest and the median (wall and CPU)
Prints the machine, the load average before and after, wall and CPU seconds (this process and its children).
"""
from __future__ import annotations

import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from cdpm_plan.io.mcap_log import read_plan_mcap  # noqa: E402
from cdpm_plan.io.write import write_plan_outputs  # noqa: E402
from cdpm_plan.report import build_report  # noqa: E402
from cdpm_plan.report.load import read_plan_folder  # noqa: E402
from machine import cpu_model  # noqa: E402

BUNDLED = (("cogiro_sim", "paper_sim"), ("ipanema_sim", "paper_sim"), ("paper_prototype", "paper_static_poses"),
           ("paper_prototype", "prototype_hop"))


def cpu_s() -> float:
    """CPU seconds (user + system) of this process and its waited-for children."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed_report(folder: Path, repeat: int) -> tuple[list[float], list[float]]:
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = cpu_s(), time.perf_counter()
        build_report(folder)
        walls.append(time.perf_counter() - t0)
        cpus.append(cpu_s() - c0)
    return walls, cpus


def stages(folder: Path) -> None:
    """Time each stage of one report by wrapping the figure functions and the folder reader."""
    from cdpm_plan.report import build, figures

    spent: dict[str, float] = {}

    def wrap(mod, name, label):
        fn = getattr(mod, name, None)
        if fn is None:
            return None

        def inner(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[label] = spent.get(label, 0.0) + time.perf_counter() - t0
        setattr(mod, name, inner)
        return fn

    saved = [(build, "read_plan_folder", wrap(build, "read_plan_folder", "read folder"))]
    for name in ("path_3d", "top_view", "pose_velocity", "cable_quantities", "cable_sag", "positioning_error",
                 "tension_margins", "stiffness"):
        saved.append((figures, name, wrap(figures, name, f"build {name}")))
    saved.append((figures, "to_png", wrap(figures, "to_png", "render PNGs (all)")))
    saved.append((build, "render_all", wrap(build, "render_all", "draw figures (all, incl. render)")))
    t0 = time.perf_counter()
    try:
        build_report(folder)
    finally:
        for mod, name, fn in saved:
            if fn is not None:
                setattr(mod, name, fn)
    total = time.perf_counter() - t0
    for label, s in spent.items():
        print(f"    {label:<36} {s:6.2f} s")
    print(f"    {'whole report':<36} {total:6.2f} s")


def bundled(repeat: int, show_stages: bool) -> None:
    from cdpm_plan.description import load_robot, load_trajectory
    from cdpm_plan.plan import plan
    from cdpm_plan.result import PlanOptions

    tmp = Path(tempfile.mkdtemp(prefix="bench_report_"))
    try:
        print(f"{'plan':<38} {'samples':>8} {'wall best s':>11} {'wall med s':>10} {'CPU best s':>10}")
        for robot, traj in BUNDLED:
            p = plan(load_robot(ROOT / "robots" / f"{robot}.yaml"),
                     load_trajectory(ROOT / "trajectories" / f"{traj}.yaml"), PlanOptions())
            out = tmp / f"{robot}-{traj}"
            write_plan_outputs(p, out)
            build_report(out)                       # warm: imports, font cache
            walls, cpus = timed_report(out, repeat)
            print(f"{robot + ' / ' + traj:<38} {p.n_samples:>8} {min(walls):>11.2f} {statistics.median(walls):>10.2f}"
                  f" {min(cpus):>10.2f}", flush=True)
            if show_stages:
                stages(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def synthetic(sizes: list[int], with_mcap: bool, repeat: int, show_stages: bool) -> None:
    from helpers.report_synthetic import make_plan

    print(f"{'samples':>9} {'write plan s':>12} {'read folder s':>13} {'read mcap s':>11} {'report wall s':>13} "
          f"{'report CPU s':>12}")
    for n in sizes:
        tmp = Path(tempfile.mkdtemp(prefix="bench_report_"))
        try:
            plan = make_plan("cogiro_sim.yaml", "paper_sim.yaml", n_samples=n, rate_hz=1000.0, radius_m=3.0,
                             verify_every=max(1, n // 2000))
            t0 = time.perf_counter()
            write_plan_outputs(plan, tmp / "plan")
            t_write = time.perf_counter() - t0
            del plan
            t0 = time.perf_counter()
            read_plan_folder(tmp / "plan")
            t_read = time.perf_counter() - t0
            t_mcap = float("nan")
            if with_mcap:
                t0 = time.perf_counter()
                read_plan_mcap(tmp / "plan" / "plan.mcap")
                t_mcap = time.perf_counter() - t0
            walls, cpus = timed_report(tmp / "plan", repeat)
            print(f"{n:>9} {t_write:>12.1f} {t_read:>13.2f} {t_mcap:>11.2f} {min(walls):>13.2f} {min(cpus):>12.2f}",
                  flush=True)
            if show_stages:
                stages(tmp / "plan")
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def main(argv: list[str]) -> None:
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 1
    args = [a for i, a in enumerate(argv) if not a.startswith("--") and not (i and argv[i - 1] == "--repeat")]
    print(f"machine: {cpu_model()}, {os.cpu_count()} CPUs; load average before: "
          + ", ".join(f"{x:.1f}" for x in os.getloadavg()))
    if "--bundled" in argv:
        bundled(repeat, "--stages" in argv)
    sizes = [int(a) for a in args] or ([] if "--bundled" in argv else [60_000, 600_000])
    if sizes:
        synthetic(sizes, "--mcap" in argv, repeat, "--stages" in argv)
    print("load average after: " + ", ".join(f"{x:.1f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main(sys.argv[1:])
