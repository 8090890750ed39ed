"""`make demo`: run the bundled example with whatever commands exist so far."""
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


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as err:
        sys.exit(err.returncode)
