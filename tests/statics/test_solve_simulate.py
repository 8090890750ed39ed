"""Sag-aware statics with the cable models, and the exact forward-statics simulator.

Independent references: the exact catenary's own inverse (forces from lengths), finite differences, a numerical
quadrature of the cables' potential energy (scipy), closed-form tension magnitudes.
"""

import numpy as np
import pytest

from cdpm_plan.cable import catenary
from cdpm_plan.cable import get_model

from scipy.integrate import quad

from cdpm_plan.conventions import rotation_matrix
from cdpm_plan.description import load_robot, robot_from_document
from cdpm_plan.errors import InfeasiblePlanError
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.simulate import residual_and_jacobian, simulate_equilibrium
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.structure import linear_structure
from cdpm_plan.statics.wrench import euler_rate_matrix, required_wrench

from helpers import ROOT

SIM_ROBOTS = ("cogiro_sim", "ipanema_sim")


def rectangle_poses(n, z=1.5):
    """Poses on the bundled paper_sim path: the rectangle x in [-5, 5], y in [-3.5, 3.5] at z = 1.5 m."""
    corners = np.array([[5, -3.5], [5, 3.5], [-5, 3.5], [-5, -3.5], [5, -3.5]])
    s = np.linspace(0, 4, n, endpoint=False)
    seg = s.astype(int)
    xy = corners[seg] + (s - seg)[:, None] * (corners[seg + 1] - corners[seg])
    return np.column_stack([xy, np.full(n, z), np.zeros((n, 3))])


@pytest.fixture(scope="module", params=SIM_ROBOTS)
def sim_robot(request):
    return load_robot(ROOT / "robots" / f"{request.param}.yaml")


def check_plan(robot, poses, res, model):
    """Balance with the model's own Tz, tension limits at both ends, lengths consistent with the catenary."""
    geo = cable_geometry(robot, poses)
    w = robot.weight_per_length_Npm
    np.testing.assert_allclose(cable_wrench(geo, res.tx_N, res.tz_N)[:, :robot.dof],
                               required_wrench(robot, poses)[:, :robot.dof], atol=1e-6)
    st = get_model(model).tz_and_length(res.tx_N, geo.span_m, geo.dz_m, w[None], robot.stiffness_N[None])
    np.testing.assert_allclose(st.tz_N, res.tz_N, atol=1e-9)
    np.testing.assert_allclose(st.length_m, res.length_m, atol=1e-12)
    tp = np.hypot(res.tx_N, res.tz_N)
    ta = np.hypot(res.tx_N, res.tz_N + w * res.length_m)
    np.testing.assert_allclose(res.tension_platform_N, tp)
    np.testing.assert_allclose(res.tension_anchor_N, ta)
    for t in (tp, ta):
        assert np.all(t >= robot.tension_min_N - 1e-6) and np.all(t <= robot.tension_max_N + 1e-6)


@pytest.mark.parametrize("objective", ["smooth", "min-norm", "centroid"])
def test_exact_plan_returns_the_desired_pose_in_the_truth_simulator(sim_robot, objective):
    poses = rectangle_poses(36)
    res = solve_statics(sim_robot, poses, required_wrench(sim_robot, poses), "exact", objective)
    check_plan(sim_robot, poses, res, "exact")
    assert res.iterations <= 5 and res.wrench_residual.max() < 1e-6 and res.closure_m.max() < 1e-9
    # independent inverse: the catenary's forces for the planned lengths are the planned forces
    geo = cable_geometry(sim_robot, poses)
    tx, tz = catenary.forces(geo.span_m.ravel(), geo.dz_m.ravel(), res.length_m.ravel(),
                             np.tile(sim_robot.weight_per_length_Npm, len(poses)),
                             np.tile(sim_robot.stiffness_N, len(poses)))
    np.testing.assert_allclose(tx.reshape(res.tx_N.shape), res.tx_N, rtol=1e-8)
    # start the simulator away from the answer: 2 cm off and rotated by 0.02 rad
    start = poses + np.r_[0.02, -0.01, 0.015, 0.02, -0.01, 0.015]
    sim = simulate_equilibrium(sim_robot, res.length_m, start, desired_poses=poses)
    assert sim.converged.all()
    assert np.abs(sim.poses - poses).max() < 1e-6
    assert sim.error_mm.max() < 1e-3
    np.testing.assert_allclose(sim.tx_N, res.tx_N, atol=1e-5)


