"""The approximate models (paper, parabolic, straight) and the model interface, checked against the exact catenary,
closed forms and finite differences.

The contract tests (``test_contract_*``, the hypothesis test over every model and the bad-input test) run every model
registered in CABLE_MODELS: a new model is checked as soon as it is registered."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cdpm_plan.cable import CableModel, catenary, get_model, paper, parabolic, straight
from cdpm_plan.errors import CableModelError, InputError
from cdpm_plan.registry import CABLE_MODELS

from helpers.cable_refs import EXPERIMENT, G, SIMULATION
from helpers.paths import bundled_robot

pytestmark = pytest.mark.filterwarnings("error")

W_SIM = SIMULATION[0] * G
EA_SIM = SIMULATION[1] * SIMULATION[2]
W_EXP = EXPERIMENT[0] * G
EA_EXP = EXPERIMENT[1] * EXPERIMENT[2]


def test_registry():
    assert set(CABLE_MODELS.names()) >= {"exact", "paper", "parabolic", "straight"}
    assert get_model("exact") is catenary.MODEL and get_model("paper") is paper.MODEL
    with pytest.raises(InputError, match="unknown cable model 'irvine'"):
        get_model("irvine")


def test_small_sag_limit_of_the_inextensible_catenary():
    # classical catenary through two points with horizontal force H (computed here, not by the library):
    # L^2 = h^2 + (2H/w sinh(w l / 2H))^2; its excess over the chord tends to w^2 D^3 cos^4(beta) / (24 H^2)
    w, l, h = 1.0, 6.0, -3.0
    d_chord = np.hypot(l, h)
    cos_b = l / d_chord
    for H, tol in ((50.0, 2e-3), (500.0, 2e-5), (5000.0, 2e-7)):
        length = np.sqrt(h**2 + (2 * H / w * np.sinh(w * l / (2 * H)))**2)
        d_small = w**2 * d_chord**3 * cos_b**4 / (24 * H**2)
        assert abs((length - d_chord) / d_small - 1) < tol
        st_par = parabolic.tz_and_length(H, l, h, w, np.inf)
        np.testing.assert_allclose(st_par.length_m - d_chord, d_small, rtol=1e-12, atol=1e-15)
        st_ex = catenary.tz_and_length(H, l, h, w, np.inf)
        np.testing.assert_allclose(st_ex.length_m, length, rtol=1e-13)


@pytest.mark.parametrize("cable", [EXPERIMENT, SIMULATION])
@pytest.mark.parametrize("beta_deg", [-60.0, 0.0, 35.0, 80.0])
def test_parabolic_converges_to_exact(cable, beta_deg):
    """The parabolic L error is a small fraction of the sag length and vanishes as the sag does; Tz differs by
    w*(L - D)/2 + O(sag)."""
    w, ea = cable[0] * G, cable[1] * cable[2]
    d_chord = 5.0
    span, dz = d_chord * np.cos(np.radians(beta_deg)), -d_chord * np.sin(np.radians(beta_deg))
    errs = []
    for tx in (50.0, 200.0, 800.0):
        ex = catenary.tz_and_length(tx, span, dz, w, ea)
        par = parabolic.tz_and_length(tx, span, dz, w, ea)
        sag_len = w**2 * span**4 / (d_chord * tx**2) / 24
        err = abs(par.length_m - ex.length_m)
        errs.append(err)
        assert err <= 0.03 * sag_len + 1e-4 * d_chord * (w * d_chord / tx)
        assert abs(par.tz_N - ex.tz_N) <= w * abs(ex.length_m - d_chord) / 2 + 0.05 * w * d_chord
    assert errs[2] < errs[1] < errs[0]


def test_paper_tz_line_sign_against_exact():
    """Eq. (30) in our convention: Tz = tan(beta)*Tx - w*D/2 (tan(beta) = -dz/span), the small-sag exact limit."""
    w, ea = W_EXP, EA_EXP
    for span, dz in ((4.0, -3.0), (4.0, 3.0), (4.0, 0.0)):
        tx = 2000.0  # small sag: the exact Tz approaches the line
        d_chord = np.hypot(span, dz)
        ex = catenary.tz_and_length(tx, span, dz, w, ea)
        pa = paper.tz_and_length(tx, span, dz, w, ea)
        a, b = paper.tz_coefficients(span, dz, w)
        np.testing.assert_allclose([a, b], [-dz / span, -w * d_chord / 2], rtol=1e-15)
        np.testing.assert_allclose(pa.tz_N, a * tx + b, rtol=1e-15)
        # the exact small-sag limit carries the weight of the unstrained length L (errata 4), the paper's line D
        assert abs(ex.tz_N - (a * tx - w * ex.length_m / 2)) < 1e-3 * w * d_chord
        assert abs((pa.tz_N - ex.tz_N) + w * (d_chord - ex.length_m) / 2) < 1e-3 * w * d_chord
        # slope dTz/dTx: the exact relation is nearly affine with the same slope
        np.testing.assert_allclose(ex.dtz_dtx, a, atol=1e-3)


def test_paper_k_p_is_nine_percent_above_parabolic():
    ratio = paper.k_sag(9.81) / parabolic.K_SAG
    assert 0.09 < ratio - 1 < 0.10  # 4.385 / (9.81^2 / 24) = 1.0935
    span, dz, tx = 3.0, -2.0, 150.0
    d_chord = np.hypot(span, dz)
    d_pa = paper.tz_and_length(tx, span, dz, W_EXP, np.inf).length_m - d_chord
    d_par = parabolic.tz_and_length(tx, span, dz, W_EXP, np.inf).length_m - d_chord
    np.testing.assert_allclose(d_pa / d_par, ratio, rtol=1e-9)


def test_paper_errata_length_identity():
    """L = D + d - elongation with the elongation T*L/EA from the platform-end tension |(Tx, Tz)| (errata 6)."""
    span, dz, tx, w, ea = 7.0, -4.0, 300.0, W_SIM, EA_SIM
    d_chord = np.hypot(span, dz)
    s = paper.tz_and_length(tx, span, dz, w, ea)
    tz = -dz / span * tx - w * d_chord / 2
    d = 4.385 * (w / 9.81)**2 * (span / d_chord)**4 * d_chord**3 / tx**2
    np.testing.assert_allclose(s.length_m, d_chord + d - np.hypot(tx, tz) * s.length_m / ea, rtol=1e-14)


def test_straight_is_the_massless_catenary():
    span, dz, tx, ea = 5.0, -2.0, 400.0, EA_EXP
    s = straight.tz_and_length(tx, span, dz, W_EXP, ea)  # the weight is ignored
    tx_c, tz_c = catenary.forces(span, dz, s.length_m, 0.0, ea)
    np.testing.assert_allclose([tx_c, tz_c], [tx, s.tz_N], rtol=1e-12)
    np.testing.assert_allclose(s.length_m, np.hypot(span, dz) / (1 + np.hypot(tx, s.tz_N) / ea), rtol=1e-15)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(sorted(CABLE_MODELS.names())), st.floats(5.0, 3000.0), st.floats(0.5, 15.0),
       st.floats(-1.4, 1.4), st.sampled_from([EXPERIMENT, SIMULATION]))
def test_every_model_derivatives_and_inverse(name, tx, chord, beta, cable):
    model = get_model(name)
    w, ea = cable[0] * G, cable[1] * cable[2]
    span, dz = chord * np.cos(beta), -chord * np.sin(beta)
    s = model.tz_and_length(tx, span, dz, w, ea)
    h = 1e-5 * tx
    up, dn = model.tz_and_length(tx + h, span, dz, w, ea), model.tz_and_length(tx - h, span, dz, w, ea)
    np.testing.assert_allclose(s.dtz_dtx, (up.tz_N - dn.tz_N) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(s.dlength_dtx, (up.length_m - dn.length_m) / (2 * h), rtol=1e-6,
                               atol=1e-12 * chord / tx)
    tx_i, tz_i, status = model.tx_from_length(s.length_m, span, dz, w, ea)
    assert status == 0
    np.testing.assert_allclose([tx_i, tz_i], [tx, s.tz_N], rtol=1e-8, atol=1e-8 * tx)


@pytest.mark.parametrize("name", CABLE_MODELS.names())
def test_contract_bad_input(name):
    model = get_model(name)
    tx = np.full((3, 4), 100.0)
    tx[1, 3] = -1.0
    with pytest.raises(CableModelError, match=r"sample 1, cable 3: horizontal force Tx must be > 0"):
        model.tz_and_length(tx, 2.0, -1.0, W_SIM, EA_SIM)
    with pytest.raises(CableModelError, match="vertical"):
        model.tz_and_length(100.0, 0.0, -1.0, W_SIM, EA_SIM)
    with pytest.raises(CableModelError, match="NaN"):
        model.tz_and_length(100.0, np.nan, -1.0, W_SIM, EA_SIM)
    with pytest.raises(CableModelError, match="EA must be > 0"):
        model.tz_and_length(100.0, 2.0, -1.0, W_SIM, 0.0)
    state, status = model.tz_and_length_status(tx, 2.0, -1.0, W_SIM, EA_SIM)
    assert np.count_nonzero(status) == 1 and np.isnan(state.length_m[1, 3])
    assert np.all(np.isfinite(np.delete(state.length_m.ravel(), 7)))


def test_straight_longer_than_chord_is_slack():
    tx, tz, status = straight.tx_from_length([2.0, 3.0], 2.0, -1.0, W_SIM, EA_SIM)
    assert status[0] == 0 and status[1] != 0 and np.isnan(tx[1])
    np.testing.assert_allclose(np.hypot(tx[0], tz[0]), EA_SIM * (np.sqrt(5.0) / 2.0 - 1.0), rtol=1e-12)


# ------------------------------------------------------------------------- contract of every registered model
MODEL_NAMES = CABLE_MODELS.names()
# a grid of end positions (chord 0.5-15 m, elevation -80..80 deg) and Tx 20-2000 N, shaped (samples, cables)
_CHORD, _BETA, _TX = np.meshgrid([0.5, 3.0, 15.0], np.radians([-80.0, -30.0, 0.0, 40.0, 80.0]), [20.0, 300.0, 2000.0],
                                 indexing="ij")
SPAN, DZ, TX = (_CHORD * np.cos(_BETA)).reshape(9, 5), (-_CHORD * np.sin(_BETA)).reshape(9, 5), _TX.reshape(9, 5)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_contract_declares_its_capabilities(name):
    model = get_model(name)
    assert isinstance(model, CableModel) and model.name == name
    assert isinstance(model.affine, bool) and isinstance(model.elastic_start, bool)
    assert model.eq54_margin_N is None or (np.isfinite(model.eq54_margin_N) and model.eq54_margin_N >= 0)
    assert not model.affine or callable(getattr(model, "tz_coefficients", None))   # affine: gives its (a, b)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_contract_vectorized_round_trip_without_raising(name):
    """(samples, cables) arrays: every state solves, the inverse returns Tx and Tz, each element equals its scalar
    evaluation; a bad element gets a status, NaN outputs, and leaves the others alone."""
    model = get_model(name)
    st_, status = model.tz_and_length_status(TX, SPAN, DZ, W_EXP, EA_EXP)
    assert status.shape == TX.shape and status.dtype == np.int8 and not status.any()
    for f in st_:
        assert f.shape == TX.shape and np.all(np.isfinite(f))
    one = model.tz_and_length(TX[4, 2], SPAN[4, 2], DZ[4, 2], W_EXP, EA_EXP)
    np.testing.assert_allclose([one.tz_N, one.length_m], [st_.tz_N[4, 2], st_.length_m[4, 2]], rtol=1e-14)
    tx, tz, status = model.tx_from_length(st_.length_m, SPAN, DZ, W_EXP, EA_EXP)
    assert not status.any()
    np.testing.assert_allclose(tx, TX, rtol=1e-8)
    np.testing.assert_allclose(tz, st_.tz_N, rtol=1e-8, atol=1e-8 * TX.max())
    bad_l = st_.length_m.copy()
    bad_l[3, 1], bad_l[5, 4] = -1.0, np.nan
    tx, tz, status = model.tx_from_length(bad_l, SPAN, DZ, W_EXP, EA_EXP)
    assert np.count_nonzero(status) == 2 and status[3, 1] and status[5, 4]
    assert np.isnan(tx[3, 1]) and np.isnan(tz[5, 4]) and np.isfinite(np.delete(tx.ravel(), [16, 29])).all()


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_contract_massless_limit_is_the_elastic_straight_cable(name):
    """w = 0: Tz = -dz/span Tx, L = D/(1 + T/EA) with T = Tx D/span (closed form), and no sag."""
    model = get_model(name)
    s = model.tz_and_length(TX, SPAN, DZ, 0.0, EA_SIM)
    chord = np.hypot(SPAN, DZ)
    np.testing.assert_allclose(s.tz_N, -DZ / SPAN * TX, rtol=1e-12, atol=1e-9 * TX.max())
    np.testing.assert_allclose(s.length_m, chord / (1 + TX * chord / (SPAN * EA_SIM)), rtol=1e-12)
    np.testing.assert_array_equal(model.sag_m(TX, s.tz_N, s.length_m, SPAN, DZ, 0.0, EA_SIM), 0.0)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_contract_sag_is_below_the_chord_and_shrinks_with_tension(name):
    model = get_model(name)
    s = model.tz_and_length(TX, SPAN, DZ, W_EXP, EA_EXP)
    sag = model.sag_m(TX, s.tz_N, s.length_m, SPAN, DZ, W_EXP, EA_EXP)
    assert sag.shape == TX.shape and np.all(np.isfinite(sag)) and np.all(sag >= 0)
    assert np.all(np.diff(sag.reshape(3, 5, 3), axis=2) <= 1e-15)   # more Tx, less sag (Tx is the last grid axis)


@pytest.mark.parametrize("name", [n for n in MODEL_NAMES if get_model(n).affine])
def test_contract_affine_models_tangent_is_exact(name):
    """An affine model's tangent line at one Tx gives its Tz at every other Tx, and tz_coefficients is that line."""
    model = get_model(name)
    a, b = model.tz_coefficients(SPAN, DZ, W_EXP)
    at = model.tz_and_length(TX, SPAN, DZ, W_EXP, EA_EXP)
    np.testing.assert_allclose(at.dtz_dtx, a, rtol=1e-15)
    np.testing.assert_allclose(at.tz_N, a * TX + b, rtol=1e-14, atol=1e-12)
    far = model.tz_and_length(7.0 * TX, SPAN, DZ, W_EXP, EA_EXP)
    np.testing.assert_allclose(far.tz_N, at.tz_N + at.dtz_dtx * 6.0 * TX, rtol=1e-13, atol=1e-11)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_contract_gravity_binding(name):
    """for_robot binds the robot's g: the same as with_gravity(g), same name and capabilities, and at the default
    g = 9.81 the model itself. A bad g is an InputError."""
    model = get_model(name)
    robot = bundled_robot("paper_prototype")
    assert model.for_robot(robot) == model.with_gravity(robot.gravity_mps2)
    at_default = model.with_gravity(9.81).tz_and_length(TX, SPAN, DZ, W_EXP, EA_EXP)
    np.testing.assert_array_equal(at_default.length_m, model.tz_and_length(TX, SPAN, DZ, W_EXP, EA_EXP).length_m)
    other = model.with_gravity(3.7)
    assert (other.name, other.affine, other.eq54_margin_N, other.elastic_start) == \
        (model.name, model.affine, model.eq54_margin_N, model.elastic_start)
    assert np.all(np.isfinite(other.tz_and_length(TX, SPAN, DZ, W_EXP, EA_EXP).length_m))
    for bad in (0.0, -9.81, np.nan, np.inf):
        with pytest.raises(InputError, match="gravity"):
            model.with_gravity(bad)


def test_paper_model_holds_k_p_and_g():
    """Only the paper model depends on g beyond w: its sag constant is k_p / g^2."""
    at5 = paper.MODEL.with_gravity(5.0)
    assert at5.k_p_m2ps4 == paper.K_P and at5.gravity_mps2 == 5.0 and at5.k_sag == paper.K_P / 25.0
    assert paper.MODEL.gravity_mps2 == 9.81 and paper.MODEL.with_gravity(9.81) is paper.MODEL
    assert parabolic.MODEL.with_gravity(5.0) is parabolic.MODEL and catenary.MODEL.with_gravity(5.0) is catenary.MODEL
