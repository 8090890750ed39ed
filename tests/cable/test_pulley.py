"""The cable over a swivel pulley (cable/pulley.py) against independent checks: the fixed anchor as R -> 0, the
straight-cable tangent construction (Pott 2018), the catenary's own end tangent, the ODE, finite differences and
the wheel's equilibrium."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.cable import catenary, paper, parabolic, pulley, straight

from helpers.cable_refs import EXPERIMENT, G, integrate_cable

pytestmark = pytest.mark.filterwarnings("error")

W = EXPERIMENT[0] * G
EA = EXPERIMENT[1] * EXPERIMENT[2]
RNG = np.random.default_rng(15)
N = 60
TX = 10.0 ** RNG.uniform(1.3, 3.0, N)
SPAN = RNG.uniform(0.5, 6.0, N)
DZ = RNG.uniform(-4.0, 1.0, N)
SIGN = np.where(RNG.random(N) < 0.5, 1.0, -1.0)
R = 0.04


def _pott(span, dz, radius, sign):
    """Straight cable from the wheel to B, built here from the tangent's geometry: with d = |CB| the tangent length
    is sqrt(d^2 - R^2) and CE makes the angle acos(R/d) with CB; over the top (inlet below) E is on the side of
    CB turned toward +z, under the wheel (inlet above) toward -z. The wrap runs from A (angle pi about C)."""
    cb = np.stack([span - radius, dz], axis=-1)
    d = np.linalg.norm(cb, axis=-1)
    ub = cb / d[:, None]
    ang = np.arccos(radius / d)
    # rotate CB's direction by +-ang: over the top (sign +1) counter-clockwise
    c, s = np.cos(ang), sign * np.sin(ang)
    ue = np.stack([c * ub[:, 0] - s * ub[:, 1], s * ub[:, 0] + c * ub[:, 1]], axis=-1)
    e = np.array([radius, 0.0]) + radius * ue
    # wrap: the angle swept from CA = (-1, 0) to CE, clockwise over the top or counter-clockwise under
    cross = -ue[:, 1] * 1.0           # (-1, 0) x ue = -ue_y
    dot = -ue[:, 0]
    swept = np.arctan2(cross, dot)    # counter-clockwise angle from CA to CE
    wrap = np.where(sign > 0, np.mod(-swept, 2 * np.pi), np.mod(swept, 2 * np.pi))
    return e, wrap, radius * wrap + np.sqrt(d * d - radius * radius)


@pytest.mark.parametrize("model", [catenary, straight, parabolic, paper])
def test_zero_radius_is_the_fixed_anchor_to_round_off(model):
    ref = model.tz_and_length(TX, SPAN, DZ, W, EA)
    got, status = pulley.tz_and_length_status(model, TX, SPAN, DZ, W, EA, 0.0, SIGN)
    assert np.all(status == 0)
    for a, b in zip(got.state, ref):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(got.exit_h_m, 0.0)
    np.testing.assert_array_equal(np.abs(got.exit_z_m), 0.0)
    np.testing.assert_allclose(got.hanging_m, ref.length_m, rtol=1e-15)


def test_small_radius_converges_to_the_fixed_anchor():
    ref = catenary.tz_and_length(TX, SPAN, DZ, W, EA)
    errs = []
    for r in (1e-2, 1e-3, 1e-4):
        got = pulley.tz_and_length(catenary, TX, SPAN, DZ, W, EA, r, SIGN)
        errs.append(np.abs(got.state.length_m - ref.length_m).max())
    assert errs[1] < 0.2 * errs[0] and errs[2] < 0.2 * errs[1]


@pytest.mark.parametrize("model,w,ea", [(catenary, 0.0, np.inf), (straight, W, np.inf), (straight, 0.0, np.inf)])
def test_weightless_inextensible_cable_is_potts_tangent_construction(model, w, ea):
    got = pulley.tz_and_length(model, TX, SPAN, DZ, w, ea, R, SIGN)
    e, wrap, length = _pott(SPAN, DZ, R, SIGN)
    np.testing.assert_allclose(got.exit_h_m, e[:, 0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.exit_z_m, e[:, 1], rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.wrap_rad, wrap, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.state.length_m, length, rtol=1e-14)
    eh, ez, wr = pulley.straight_exit(SPAN, DZ, R, SIGN)
    np.testing.assert_allclose(np.c_[eh, ez], e, atol=1e-14)
    np.testing.assert_allclose(wr, wrap, atol=1e-13)


def test_issue_wrap_angle_convention():
    # straight on toward B at the wheel's height: a quarter turn either way
    got = pulley.tz_and_length(catenary, 100.0, 3.0, np.array([R, -R]), 0.0, np.inf, R, np.array([1.0, -1.0]))
    np.testing.assert_allclose(got.wrap_rad, np.pi / 2, atol=1e-12)
    # below: phi = pi/2 + delta, delta the departure angle below horizontal; above: pi/2 - delta
    got = pulley.tz_and_length(catenary, 100.0, 2.0, -2.0, W, EA, R, np.array([1.0, -1.0]))
    delta = np.arctan2(got.tz_exit_N, 100.0)
    np.testing.assert_allclose(got.wrap_rad, [np.pi / 2 + delta[0], np.pi / 2 - delta[1]], atol=1e-14)
    assert 0 < got.wrap_rad[1] < got.wrap_rad[0] < np.pi


def test_exit_tangent_is_the_catenarys_end_tangent_and_the_wheel_holds():
    got = pulley.tz_and_length(catenary, TX, SPAN, DZ, W, EA, R, SIGN)
    tz, lf = got.state.tz_N, got.hanging_m
    e = np.stack([got.exit_h_m, got.exit_z_m], axis=-1)
    centre = np.array([R, 0.0])
    np.testing.assert_allclose(np.linalg.norm(e - centre, axis=-1), R, rtol=1e-13)
    # the catenary's tangent at E by a central difference of its own points (unstrained distance s from B)
    eps = 1e-4
    sp_p, dz_p = catenary.end_position(TX, tz, lf + eps, W, EA)
    sp_m, dz_m = catenary.end_position(TX, tz, lf - eps, W, EA)
    toward_b = np.stack([sp_p - sp_m, dz_p - dz_m], axis=-1)      # P(Lf - eps) - P(Lf + eps)
    # the wheel's tangent at E in the direction of travel: perpendicular to CE, turning clockwise over the top
    ce = (e - centre) / R
    wheel = np.where(SIGN[:, None] > 0, np.stack([ce[:, 1], -ce[:, 0]], -1), np.stack([-ce[:, 1], ce[:, 0]], -1))
    ang = np.arctan2(wheel[:, 1], wheel[:, 0]) - np.arctan2(toward_b[:, 1], toward_b[:, 0])
    assert np.abs(ang).max() < 1e-9
    # the free cable integrated from B by its equilibrium ODE ends at E
    for k in range(0, N, 7):
        h, z = integrate_cable(TX[k], tz[k], lf[k], W, EA)
        np.testing.assert_allclose([SPAN[k] - h[0], DZ[k] + z[0]], e[k], atol=2e-9)
    # the wheel: the two tension forces on it (inlet at A, exit at E) have no moment about its axle, and the
    # axle load is 2 T sin(phi / 2)
    t_e = np.hypot(TX, got.tz_exit_N)
    u_in = np.stack([np.zeros(N), -SIGN], axis=-1)
    u_out = toward_b / np.linalg.norm(toward_b, axis=-1, keepdims=True)
    ra, re = np.array([-R, 0.0]), e - centre
    moment = (ra[0] * u_in[:, 1] - ra[1] * u_in[:, 0]) + (re[:, 0] * u_out[:, 1] - re[:, 1] * u_out[:, 0])
    np.testing.assert_allclose(t_e * moment, 0.0, atol=1e-7 * t_e.max() * R)
    np.testing.assert_allclose(np.linalg.norm(t_e[:, None] * (u_in + u_out), axis=-1),
                               2 * t_e * np.sin(got.wrap_rad / 2), rtol=1e-8)
    # the unstrained length: the stretched wrap plus the free catenary
    np.testing.assert_allclose(got.state.length_m, R * got.wrap_rad / (1 + t_e / EA) + lf, rtol=1e-15)


@pytest.mark.parametrize("model", [catenary, straight, parabolic, paper])
def test_derivatives_against_finite_differences(model):
    h = 1e-4 * TX
    up = pulley.tz_and_length(model, TX + h, SPAN, DZ, W, EA, R, SIGN)
    dn = pulley.tz_and_length(model, TX - h, SPAN, DZ, W, EA, R, SIGN)
    got = pulley.tz_and_length(model, TX, SPAN, DZ, W, EA, R, SIGN)
    pairs = [(got.state.dtz_dtx, up.state.tz_N, dn.state.tz_N),
             (got.state.dlength_dtx, up.state.length_m, dn.state.length_m),
             (got.dhanging_dtx, up.hanging_m, dn.hanging_m), (got.dtz_exit_dtx, up.tz_exit_N, dn.tz_exit_N)]
    for d, a, b in pairs:
        fd = (a - b) / (2 * h)
        np.testing.assert_allclose(d, fd, rtol=2e-6, atol=1e-9 * np.abs(fd).max())


def test_closure_jacobian_against_finite_differences():
    got = pulley.tz_and_length(catenary, TX, SPAN, DZ, W, EA, R, SIGN)
    x = np.stack([TX, got.state.tz_N, got.hanging_m], axis=-1)
    length = got.state.length_m
    c0, jac = pulley.closure_and_jacobian(*x.T, SPAN, DZ, length, W, EA, R, SIGN)
    assert np.abs(c0).max() < 1e-13
    for col in range(3):
        step = 1e-4 * np.maximum(np.abs(x[:, col]), 1.0)
        xp, xm = x.copy(), x.copy()
        xp[:, col] += step
        xm[:, col] -= step
        cp, _ = pulley.closure_and_jacobian(*xp.T, SPAN, DZ, length, W, EA, R, SIGN)
        cm, _ = pulley.closure_and_jacobian(*xm.T, SPAN, DZ, length, W, EA, R, SIGN)
        np.testing.assert_allclose(jac[..., col], (cp - cm) / (2 * step[:, None]), rtol=1e-6, atol=1e-10)


def test_exit_beyond_the_attachment_is_a_status_and_a_named_error():
    from cdpm_plan.errors import CableModelError

    _, status = pulley.tz_and_length_status(catenary, 100.0, np.array([[2.0, 0.01]]), -0.5, W, EA, R, 1.0)
    assert status.tolist() == [[0, 11]]
    with pytest.raises(CableModelError, match="sample 0, cable 1: the pulley's exit point") as err:
        pulley.tz_and_length(catenary, 100.0, np.array([[2.0, 0.01]]), -0.5, W, EA, R, 1.0)
    assert err.value.where["cable"] == 1


def test_forces_from_the_length_invert_tz_and_length():
    got = pulley.tz_and_length(catenary, TX, SPAN, DZ, W, EA, R, SIGN)
    tx, tz, lf, status = pulley.forces_status(SPAN, DZ, got.state.length_m, W, EA, R, SIGN)
    assert np.all(status == 0)
    np.testing.assert_allclose(tx, TX, rtol=1e-9)
    np.testing.assert_allclose(tz, got.state.tz_N, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(lf, got.hanging_m, rtol=1e-12)
    np.testing.assert_allclose(pulley.hanging_length(tx, tz, got.state.length_m, W, EA, R, SIGN), lf, rtol=1e-14)
    # R = 0: the fixed-anchor inverse
    tx0, tz0, lf0, st0 = pulley.forces_status(SPAN, DZ, got.state.length_m, W, EA, 0.0, SIGN)
    ref = catenary.forces(SPAN, DZ, got.state.length_m, W, EA)
    np.testing.assert_array_equal(tx0, ref[0])
    np.testing.assert_array_equal(lf0, got.state.length_m)


@pytest.mark.parametrize("model", [catenary, straight, parabolic, paper])
def test_tx_from_length_inverts_every_model_over_its_pulley(model):
    tx = np.where(model is straight, 3 * TX, TX)          # a straight cable needs L < D: keep it taut
    got = pulley.tz_and_length(model, tx, SPAN, DZ, W, EA, R, SIGN)
    back, tz, status = pulley.tx_from_length(model, got.state.length_m, SPAN, DZ, W, EA, R, SIGN)
    assert np.all(status == 0)
    np.testing.assert_allclose(back, tx, rtol=1e-8)
    np.testing.assert_allclose(tz, got.state.tz_N, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("model", [straight, parabolic, paper])
def test_affine_models_leave_the_wheel_along_their_own_shape(model):
    """The exit tangent is the model's own upper-end tangent on the free chord E -> B: along the chord for the
    straight cable (the tangent line through B), slope a - b/Tx for the parabola (its end tangent)."""
    got = pulley.tz_and_length(model, TX, SPAN, DZ, W, EA, R, SIGN)
    e = np.stack([got.exit_h_m, got.exit_z_m], axis=-1)
    centre = np.array([R, 0.0])
    np.testing.assert_allclose(np.linalg.norm(e - centre, axis=-1), R, rtol=1e-13)
    ce = (e - centre) / R
    wheel = np.where(SIGN[:, None] > 0, np.stack([ce[:, 1], -ce[:, 0]], -1), np.stack([-ce[:, 1], ce[:, 0]], -1))
    span_f, dz_f = SPAN - e[:, 0], DZ - e[:, 1]
    if model is straight:
        chord = np.stack([span_f, dz_f], axis=-1) / np.hypot(span_f, dz_f)[:, None]
        np.testing.assert_allclose(wheel, chord, atol=1e-12)
    else:
        a, b = model.tz_coefficients(span_f, dz_f, W)
        slope_down = a - b / TX                       # Tz at the upper end over Tx: the cable goes down by this
        np.testing.assert_allclose(-wheel[:, 1] / wheel[:, 0], slope_down, rtol=1e-11, atol=1e-12)
    free = model.tz_and_length(TX, span_f, dz_f, W, EA)
    np.testing.assert_allclose(got.state.tz_N, free.tz_N, rtol=1e-12)
    np.testing.assert_allclose(got.hanging_m, free.length_m, rtol=1e-13)
    t_e = TX * np.hypot(1.0, -wheel[:, 1] / wheel[:, 0])          # the model's own tension at E stretches the wrap
    np.testing.assert_allclose(got.state.length_m, R * got.wrap_rad / (1 + t_e / EA) + free.length_m, rtol=1e-13)
