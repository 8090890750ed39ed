"""`cdpm calibrate`: identify a rig's anchors, length offsets, cable density and EA from measured static poses
(measurements.py: the CSV; parameters.py: the parameter vector; sensitivity.py: equilibria and their analytic
derivatives; residuals.py: weighted residuals; identify.py: identifiability; fit.py: the least-squares fit;
write.py: CALIBRATED.yaml; report.py: figures and HTML; synthetic.py: a synthetic rig for tests and the demo)."""
from .fit import Calibration, calibrate
from .measurements import Measurements, read_measurements, write_measurements
from .parameters import GROUPS, ParameterSet, RigValues
from .residuals import Sigmas

__all__ = ["GROUPS", "Calibration", "Measurements", "ParameterSet", "RigValues", "Sigmas", "calibrate",
           "read_measurements", "write_measurements"]