def test_paper_model_plan_errors_are_millimetres(sim_robot):
    """The paper's approximate model has a few mm of positioning error (its Section 7.1: within about 6 mm)."""
    poses = rectangle_poses(24)
    res = solve_statics(sim_robot, poses, required_wrench(sim_robot, poses), "paper")
    check_plan(sim_robot, poses, res, "paper")
    sim = simulate_equilibrium(sim_robot, res.length_m, poses)
    assert sim.converged.all()
    assert 0.1 < sim.error_mm.max() < 20.0


@pytest.mark.parametrize("model", ["exact", "paper", "parabolic", "straight"])
def test_linear_structure_and_tension_interval(model):
    robot = load_robot(ROOT / "robots" / "ipanema_sim.yaml")
    poses = rectangle_poses(8)
    geo = cable_geometry(robot, poses)
    tx = np.full((8, 8), 60.0)
    h, offset, lo, hi = linear_structure(robot, poses, model, tx)
    m = get_model(model)
    w, ea = robot.weight_per_length_Npm[None], robot.stiffness_N[None]
    st = m.tz_and_length(tx, geo.span_m, geo.dz_m, w, ea)
    np.testing.assert_allclose(np.einsum("kdi,ki->kd", h, tx) + offset, cable_wrench(geo, tx, st.tz_N), atol=1e-9)
    # the interval's ends put a tension limit on one of the two ends of the cable exactly
    for x, limit, pick in ((lo, robot.tension_min_N, np.minimum), (hi, robot.tension_max_N, np.maximum)):
        s = m.tz_and_length(x, geo.span_m, geo.dz_m, w, ea)
        t = pick(np.hypot(x, s.tz_N), np.hypot(x, s.tz_N + w * s.length_m))
        ok = x > 1e-3 + 1e-9
        if model == "paper":          # Eq. 54 may set the lower end instead
            ok &= ~np.isclose(x, -(s.tz_N - s.dtz_dtx * x) / np.abs(s.dtz_dtx))
        np.testing.assert_allclose(t[ok], np.broadcast_to(limit, t.shape)[ok], rtol=1e-9)
        # just inside the interval the tensions hold at both ends
        xi = x + (1e-6 if limit is robot.tension_min_N else -1e-6)
        s = m.tz_and_length(xi, geo.span_m, geo.dz_m, w, ea)
        for tt in (np.hypot(xi, s.tz_N), np.hypot(xi, s.tz_N + w * s.length_m)):
            assert np.all(tt >= robot.tension_min_N - 1e-6) and np.all(tt <= robot.tension_max_N + 1e-6)


def test_smooth_series_on_the_path_has_no_jumps(sim_robot):
    steps = []
    for n in (400, 1600):
        poses = rectangle_poses(n)
        tx = solve_statics(sim_robot, poses, required_wrench(sim_robot, poses), "exact").tx_N
        steps.append(np.abs(np.diff(tx, axis=0)).max())
    assert steps[1] < 0.35 * steps[0]


def test_infeasible_sample_is_reported_with_time_pose_and_cables():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    poses = rectangle_poses(10)
    wr = required_wrench(robot, poses)
    wr[6, 2] *= 40.0                                     # 2 t payload on one sample
    t_s = np.arange(10) * 0.5
    with pytest.raises(InfeasiblePlanError, match=r"t = 3 s \(sample 6\), pose \[.*conflicting cables: c\d"):
        solve_statics(robot, poses, wr, "exact", t_s=t_s)


