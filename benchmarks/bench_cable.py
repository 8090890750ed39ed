"""Throughput of the cable models on 10^6 cable-samples over the paper's ranges (one core). Prints a table.

    python benchmarks/bench_cable.py [--n 1000000] [--fsolve 2000]

Cases: D 0.5-15 m, beta -80..80 deg, Tx 10-3000 N (log-uniform), the paper's simulation cable
(rho = 0.067 kg/m, E = 2 GPa, A = 2 mm^2), as an array (n/8, 8) like (n_samples, n_cables).
"""
from __future__ import annotations

import argparse
import os
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.optimize import fsolve  # noqa: E402

from cdpm_plan.cable import catenary, paper, parabolic, straight  # noqa: E402
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py)

G = 9.81
W, EA = 0.067 * G, 2e9 * 2e-6


def cases(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    shape = (n // 8, 8)
    chord = rng.uniform(0.5, 15.0, shape)
    beta = np.radians(rng.uniform(-80.0, 80.0, shape))
    tx = np.exp(rng.uniform(np.log(10.0), np.log(3000.0), shape))
    return chord * np.cos(beta), -chord * np.sin(beta), tx


def best_of(fun, repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fun()
        times.append(time.perf_counter() - t0)
    return min(times)


def naive_fsolve(span, dz, length, w, ea):
    """One scipy.optimize.fsolve per cable on Irvine's two end-point equations, straight-cable start."""
    out = np.empty((span.size, 2))
    warnings.simplefilter("ignore", RuntimeWarning)  # fsolve's "not making good progress" near convergence
    for k, (s, z, l_) in enumerate(zip(span, dz, length)):
        def res(f):
            tx, tz = f
            tza = tz + w * l_
            return [tx * l_ / ea + tx / w * (np.arcsinh(tza / tx) - np.arcsinh(tz / tx)) - s,
                    -(tz * l_ + w * l_ * l_ / 2) / ea - (np.hypot(tx, tza) - np.hypot(tx, tz)) / w - z]
        d = np.hypot(s, z)
        t0 = max(ea * (d / l_ - 1.0), 10.0)
        out[k] = fsolve(res, [t0 * s / d, -t0 * z / d], xtol=1e-12)
    return out



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--fsolve", type=int, default=2000)
    args = ap.parse_args()
    span, dz, tx = cases(args.n)
    n = span.size
    state = catenary.tz_and_length(tx, span, dz, W, EA)
    length = state.length_m
    rows = [
        ("exact tz_and_length (Tz(Tx), L(Tx))", lambda: catenary.tz_and_length(tx, span, dz, W, EA), n),
        ("exact forces (inverse, Tx,Tz from L)", lambda: catenary.forces(span, dz, length, W, EA), n),
        ("exact end_position (forward)", lambda: catenary.end_position(tx, state.tz_N, length, W, EA), n),
        ("exact end_position_jacobian", lambda: catenary.end_position_jacobian(tx, state.tz_N, length, W, EA), n),
        ("paper tz_and_length", lambda: paper.tz_and_length(tx, span, dz, W, EA), n),
        ("parabolic tz_and_length", lambda: parabolic.tz_and_length(tx, span, dz, W, EA), n),
        ("straight tz_and_length", lambda: straight.tz_and_length(tx, span, dz, W, EA), n),
        ("paper tx_from_length (inverse)", lambda: paper.tx_from_length(length, span, dz, W, EA), n),
    ]
    m = min(args.fsolve, n)
    sub = (span.ravel()[:m], dz.ravel()[:m], length.ravel()[:m])
    ref = np.column_stack(catenary.forces(*sub, W, EA))
    got = naive_fsolve(*sub, W, EA)
    fs_err = np.max(np.abs(got - ref) / np.hypot(ref[:, 0], ref[:, 1])[:, None])
    # interleaved rounds, best per operation: on a shared machine every operation sees the same load
    best = [np.inf] * len(rows)
    for _ in range(7):
        for k, (_, fun, _) in enumerate(rows):
            best[k] = min(best[k], best_of(fun, repeat=1))
    results = [(name, t, count) for (name, _, count), t in zip(rows, best)]
    t_fs = best_of(lambda: naive_fsolve(*sub, W, EA), repeat=1)
    results.append((f"naive scipy fsolve loop (max rel. diff {fs_err:.1e})", t_fs, m))
    t_paper = results[4][1] / n
    print(f"machine: {cpu_model()}, numpy {np.__version__}, one process; best of 7 interleaved rounds")
    print(f"{'operation':<52} {'n':>9} {'time s':>9} {'per s':>11} {'us each':>8} {'x paper':>8}")
    for name, t, count in results:
        per = t / count
        print(f"{name:<52} {count:>9} {t:>9.3f} {count / t:>11.3g} {per * 1e6:>8.3f} {per / t_paper:>8.2f}")


if __name__ == "__main__":
    main()
