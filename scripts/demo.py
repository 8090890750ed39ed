"""`make demo`: plan the bundled paper example and write its report into outputs/."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CDPM = [sys.executable, "-m", "cdpm_plan"]


def run(*args: str) -> None:
    print("$ cdpm " + " ".join(args), flush=True)
    subprocess.run(CDPM + list(args), cwd=ROOT, check=True)


def main() -> None:
    from cdpm_plan.cli.main import COMMANDS

    run("validate", "robots/paper_prototype.yaml", "robots/cogiro_sim.yaml", "robots/ipanema_sim.yaml",
        "trajectories/paper_sim.yaml", "trajectories/paper_static_poses.yaml")
    run("cable", "--span", "10", "--dz", "-4", "--rho", "0.067", "--E", "2e9", "--area", "2e-6", "--tx", "200")
    run("plan", "robots/cogiro_sim.yaml", "trajectories/paper_sim.yaml", "-o", "outputs/paper-sim", "--force")
    run("plan", "robots/cogiro_sim.yaml", "trajectories/paper_sim.yaml", "-o", "outputs/paper-sim-paper-model",
        "--model", "paper", "--force")
    if "execute" in COMMANDS:
        run("plan", "robots/paper_prototype.yaml", "trajectories/paper_static_poses.yaml", "-o",
            "outputs/paper-static-poses", "--force")
        run("execute", "outputs/paper-static-poses/plan.mcap")
    if "report" in COMMANDS:
        run("report", "outputs/paper-sim", "--compare", "outputs/paper-sim-paper-model")
        if "execute" in COMMANDS:
            run("report", "outputs/paper-static-poses")


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as err:
        sys.exit(err.returncode)