# ------------------------------------------------------------------------------------------ the simulator
def test_simulator_jacobian_against_finite_differences():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    p = np.array([[1.0, -0.5, 1.8, 0.1, -0.05, 0.08]])
    rng = np.random.default_rng(0)
    tx, tz = rng.uniform(50, 150, (1, 8)), rng.uniform(30, 100, (1, 8))
    length = cable_geometry(robot, p).chord_m * 1.01
    _, _, jac, g_mat, b_mat, wp = residual_and_jacobian(robot, p, tx, tz, length)
    eps = 1e-6
    for j in range(6):
        dp = np.zeros((1, 6))
        dp[0, j] = eps
        c1, b1, *_ = residual_and_jacobian(robot, p + dp, tx, tz, length)
        c0, b0, *_ = residual_and_jacobian(robot, p - dp, tx, tz, length)
        np.testing.assert_allclose(-(c1 - c0)[0] / (2 * eps), g_mat[0, :, :, j], atol=1e-7)
        np.testing.assert_allclose((b1 - b0)[0] / (2 * eps), wp[0, :, j], atol=1e-5)
    for i in range(8):
        for a in range(2):
            d = np.zeros((1, 8))
            d[0, i] = eps
            plus = (tx + d, tz) if a == 0 else (tx, tz + d)
            minus = (tx - d, tz) if a == 0 else (tx, tz - d)
            c1, b1, *_ = residual_and_jacobian(robot, p, *plus, length)
            c0, b0, *_ = residual_and_jacobian(robot, p, *minus, length)
            np.testing.assert_allclose((b1 - b0)[0] / (2 * eps), b_mat[0, :, i, a], atol=1e-7)
            np.testing.assert_allclose((c1 - c0)[0, i] / (2 * eps), jac[0, i, :, a], rtol=1e-5, atol=1e-12)


def potential_energy(robot, pose, length):
    """Cables' elastic + gravitational energy (quadrature along each cable) plus the platform's weight."""
    geo = cable_geometry(robot, pose[None])
    w, ea = robot.weight_per_length_Npm, robot.stiffness_N
    tx, tz = catenary.forces(geo.span_m[0], geo.dz_m[0], length, w, ea)
    u = robot.platform.mass_kg * robot.gravity_mps2 * (pose[2] + (rotation_matrix(pose[3:]) @ robot.com_platform_m)[2])
    for i in range(robot.n_cables):
        zb = geo.attach_world_m[0, i, 2]

        def z_at(s, i=i):                 # the point s (unstrained) from B: B minus the end of a sub-cable of length s
            return zb - catenary.end_position(tx[i], tz[i], s, w[i], ea[i])[1] if s > 0 else zb

        elastic = quad(lambda s: (tx[i] ** 2 + (tz[i] + w[i] * s) ** 2) / (2 * ea[i]), 0, length[i],
                       epsabs=1e-13, epsrel=1e-13)[0]
        grav = quad(lambda s: w[i] * z_at(s), 0, length[i], epsabs=1e-12, epsrel=1e-13, limit=200)[0]
        u += elastic + grav
    return u


def test_cable_forces_derive_from_the_potential_energy():
    """-dU/dp equals the generalized force of the net wrench [F; E^T M]: the simulator's stiffness is U's Hessian."""
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    pose = np.array([0.5, 0.3, 1.6, 0.05, -0.03, 0.04])
    length = cable_geometry(robot, pose[None]).chord_m[0] * 1.02
    geo = cable_geometry(robot, pose[None])
    tx, tz = catenary.forces(geo.span_m[0], geo.dz_m[0], length, robot.weight_per_length_Npm, robot.stiffness_N)
    net = cable_wrench(geo, tx[None], tz[None]) - required_wrench(robot, pose[None])
    q = np.r_[net[0, :3], euler_rate_matrix(pose[3:]).T @ net[0, 3:]]
    h = 1e-5
    for j in range(6):
        dp = np.zeros(6)
        dp[j] = h
        du = (potential_energy(robot, pose + dp, length) - potential_energy(robot, pose - dp, length)) / (2 * h)
        assert -du == pytest.approx(q[j], abs=2e-3 * (1 + abs(q[j])))


