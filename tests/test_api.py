"""Pins the public names of cdpm_plan, so that a change to the API is deliberate."""
import cdpm_plan


def test_public_api():
    assert sorted(cdpm_plan.__all__) == ["CdpmError", "InfeasiblePlanError", "InputError", "RigError", "Robot",
                                         "TrajectorySpec", "__version__", "load_robot", "load_trajectory"]
    for name in cdpm_plan.__all__:
        assert hasattr(cdpm_plan, name)


def test_exit_codes():
    from cdpm_plan.errors import CableModelError, InfeasiblePlanError, InputError, RigError, RobotFileError
    assert (InputError.exit_code, RobotFileError.exit_code, CableModelError.exit_code) == (2, 2, 2)
    assert InfeasiblePlanError.exit_code == 3 and RigError.exit_code == 4
