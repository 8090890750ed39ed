"""The geometric path through a piece's waypoints (trajectory/path.py): exact through the waypoints without a
tolerance, within the tolerance of the others (the 3/16 bound reached), C2, and no coordinate leaving the range of
its two waypoints beyond their tolerances; checked densely and on the polynomial pieces themselves."""
from __future__ import annotations

from math import factorial

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpm_plan.trajectory.path import BLEND_PEAK, build_path, chord_knots

VMAX = np.array([1.0, 0.8, 0.5, 0.3, 0.3, 0.2])


def _one_sided(path, nu):
    """Left limits at the inner breakpoints and right values there, of derivative nu, from the PPoly pieces."""
    c, dx = path.poly.c, np.diff(path.breaks)
    left = sum(c[5 - p, :-1, :] * (factorial(p) / factorial(p - nu)) * dx[:-1, None] ** (p - nu)
               for p in range(nu, 6))
    return left, c[5 - nu, 1:, :] * factorial(nu)


@st.composite
def waypoints(draw):
    n = draw(st.integers(2, 7))
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 32 - 1)))
    q = rng.normal(size=(n, 6)) * [2, 2, 1, 0.3, 0.3, 0.3]
    keep = rng.random((n, 6)) < 0.3                 # some coordinates stay put from one waypoint to the next
    for i in range(1, n):
        q[i, keep[i]] = q[i - 1, keep[i]]
        if np.abs(q[i] - q[i - 1]).max() < 1e-3:
            q[i, 0] += 0.5
    tol = np.where(rng.random((n, 2)) < 0.5, rng.uniform(0.0, 0.5, (n, 2)) * [1.0, 0.2], 0.0)
    return q, tol


@settings(max_examples=150, deadline=None)
@given(waypoints())
def test_path_exact_within_tolerance_c2_and_no_overshoot(data):
    q, tol = data
    n = q.shape[0]
    knots = chord_knots(q, VMAX)
    path = build_path(q, knots, tol)
    at = path(knots)
    for i in range(n):
        err = at[i] - q[i]
        if i in (0, n - 1):
            np.testing.assert_allclose(err, 0.0, atol=1e-12)
        else:
            assert np.linalg.norm(err[:3]) <= tol[i, 0] * (1 + 1e-9) + 1e-12
            assert np.linalg.norm(err[3:]) <= tol[i, 1] * (1 + 1e-9) + 1e-12
            if tol[i, 0] == 0:
                np.testing.assert_allclose(err[:3], 0.0, atol=1e-12)
            if tol[i, 1] == 0:
                np.testing.assert_allclose(err[3:], 0.0, atol=1e-12)
    s = np.linspace(0.0, knots[-1], 20001)
    p = path(s)
    for j in range(1, n):
        sel = (s >= knots[j - 1]) & (s <= knots[j])
        e = np.repeat(np.maximum(tol[j - 1] * (j > 1), tol[j] * (j < n - 1)), 3)
        lo, hi = np.minimum(q[j - 1], q[j]) - e, np.maximum(q[j - 1], q[j]) + e
        assert (p[sel] >= lo - 1e-9).all() and (p[sel] <= hi + 1e-9).all()
    for nu in range(3):                              # C2: value, slope, curvature continuous at every breakpoint
        left, right = _one_sided(path, nu)
        if left.size:
            assert np.abs(left - right).max() <= 1e-7 * (1 + np.abs(right).max())


def test_blend_deviation_is_the_stated_bound():
    # A right-angle corner with room: the blend's closest point is exactly 3/16 h |d_out - d_in| = the tolerance.
    q = np.array([[0.0, 0, 1, 0, 0, 0], [4.0, 0, 1, 0, 0, 0], [4.0, 3.0, 1, 0, 0, 0]])
    knots = chord_knots(q, np.ones(6))
    path = build_path(q, knots, np.array([[0, 0], [0.2, 0], [0, 0]], dtype=float))
    h = path.half_width[1, 0]
    assert BLEND_PEAK * h * np.sqrt(2.0) == pytest.approx(0.2, rel=1e-12)
    s = np.linspace(knots[1] - h, knots[1] + h, 20001)
    dist = np.linalg.norm(path(s)[:, :3] - q[1, :3], axis=1)
    assert dist.min() == pytest.approx(0.2, rel=1e-9)
    # Outside the blend the edges are straight: y = 0 up to the blend, x = 4 after it.
    before = np.linspace(0.0, knots[1] - h, 100)
    np.testing.assert_allclose(path(before)[:, 1], 0.0, atol=1e-12)
    after = np.linspace(knots[1] + h, knots[1] + 1.0, 100)
    np.testing.assert_allclose(path(after)[:, 0], 4.0, atol=1e-12)


def test_sharp_yaw_zigzag_stays_within_its_waypoints():
    # The case a not-a-knot cubic spline swung to -1.3 rad on: yaw zigzags within +-0.15 rad along a slow line.
    yaw = np.array([0.0, 0.15, -0.15, 0.15, -0.15, 0.0])
    q = np.zeros((6, 6))
    q[:, 0] = np.linspace(0.0, 0.05, 6)
    q[:, 5] = yaw
    knots = chord_knots(q, VMAX)
    path = build_path(q, knots, np.zeros((6, 2)))
    p = path(np.linspace(0, knots[-1], 50001))
    assert p[:, 5].min() >= -0.15 - 1e-12 and p[:, 5].max() <= 0.15 + 1e-12
