"""The exact model's tangent iterations: the elastic first-order start and the closed-form Newton polish.

Independent references: the catenary's own derivatives in the weightless limit, the full projection
(``distribute(..., 'nearest')``), balance and limits recomputed from the model.
"""

import numpy as np

from cdpm_plan.cable import catenary
from cdpm_plan.description import load_robot
from cdpm_plan.statics.distribution import distribute
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.statics.solve import _newton_step, solve_statics
from cdpm_plan.statics.structure import first_order_tangent
from cdpm_plan.statics.wrench import required_wrench

from test_distribution import moving_case

from helpers import ROOT


def test_elastic_start_is_the_weightless_catenary_tangent():
    """w -> 0: the elastic catenary is a straight elastic bar, L = D / (1 + T / EA), T = Tx D / span; at Tx -> 0
    its dL/dTx is -D^2 / (EA span), the start's slope correction; the start is closer to the real catenary too."""
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    poses = np.array([[1.0, -0.5, 1.8, 0.0, 0.0, 0.0], [-3.0, 2.0, 1.2, 0.0, 0.0, 0.0]])
    geo = cable_geometry(robot, poses)
    start = first_order_tangent(geo, robot, elastic=True)
    ea = robot.stiffness_N[None, :]
    st = catenary.tz_and_length(np.full_like(geo.span_m, 1e-3), geo.span_m, geo.dz_m, 1e-9, ea)
    np.testing.assert_allclose(start.dlength_dtx, st.dlength_dtx, rtol=1e-4)
    np.testing.assert_allclose(start.length_m, st.length_m, rtol=1e-6)
    w = robot.weight_per_length_Npm[None, :]
    plain = first_order_tangent(geo, robot)
    for tx in (50.0, 200.0):
        exact = catenary.tz_and_length(np.full_like(geo.span_m, tx), geo.span_m, geo.dz_m, w, ea).tz_N
        err_el = np.abs(start.slope * tx + start.intercept_N - exact).max()
        err_plain = np.abs(plain.slope * tx + plain.intercept_N - exact).max()
        assert err_el < 0.4 * err_plain


def test_newton_step_equals_the_nearest_projection_with_the_same_active_set():
    h, off, w, lo, hi = moving_case(200, 6, 8)
    first = distribute(h, off, w, lo, hi, "min-norm")
    assert np.any(first.faces >= 0)                                # limits are active: the test is real
    rng = np.random.default_rng(1)
    h2 = h * (1.0 + 1e-4 * rng.normal(size=h.shape))               # the next tangent structure
    lo2, hi2 = lo + 1e-3 * rng.normal(size=lo.shape), hi + 1e-3
    step = _newton_step(h2, off, w, first.tx_N, first.faces, lo2, hi2)
    np.testing.assert_allclose(np.einsum("kdi,ki->kd", h2, step) + off, w, atol=1e-9)
    near = distribute(h2, off, w, lo2, hi2, "nearest", target_N=first.tx_N)
    same = np.all(np.sort(near.faces, axis=1) == np.sort(first.faces, axis=1), axis=1)
    assert same.sum() >= 50 and np.any(near.faces[same] >= 0)
    np.testing.assert_allclose(step[same], near.tx_N[same], atol=1e-8)
    # elsewhere a limit was released or reached: the held active set is another balanced point nearby
    assert np.abs(step - near.tx_N).max() < 0.5


def test_exact_plans_converge_in_few_iterations_with_limits_active():
    """ipanema_sim on the rectangle has cables on their tension_min at the anchor end: Newton steps with the
    active limits held, or the projection where a limit becomes active; balance and limits to 1e-6."""
    robot = load_robot(ROOT / "robots" / "ipanema_sim.yaml")
    corners = np.array([[5, -3.5], [5, 3.5], [-5, 3.5], [-5, -3.5], [5, -3.5]])
    s = np.linspace(0, 4, 3000, endpoint=False)
    seg = s.astype(int)
    xy = corners[seg] + (s - seg)[:, None] * (corners[seg + 1] - corners[seg])
    poses = np.column_stack([xy, np.full(len(s), 1.5), np.zeros((len(s), 3))])
    wr = required_wrench(robot, poses)
    for objective in ("smooth", "min-norm", "centroid"):
        res = solve_statics(robot, poses, wr, "exact", objective, t_s=np.arange(len(s)) * 0.02)
        assert res.iterations <= 4 and res.wrench_residual.max() < 1e-7
        for t in (res.tension_platform_N, res.tension_anchor_N):
            assert np.all(t >= robot.tension_min_N - 1e-6) and np.all(t <= robot.tension_max_N + 1e-6)
        if objective != "centroid":
            assert np.isclose(res.tension_anchor_N, robot.tension_min_N, atol=1e-6).any()


def test_spd_solve_matches_lapack_and_falls_back_on_indefinite_rows():
    from cdpm_plan.statics.distribution import spd_solve
    rng = np.random.default_rng(8)
    g = rng.normal(size=(300, 6, 9))
    a = g @ np.swapaxes(g, 1, 2)                                   # SPD
    a[:5] -= 20.0 * np.eye(6)                                      # indefinite rows: the LAPACK fallback
    b = rng.normal(size=(300, 6, 3))
    np.testing.assert_allclose(spd_solve(a, b), np.linalg.solve(a, b), rtol=1e-9, atol=1e-12)
