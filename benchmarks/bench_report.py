"""`cdpm report` of long plans: reading the folder, and the whole report (figures and HTML), against plan length.

Plans are synthetic (tests/report/report_synthetic.py: one rest-to-rest circle, every cable an exact elastic
catenary, 8 cables) written with the real writers. Usage: python benchmarks/bench_report.py [--mcap] [N ...]
(--mcap also times read_plan_mcap, which decodes every JSON message of plan.mcap).
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "report"))

from cdpm_plan.io.mcap_log import read_plan_mcap  # noqa: E402
from cdpm_plan.io.write import write_plan_outputs  # noqa: E402
from cdpm_plan.report import build_report  # noqa: E402
from cdpm_plan.report.load import read_plan_folder  # noqa: E402
from report_synthetic import make_plan  # noqa: E402


def main(argv: list[str]) -> None:
    with_mcap = "--mcap" in argv
    sizes = [int(a) for a in argv if not a.startswith("--")] or [60_000, 600_000]
    print(f"{'samples':>9} {'write plan s':>12} {'read folder s':>13} {'read mcap s':>11} {'report s':>9}")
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
            t0 = time.perf_counter()
            build_report(tmp / "plan")
            t_report = time.perf_counter() - t0
            print(f"{n:>9} {t_write:>12.1f} {t_read:>13.2f} {t_mcap:>11.2f} {t_report:>9.2f}", flush=True)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main(sys.argv[1:])
