"""`cdpm cable --cases` end to end on a batch of 10^6 rows (issue 16 item 8): a fresh `cdpm` process reads the
CSV, checks every column, solves every row with the exact model and writes the results CSV. Prints the wall and
CPU time and rows/s (best of 3), the machine and its load (the wall time on a shared machine is mostly waiting),
then where the time goes: the same batch once in this process, wall and CPU time of each phase (reading and
parsing, the column checks, the solve, formatting and writing the CSV; the rest of run_batch is assembling the
output columns and messages) and of the start-up (`import` of the CLI's modules, measured in a fresh process).

    python benchmarks/bench_cable_batch.py [--rows 1000000] [--model exact] [--repeat 3]

Rows: the paper's simulation cable (rho = 0.067 kg/m, E = 2 GPa, A = 2 mm^2), spans 0.5-15 m, dz -8..8 m, half of
the rows given Tx (10-3000 N, log-uniform), half given L (1.0-1.05 times the chord).
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from machine import cpu_model  # benchmarks/machine.py


def write_cases(path: Path, n: int, seed: int = 0) -> None:
    import pyarrow as pa
    import pyarrow.csv as pacsv

    rng = np.random.default_rng(seed)
    span, dz = rng.uniform(0.5, 15.0, n), rng.uniform(-8.0, 8.0, n)
    by_length = rng.uniform(size=n) < 0.5
    tx = np.exp(rng.uniform(np.log(10.0), np.log(3000.0), n))
    length = np.hypot(span, dz) * rng.uniform(1.0, 1.05, n)
    cols = {"span_m": span, "dz_m": dz, "rho_kgpm": np.full(n, 0.067), "E_Pa": np.full(n, 2e9),
            "A_m2": np.full(n, 2e-6), "L_m": pa.array(length, mask=~by_length),
            "Tx_N": pa.array(tx, mask=by_length)}
    pacsv.write_csv(pa.table(cols), path, write_options=pacsv.WriteOptions(quoting_style="none"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--model", default="exact")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory() as tmp:
        cases, out = Path(tmp) / "cases.csv", Path(tmp) / "results.csv"
        write_cases(cases, a.rows)
        sys.path.insert(0, str(root))
        breakdown = phases(cases, out, a.model)
        times, cpu, last = [], [], None
        for _ in range(a.repeat):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            last = subprocess.run([sys.executable, "-m", "cdpm_plan", "cable", "--cases", str(cases), "-o",
                                   str(out), "--model", a.model], capture_output=True, text=True, env=env)
            times.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        size = cases.stat().st_size / 1e6
    load = os.getloadavg()[0]
    print(f"machine: {cpu_model()}, load average {load:.1f}; one `cdpm` process per run, best of {a.repeat}")
    print(f"exit {last.returncode}: {last.stdout.strip() or last.stderr.strip()}")
    best = min(times)
    print("| rows | model | input MB | wall s (best) | wall s (all) | CPU s (user + sys, best) | rows/s (wall) |")
    print(f"| {a.rows:,} | {a.model} | {size:.0f} | {best:.2f} | {', '.join(f'{t:.2f}' for t in times)} | "
          f"{min(cpu):.2f} | {a.rows / best:,.0f} |")
    wall0, cpu0 = startup(env)
    print(f"\nwhere the time goes (one run in this process, load average {os.getloadavg()[0]:.1f}):")
    print("| phase | wall s | CPU s |")
    print("| --- | --- | --- |")
    print(f"| start-up (imports, fresh process) | {wall0:.2f} | {cpu0:.2f} |")
    for name, w, c in breakdown:
        print(f"| {name} | {w:.2f} | {c:.2f} |")


def phases(cases: Path, out: Path, model: str) -> list[tuple[str, float, float]]:
    """(phase, wall s, CPU s) of one run_batch in this process (each phase's function timed where it is called)."""
    import functools

    import cdpm_plan.cases as C

    got: list[tuple[str, float, float]] = []
    names = {"read_cases": "read + parse", "check_values": "column checks", "solve_cases": "solve",
             "_write_table": "format + write CSV"}
    saved = {name: getattr(C, name) for name in names}

    def timed(name, fn):
        @functools.wraps(fn)
        def run(*args, **kw):
            w, c = time.perf_counter(), time.process_time()
            try:
                return fn(*args, **kw)
            finally:
                got.append((names[name], time.perf_counter() - w, time.process_time() - c))
        return run

    for name, fn in saved.items():
        setattr(C, name, timed(name, fn))
    try:
        w, c = time.perf_counter(), time.process_time()
        C.run_batch(cases, out, model)
        total = (time.perf_counter() - w, time.process_time() - c)
    finally:
        for name, fn in saved.items():
            setattr(C, name, fn)
    got.append(("rest (columns, messages)", total[0] - sum(g[1] for g in got), total[1] - sum(g[2] for g in got)))
    got.append(("run_batch total", *total))
    return got


def startup(env: dict) -> tuple[float, float]:
    """Wall and CPU s of a fresh process importing what `cdpm cable` imports before it reads the batch."""
    code = ("import time, resource; w = time.perf_counter(); import cdpm_plan.cli.main, cdpm_plan.cli.cable, "
            "cdpm_plan.cases, pyarrow.csv; r = resource.getrusage(resource.RUSAGE_SELF); "
            "print(time.perf_counter() - w, r.ru_utime + r.ru_stime)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    wall, cpu = map(float, out.split())
    return wall, cpu


if __name__ == "__main__":
    main()
