"""The batched active-set LP against scipy's HiGHS on random margin-shaped LPs."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_plan.workspace.lp import max_last, max_last_scipy


def _random_lp(rng, n_s: int, n: int, r: int):
    basis = rng.normal(size=(n_s, n, r))
    rows, rhs = [], []
    for _ in range(2):                                   # two ends, each with a lower and an upper row per cable
        g = rng.uniform(0.3, 1.3, size=(n_s, n, 1))
        ones = np.ones((n_s, n, 1))
        rows += [np.concatenate([-g * basis, ones], -1), np.concatenate([g * basis, ones], -1)]
        rhs += [rng.uniform(-20, 60, (n_s, n)), rng.uniform(-20, 60, (n_s, n))]
    return np.concatenate(rows, 1), np.concatenate(rhs, 1)


@pytest.mark.parametrize("r", [1, 2, 3])
def test_matches_highs(r):
    rng = np.random.default_rng(r)
    a, b = _random_lp(rng, 300, 8 if r < 3 else 9, r)
    lam0 = rng.normal(scale=5.0, size=(300, r))
    x, active, ok = max_last(a, b, lam0)
    assert ok.mean() > 0.95
    feas = ((a @ x[..., None])[..., 0] - b).max(axis=1)
    assert np.all(feas[ok] <= 1e-9)
    for i in np.flatnonzero(ok)[:120]:
        ref, good = max_last_scipy(a[i], b[i])
        assert good
        assert x[i, -1] == pytest.approx(ref[-1], abs=1e-8)


def test_warm_guess_gives_the_same_optimum():
    rng = np.random.default_rng(7)
    a, b = _random_lp(rng, 400, 8, 2)
    lam0 = np.zeros((400, 2))
    x, active, ok = max_last(a, b, lam0)
    # perturb the problems slightly: the old active sets are mostly still optimal
    b2 = b + rng.normal(scale=1e-3, size=b.shape)
    cold, _, ok_c = max_last(a, b2, lam0)
    warm, _, ok_w = max_last(a, b2, lam0, guess=np.where(ok[:, None], active, -1))
    both = ok_c & ok_w
    assert both.mean() > 0.95
    np.testing.assert_allclose(warm[both, -1], cold[both, -1], atol=1e-9)
    # a wrong guess (a vertex that is not optimal) is not accepted
    bad_guess = np.tile(np.array([0, 1, 2]), (400, 1))
    x3, _, ok3 = max_last(a, b2, lam0, guess=bad_guess)
    np.testing.assert_allclose(x3[ok3 & both, -1], cold[ok3 & both, -1], atol=1e-9)


def test_trust_region_rows_without_m():
    rng = np.random.default_rng(3)
    a, b = _random_lp(rng, 50, 8, 2)
    lam0 = rng.normal(size=(50, 2))
    box = np.zeros((50, 4, 3))
    box[:, 0, 0], box[:, 1, 1], box[:, 2, 0], box[:, 3, 1] = 1, 1, -1, -1
    bb = np.concatenate([lam0 + 0.5, 0.5 - lam0], axis=1)
    aa, ba = np.concatenate([a, box], 1), np.concatenate([b, bb], 1)
    x, _, ok = max_last(aa, ba, lam0)
    for i in np.flatnonzero(ok)[:30]:
        ref, good = max_last_scipy(aa[i], ba[i])
        assert x[i, -1] == pytest.approx(ref[-1], abs=1e-8)
