"""Benchmark the whole `cdpm plan` on a 10-minute path at 1 kHz (about 600,000 samples, 8 cables).

Runs `cdpm plan` in a fresh process per model (exact, then paper) with the default options (smooth objective,
default verification) and prints wall time, the planning and writing times the command reports, peak memory (max
RSS of the command's process, and of the forked plan.mcap writer: they share pages, so do not add them), the
output size, the load average before/after each run, and the CPU time of planning and of writing (this
process's, and the forked writer's): on a loaded machine the wall times are mostly waiting for a core. Usage:
    python benchmarks/bench_plan.py [--minutes 10] [--rate 1000] [--robot robots/cogiro_sim.yaml]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def long_path(minutes: float, rate: float, seed: int = 1) -> dict:
    """Waypoints on a 3-D tour of the central workspace, quintic segments of 6-12 s, totalling `minutes`."""
    rng = np.random.default_rng(seed)
    waypoints, total, prev = [], 0.0, np.array([0.0, 0.0, 1.5])
    while total < minutes * 60.0:
        p = np.array([rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(1.0, 3.0)])
        if np.linalg.norm(p - prev) < 0.5:
            continue
        d = float(rng.uniform(6.0, 12.0))
        total += d
        waypoints.append({"pose": [*map(float, p), 0.0, 0.0, 0.0], "duration": d})
        prev = p
    return {"name": "bench-10min", "generator": "quintic", "rate": rate, "start": [0, 0, 1.5, 0, 0, 0],
            "waypoints": waypoints}


# Runs the real `cdpm plan` command in a child process and reports that child's own peak memory.
_CHILD = """
import resource, sys, time
import cdpm_plan.plan, cdpm_plan.io.write
from cdpm_plan.cli.main import cli

cpu = {}
def timed(mod, name, key):
    inner = getattr(mod, name)
    def wrapper(*a, **k):
        c0 = time.process_time()
        try:
            return inner(*a, **k)
        finally:
            cpu[key] = time.process_time() - c0
    setattr(mod, name, wrapper)
timed(cdpm_plan.plan, "plan", "plan")
timed(cdpm_plan.io.write, "write_plan_outputs", "write")
try:
    cli(sys.argv[1:], prog_name="cdpm")
except SystemExit as e:
    code = e.code
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, kids.ru_maxrss, cpu.get("plan", 0.0), cpu.get("write", 0.0),
      kids.ru_utime + kids.ru_stime, file=sys.stderr)
sys.exit(code)
"""


def run(robot: str, path: Path, model: str, out: Path, fmt: str = "csv") -> dict:
    cmd = [sys.executable, "-c", _CHILD, "plan", robot, str(path), "-o", str(out), "--model", model, "--force",
           "--format", fmt]
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    written = re.search(r"^wrote .* in ([0-9.]+) s$", proc.stdout, re.M)
    rss, child, cpu_plan, cpu_write, cpu_child = proc.stderr.strip().splitlines()[-1].split()
    rss_kb, child_kb = int(rss), int(child)
    summary = json.loads((out / "plan.json").read_text())
    size = sum(p.stat().st_size for p in out.iterdir()) / 1e6
    return {"model": model, "wall_s": wall, "plan_wall_s": summary["wall_s"], "samples": summary["samples"],
            "write_s": float(written.group(1)) if written else float("nan"), "size_MB": size, "format": fmt,
            "max_rss_MB": rss_kb / 1024.0, "writer_rss_MB": child_kb / 1024.0,
            "load": (load0, os.getloadavg()[0]), "cpu_plan_s": float(cpu_plan),
            "cpu_write_s": float(cpu_write), "cpu_writer_child_s": float(cpu_child), "err_max_mm": summary["positioning_error_mm"]["max"],
            "verified": summary["positioning_error_mm"]["verified_samples"]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--robot", default=str(ROOT / "robots" / "cogiro_sim.yaml"))
    ap.add_argument("--format", default="csv", help="table format (csv or parquet)")
    ap.add_argument("--models", default="exact,paper")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.yaml"
        path.write_text(yaml.safe_dump(long_path(args.minutes, args.rate)))
        rows = [run(args.robot, path, m, Path(tmp) / m, args.format) for m in args.models.split(",")]
    print(f"cdpm plan, {args.minutes:g} min at {args.rate:g} Hz on {Path(args.robot).name}, "
          f"{os.cpu_count()} CPUs, one process per model")
    print(f"{'model':<8}{'samples':>10}{'wall s':>9}{'in plan s':>11}{'write s':>9}{'write/plan':>11}"
          f"{'max RSS MB':>12}{'writer MB':>11}{'out MB':>8}{'verified':>10}{'max err mm':>12}{'load':>12}")
    for r in rows:
        print(f"{r['model']:<8}{r['samples']:>10}{r['wall_s']:>9.1f}{r['plan_wall_s']:>11.1f}{r['write_s']:>9.1f}"
              f"{r['write_s'] / r['plan_wall_s']:>11.2f}{r['max_rss_MB']:>12.0f}{r['writer_rss_MB']:>11.0f}"
              f"{r['size_MB']:>8.0f}{r['verified']:>10}{r['err_max_mm']:>12.3g}"
              f"{r['load'][0]:>6.1f}-{r['load'][1]:<5.1f}")
        print(f"  CPU s: planning {r['cpu_plan_s']:.1f}, writing {r['cpu_write_s']:.1f} in the command's process "
              f"+ {r['cpu_writer_child_s']:.1f} in the forked plan.mcap writer (in parallel)")
    print(f"load average before/after: {os.getloadavg()}")
    if len(rows) > 1:
        print(f"exact / paper wall time: {rows[0]['wall_s'] / rows[1]['wall_s']:.2f}")


if __name__ == "__main__":
    main()
