"""Rigorous enclosures (trajectory/enclosure.py) and the exact catenary structure's derivative bounds
(trajectory/sag_bounds.py), checked against dense sampling of the exact quantities."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.cable import get_model
from cdpm_plan.description import load_robot
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.trajectory import enclosure as en
from cdpm_plan.trajectory import sag_bounds as sb
from cdpm_plan.trajectory.sag_bounds import sag_structure


def _points(iv: en.Interval, rng, k: int = 7) -> np.ndarray:
    t = rng.uniform(0, 1, (k,) + iv.lo.shape)
    return iv.lo + t * (iv.hi - iv.lo)


def _inside(x, iv: en.Interval, tol=1e-12):
    scale = tol * (1.0 + np.abs(x))
    return bool(((x >= iv.lo - scale) & (x <= iv.hi + scale)).all())


def test_interval_operations_contain_every_point_value():
    rng = np.random.default_rng(0)
    a = en.Interval(*np.sort(rng.normal(size=(2, 200)) * 3, axis=0))
    b = en.Interval(*np.sort(rng.normal(size=(2, 200)) * 3, axis=0))
    pos = en.Interval(*np.sort(rng.uniform(0.1, 3.0, (2, 200)), axis=0))
    x, y, p = _points(a, rng), _points(b, rng), _points(pos, rng)
    assert _inside(x + y, a + b) and _inside(x - y, a - b) and _inside(x * y, a * b)
    assert _inside(x * x, a.sqr()) and _inside(y / p, b / pos) and _inside(np.sqrt(p), en.sqrt(pos))
    assert _inside(np.sinh(x), en.sinh(a)) and _inside(np.cosh(x), en.cosh(a))
    assert _inside(np.sinh(p) / p, en.sinhc(pos))
    assert not (a / b).valid()[(b.lo <= 0) & (b.hi >= 0)].any()          # a divisor containing 0: no bound


def test_sinhc_derivatives_match_their_closed_forms():
    x = np.linspace(0.05, 3.0, 60)
    sh, ch = np.sinh(x), np.cosh(x)
    closed = [sh / x, (x * ch - sh) / x ** 2, ((x * x + 2) * sh - 2 * x * ch) / x ** 3,
              ((x ** 3 + 6 * x) * ch - (3 * x * x + 6) * sh) / x ** 4]
    for k, f in enumerate(closed):
        np.testing.assert_allclose(en._sinhc_deriv(k)(x), f, rtol=1e-9, atol=1e-12)
    d3 = en._sinhc_deriv(3)
    fd = (d3(x + 1e-5) - d3(x - 1e-5)) / 2e-5
    np.testing.assert_allclose(en._sinhc_deriv(4)(x), fd, rtol=1e-6, atol=1e-8)


def _dense_jet(f, s):
    """Values, first and second divided differences of f at dense points s (equal spacing): a first difference
    is the mean of f' over its span, a second the hat-weighted mean of f'': both lie in the range of the
    derivative over their span."""
    v = f(s)
    d = s[1] - s[0]
    return v, np.diff(v, axis=0) / d, (v[2:] - 2 * v[1:-1] + v[:-2]) / d ** 2


def test_jet_rules_enclose_a_composite_function_and_its_derivatives():
    rng = np.random.default_rng(1)
    c = rng.normal(size=(4, 30)) * [[1.0], [0.8], [0.5], [0.3]]
    h = 0.3
    g = lambda s: c[0] + c[1] * s[:, None] + c[2] * s[:, None] ** 2 + c[3] * s[:, None] ** 3     # noqa: E731
    # g's exact ranges on [0, h] (cubic: a fine grid plus the cubic's small error is enough at this size)
    s = np.linspace(0.0, h, 4001)
    gv, g1, g2 = c[0] + c[1] * s[:, None] + c[2] * s[:, None] ** 2 + c[3] * s[:, None] ** 3, \
        c[1] + 2 * c[2] * s[:, None] + 3 * c[3] * s[:, None] ** 2, 2 * c[2] + 6 * c[3] * s[:, None]
    pad = lambda v: en.Interval(v.min(0) - 1e-3, v.max(0) + 1e-3)                                  # noqa: E731
    G = en.Jet(pad(gv), pad(g1), pad(g2))

    def comp(x):
        return en.sqrt(1.0 + en.sqr(en.sinh(x))) / (2.0 + en.cosh(x) * en.sqr(x)) + en.sinhc(en.sqr(x) * 0.1) * x

    fj = comp(G)
    assert fj.f.valid().all() and fj.d1.valid().all() and fj.d2.valid().all()
    f = lambda s: np.sqrt(1 + np.sinh(g(s)) ** 2) / (2 + np.cosh(g(s)) * g(s) ** 2) + \
        np.sinh(0.1 * g(s) ** 2) / (0.1 * g(s) ** 2) * g(s)                                            # noqa: E731
    v, d1, d2 = _dense_jet(f, np.linspace(0.0, h, 2001))
    assert _inside(v, fj.f, 1e-9) and _inside(d1, fj.d1, 1e-6) and _inside(d2, fj.d2, 1e-4)
    # Dual: the partial derivative with respect to an unknown, itself a Jet
    du = comp(en.Dual(G, (1.0,)))
    assert du.g[0].f.valid().all() and du.g[0].d1.valid().all()
    eps = 1e-6
    fd = lambda s: (comp_np(g(s) + eps) - comp_np(g(s) - eps)) / (2 * eps)                              # noqa: E731
    v, d1, _ = _dense_jet(fd, np.linspace(0.0, h, 2001))
    assert _inside(v, du.g[0].f, 1e-5) and _inside(d1, du.g[0].d1, 1e-3)


def comp_np(x):
    return np.sqrt(1 + np.sinh(x) ** 2) / (2 + np.cosh(x) * x * x) + np.sinh(0.1 * x * x) / (0.1 * x * x) * x


def test_implicit_jet_encloses_a_known_root_and_its_derivatives():
    # y^3 + y = x(s), x(s) = 1 + 2 s + s^2 on [0, 0.5]: y' = x' / (3 y^2 + 1), y'' by the dense differences
    h = 0.5
    x = lambda s: 1.0 + 2.0 * s + s * s                                                              # noqa: E731

    def root(xv):                                       # Cardano: the one real root of y^3 + y - x
        r = np.sqrt(xv * xv / 4 + 1 / 27)
        return np.cbrt(xv / 2 + r) + np.cbrt(xv / 2 - r)

    X = en.Jet(en.Interval(np.array([1.0]), np.array([x(h)])), en.Interval(np.array([2.0]), np.array([2.0 + 2 * h])),
               en.Interval(np.array([2.0]), np.array([2.0])))
    (yj,), ok = sb.implicit_jet(lambda ys, xs: [ys[0] * ys[0] * ys[0] + ys[0] - xs[0]], (X,),
                                [root(np.array([x(0.0)]))], [root(np.array([x(h)]))], h, (1,))
    assert ok.all()
    v, d1, d2 = _dense_jet(lambda s: root(x(s)), np.linspace(0, h, 2001))
    assert _inside(v, yj.f, 1e-9) and _inside(d1, yj.d1, 1e-6) and _inside(d2, yj.d2, 1e-4)


def test_catenary_relation_is_the_model(cogiro):
    rng = np.random.default_rng(2)
    span, dz, tx = rng.uniform(1, 8, 50), rng.uniform(-5, -0.5, 50), rng.uniform(5, 900, 50)
    w, ea = cogiro.weight_per_length_Npm[0], cogiro.stiffness_N[0]
    st = get_model("exact").tz_and_length(tx, span, dz, w, ea)
    R, tz = sb.catenary(tx, st.length_m, span, dz, w, 1.0 / ea)
    np.testing.assert_allclose(R, 0.0, atol=1e-11)
    np.testing.assert_allclose(tz, st.tz_N, rtol=1e-12, atol=1e-9)


def _cubic(seed: int, tilt: float):
    rng = np.random.default_rng(seed)
    q0 = np.array([0.0, 0.0, 2.3, 0.0, 0.0, 0.0]) + rng.uniform(-1, 1, 6) * [2.5, 2.0, 0.6, tilt, tilt, tilt]
    co = [rng.normal(size=6) * np.array([1, 1, 1, tilt, tilt, tilt]) * k for k in (1.5, 1.0, 0.6)]
    q = lambda s: q0 + sum(c * s[:, None] ** (k + 1) for k, c in enumerate(co))                     # noqa: E731
    d = [q, lambda s: co[0] + 2 * co[1] * s[:, None] + 3 * co[2] * s[:, None] ** 2,
         lambda s: 2 * co[1] + 6 * co[2] * s[:, None], lambda s: np.broadcast_to(6 * co[2], (s.size, 6))]
    return d


def _scalars(robot, q):
    """The structure's per-cable scalars at poses q: slope a, intercept b (the tangent the planner takes), lo, hi."""
    fn = sag_structure(robot, "exact")
    H, off, lo, hi = fn(q)
    geo = cable_geometry(robot, q)
    tx = np.sqrt(robot.tension_min_N * robot.tension_max_N)[None, :] * np.cos(geo.elevation_rad)
    st = get_model("exact").tz_and_length(tx, geo.span_m, geo.dz_m, robot.weight_per_length_Npm[None, :],
                                          robot.stiffness_N[None, :])
    np.testing.assert_allclose(H[:, 2, :], st.dtz_dtx, rtol=1e-12)            # the column's z is the slope
    return dict(a=st.dtz_dtx, b=st.tz_N - st.dtz_dtx * tx, lo=lo, hi=hi), H, off


