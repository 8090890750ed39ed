"""`cdpm cable --cases` end to end on a batch of 10^6 rows (issue 16 item 8): a fresh `cdpm` process reads the
CSV, checks every column, solves every row with the exact model and writes the results CSV. Prints the wall and
CPU time and rows/s (best of 3), the machine and its load (the wall time on a shared machine is mostly waiting).

    python benchmarks/bench_cable_batch.py [--rows 1000000] [--model exact]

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


if __name__ == "__main__":
    main()
