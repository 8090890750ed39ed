"""`make demo`: plan the bundled paper example and write its report into outputs/."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CDPM = [sys.executable, "-m", "cdpm_plan"]


def run(*args: str) -> None:
    print("$ cdpm " + " ".join(args), flush=True)
    subprocess.run(CDPM + list(args), cwd=ROOT, check=True)


def main() -> None:
    run("validate", "robots/paper_prototype.yaml", "robots/cogiro_sim.yaml", "robots/ipanema_sim.yaml",
        "trajectories/paper_sim.yaml", "trajectories/paper_static_poses.yaml")
    run("cable", "--span", "10", "--dz", "-4", "--rho", "0.067", "--E", "2e9", "--area", "2e-6", "--tx", "200")
    run("plan", "robots/cogiro_sim.yaml", "trajectories/paper_sim.yaml", "-o", "outputs/paper-sim", "--force")
    run("plan", "robots/cogiro_sim.yaml", "trajectories/paper_sim.yaml", "-o", "outputs/paper-sim-paper-model",
        "--model", "paper", "--force")
    run("plan", "robots/paper_prototype.yaml", "trajectories/paper_static_poses.yaml", "-o",
        "outputs/paper-static-poses", "--force")
    # a short hop streamed in real time to the emulated rig (4 S7 PLC emulators on 127.0.0.1)
    run("plan", "robots/paper_prototype.yaml", "trajectories/prototype_hop.yaml", "-o", "outputs/prototype-hop",
        "--force")
    run("execute", "outputs/prototype-hop/plan.mcap")
    run("report", "outputs/paper-sim", "--compare", "outputs/paper-sim-paper-model")
    run("report", "outputs/paper-static-poses")
    run("report", "outputs/prototype-hop")
    # a synthetic "real rig" (the prototype with its anchors, winch zeros and cable off) calibrated from measurements
    print("$ python scripts/calibration_demo.py", flush=True)
    subprocess.run([sys.executable, "scripts/calibration_demo.py"], cwd=ROOT, check=True)
    print("reports: outputs/paper-sim/report.html, outputs/paper-static-poses/report.html, "
          "outputs/prototype-hop/report.html, outputs/calibration/report.html")


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as err:
        sys.exit(err.returncode)
