"""`make paper`: reproduce Luan & Thinh 2020's simulation (Section 7.1) and static-pose test (Table 2).

Plans paper_sim on both simulation robots with the paper's model and the exact one, and paper_static_poses on the
prototype, all verified with the exact forward-statics simulator; writes each plan into outputs/paper/ and prints
the positioning errors beside the paper's as a Markdown table (also saved as outputs/paper/summary.md). Ends with
what ignoring the prototype's swivel pulleys costs (``pulley_cost``). Every plan folder gets its report
(report.html); the prototype's Table 2 plan's report shows the paper's Table 2 beside the exact and the paper model.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cdpm_plan.description import load_robot, load_trajectory  # noqa: E402
from cdpm_plan.errors import CdpmError  # noqa: E402
from cdpm_plan.io.write import write_plan_outputs  # noqa: E402
from cdpm_plan.plan import plan  # noqa: E402
from cdpm_plan.report import build_report  # noqa: E402
from cdpm_plan.result import PlanOptions  # noqa: E402

# Table 2 of the paper: desired position and the measured positioning error (mm) on the prototype.
TABLE2_MM = [17.1464, 44.7884, 14.1774, 5.0990, 6.0828, 27.1477, 1.7321, 42.3438, 17.4642, 8.0623]


def run(robot: str, path: str, model: str, out: Path):
    r = load_robot(ROOT / "robots" / f"{robot}.yaml")
    s = load_trajectory(ROOT / "trajectories" / f"{path}.yaml")
    p = plan(r, s, PlanOptions(cable_model=model, verify_every=10))
    write_plan_outputs(p, out / f"{robot}-{path}-{model}", force=True)
    return p


def main() -> None:
    out = ROOT / "outputs" / "paper"
    lines = ["| robot | path | model | max error (mm) | mean (mm) | paper |", "| --- | --- | --- | --- | --- | --- |"]
    for robot in ("cogiro_sim", "ipanema_sim"):
        for model in ("paper", "exact"):
            p = run(robot, "paper_sim", model, out)
            e = p.error_stats_mm()
            paper = "within about ±6 mm (Fig. 22)" if model == "paper" else "(not in the paper)"
            lines.append(f"| {robot} | paper_sim | {model} | {e['max']:.4g} | {e['mean']:.4g} | {paper} |")
    table2 = ["", "Table 2 (prototype, static poses): error at each test position (mm)", "",
              "| point | desired (m) | paper's measured error | paper model (simulated) | exact model (simulated) |",
              "| --- | --- | --- | --- | --- |"]
    plans = {m: run("paper_prototype", "paper_static_poses", m, out) for m in ("paper", "exact")}
    for model, p in plans.items():
        e = p.error_stats_mm()
        lines.append(f"| paper_prototype | paper_static_poses | {model} | {e['max']:.4g} | {e['mean']:.4g} | "
                     f"Table 2: 1.7 to 44.8 mm measured |")
    idx = {m: np.searchsorted(p.t_s, p.waypoint_times_s - 1e-9) for m, p in plans.items()}
    for i in range(10):
        pos = plans["exact"].pose[idx["exact"][i], :3]
        cells = [f"{plans[m].err_mm[idx[m][i]]:.4g}" for m in ("paper", "exact")]
        table2.append(f"| P{i + 1} | ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) | {TABLE2_MM[i]:.4g} | "
                      f"{cells[0]} | {cells[1]} |")
    text = "\n".join(lines + table2 + pulley_cost(out)) + "\n"
    (out / "summary.md").write_text(text)
    print(text)
    for folder in sorted(p for p in out.iterdir() if (p / "plan.mcap").is_file()):
        print(f"report: {build_report(folder)}")


def pulley_cost(out: Path) -> list[str]:
    """What ignoring the prototype's 40 mm swivel pulleys costs (issue 15): plan paper_static_poses on the robot with
    pulleys (exact, verified with the pulley simulator), plan it again as if the anchors were fixed points at
    `anchor`, set the winch zeros at the start pose (the second plan's lengths shifted so that they equal the first
    plan's at sample 0), and simulate those lengths on the robot with pulleys at the ten test positions."""
    from cdpm_plan.statics.simulate import simulate_equilibrium

    with_p = run("paper_prototype_pulleys", "paper_static_poses", "exact", out)
    fixed = run("paper_prototype", "paper_static_poses", "exact", out)
    idx = np.searchsorted(with_p.t_s, with_p.waypoint_times_s[:10] - 1e-9)
    desired = with_p.pose[idx]
    zeroed = fixed.length_m[idx] + (with_p.length_m[0] - fixed.length_m[0])[None, :]
    start = desired + np.array([0.005, -0.005, 0.005, 0.002, -0.002, 0.002])
    sim = simulate_equilibrium(with_p.robot, zeroed, start, desired_poses=desired)
    raw = simulate_equilibrium(with_p.robot, fixed.length_m[idx], start, desired_poses=desired)
    if not (sim.converged.all() and raw.converged.all()):
        raise CdpmError("pulley comparison: the simulator did not converge")
    dl = np.abs(fixed.length_m - with_p.length_m)
    e = with_p.error_stats_mm()
    return ["", "Swivel pulleys (40 mm, inlet below) on the prototype, paper_static_poses, exact model", "",
            "| plan | max error (mm) | mean (mm) |", "| --- | --- | --- |",
            f"| with the pulleys (paper_prototype_pulleys) | {e['max']:.2g} | {e['mean']:.2g} |",
            f"| anchors as fixed points, winch zeros at the start pose | {sim.error_mm.max():.3g} | "
            f"{sim.error_mm.mean():.3g} |",
            f"| anchors as fixed points, no zeroing | {raw.error_mm.max():.3g} | {raw.error_mm.mean():.3g} |", "",
            f"Length difference between the two plans: {dl.min() * 1e3:.1f} to {dl.max() * 1e3:.1f} mm per cable; "
            f"errors at P1..P10 with zeroing: " + ", ".join(f"{v:.3g}" for v in sim.error_mm) + " mm."]


if __name__ == "__main__":
    try:
        main()
    except CdpmError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(err.exit_code)
