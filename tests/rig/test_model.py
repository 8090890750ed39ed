"""The emulator's winch model and stand-in load cells against closed forms and brute force (no sockets)."""
from __future__ import annotations

import numpy as np

from cdpm_plan.rig.emulator import PlannedLoadCell, winch_step


def test_small_step_decays_exponentially():
    """Below the rate limit the winch is a first-order lag: e(t) = e0 exp(-t / tau)."""
    tau, dt, e0 = 0.02, 0.001, 100.0
    x, target = np.zeros(1), np.full(1, e0)
    for k in range(1, 101):
        x = winch_step(x, target, dt, tau, np.full(1, 1e9))
        if k in (10, 20, 50, 100):
            np.testing.assert_allclose(target - x, e0 * np.exp(-k * dt / tau), rtol=1e-9)


def test_large_step_is_rate_limited():
    """A step far beyond v tau: the winch moves at exactly v_max until it is within v_max tau of the target."""
    tau, dt, vmax = 0.02, 0.001, 4.0e6          # 4e6 counts/s ~ 1 m/s on the prototype
    x, target = np.zeros(1), np.full(1, 1.0e6)  # 0.24 m
    xs = [x[0]]
    for _ in range(400):
        x = winch_step(x, target, dt, tau, np.full(1, vmax))
        xs.append(x[0])
    xs = np.array(xs)
    speed = np.diff(xs) / dt
    ramp = target[0] - xs[:-1] > vmax * tau * 1.01
    np.testing.assert_allclose(speed[ramp], vmax, rtol=1e-12)
    assert ramp.sum() == int((1.0e6 - vmax * tau) / (vmax * dt))   # ramp time (e0 - v tau) / v
    # after the ramp, the lag decays exactly as exp(-dt / tau) per step
    e = target[0] - xs[~np.r_[ramp, False]][1:]
    e = e[e > 1e-6]
    np.testing.assert_allclose(e[1:] / e[:-1], np.exp(-dt / tau), rtol=1e-6)


def test_ramp_following_lag():
    """Following a ramp r_k = v k dt, e_k = a (e_(k-1) + v dt) with a = exp(-dt / tau): the lag settles to
    v dt a / (1 - a) ~ v (tau - dt / 2)."""
    tau, dt, v = 0.02, 0.002, 1.0e5
    x = np.zeros(1)
    for k in range(1, 501):
        x = winch_step(x, np.full(1, v * k * dt), dt, tau, np.full(1, 1e9))
    lag = v * 500 * dt - x[0]
    a = np.exp(-dt / tau)
    np.testing.assert_allclose(lag, v * dt * a / (1 - a), rtol=1e-9)
    assert abs(lag - v * (tau - dt / 2)) < 1e-3 * v * tau


def test_planned_loadcell_finds_the_nearest_sample():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 0.8, 400)              # not a closed loop: the nearest sample is unique
    length = np.stack([2 + 0.3 * np.sin(2 * np.pi * t + ph) for ph in np.linspace(0, 2, 8)], axis=1)
    tension = 100 + 50 * rng.random(length.shape)
    cell = PlannedLoadCell(length, tension, noise_N=0.0, window=16)
    for k in range(0, 400, 7):                 # a continuous walk: the window suffices
        np.testing.assert_array_equal(cell(length[k]), tension[k])
    for k in rng.integers(0, 400, 20):         # jumps anywhere: must agree with brute force
        q = length[k] + 1e-4 * rng.standard_normal(8)
        brute = int(np.argmin(np.sum((length - q) ** 2, axis=1)))
        np.testing.assert_array_equal(cell(q), tension[brute])


def test_planned_loadcell_noise_is_seeded_with_the_given_std():
    length = np.ones((10, 4))
    tension = np.full((10, 4), 200.0)
    a = PlannedLoadCell(length, tension, noise_N=2.0, seed=7)
    b = PlannedLoadCell(length, tension, noise_N=2.0, seed=7)
    draws = np.array([a(length[0]) for _ in range(3000)])
    np.testing.assert_array_equal(draws[-1], [b(length[0]) for _ in range(3000)][-1])
    np.testing.assert_allclose(draws.mean(), 200.0, atol=0.1)
    np.testing.assert_allclose(draws.std(), 2.0, rtol=0.05)
