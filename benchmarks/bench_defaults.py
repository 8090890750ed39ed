"""`cdpm execute` defaults under load: the bundled static-pose plan and a 60 s 1 kHz plan, N runs each, beside
CPU-bound processes; then kill -9 of the executor and the time until every PLC holds (issue 12 item 6).

    python benchmarks/bench_defaults.py [--buffer-s 0.5] [--watchdog-ms 500] [--runs 5] [--burners 2]
                                        [--plans static,1k60] [--kills 3]

Every run is the user's command line, `cdpm execute PLAN.mcap --buffer-s B --watchdog-ms W` (the emulated PLCs in
their own processes, truth-simulator load cells). ``--buffer-s`` / ``--watchdog-ms`` left out: the CLI's defaults.
``--nice -10`` runs the executor and its emulated PLCs ahead of the burners and the machine's other jobs (nice 0).
Kill test: `cdpm emulate` in its own process group, `cdpm execute --target plc` against it, SIGKILL of the
executor 2 s into the run; this script then reads every PLC's status (its own S7 connection, every ~1 ms) until it
reports FAULT with PC_WATCHDOG, and prints the time from the kill. The burners are started and stopped here; the
load average (1 min) is printed with every figure, since the machine may carry more than the burners.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
CDPM = [str(Path(sys.executable).parent / "cdpm")]
ROBOT = ROOT / "robots" / "paper_prototype.yaml"


def load() -> float:
    return os.getloadavg()[0]


def burners(n: int, nice: int = 0) -> list[subprocess.Popen]:
    """n CPU-bound processes at the nice value this script started with (its own ``--nice`` undone)."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=lambda: os.nice(-nice))
            for _ in range(n)]


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def make_plans(out: Path, which: list[str]) -> dict[str, Path]:
    """plan.mcap of the bundled static-pose trajectory and of a ~60 s prototype trajectory at 1 kHz."""
    plans = {}
    for name in which:
        if name == "static":
            traj = ROOT / "trajectories" / "paper_static_poses.yaml"
        elif name == "1k60":
            doc = yaml.safe_load((ROOT / "trajectories" / "prototype_hop.yaml").read_text())
            doc.update(name="hop-1khz-60s", rate=1000)
            doc["waypoints"] = [{"pose": [0.22, -0.45, 1.43, 0, 0, 0], "dwell": 25.5},
                                {"pose": [0, 0, 1.5, 0, 0, 0], "dwell": 25.5}]
            traj = out / "hop_1k60.yaml"
            traj.write_text(yaml.safe_dump(doc))
        else:
            raise SystemExit(f"unknown plan {name!r} (static, 1k60)")
        folder = out / name
        subprocess.run(CDPM + ["plan", str(ROBOT), str(traj), "-o", str(folder)], check=True,
                       stdout=subprocess.DEVNULL)
        plans[name] = folder / "plan.mcap"
    return plans


def timing_args(buffer_s: float | None, watchdog_ms: int | None) -> list[str]:
    args = []
    if buffer_s is not None:
        args += ["--buffer-s", f"{buffer_s:g}"]
    if watchdog_ms is not None:
        args += ["--watchdog-ms", str(watchdog_ms)]
    return args


def one_run(plan: Path, log: Path, targs: list[str]) -> dict:
    from cdpm_plan.rig import read_execution_log

    l0, t0 = load(), time.monotonic()
    res = subprocess.run(CDPM + ["execute", str(plan), "-o", str(log)] + targs, capture_output=True, text=True)
    wall = time.monotonic() - t0
    logs = [log] if log.exists() else list(log.parent.glob(log.stem + "*nothing-moved*"))
    s = read_execution_log(logs[0]).summary if logs else {}
    lat = read_execution_log(logs[0]).latency_s if logs else np.zeros(1)
    err = res.stderr.strip().splitlines()[-1] if res.returncode else ""
    return {"exit": res.returncode, "outcome": s.get("outcome", "?"), "underruns": s.get("underruns", -1),
            "p99_ms": float(np.percentile(lat, 99) * 1e3) if lat.size else float("nan"),
            "max_ms": float(lat.max() * 1e3) if lat.size else float("nan"),
            "least_buffer_ms": (s.get("min_buffer_s") or 0.0) * 1e3, "wall_s": wall,
            "load": f"{l0:.1f}-{load():.1f}", "error": err}


