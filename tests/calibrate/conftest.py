"""A synthetic rig (the prototype with anchors, offsets, density and EA off) measured at Table 2's poses and more."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import bundled_robot


@pytest.fixture(scope="session")
def proto():
    return bundled_robot("paper_prototype")


@pytest.fixture(scope="session")
def rig(proto):
    """(truth RigValues, measurements with orientation and load cells, true poses) at 11 + 29 poses."""
    from cdpm_plan.calibrate import synthetic as S

    truth = S.true_values(proto, seed=1)
    poses, labels = S.rig_poses(proto, 29, seed=2, angle_rad=0.1)
    meas, true_poses = S.measure(proto, truth, poses, sigma_rot_rad=1e-4, labels=labels, seed=3)
    return truth, meas, true_poses, poses

