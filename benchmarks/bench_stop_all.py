"""Stop-all latency and fault-to-exit time of `execute` on 4 emulated PLCs (real time, real sockets, 127.0.0.1).

    python benchmarks/bench_stop_all.py [--trials 5] [--watchdog-ms 250]

Three faults on plc2, 0.5 s into a 3 s plan at 100 Hz:
- blackhole: plc2 is reached through a proxy that stops forwarding and keeps its socket open;
- killed: plc2's server is stopped (its socket closes, as when the PLC process is killed);
- process: the emulated PLCs run in their own processes (rig.procs, as `cdpm emulate` and `--target sim` run
  them) and plc2's process is killed with SIGKILL.
For each: the time from the fault to its detection by the PC, from detection to STOP written on every other PLC
(stop-all), and from the fault to `execute` raising (fault-to-exit; every PLC was told to hold by then). Times on
the streamer's clock (time.perf_counter), from the log's events; the streamer's origin is taken as the moment
`execute` was called (it is a few ms later: setpoint checks and the log's opening).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from cdpm_plan.description import load_robot  # noqa: E402
from cdpm_plan.description.robot import Plc  # noqa: E402
from cdpm_plan.errors import RigError  # noqa: E402
from cdpm_plan.rig import PlannedLoadCell, StreamOptions, execute, read_execution_log  # noqa: E402
from cdpm_plan.rig.emulator import EmulatedRig  # noqa: E402
from cdpm_plan.rig.setpoints import synthetic_setpoints  # noqa: E402
from helpers.blackhole import Blackhole  # noqa: E402
from machine import cpu_model  # noqa: E402


def trial(robot, plan, options, kind: str, fault_after_s: float) -> dict[str, float]:
    rig = EmulatedRig(robot, PlannedLoadCell(plan.length_m, plan.tension_N), plan.length_m[0])
    with rig, tempfile.TemporaryDirectory() as tmp:
        plc2 = next(q for q in rig.plcs if q.name == "plc2")
        hole = Blackhole(plc2.transport.port).__enter__()
        try:
            port = hole.port if kind == "blackhole" else plc2.transport.port
            plcs = tuple(Plc(q.name, dataclasses.replace(q.transport, port=port)) if q.name == "plc2" else q
                         for q in rig.plcs)
            fault_at: list[float] = []

            def fault() -> None:
                fault_at.append(time.perf_counter())
                if kind == "blackhole":
                    hole.mute()
                else:
                    next(g for g in rig._programs if g.plc.name == "plc2").server.stop()

            t0 = time.perf_counter()
            timer = threading.Timer(fault_after_s, fault)
            timer.start()
            try:
                execute(dataclasses.replace(robot, plcs=plcs), plan, "plc", Path(tmp) / "x.mcap", options=options)
                raise SystemExit(f"{kind}: the run did not fault")
            except RigError:
                t_exit = time.perf_counter()
            finally:
                timer.cancel()
            log = read_execution_log(Path(tmp) / "x.mcap")
        finally:
            hole.close()
    t_fault = fault_at[0] - t0
    t_detect = next(e["wall_s"] for e in log.events if "stopping all PLCs" in e["text"])
    stops = [e["wall_s"] for e in log.events if e["text"] == "STOP written" and e["plc"] != "plc2"]
    return {"detect_s": t_detect - t_fault, "stop_all_s": max(stops) - t_detect, "exit_s": t_exit - t0 - t_fault}


def trial_process(robot, plan, options, fault_after_s: float) -> dict[str, float]:
    """plc2's own process killed with SIGKILL (the PLCs in their own processes, rig.procs)."""
    import signal

    from cdpm_plan.rig.procs import ProcessRig, RigSpec

    spec = RigSpec(robot, plan.length_m[0], PlannedLoadCell(plan.length_m, plan.tension_N))
    with ProcessRig(spec) as rig, tempfile.TemporaryDirectory() as tmp:
        fault_at: list[float] = []

        def fault() -> None:
            fault_at.append(time.perf_counter())
            os.kill(rig.pids["plc2"], signal.SIGKILL)

        t0 = time.perf_counter()
        timer = threading.Timer(fault_after_s, fault)
        timer.start()
        try:
            execute(dataclasses.replace(robot, plcs=rig.plcs), plan, "plc", Path(tmp) / "x.mcap", options=options)
            raise SystemExit("process: the run did not fault")
        except RigError:
            t_exit = time.perf_counter()
        finally:
            timer.cancel()
        log = read_execution_log(Path(tmp) / "x.mcap")
    t_fault = fault_at[0] - t0
    t_detect = next(e["wall_s"] for e in log.events if "stopping all PLCs" in e["text"])
    stops = [e["wall_s"] for e in log.events if e["text"] == "STOP written" and e["plc"] != "plc2"]
    return {"detect_s": t_detect - t_fault, "stop_all_s": max(stops) - t_detect, "exit_s": t_exit - t0 - t_fault}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--watchdog-ms", type=int, default=250)
    ap.add_argument("--kinds", default="blackhole,killed,process", help="comma-separated faults to measure")
    args = ap.parse_args()
    robot = load_robot(ROOT / "robots" / "paper_prototype.yaml")
    plan = synthetic_setpoints(robot, 3.0, 100.0, amplitude_m=0.02)
    wd = args.watchdog_ms * 1e-3
    options = StreamOptions(lookahead_s=0.25, watchdog_ms=args.watchdog_ms, plc_timeout_s=wd, io_timeout_s=1.0)
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; "
          f"watchdog {args.watchdog_ms} ms, plc_timeout_s {wd:g} s, io_timeout_s 1 s")
    for kind in args.kinds.split(","):
        rows = [trial_process(robot, plan, options, 0.5 + 0.3) if kind == "process" else
                trial(robot, plan, options, kind, 0.5 + 0.3) for _ in range(args.trials)]
        for key, label in (("detect_s", "fault -> detection"), ("stop_all_s", "detection -> STOP on all others"),
                           ("exit_s", "fault -> execute raises")):
            v = np.array([r[key] for r in rows]) * 1e3
            print(f"{kind:<10} {label:<32} median {np.median(v):7.1f} ms  max {v.max():7.1f} ms  (n={v.size}, "
                  f"load {os.getloadavg()[0]:.1f})")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
