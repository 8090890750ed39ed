"""Geometry and required wrench checked against finite differences and closed forms."""
import numpy as np
import pytest

from cdpm_plan.conventions import rotation_matrix
from cdpm_plan.statics.geometry import cable_geometry, cable_wrench
from cdpm_plan.statics.wrench import (angular_velocity_acceleration, path_wrench_coefficients,
                                      required_wrench)

rng = np.random.default_rng(7)


@pytest.fixture(scope="module")
def robot(cogiro):
    return cogiro


def _rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_rotation_is_rz_ry_rx():
    for a, b, g in rng.uniform(-np.pi, np.pi, (20, 3)):
        expect = _rot("z", a) @ _rot("y", b) @ _rot("x", g)
        np.testing.assert_allclose(rotation_matrix(np.array([a, b, g])), expect, atol=1e-14)


def test_geometry_against_direct_formulas(robot):
    poses = np.column_stack([rng.uniform(-3, 3, (5, 2)), rng.uniform(1, 3, 5), rng.uniform(-0.3, 0.3, (5, 3))])
    geo = cable_geometry(robot, poses)
    for k, p in enumerate(poses):
        r = rotation_matrix(p[3:])
        for i, c in enumerate(robot.cables):
            b = p[:3] + r @ np.array(c.attachment_m)
            a = np.array(c.anchor_m)
            np.testing.assert_allclose(geo.attach_world_m[k, i], b, atol=1e-12)
            assert geo.chord_m[k, i] == pytest.approx(np.linalg.norm(a - b))
            assert geo.span_m[k, i] == pytest.approx(np.linalg.norm((a - b)[:2]))
            assert geo.dz_m[k, i] == pytest.approx(b[2] - a[2])
            assert np.tan(geo.elevation_rad[k, i]) == pytest.approx((a[2] - b[2]) / geo.span_m[k, i])
            # horizontal unit vector points from B toward A
            np.testing.assert_allclose(geo.horizontal[k, i, :2] * geo.span_m[k, i], (a - b)[:2], atol=1e-12)
            # the paper's theta: direction of a = B - A
            assert np.cos(geo.theta_rad[k, i]) * geo.span_m[k, i] == pytest.approx((b - a)[0])


def test_cable_wrench_is_sum_of_forces_and_moments(robot):
    poses = np.array([[0.5, -0.2, 1.5, 0.1, -0.05, 0.2]])
    geo = cable_geometry(robot, poses)
    tx, tz = rng.uniform(10, 100, (1, 8)), rng.uniform(10, 100, (1, 8))
    w = cable_wrench(geo, tx, tz)[0]
    f = geo.horizontal[0] * tx[0, :, None] + np.outer(tz[0], [0, 0, 1])
    np.testing.assert_allclose(w[:3], f.sum(0))
    p = poses[0, :3]
    np.testing.assert_allclose(w[3:], sum(np.cross(geo.attach_world_m[0, i] - p, f[i]) for i in range(8)))


def _theta(t):
    return np.array([0.3 * np.sin(t), 0.2 * np.cos(1.3 * t), 0.25 * np.sin(0.7 * t + 1)])


def _dtheta(t, h=1e-5):
    return (_theta(t + h) - _theta(t - h)) / (2 * h), (_theta(t + h) - 2 * _theta(t) + _theta(t - h)) / h**2


def _omega_fd(t, h=1e-6):
    r = rotation_matrix(_theta(t))
    rdot = (rotation_matrix(_theta(t + h)) - rotation_matrix(_theta(t - h))) / (2 * h)
    s = rdot @ r.T
    return np.array([s[2, 1], s[0, 2], s[1, 0]])


def test_angular_velocity_and_acceleration_vs_finite_differences():
    for t in (0.0, 0.7, 2.1):
        rates, accs = _dtheta(t)
        omega, omega_dot = angular_velocity_acceleration(_theta(t), rates, accs)
        np.testing.assert_allclose(omega, _omega_fd(t), atol=1e-8)
        h = 1e-4
        np.testing.assert_allclose(omega_dot, (_omega_fd(t + h) - _omega_fd(t - h)) / (2 * h), atol=1e-5)


def test_dynamic_moment_is_rate_of_angular_momentum(robot):
    inertia_c = robot.inertia_kgm2

    def momentum(t):
        r = rotation_matrix(_theta(t))
        return r @ inertia_c @ r.T @ _omega_fd(t)

    t, h = 0.9, 1e-4
    rates, accs = _dtheta(t)
    pose = np.concatenate([[1, 2, 1.5], _theta(t)])
    vel = np.concatenate([[0.1, 0, 0], rates])
    acc = np.concatenate([[0.3, -0.2, 0.1], accs])
    w = required_wrench(robot, pose[None], vel[None], acc[None], dynamic=True)[0]
    m, g = robot.platform.mass_kg, robot.gravity_mps2
    np.testing.assert_allclose(w[:3], m * (acc[:3] + [0, 0, g]), rtol=1e-12)
    np.testing.assert_allclose(w[3:], (momentum(t + h) - momentum(t - h)) / (2 * h), atol=1e-5)


def test_quasi_static_is_weight(robot):
    w = required_wrench(robot, np.array([[1, 1, 2, 0.2, 0.1, 0.0]]))
    np.testing.assert_allclose(w[0], [0, 0, 50 * 9.81, 0, 0, 0])


def test_path_coefficients_reproduce_timed_wrench(robot):
    # path q(s) and time law s(t) = t^2: q_dot = q' s_dot, q_ddot = q' s_ddot + q'' s_dot^2
    def q(s):
        return np.array([s, 0.5 * s * s, 1.5 + 0.1 * s, 0.2 * np.sin(s), 0.1 * s, 0.3 * np.cos(s)])

    s, h = 0.8, 1e-4
    dq = (q(s + h) - q(s - h)) / (2 * h)
    d2q = (q(s + h) - 2 * q(s) + q(s - h)) / h**2
    a, b, c = path_wrench_coefficients(robot, q(s)[None], dq[None], d2q[None])
    t = np.sqrt(s)
    sd, sdd = 2 * t, 2.0
    direct = required_wrench(robot, q(s)[None], (dq * sd)[None], (dq * sdd + d2q * sd**2)[None], dynamic=True)
    np.testing.assert_allclose(a * sdd + b * sd**2 + c, direct, rtol=1e-9, atol=1e-9)