def test_stability_flag_matches_finite_difference_hessian():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    poses = rectangle_poses(8)
    res = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid")
    sim = simulate_equilibrium(robot, res.length_m, poses)
    w, ea = robot.weight_per_length_Npm, robot.stiffness_N

    def gen_force(p):
        geo = cable_geometry(robot, p[None])
        tx, tz = catenary.forces(geo.span_m[0], geo.dz_m[0], res.length_m[k], w, ea)
        net = cable_wrench(geo, tx[None], tz[None]) - required_wrench(robot, p[None])
        return np.r_[net[0, :3], euler_rate_matrix(p[3:]).T @ net[0, 3:]]

    for k in (0, 3):
        hess = np.zeros((6, 6))
        for j in range(6):
            dp = np.zeros(6)
            dp[j] = 1e-6
            hess[:, j] = -(gen_force(sim.poses[k] + dp) - gen_force(sim.poses[k] - dp)) / 2e-6
        assert np.abs(hess - hess.T).max() < 1e-3 * np.abs(hess).max()       # conservative: symmetric
        ev = np.linalg.eigvalsh(0.5 * (hess + hess.T))
        assert sim.stiffness_min[k] == pytest.approx(ev[0], rel=1e-4, abs=1e-3)
        assert sim.stable[k] == (ev[0] > 0)


# --------------------------------------------------------------------------------------- robots in code
def make_robot(n, platform="rigid", top=None):
    """n cables: anchors on a circle (radius 4 m, alternately top z = 4 and bottom z = 0 beyond ``top``)."""
    top = n if top is None else top
    cables = []
    for i in range(n):
        ang = 2 * np.pi * (i + 0.5) / n
        up = i < top or i % 2 == 0 and top == n
        anchor = [4 * np.cos(ang), 4 * np.sin(ang), 4.0 if i < top else 0.0]
        if platform == "point":
            att = [0.0, 0.0, 0.0]
        else:
            a2 = ang + (np.pi / 2 if i % 2 else -np.pi / 2) * 0.6
            att = [0.2 * np.cos(a2), 0.2 * np.sin(a2), (0.15 if i % 2 else -0.15) if up and i < top else -0.15]
        cables.append({"name": f"k{i}", "anchor": anchor, "attachment": att})
    doc = {"name": f"test{n}", "frame": {"min": [-5, -5, 0], "max": [5, 5, 5]},
           "platform": {"type": platform, "mass": 20.0, "size": [0.4, 0.4, 0.3], "com": [0, 0, 0]},
           "cable": {"linear_density": 0.05, "youngs_modulus": 5e9, "area": 3e-6, "tension_min": 5.0,
                     "tension_max": 3000.0},
           "cables": cables}
    return robot_from_document(doc)


@pytest.mark.parametrize("n,platform,top", [(3, "point", 3), (4, "point", 4), (6, "rigid", 6), (7, "rigid", 7),
                                            (8, "rigid", 8), (10, "rigid", 10)])
def test_robots_of_every_size(n, platform, top):
    robot = make_robot(n, platform, top)
    poses = np.column_stack([0.4 * np.cos(np.linspace(0, 2, 6)), 0.4 * np.sin(np.linspace(0, 2, 6)),
                             np.full(6, 2.0), np.zeros((6, 3))])
    res = solve_statics(robot, poses, required_wrench(robot, poses), "exact")
    check_plan(robot, poses, res, "exact")
    sim = simulate_equilibrium(robot, res.length_m, poses + np.r_[0.01, 0.01, -0.01, 0, 0, 0], desired_poses=poses)
    assert sim.converged.all()
    assert sim.error_mm.max() < 1e-3
