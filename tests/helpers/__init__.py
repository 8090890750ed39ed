"""Helpers shared by the test suite (import as ``from helpers import ...``; ``tests/`` is on pytest's pythonpath).

- ``helpers.paths``: the checkout's ROOT and the bundled robot and trajectory files;
- ``helpers.cli``: run ``cdpm`` in-process (``invoke``) or as a bounded subprocess (``run_cdpm``), and check that a
  failure is one ``error:`` line with no traceback;
- ``helpers.cable_refs``: independent cable references (Irvine in 50-digit decimals, the equilibrium ODE);
- ``helpers.trajectory``: independent checks of a sampled trajectory, shared by every generator's tests;
- ``helpers.report_synthetic``: synthetic plans for the report tests;
- ``helpers.plans``: ``synthetic_plan``, a self-consistent plan for the writers' and readers' tests.
- ``helpers.workspace_lp``: the workspace tests' independent LP (HiGHS on the exact structure), limits shifted.
- ``helpers.workspace_fake``: an analytic stand-in for the workspace's per-point physics (pipeline tests) and workspace.vti
  read by VTK's own reader.
"""
from .paths import COGIRO, HOP, PROTO, ROBOTS, ROOT, TRAJECTORIES, bundled_robot, bundled_trajectory

__all__ = ["ROOT", "ROBOTS", "TRAJECTORIES", "COGIRO", "PROTO", "HOP", "bundled_robot", "bundled_trajectory"]