@pytest.mark.parametrize("seed,h,tilt,group", [(0, 0.02, 0.05, 8), (1, 0.01, 0.0, 4), (2, 0.04, 0.1, 8),
                                               (3, 0.02, 0.2, 1), (4, 0.005, 0.05, 16)])
def test_catenary_bounds_hold_against_dense_sampling(cogiro, seed, h, tilt, group):
    """Every enclosure (a, b, lo, hi and their two derivatives, per group) holds at dense points, and so do the
    column bounds G2, C2 (second differences of the exact g_j and c within each cell)."""
    robot = cogiro
    derivs = _cubic(seed, tilt)
    n_cell = 16
    s = np.linspace(0.0, n_cell * h, n_cell + 1)
    fn = sag_structure(robot, "exact")
    H, off, lo, hi = fn(derivs[0](s))
    grid = [d(s) for d in derivs]
    jets = sb.catenary_jets(robot, get_model("exact"), grid, s, lo, hi, group)
    g2, c2 = fn.column_curvature(grid, s, lo, hi)
    assert jets["ok"].mean() > 0.9 and np.isfinite(g2).mean() > 0.9
    per = 64
    noise = {"a": 1e-12, "b": 1e-9, "lo": 1e-8, "hi": 1e-8}
    for g_idx in range(jets["a"].f.lo.shape[0]):
        ia, ib = g_idx * group, min((g_idx + 1) * group, n_cell)
        sd = np.linspace(s[ia], s[ib], (ib - ia) * per + 1)
        d = sd[1] - sd[0]
        vals, *_ = _scalars(robot, derivs[0](sd))
        ok = jets["ok"][g_idx]
        for name, v in vals.items():
            j = jets[name]
            sl = lambda iv: en.Interval(iv.lo[g_idx][ok], iv.hi[g_idx][ok])                    # noqa: E731
            tol = noise[name]
            assert _inside(v[:, ok], sl(j.f), 1e-10), name
            d1 = np.diff(v, axis=0)[:, ok] / d
            assert ((d1 >= sl(j.d1).lo - 2 * tol / d) & (d1 <= sl(j.d1).hi + 2 * tol / d)).all(), name
            d2 = (v[2:] - 2 * v[1:-1] + v[:-2])[:, ok] / d ** 2
            assert ((d2 >= sl(j.d2).lo - 4 * tol / d ** 2) & (d2 <= sl(j.d2).hi + 4 * tol / d ** 2)).all(), name
    # Column bounds per cell: the exact generators and centre at dense points inside each cell.
    for i in range(n_cell):
        sd = np.linspace(s[i], s[i + 1], per + 1)
        d = sd[1] - sd[0]
        Hd, offd, lod, hid = fn(derivs[0](sd))
        gen = Hd * (0.5 * (hid - lod))[:, None, :]
        cen = offd + np.einsum("pdn,pn->pd", Hd, 0.5 * (hid + lod))
        fd = lambda f: np.linalg.norm(f[2:] - 2 * f[1:-1] + f[:-2], axis=1) / d ** 2            # noqa: E731
        allow = 4 * 1e-8 * 2 / d ** 2
        assert (fd(gen) <= g2[i][None, :] + allow).all()
        assert (fd(cen[:, :, None])[:, 0] <= c2[i] + allow * robot.n_cables).all()


