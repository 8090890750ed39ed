"""cdpm: batch planner for cable-driven parallel robots with sagging cables.

The public API; heavy libraries (toppra, ruckig, matplotlib, snap7) are imported only where used.
"""
import logging

from .description import Robot, TrajectorySpec, load_robot, load_trajectory
from .errors import CdpmError, InfeasiblePlanError, InputError, RigError

__version__ = "0.1.0"

__all__ = ["CdpmError", "InfeasiblePlanError", "InputError", "RigError", "Robot", "TrajectorySpec",
           "__version__", "load_robot", "load_trajectory"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