def kill_test(plan: Path, work: Path, targs: list[str], watchdog_ms: int) -> dict:
    """SIGKILL the executor 2 s into streaming; seconds from the kill until each PLC reports PC_WATCHDOG."""
    from cdpm_plan.description.robot import Plc
    from cdpm_plan.rig import protocol as p
    from cdpm_plan.rig.transports import S7Settings, link_for

    emu = subprocess.Popen(CDPM + ["emulate", str(ROBOT), "--plan", str(plan), "--ports", "0,0,0,0"],
                           stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    execu = None
    links = []
    try:
        doc = yaml.safe_load(ROBOT.read_text())
        endpoints = {}
        while len(endpoints) < len(doc["plcs"]):
            line = emu.stdout.readline()
            if not line:
                raise SystemExit("cdpm emulate ended before it served")
            name, addr, db = line.split()
            endpoints[name] = int(addr.rsplit(":", 1)[1])
        for q in doc["plcs"]:
            for k in ("host", "port", "rack", "slot", "db"):
                q.pop(k, None)
            q["transport"] = {"kind": "s7", "host": "127.0.0.1", "port": endpoints[q["name"]], "db": 10}
        rig = work / "rig.yaml"
        rig.write_text(yaml.safe_dump(doc))
        links = [link_for(Plc(n, S7Settings(host="127.0.0.1", port=port, db=10)), connect_timeout_s=5.0, io_timeout_s=2.0)
                 for n, port in endpoints.items()]
        for lk in links:
            lk.connect()
            lk.handshake()
        execu = subprocess.Popen(CDPM + ["execute", str(plan), "--target", "plc", "--robot", str(rig), "-o",
                                         str(work / "killed.mcap")] + targs,
                                 stdout=subprocess.DEVNULL, stderr=open(work / "killed.err", "w"))
        deadline = time.monotonic() + 60
        while not all(lk.read_status().state == p.PlcState.RUNNING for lk in links):
            if time.monotonic() > deadline or execu.poll() is not None:
                return {"error": "the run did not start: " + (work / "killed.err").read_text().strip()[-300:]}
            time.sleep(0.01)
        time.sleep(2.0)
        l0 = load()
        execu.send_signal(signal.SIGKILL)
        t_kill = time.monotonic()
        execu.wait(10)
        held: dict[str, float] = {}
        states: dict[str, str] = {}
        while len(held) < len(links) and time.monotonic() - t_kill < 10 * watchdog_ms * 1e-3 + 5:
            for lk in links:
                if lk.plc_name in held:
                    continue
                st = lk.read_status()
                if st.state in (p.PlcState.FAULT, p.PlcState.HOLD):
                    held[lk.plc_name] = time.monotonic() - t_kill
                    states[lk.plc_name] = f"{st.state.name} {'|'.join(f.name for f in p.Fault if f and f in st.fault)}"
            time.sleep(0.001)
        return {"held_s": held, "states": states, "load": f"{l0:.1f}"}
    finally:
        for lk in links:
            lk.close()
        if execu is not None and execu.poll() is None:
            execu.kill()
            execu.wait(5)
        os.killpg(emu.pid, signal.SIGTERM)
        try:
            emu.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(emu.pid, signal.SIGKILL)
            emu.wait(5)


def main() -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from machine import cpu_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--buffer-s", type=float, default=None, help="default: the CLI's")
    ap.add_argument("--watchdog-ms", type=int, default=None, help="default: the CLI's")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--burners", type=int, default=2, help="CPU-bound processes beside the executor (default 2)")
    ap.add_argument("--plans", default="static,1k60", help="comma-separated: static, 1k60")
    ap.add_argument("--kills", type=int, default=3, help="kill -9 trials (0: none)")
    ap.add_argument("--nice", type=int, default=0,
                    help="run the executor and its emulated PLCs at this nice increment, the burners and every other "
                         "job of the machine not (e.g. -10: the executor at the priority a rig PC gives it; needs "
                         "privilege)")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))   # finally: stop the burners
    if args.nice:
        os.nice(args.nice)
    from cdpm_plan.cli.execute import execute as cli_execute

    wd_default = next(p.default for p in cli_execute.params if p.name == "watchdog_ms")
    watchdog = args.watchdog_ms if args.watchdog_ms is not None else wd_default
    targs = timing_args(args.buffer_s, args.watchdog_ms)
    print(f"# bench_defaults: {cpu_model()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}, "
          f"load average {load():.1f} at start; {args.burners} burners; nice {os.nice(0)}; execute "
          f"{' '.join(targs) or '(defaults)'}",
          flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        plans = make_plans(work, args.plans.split(","))
        burn = burners(args.burners, args.nice)
        try:
            for name, plan in plans.items():
                ok = 0
                for i in range(args.runs):
                    r = one_run(plan, work / f"{name}-{i}.mcap", targs)
                    ok += r["exit"] == 0 and r["underruns"] == 0
                    print(f"{name} run {i + 1}: exit {r['exit']} {r['outcome']}, underruns {r['underruns']}, cycle "
                          f"latency p99 {r['p99_ms']:.1f} max {r['max_ms']:.1f} ms, least buffer "
                          f"{r['least_buffer_ms']:.0f} ms, {r['wall_s']:.0f} s, load {r['load']}"
                          + (f"; {r['error']}" if r["error"] else ""), flush=True)
                print(f"{name}: {ok} of {args.runs} done with 0 underruns", flush=True)
            plan = plans.get("1k60") or next(iter(plans.values()))
            worst = []
            for i in range(args.kills):
                r = kill_test(plan, work, targs, watchdog)
                if "error" in r:
                    print(f"kill -9 trial {i + 1}: {r['error']}", flush=True)
                    continue
                worst.append(max(r["held_s"].values()) if len(r["held_s"]) == 4 else float("inf"))
                print(f"kill -9 trial {i + 1} (load {r['load']}): " + ", ".join(
                    f"{n} {r['states'][n]} after {t * 1e3:.0f} ms" for n, t in sorted(r["held_s"].items())),
                    flush=True)
            if worst:
                print(f"kill -9: every PLC held within {max(worst) * 1e3:.0f} ms of the kill (watchdog "
                      f"{watchdog} ms) in {len(worst)} trials", flush=True)
        finally:
            stop(burn)


if __name__ == "__main__":
    main()