def test_catenary_bounds_are_within_a_small_factor_of_the_truth(cogiro):
    """Tight enough to matter: on a moderate path the column bound is within 8 x the densely sampled maximum
    (the straight cables' chain rule: 2-4 x)."""
    derivs = _cubic(0, 0.05)
    s = np.linspace(0.0, 0.32, 17)
    fn = sag_structure(cogiro, "exact")
    grid = [d(s) for d in derivs]
    H, off, lo, hi = fn(grid[0])
    g2, c2 = fn.column_curvature(grid, s, lo, hi)
    sd = np.linspace(0.0, 0.32, 16 * 64 + 1)
    Hd, offd, lod, hid = fn(derivs[0](sd))
    gen = Hd * (0.5 * (hid - lod))[:, None, :]
    d = sd[1] - sd[0]
    true = np.linalg.norm(gen[2:] - 2 * gen[1:-1] + gen[:-2], axis=1).max(axis=0) / d ** 2
    assert (g2.max(axis=0) >= true).all() and (g2.max(axis=0) <= 8.0 * true).all()


def test_only_the_exact_catenary_without_pulleys_declares_bounds(cogiro, root):
    pulleys = load_robot(root / "robots" / "paper_prototype_pulleys.yaml")
    assert hasattr(sag_structure(cogiro, "exact"), "column_curvature")
    assert not hasattr(sag_structure(cogiro, "paper"), "column_curvature")
    assert not hasattr(sag_structure(pulleys, "exact"), "column_curvature")
