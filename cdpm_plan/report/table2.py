"""The paper's Table 2 beside a plan: its measured positions (bundled data file) and the paper model's prediction.

`reference()` reads cdpm_plan/data/luan_thinh_2020_table2.csv (the paper's desired and measured positions, m, and
errors, mm). `match(plan, rows)` pairs the plan's static poses with the paper's test positions (same desired position
to 0.5 mm), so the comparison appears for any trajectory through the paper's ten points, and only for such a one.
`predict(plan, samples, model)` is what a cable model predicts at given samples: that model's lengths for the
desired poses at rest (tensions by `rest_objective`), put into the exact forward-statics simulator, the same truth
the planner verifies with. For the `paper` model this is the paper's prediction error on its own prototype.
Pure numpy and the statics library; nothing here draws.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources

import numpy as np

from ..errors import CdpmError
from ..result import Plan

DATA_FILE = "luan_thinh_2020_table2.csv"
MATCH_TOL_M = 5e-4          # a static pose is the paper's test position when the desired positions agree this well
ROUND_OFF_MM = 1e-6         # an exact-model error below this is floating-point round-off, not a signal


@dataclass(frozen=True)
class Measured:
    """The paper's Table 2: point names, desired and measured ("actual") positions (k, 3) in m, errors (k,) in mm
    as printed."""

    points: tuple[str, ...]
    desired_m: np.ndarray
    actual_m: np.ndarray
    error_mm: np.ndarray

    @property
    def delta_mm(self) -> np.ndarray:
        """(k, 3) measured minus desired position, mm."""
        return (self.actual_m - self.desired_m) * 1e3


def reference() -> Measured:
    """The bundled Table 2 of Luan & Thinh 2020 (citation in the file's header)."""
    text = resources.files("cdpm_plan").joinpath("data", DATA_FILE).read_text(encoding="utf-8")
    rows = list(csv.DictReader(line for line in text.splitlines() if line and not line.startswith("#")))
    num = lambda keys: np.array([[float(r[k]) for k in keys] for r in rows])   # noqa: E731
    return Measured(points=tuple(r["point"] for r in rows),
                    desired_m=num(("desired_x_m", "desired_y_m", "desired_z_m")),
                    actual_m=num(("actual_x_m", "actual_y_m", "actual_z_m")),
                    error_mm=num(("error_mm",))[:, 0])


def match(desired_m: np.ndarray, measured: Measured) -> np.ndarray | None:
    """For each of the paper's points, the index of the row of desired_m (k, 3) at its desired position; None unless
    every paper point is found (a path that is not the Table 2 test)."""
    desired_m = np.asarray(desired_m, dtype=float).reshape(-1, 3)
    if desired_m.shape[0] == 0:
        return None
    dist = np.linalg.norm(measured.desired_m[:, None, :] - desired_m[None, :, :], axis=-1)
    idx = np.argmin(dist, axis=1)
    if not np.all(dist[np.arange(idx.size), idx] <= MATCH_TOL_M):
        return None
    return idx


def rest_objective(plan: Plan):
    """The tension objective for poses held at rest: the plan's own, except that the smooth tracker (sequential,
    it needs the previous sample) is replaced by the min-norm distribution it settles to during a dwell."""
    objective = plan.options.tension_objective()
    return "min-norm" if getattr(objective, "sequential", False) else objective


def predict(plan: Plan, samples: np.ndarray, model: str) -> np.ndarray:
    """Equilibrium poses (k, 6) the exact simulator reaches with `model`'s unstrained lengths for the plan's desired
    (quasi-static) poses at `samples`; NaN rows where that model has no solution or the simulator does not converge
    (the report says so instead of showing a number)."""
    from ..plan import VERIFY_START_OFFSET
    from ..statics.simulate import simulate_equilibrium
    from ..statics.solve import solve_statics
    from ..statics.wrench import required_wrench

    samples = np.asarray(samples, dtype=int)
    robot = plan.robot
    poses = np.array(plan.pose[samples], dtype=float)
    out = np.full((samples.size, 6), np.nan)
    if samples.size == 0:
        return out
    try:
        res = solve_statics(robot, poses, required_wrench(robot, poses), model, rest_objective(plan))
        start = poses + VERIFY_START_OFFSET[None, :]
        if robot.platform.type == "point":
            start[:, 3:] = 0.0
        sim = simulate_equilibrium(robot, res.length_m, start, desired_poses=poses)
    except CdpmError:
        return out
    ok = sim.converged & sim.stable
    out[ok] = sim.poses[ok]
    return out
