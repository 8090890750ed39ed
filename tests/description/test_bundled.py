"""The bundled robot and trajectory files load and match the paper's parameters."""
import numpy as np
import pytest

from cdpm_plan.description import load_robot, load_trajectory


@pytest.mark.parametrize("name, rho, ea, frame", [
    ("paper_prototype", 0.09, 3.5e9 * 4e-6, (3.0, 6.0, 3.0)),
    ("cogiro_sim", 0.067, 2e9 * 2e-6, (15.0, 11.0, 6.0)),
    ("ipanema_sim", 0.067, 2e9 * 2e-6, (15.0, 11.0, 6.0)),
])
def test_bundled_robot(root, name, rho, ea, frame):
    r = load_robot(root / "robots" / f"{name}.yaml")
    assert r.n_cables == 8 and r.dof == 6
    assert r.platform.mass_kg == 50.0
    np.testing.assert_allclose(np.subtract(r.frame_max_m, r.frame_min_m), frame)
    np.testing.assert_allclose(r.weight_per_length_Npm, rho * 9.81)
    np.testing.assert_allclose(r.stiffness_N, ea)
    assert r.anchor_world_m.shape == (8, 3) and not r.anchor_world_m.flags.writeable
    # box inertia about the centre: m (b^2 + c^2) / 12
    np.testing.assert_allclose(r.inertia_kgm2[0, 0], 50.0 * (0.3**2 + 0.5**2) / 12)
    assert len(r.sha256) == 64


def test_bundled_trajectories(root):
    t = load_trajectory(root / "trajectories" / "paper_sim.yaml")
    assert t.generator == "quintic" and t.rate_hz == 100
    poses = t.poses()
    assert np.allclose(poses[:, 2], 1.5) and np.allclose(poses[:, 3:], 0.0)
    assert np.allclose(poses[0], poses[-1])  # closed path
    s = load_trajectory(root / "trajectories" / "paper_static_poses.yaml")
    assert len(s.waypoints) == 11 and s.waypoints[0].dwell_s == 5.0
