"""Benchmark the whole `cdpm plan` on a 10-minute path at 1 kHz (about 600,000 samples, 8 cables).

Runs `cdpm plan` in a fresh process per model (exact, then paper) with the default options (smooth objective,
default verification) and prints wall time, the planning and writing times the command reports, peak memory (max
RSS of the command's process, and of the forked plan.mcap writer: they share pages, so do not add them), the
output size and the load average before/after each run. Usage:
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
import resource, sys
from cdpm_plan.cli.main import cli
try:
    cli(sys.argv[1:], prog_name="cdpm")
except SystemExit as e:
    code = e.code
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
      file=sys.stderr)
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
    rss_kb, child_kb = map(int, proc.stderr.strip().splitlines()[-1].split())
    summary = json.loads((out / "plan.json").read_text())
    size = sum(p.stat().st_size for p in out.iterdir()) / 1e6
    return {"model": model, "wall_s": wall, "plan_wall_s": summary["wall_s"], "samples": summary["samples"],
            "write_s": float(written.group(1)) if written else float("nan"), "size_MB": size, "format": fmt,
            "max_rss_MB": rss_kb / 1024.0, "writer_rss_MB": child_kb / 1024.0,
            "load": (load0, os.getloadavg()[0]), "err_max_mm": summary["positioning_error_mm"]["max"],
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
    print(f"load average before/after: {os.getloadavg()}")
    if len(rows) > 1:
        print(f"exact / paper wall time: {rows[0]['wall_s'] / rows[1]['wall_s']:.2f}")


if __name__ == "__main__":
    main()
