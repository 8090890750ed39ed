"""Robot and trajectory descriptions: immutable objects loaded from validated YAML."""
from .load import load_robot, load_trajectory, robot_from_document, trajectory_from_document, validate_files
from .robot import Cable, Platform, Plc, Robot, Winch
from .trajectory import Limits, TrajectorySpec, Waypoint

__all__ = ["Cable", "Limits", "Platform", "Plc", "Robot", "TrajectorySpec", "Waypoint", "Winch", "load_robot",
           "load_trajectory", "robot_from_document", "trajectory_from_document", "validate_files"]
