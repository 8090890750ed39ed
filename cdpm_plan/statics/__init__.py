"""Statics of the platform: geometry of the cables, required wrench, sag-aware structure, tension
distribution and the exact forward-statics (truth) simulator."""

from .simulate import SimulationResult, simulate_equilibrium
from .solve import StaticsResult, solve_statics
from .structure import linear_structure

__all__ = ["SimulationResult", "StaticsResult", "linear_structure", "simulate_equilibrium",
           "solve_statics"]
