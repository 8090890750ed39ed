"""The compiled kernels (workspace/kernel.py) against the NumPy path they replace and against independent
references: the LP against HiGHS, the tangent data against the batched NumPy construction (numpy's QR), the
catenary against the NumPy model, and whole evaluations (feasible, margin_N, stable, kmin, f1) on random points
of every bundled robot against the NumPy path."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cdpm_plan.cable import catenary
from cdpm_plan.description import load_robot
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.statics.wrench import required_wrench
from cdpm_plan.workspace import evaluate
from cdpm_plan.workspace.lp import max_last, max_last_scipy
from cdpm_plan.workspace.run import resolve_model

ROOT = Path(__file__).resolve().parents[2]


def _random_lp(rng, n_s: int, n: int, r: int):
    basis = rng.normal(size=(n_s, n, r))
    rows, rhs = [], []
    for _ in range(2):
        g = rng.uniform(0.3, 1.3, size=(n_s, n, 1))
        ones = np.ones((n_s, n, 1))
        rows += [np.concatenate([-g * basis, ones], -1), np.concatenate([g * basis, ones], -1)]
        rhs += [rng.uniform(-20, 60, (n_s, n)), rng.uniform(-20, 60, (n_s, n))]
    return np.concatenate(rows, 1), np.concatenate(rhs, 1)


@pytest.mark.parametrize("r", [1, 2, 3, 5])
def test_compiled_lp_matches_numpy_and_highs(r):
    rng = np.random.default_rng(40 + r)
    n = 8 if r < 5 else 9
    a, b = _random_lp(rng, 200, n, r)
    lam0 = rng.normal(scale=5.0, size=(200, r))
    x, act, ok = max_last(a, b, lam0)
    xn, actn, okn = max_last(a, b, lam0, compiled=False)
    assert ok.mean() > 0.95
    np.testing.assert_array_equal(ok, okn)
    both = ok & okn
    np.testing.assert_allclose(x[both, -1], xn[both, -1], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(np.sort(act[both], axis=1), np.sort(actn[both], axis=1))
    for i in np.flatnonzero(ok)[:60]:
        ref, good = max_last_scipy(a[i], b[i])
        assert good and x[i, -1] == pytest.approx(ref[-1], abs=1e-8)
    # warm guesses: the optimum's own active set is accepted in one solve; a wrong one is not accepted
    warm, _, okw = max_last(a, b, lam0, guess=np.where(ok[:, None], act, -1))
    np.testing.assert_allclose(warm[ok & okw, -1], x[ok & okw, -1], atol=1e-9)
    bad = np.tile(np.arange(r + 1), (200, 1))
    xb, _, okb = max_last(a, b, lam0, guess=bad)
    np.testing.assert_allclose(xb[okb & ok, -1], x[okb & ok, -1], atol=1e-9)


def test_compiled_lp_with_a_trust_region():
    rng = np.random.default_rng(5)
    a, b = _random_lp(rng, 100, 8, 2)
    lam0 = rng.normal(size=(100, 2))
    box = np.zeros((100, 4, 3))
    box[:, 0, 0], box[:, 1, 1], box[:, 2, 0], box[:, 3, 1] = 1, 1, -1, -1
    bb = np.concatenate([lam0 + 0.5, 0.5 - lam0], axis=1)
    aa, ba = np.concatenate([a, box], axis=1), np.concatenate([b, bb], axis=1)
    x, _, ok = max_last(aa, ba, lam0)
    xn, _, okn = max_last(aa, ba, lam0, compiled=False)
    both = ok & okn
    assert both.mean() > 0.95
    np.testing.assert_allclose(x[both], xn[both], atol=1e-9)
    assert np.all(np.abs(x[ok, :2] - lam0[ok]) <= 0.5 + 1e-9)


def _robot(name):
    return load_robot(ROOT / "robots" / f"{name}.yaml")


def _random_poses(robot, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(robot.frame_min_m), np.asarray(robot.frame_max_m)
    poses = np.zeros((n, 6))
    poses[:, :3] = lo + rng.uniform(0.05, 0.95, size=(n, 3)) * (hi - lo)
    return poses


@pytest.mark.parametrize("name", ["cogiro_sim", "ipanema_sim"])
def test_compiled_tangent_data_matches_numpy(name, monkeypatch):
    robot = _robot(name)
    model = resolve_model(robot, "exact")
    poses = _random_poses(robot, 300, 3)
    geo = cable_geometry(robot, poses)
    tx = np.sqrt(robot.tension_min_N * robot.tension_max_N)[None, :] * np.cos(geo.elevation_rad)
    tx = tx * np.random.default_rng(1).uniform(0.5, 1.5, size=tx.shape)
    st = model.tz_and_length(tx, geo.span_m, geo.dz_m, robot.weight_per_length_Npm[None, :],
                             robot.stiffness_N[None, :])
    w = robot.weight_per_length_Npm[None, :]
    args = (geo, tx, st.tz_N, st.dtz_dtx, st.length_m, st.tz_N + w * st.length_m, st.dtz_dtx + w * st.dlength_dtx,
            required_wrench(robot, poses)[:, :robot.dof], robot.tension_min_N[None, :], robot.tension_max_N[None, :],
            robot.dof)
    monkeypatch.setattr(evaluate, "COMPILED", True)
    new = evaluate._tangent_data(*args)
    monkeypatch.setattr(evaluate, "COMPILED", False)
    old = evaluate._tangent_data(*args)
    np.testing.assert_array_equal(new["ok"], old["ok"])
    np.testing.assert_array_equal(new["taut"], old["taut"])
    scale = float(np.max(robot.tension_max_N))
    np.testing.assert_allclose(new["m"], old["m"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(new["res"], old["res"], rtol=0, atol=1e-8)
    np.testing.assert_allclose(new["t0"], old["t0"], rtol=0, atol=1e-9 * scale)
    # the same orthonormal basis (LAPACK's Householder conventions), hence the same LP in the same coordinates
    np.testing.assert_allclose(new["basis"], old["basis"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(new["lam0"], old["lam0"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(new["a"], old["a"], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(new["b"], old["b"], rtol=0, atol=1e-9 * scale)


def test_compiled_catenary_matches_the_model():
    from cdpm_plan.workspace.kernel import catenary_batch

    rng = np.random.default_rng(9)
    n_s, n = 2000, 4
    span = rng.uniform(0.05, 30.0, (n_s, n))
    dz = rng.uniform(-20.0, 20.0, (n_s, n))
    tx = 10.0 ** rng.uniform(-2.0, 4.0, (n_s, n))
    w = np.array([0.0, 0.1, 5.0, 40.0])
    ea = np.array([1e5, 2e6, 1e8, 3e5])
    tx[0, 0], span[1, 1], tx[2, 2] = -1.0, 0.0, np.nan                   # invalid inputs: status 1
    out = [np.empty((n_s, n)) for _ in range(4)]
    status = np.empty((n_s, n), dtype=np.int8)
    catenary_batch(tx, span, dz, w, 1.0 / ea, True, *out, status)
    ref, ref_status = catenary.tz_and_length_status(tx, span, dz, w[None, :], ea[None, :])
    assert status[0, 0] == status[1, 1] == status[2, 2] == 1
    assert np.all(ref_status[status == 1] != 0) and np.all(status[ref_status != 0] != 0)
    good = status == 0
    assert good.mean() > 0.6 and np.all(ref_status[good] == 0)
    for mine, theirs in zip(out, ref):
        np.testing.assert_allclose(mine[good], theirs[good], rtol=1e-11, atol=1e-12)
    assert np.all(np.isnan(out[0][~good]))
    # the workspace's call: the kernel's unsettled elements (status 2: deep sag here) go to the NumPy model
    assert (status == 2).sum() > 100
    robot = SimpleNamespace(weight_per_length_Npm=w, stiffness_N=ea)
    tz, slope, length, tza, dtza, evaluated = evaluate._catenary_compiled(
        catenary.MODEL, tx, SimpleNamespace(span_m=span, dz_m=dz), robot)
    # (rows whose cables stay below 1e50 N: beyond, the model's own bracketed iteration depends on the batch it
    # is called with, through overflowing derivatives)
    rows = np.all(~(np.abs(ref.tz_N) > 1e50), axis=1) & np.all(~(np.abs(tz) > 1e50), axis=1)
    assert (rows & np.any(status == 2, axis=1)).sum() > 50
    np.testing.assert_array_equal(evaluated[rows], np.all(ref_status == 0, axis=1)[rows])
    solved = rows[:, None] & (ref_status == 0)
    for mine, theirs in zip((tz, length, slope), (ref.tz_N, ref.length_m, ref.dtz_dtx)):
        np.testing.assert_allclose(mine[solved], theirs[solved], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(tza[solved], (ref.tz_N + w * ref.length_m)[solved], rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("name", ["cogiro_sim", "ipanema_sim", "paper_prototype", "paper_prototype_pulleys"])
def test_compiled_evaluation_matches_the_numpy_path(name, fused, monkeypatch):
    robot = _robot(name)
    model = resolve_model(robot, "exact")
    poses = _random_poses(robot, 400, 17)
    orient = np.zeros((1, 3))
    monkeypatch.setattr(evaluate, "COMPILED", True)
    monkeypatch.setattr(evaluate, "FUSED", fused)
    new = evaluate.evaluate_points(robot, model, poses[:, :3], orient)
    monkeypatch.setattr(evaluate, "COMPILED", False)
    old = evaluate.evaluate_points(robot, model, poses[:, :3], orient)
    both = new.resolved & old.resolved
    assert both.mean() > 0.5
    # margins of converged points agree to the optimality gaps (and round-off); feasibility wherever the
    # margin is not within that of the threshold
    tol = 1e-6 + np.maximum(new.gap_N, old.gap_N)
    close = np.abs(new.margin_N - old.margin_N) <= tol + 1e-9 * np.abs(old.margin_N)
    assert close[both].mean() >= 0.99, np.abs(new.margin_N - old.margin_N)[both & ~close]
    clear = both & (np.abs(old.margin_N) > 1e-3)
    np.testing.assert_array_equal(new.feasible[clear], old.feasible[clear])
    np.testing.assert_array_equal(new.resolved, old.resolved)
    same = clear & close & new.feasible
    assert same.sum() >= 20
    np.testing.assert_array_equal(new.stable[same], old.stable[same])
    np.testing.assert_allclose(new.kmin_Npm[same], old.kmin_Npm[same], rtol=1e-5)
    np.testing.assert_allclose(new.f1_hz[same], old.f1_hz[same], rtol=1e-5)


def test_help_does_not_import_numba():
    code = ("import sys; from cdpm_plan.cli.main import cli\n"
            "for args in (['--help'], ['workspace', '--help']):\n"
            "    try:\n        cli(args)\n    except SystemExit:\n        pass\n"
            "print('NUMBA', 'numba' in sys.modules, 'cdpm_plan.workspace.kernel' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "NUMBA False False" in out


@pytest.mark.parametrize("case", ["cogiro_sim", "ipanema_sim_tilted", "point4"])
def test_compiled_stiffness_matches_energy_hessian_and_modal(case, point_mass_doc, monkeypatch):
    from cdpm_plan.description.load import robot_from_document
    from cdpm_plan.statics.simulate import energy_hessian
    from cdpm_plan.statics.stiffness import modal

    if case == "point4":
        robot = robot_from_document(point_mass_doc(density=0.3), "point4.yaml")
    else:
        robot = _robot(case.replace("_tilted", ""))
    poses = _random_poses(robot, 200, 23)
    if case.endswith("tilted") and robot.dof == 6:
        poses[:, 3:] = [0.05, -0.03, 0.02]
    monkeypatch.setattr(evaluate, "COMPILED", False)
    margin, resolved, state, _ = evaluate.most_robust(robot, resolve_model(robot, "exact"), poses)
    k = np.flatnonzero(resolved & (margin > 0))
    assert k.size >= 20
    tx, tz, length = state["tx_N"][k], state["tz_N"][k], state["length_m"][k]
    kk, stable, kmin, f1 = evaluate._stiffness_compiled(robot, poses[k], tx, tz, length)
    ref = energy_hessian(robot, poses[k], tx, tz, length)
    scale = np.abs(ref).max(axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(kk, ref, rtol=0, atol=1e-10 * scale.max())
    mod = modal(robot, poses[k], ref)
    np.testing.assert_array_equal(stable, mod.stable)
    np.testing.assert_allclose(kmin, mod.kmin_Npm, rtol=1e-9)
    np.testing.assert_allclose(f1, mod.f1_hz, rtol=1e-9)


def test_fused_kernel_on_a_wall_block_matches_the_numpy_path(monkeypatch):
    """The first 4,096 points of cogiro_sim's 20,000-point grid (walls and floor: deep-sag passes, flat optima,
    degenerate LPs that the NumPy path sends to HiGHS and the kernel to its vertex enumeration): the same
    resolved points, margins within the optimality gaps, feasibility wherever the margin is clear of 0."""
    from cdpm_plan.workspace.grid import Grid

    robot = _robot("cogiro_sim")
    model = resolve_model(robot, "exact")
    grid = Grid.for_robot(robot, target_points=20000)
    poses = np.zeros((4096, 6))
    poses[:, :3] = grid.points(0, 4096)
    monkeypatch.setattr(evaluate, "COMPILED", True)
    m_new, r_new, s_new, g_new = evaluate.most_robust(robot, model, poses)
    monkeypatch.setattr(evaluate, "COMPILED", False)
    m_old, r_old, s_old, g_old = evaluate.most_robust(robot, model, poses)
    assert r_new.sum() > 3000
    assert np.mean(r_new == r_old) >= 0.998
    both = r_new & r_old
    tol = 1e-6 + np.maximum(g_new, g_old) + 1e-9 * np.abs(m_old)
    close = np.abs(m_new - m_old) <= tol
    assert close[both].mean() >= 0.995
    clear = both & (np.abs(m_old) > 1e-3)
    assert np.mean((m_new[clear] >= -1e-6) == (m_old[clear] >= -1e-6)) >= 0.999
    # every resolved distribution of the kernel balances exactly on the taut branch with the margin it reports
    k = np.flatnonzero(r_new)
    geo = cable_geometry(robot, poses[k])
    w = robot.weight_per_length_Npm[None, :]
    st = catenary.tz_and_length(s_new["tx_N"][k], geo.span_m, geo.dz_m, w, robot.stiffness_N[None, :])
    np.testing.assert_allclose(st.tz_N, s_new["tz_N"][k], rtol=1e-10, atol=1e-9)
    tb = np.hypot(s_new["tx_N"][k], st.tz_N)
    ta = np.hypot(s_new["tx_N"][k], st.tz_N + w * st.length_m)
    tmin, tmax = robot.tension_min_N, robot.tension_max_N
    exact = np.minimum(np.minimum(tb - tmin, tmax - tb), np.minimum(ta - tmin, tmax - ta)).min(axis=1)
    np.testing.assert_allclose(m_new[k], exact, atol=1e-6)
    force = (geo.horizontal * s_new["tx_N"][k][..., None]).sum(axis=1)
    force[:, 2] += st.tz_N.sum(axis=1)
    np.testing.assert_allclose(force, required_wrench(robot, poses[k])[:, :3], atol=1e-6)
    # the taut branch only: both ends' tensions increase with Tx (central differences of the model itself)
    tx = s_new["tx_N"][k]

    def tensions(t):
        sl = catenary.tz_and_length(t, geo.span_m, geo.dz_m, w, robot.stiffness_N[None, :])
        return np.hypot(t, sl.tz_N), np.hypot(t, sl.tz_N + w * sl.length_m)

    (bp, ap), (bm, am) = tensions(tx * (1 + 1e-6)), tensions(tx * (1 - 1e-6))
    assert np.all(bp > bm) and np.all(ap > am)
    assert np.all(g_new[r_new] >= 0)
