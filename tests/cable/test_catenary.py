"""The exact elastic catenary against independent references: high-precision Irvine formulas, the equilibrium ODE,
the classical inextensible catenary, the massless straight cable, finite differences, and round trips."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cdpm_plan.cable import catenary as cat
from cdpm_plan.errors import CableModelError

from helpers.cable_refs import EXPERIMENT, G, SIMULATION, integrate_cable, irvine_decimal

pytestmark = pytest.mark.filterwarnings("error")  # no numpy warning may escape the library

W_SIM = SIMULATION[0] * G
EA_SIM = SIMULATION[1] * SIMULATION[2]
W_EXP = EXPERIMENT[0] * G
EA_EXP = EXPERIMENT[1] * EXPERIMENT[2]

tx_s = st.floats(1.0, 5000.0)
tz_s = st.floats(-5000.0, 5000.0)
len_s = st.floats(0.2, 20.0)
w_s = st.one_of(st.just(0.0), st.floats(0.01, 3.0))
ea_s = st.one_of(st.just(np.inf), st.floats(2e3, 1e8))


# ----------------------------------------------------------------------------------------------- forward
@settings(max_examples=150, deadline=None)
@given(tx_s, tz_s, len_s, w_s, ea_s)
def test_end_position_matches_high_precision_irvine(tx, tz, length, w, ea):
    span, dz = cat.end_position(tx, tz, length, w, ea)
    ref_span, ref_dz = irvine_decimal(tx, tz, length, w, ea)
    scale = length * (1.0 + np.hypot(tx, abs(tz) + w * length) / ea)
    assert abs(span - ref_span) <= 1e-13 * scale
    assert abs(dz - ref_dz) <= 1e-13 * scale


@pytest.mark.parametrize("tx, tz, length, w, ea", [
    (100.0, 50.0, 5.0, W_SIM, EA_SIM),        # platform below the anchor
    (20.0, -30.0, 8.0, W_EXP, EA_EXP),        # anchor below the platform
    (15.0, -20.0, 12.0, W_SIM, EA_SIM),       # lowest point inside the span
    (3000.0, 10.0, 15.0, W_SIM, EA_SIM),      # near taut, 75 % strain
    (0.5, 200.0, 3.0, W_EXP, np.inf),         # near vertical
])
def test_end_position_and_curve_match_ode(tx, tz, length, w, ea):
    s = np.linspace(0.0, length, 7)
    h, z = integrate_cable(tx, tz, length, w, ea, s)
    span, dz = cat.end_position(tx, tz, length, w, ea)
    np.testing.assert_allclose([span, dz], [h[-1], -z[-1]], rtol=0, atol=1e-9 * length)
    pts = cat.curve(tx, tz, length, w, ea, n_points=7)
    np.testing.assert_allclose(pts[:, 0], h, atol=1e-9 * length)
    np.testing.assert_allclose(pts[:, 1], z, atol=1e-9 * length)


def test_inextensible_catenary_closed_form():
    # z = a cosh((x - x0)/a), a = H/w: the classical catenary between abscissae x1 < x2 (x toward the anchor)
    w, h_force = 2.0, 30.0
    a = h_force / w
    for x0, x1, x2 in [(0.0, -5.0, 8.0), (3.0, 4.0, 9.0), (10.0, 0.0, 6.0)]:
        length = a * (np.sinh((x2 - x0) / a) - np.sinh((x1 - x0) / a))
        # the cable pulls the platform (at x1) along its tangent toward the anchor: tz = H * slope at x1
        tz = h_force * np.sinh((x1 - x0) / a)
        span, dz = cat.end_position(h_force, tz, length, w, np.inf)
        z1, z2 = a * np.cosh((x1 - x0) / a), a * np.cosh((x2 - x0) / a)
        np.testing.assert_allclose([span, dz], [x2 - x1, z1 - z2], rtol=1e-13, atol=1e-12)
        tx_i, tz_i = cat.forces(x2 - x1, z1 - z2, length, w, np.inf)
        np.testing.assert_allclose([tx_i, tz_i], [h_force, tz], rtol=1e-10)
        st_ = cat.tz_and_length(h_force, x2 - x1, z1 - z2, w, np.inf)
        np.testing.assert_allclose([st_.tz_N, st_.length_m], [tz, length], rtol=1e-12)


def test_symmetric_sag_and_lowest_point():
    w, h_force, span = 1.5, 40.0, 10.0
    lam = w * span / (2 * h_force)
    length = 2 * h_force / w * np.sinh(lam)
    tz = -w * length / 2  # level ends: each end carries half the weight, the cable pulls the platform down
    sg = cat.sag(h_force, tz, length, w, np.inf)
    expected = h_force / w * (np.cosh(lam) - 1.0)
    np.testing.assert_allclose(sg.sag_m, expected, rtol=1e-12)
    np.testing.assert_allclose([sg.sag_h_m, sg.lowest_h_m], [span / 2, span / 2], rtol=1e-12)
    np.testing.assert_allclose(sg.lowest_z_m, -expected, rtol=1e-12)
    np.testing.assert_allclose(cat.anchor_tension(h_force, tz, length, w), cat.platform_tension(h_force, tz))


def test_sag_against_sampled_curve():
    tx, tz, length = 60.0, 20.0, 9.0
    pts = cat.curve(tx, tz, length, W_SIM, EA_SIM, n_points=20001)
    span, dz = cat.end_position(tx, tz, length, W_SIM, EA_SIM)
    dev = (-dz / span) * pts[:, 0] - pts[:, 1]
    sg = cat.sag(tx, tz, length, W_SIM, EA_SIM)
    assert sg.sag_m >= dev.max() - 1e-12
    np.testing.assert_allclose(sg.sag_m, dev.max(), rtol=1e-6)
    assert sg.lowest_h_m == 0 and sg.lowest_z_m == 0  # tz > 0: the cable rises from B


def test_massless_limit_is_straight_elastic_cable():
    tx, tz, length, ea = 300.0, -400.0, 2.0, 1e4
    t = np.hypot(tx, tz)
    strained = length * (1 + t / ea)
    exact = np.array([strained * tx / t, -strained * tz / t])
    np.testing.assert_allclose(cat.end_position(tx, tz, length, 0.0, ea), exact, rtol=1e-15)
    for w in (1e-12, 1e-8):  # continuous, first order in w
        got = np.array(cat.end_position(tx, tz, length, w, ea))
        assert np.all(np.abs(got - exact) <= 10 * w * length**2 / t * length)
    np.testing.assert_allclose(cat.forces(*exact, length, 0.0, ea), [tx, tz], rtol=1e-12)


def test_near_taut_no_cancellation():
    # w L / tx = 1e-12: the asinh difference form would lose ~12 digits; compare with 50-digit arithmetic
    for tz in (-3.0e3, -1.0, 0.0, 2.0, 5.0e3):
        got = cat.end_position(1.0e4, tz, 2.0, 5e-9, 1e6)
        ref = irvine_decimal(1.0e4, tz, 2.0, 5e-9, 1e6)
        np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-15)


# ----------------------------------------------------------------------------------------------- Jacobian
def _fd(fun, x, h):
    return (np.asarray(fun(x + h)) - np.asarray(fun(x - h))) / (2 * h)


@settings(max_examples=60, deadline=None)
@given(tx_s, tz_s, len_s, st.floats(0.01, 3.0), ea_s)
def test_jacobian_matches_finite_differences(tx, tz, length, w, ea):
    jac, dpos = cat.end_position_jacobian(tx, tz, length, w, ea)
    ht, hz, hl = 1e-6 * max(tx, 1.0), 1e-6 * max(abs(tz), tx, 1.0), 1e-7 * length
    d_tx = _fd(lambda v: cat.end_position(v, tz, length, w, ea), tx, ht)
    d_tz = _fd(lambda v: cat.end_position(tx, v, length, w, ea), tz, hz)
    d_l = _fd(lambda v: cat.end_position(tx, tz, v, w, ea), length, hl)
    scale = np.abs(jac).max()
    # a central difference carries a round-off error of about eps |position| / h besides its O(h^2) error
    size = np.abs(np.asarray(cat.end_position(tx, tz, length, w, ea))).max()
    eps = np.finfo(float).eps
    np.testing.assert_allclose(jac[:, 0], d_tx, atol=1e-6 * scale + 4 * eps * size / ht)
    np.testing.assert_allclose(jac[:, 1], d_tz, atol=1e-6 * scale + 4 * eps * size / hz)
    np.testing.assert_allclose(dpos, d_l, atol=1e-6 * np.abs(dpos).max() + 4 * eps * size / hl)
    flex = jac @ np.diag([1.0, -1.0])
    np.testing.assert_allclose(flex, flex.T, rtol=0, atol=1e-14 * scale)
    assert np.all(np.linalg.eigvalsh(flex) > 0)


def test_jacobian_massless_limit():
    # straight elastic cable: F = L/EA I + (L/T)(I - u u^T) in the force frame
    tx, tz, length, ea = 30.0, 40.0, 3.0, 1e3
    jac, _ = cat.end_position_jacobian(tx, tz, length, 0.0, ea)
    jac_w, _ = cat.end_position_jacobian(tx, tz, length, 1e-9, ea)
    u = np.array([tx, -tz]) / 50.0
    flex = length / ea * np.eye(2) + length / 50.0 * (np.eye(2) - np.outer(u, u))
    np.testing.assert_allclose(jac @ np.diag([1.0, -1.0]), flex, rtol=1e-14)
    np.testing.assert_allclose(jac_w, jac, rtol=1e-8)


# ------------------------------------------------------------------------------------------- round trips
@settings(max_examples=200, deadline=None)
@given(tx_s, tz_s, len_s, w_s, ea_s)
def test_forces_inverts_end_position(tx, tz, length, w, ea):
    span, dz = cat.end_position(tx, tz, length, w, ea)
    # an inextensible cable taut to within rounding has no well-defined force (L - D below one ulp)
    assume(not (np.isinf(ea) and length - np.hypot(span, dz) <= 1e-12 * length))
    if w == 0 and np.isinf(ea):
        with pytest.raises(CableModelError):
            cat.forces(span, dz, length, w, ea)
        return
    tx_i, tz_i = cat.forces(span, dz, length, w, ea)
    # forces are as well defined as the stiffness K = J^-1 allows: rounding of the position times |K|
    jac, _ = cat.end_position_jacobian(tx, tz, length, w, ea)
    tol = 1e-9 * (np.hypot(tx, tz) + w * length) + 1e-13 * length * np.linalg.norm(np.linalg.inv(jac), 2)
    assert abs(tx_i - tx) <= tol and abs(tz_i - tz) <= tol
    span_i, dz_i = cat.end_position(tx_i, tz_i, length, w, ea)
    assert np.hypot(span_i - span, dz_i - dz) <= 1e-11 * (length + np.hypot(span, dz))


@settings(max_examples=200, deadline=None)
@given(tx_s, tz_s, len_s, st.floats(0.01, 3.0), ea_s)
def test_tz_and_length_inverts_end_position(tx, tz, length, w, ea):
    span, dz = cat.end_position(tx, tz, length, w, ea)
    state = cat.tz_and_length(tx, span, dz, w, ea)
    t = np.hypot(tx, tz) + w * length
    assert abs(state.tz_N - tz) <= 1e-9 * t + 1e-12 * length * ea
    assert abs(state.length_m - length) <= 1e-11 * length
    span_i, dz_i = cat.end_position(tx, state.tz_N, state.length_m, w, ea)
    assert np.hypot(span_i - span, dz_i - dz) <= 1e-11 * (length + np.hypot(span, dz))


@settings(max_examples=60, deadline=None)
@given(st.floats(5.0, 3000.0), st.floats(0.5, 15.0), st.floats(-1.4, 1.4), st.sampled_from([EXPERIMENT, SIMULATION]))
def test_tz_and_length_derivatives_match_finite_differences(tx, chord, beta, cable):
    w, ea = cable[0] * G, cable[1] * cable[2]
    span, dz = chord * np.cos(beta), -chord * np.sin(beta)
    state = cat.tz_and_length(tx, span, dz, w, ea)
    h = 1e-5 * tx
    up, dn = cat.tz_and_length(tx + h, span, dz, w, ea), cat.tz_and_length(tx - h, span, dz, w, ea)
    np.testing.assert_allclose(state.dtz_dtx, (up.tz_N - dn.tz_N) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(state.dlength_dtx, (up.length_m - dn.length_m) / (2 * h), rtol=1e-6,
                               atol=1e-12 * chord / tx)
    # independent route: implicit derivatives from the end-position Jacobian
    jac, dpos = cat.end_position_jacobian(tx, state.tz_N, state.length_m, w, ea)
    a = np.column_stack([jac[:, 1], dpos])
    dtz, dl = np.linalg.solve(a, -jac[:, 0])
    np.testing.assert_allclose([state.dtz_dtx, state.dlength_dtx], [dtz, dl], rtol=1e-8, atol=1e-13)


def test_vectorized_shapes_and_warm_start():
    rng = np.random.default_rng(1)
    shape = (50, 8)
    tx = rng.uniform(10, 2000, shape)
    tz = rng.uniform(-1000, 1000, shape)
    length = rng.uniform(0.5, 15, shape)
    span, dz = cat.end_position(tx, tz, length, W_SIM, EA_SIM)
    assert span.shape == shape
    tx_i, tz_i = cat.forces(span, dz, length, W_SIM, EA_SIM, tx0_N=tx * 1.01)
    np.testing.assert_allclose(tx_i, tx, rtol=1e-9)
    np.testing.assert_allclose(tz_i, tz, rtol=1e-9, atol=1e-9)
    state = cat.tz_and_length(tx, span, dz, W_SIM, EA_SIM)
    assert all(f.shape == shape for f in state)
    jac, dpos = cat.end_position_jacobian(tx, tz, length, W_SIM, EA_SIM)
    assert jac.shape == shape + (2, 2) and dpos.shape == shape + (2,)
    assert cat.curve(tx, tz, length, W_SIM, EA_SIM, 5).shape == shape + (5, 2)


# ------------------------------------------------------------------------------------ vertical cables
def test_vertical_cable_hanging_and_standing():
    length, w, ea = 4.0, W_EXP, EA_EXP
    for tz in (50.0, -50.0 - w * length):  # platform below the anchor / above it (cable hangs from the platform)
        span, dz = cat.end_position(0.0, tz, length, w, ea)
        m = tz + w * length / 2
        assert span == 0.0
        np.testing.assert_allclose(dz, -length * m / ea - np.sign(m) * length, rtol=1e-14)
        tx_i, tz_i = cat.forces(0.0, dz, length, w, ea)
        assert tx_i == 0.0
        np.testing.assert_allclose(tz_i, tz, rtol=1e-12)
        # a nearly vertical cable is continuous with the vertical one
        tx_n, tz_n = cat.forces(1e-9, dz, length, w, ea)
        assert tx_n < 1e-3 and abs(tz_n - tz) < 1e-3
    np.testing.assert_allclose(cat.anchor_tension(0.0, 50.0, length, w), 50.0 + w * length)


# ------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("field, value, text", [
    ("L", -1.0, "L must be > 0"), ("L", 0.0, "L must be > 0"), ("w", -0.1, "w must be >= 0"),
    ("ea", 0.0, "EA must be > 0"), ("ea", -5.0, "EA must be > 0"), ("span", np.nan, "NaN"),
    ("L", np.nan, "NaN"), ("span", -1.0, "span must be >= 0"),
])
def test_forces_bad_input_names_sample_and_cable(field, value, text):
    shape = (4, 3)
    args = {"span": np.full(shape, 3.0), "dz": np.full(shape, -2.0), "L": np.full(shape, 4.0),
            "w": np.full(shape, W_SIM), "ea": np.full(shape, EA_SIM)}
    args[field][2, 1] = value
    with pytest.raises(CableModelError, match="sample 2, cable 1") as err:
        cat.forces(args["span"], args["dz"], args["L"], args["w"], args["ea"])
    assert text in str(err.value)
    assert err.value.where == {"sample": 2, "cable": 1, "status": err.value.where["status"]}
    tx, tz, status = cat.forces_status(args["span"], args["dz"], args["L"], args["w"], args["ea"])
    assert status[2, 1] != 0 and np.count_nonzero(status) == 1
    assert np.isnan(tx[2, 1]) and np.all(np.isfinite(np.delete(tx.ravel(), 7)))


def test_unreachable_and_slack():
    with pytest.raises(CableModelError, match=r"index 1: an inextensible cable cannot reach its chord"):
        cat.forces([3.0, 3.0], [-4.0, -4.0], [6.0, 4.9], W_EXP, np.inf)
    with pytest.raises(CableModelError, match="slack"):
        cat.forces(3.0, -4.0, 6.0, 0.0, EA_EXP)  # massless and longer than its chord
    with pytest.raises(CableModelError, match="slack"):
        cat.forces(0.0, -3.0, 4.0, W_EXP, EA_EXP)  # vertical and too long: it would fold
    with pytest.raises(CableModelError, match="Tx must be > 0"):
        cat.tz_and_length(0.0, 3.0, -4.0, W_EXP, EA_EXP)
    with pytest.raises(CableModelError, match="vertical"):
        cat.tz_and_length(10.0, 0.0, -4.0, W_EXP, EA_EXP)
    with pytest.raises(CableModelError, match="NaN"):
        cat.end_position(np.nan, 1.0, 1.0, W_EXP, EA_EXP)
    # an elastic cable shorter than its chord is simply stretched
    tx, tz = cat.forces(3.0, -4.0, 4.9, W_EXP, EA_EXP)
    assert tx > 0 and np.isfinite(tz)


def test_force_signs_anchor_above_and_below():
    # platform below the anchor: pulled up; platform above an anchor: pulled down (Tz < 0), more than the weight
    tx_a, tz_a = cat.forces(2.0, -3.0, 3.7, W_EXP, EA_EXP)
    tx_b, tz_b = cat.forces(2.0, 3.0, 3.7, W_EXP, EA_EXP)
    assert tx_a > 0 and tz_a > 0 and tx_b > 0 and tz_b < -W_EXP * 3.7 / 2
    # the anchor end carries the weight: its vertical force exceeds the platform's by exactly w L
    np.testing.assert_allclose(np.hypot(tx_a, tz_a + W_EXP * 3.7), cat.anchor_tension(tx_a, tz_a, 3.7, W_EXP))


def test_near_vertical_tz_and_length():
    length = 4.0
    tz = 80.0
    for tx in (1e-3, 1e-6):
        span, dz = cat.end_position(tx, tz, length, W_EXP, EA_EXP)
        state = cat.tz_and_length(tx, span, dz, W_EXP, EA_EXP)
        np.testing.assert_allclose([state.tz_N, state.length_m], [tz, length], rtol=1e-9)


def test_model_sag_from_the_given_chord_matches_the_full_sag():
    """The model interface's sag_m takes the solved cable's span and dz (one point computed) and must agree with
    sag(), which recomputes the end position from the forces."""
    from cdpm_plan.cable import get_model

    model = get_model("exact")
    rng = np.random.default_rng(1)
    n = 500
    span, dz = rng.uniform(0.5, 15.0, n), rng.uniform(-8.0, 8.0, n)
    w, ea = np.full(n, 0.067 * 9.81), np.full(n, 4000.0)
    tx = np.exp(rng.uniform(np.log(10.0), np.log(3000.0), n))
    state, status = model.tz_and_length_status(tx, span, dz, w, ea)
    assert np.all(status == 0)
    got = model.sag_m(tx, state.tz_N, state.length_m, span, dz, w, ea)
    full = cat.sag(tx, state.tz_N, state.length_m, w, ea).sag_m
    np.testing.assert_allclose(got, full, rtol=1e-9, atol=1e-12)
