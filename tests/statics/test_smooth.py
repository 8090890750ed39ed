"""The smooth objective: a rate-bounded tracker of the min-norm distribution,
t_k = Proj_k(t_{k-1} + a_k (t_ref,k - t_{k-1})), a_k = 1 - exp(-dt_k / tau).

Independent references: SLSQP projections (scipy), the closed-form exponential approach on a dwell, the path's
own start (closed paths), the truth simulator's stability check (energy Hessian).
"""

import numpy as np
import pytest

from cdpm_plan.description import load_robot
from cdpm_plan.description.load import load_trajectory
from cdpm_plan.errors import InputError
from cdpm_plan.statics.distribution import distribute
from cdpm_plan.statics.simulate import simulate_equilibrium
from cdpm_plan.statics.solve import smooth_gains, solve_statics
from cdpm_plan.statics.wrench import required_wrench
from cdpm_plan.trajectory.quintic import generate_quintic

from helpers.distribution import check_balance_and_limits, moving_case, random_case, slsqp_nearest

from helpers import ROOT


def rectangle_poses(n, z=1.5):
    corners = np.array([[5, -3.5], [5, 3.5], [-5, 3.5], [-5, -3.5], [5, -3.5]])
    s = np.linspace(0, 4, n, endpoint=False)
    seg = s.astype(int)
    xy = corners[seg] + (s - seg)[:, None] * (corners[seg + 1] - corners[seg])
    return np.column_stack([xy, np.full(n, z), np.zeros((n, 3))])


def slsqp_projection(h, off, w, lo, hi, target):
    """The feasible t nearest to target (min |t - target|), by SLSQP: an independent projection."""
    return slsqp_nearest(h, off, w, lo, hi, target)


@pytest.mark.parametrize("dof,n", [(6, 7), (6, 8), (3, 5), (6, 9)])
def test_each_step_is_the_projection_of_the_pulled_previous_solution(dof, n):
    n_s, gain = 40 if n - dof <= 2 else 8, 0.2
    h, off, w, lo, hi = moving_case(n_s, dof, n)
    dist = distribute(h, off, w, lo, hi, "smooth", smooth_gain=gain)
    check_balance_and_limits(h, off, w, lo, hi, dist.tx_N)
    for k in range(n_s):
        ref = slsqp_projection(h[k], off[k], w[k], lo[k], hi[k], np.zeros(n))      # the min-norm reference
        if k == 0:
            np.testing.assert_allclose(dist.tx_N[0], ref, atol=1e-4)              # starts at the reference
            continue
        target = dist.tx_N[k - 1] + gain * (ref - dist.tx_N[k - 1])
        np.testing.assert_allclose(dist.tx_N[k], slsqp_projection(h[k], off[k], w[k], lo[k], hi[k], target),
                                   atol=1e-4)


def test_dwell_approaches_the_reference_exponentially():
    """Fixed structure, start at a feasible point: t_k - t_ref = exp(-(k + 1) dt / tau) (t_start - t_ref)
    exactly (the segment to the reference stays feasible: the set is convex)."""
    rng = np.random.default_rng(9)
    h1, off1, w1, lo1, hi1 = random_case(rng, 1, 6, 8, spread=0.3)
    n_s, dt, tau = 300, 0.01, 0.5
    rep = [np.repeat(x, n_s, axis=0) for x in (h1, off1, w1, lo1, hi1)]
    start = distribute(h1, off1, w1, lo1, hi1, "centroid").tx_N[0]
    ref = slsqp_projection(h1[0], off1[0], w1[0], lo1[0], hi1[0], np.zeros(8))
    assert np.abs(start - ref).max() > 10.0
    gain = smooth_gains(n_s, np.arange(n_s) * dt, tau)
    tx = distribute(*rep, "smooth", tx_start_N=start, smooth_gain=gain).tx_N
    decay = np.exp(-np.arange(1, n_s + 1) * dt / tau)[:, None]
    np.testing.assert_allclose(tx, ref + decay * (start - ref), atol=1e-5)


@pytest.mark.parametrize("model", ["paper", "exact"])
def test_dwell_on_a_robot_converges_to_the_min_norm_solution(model):
    robot = load_robot(ROOT / "robots" / "ipanema_sim.yaml")
    n_s, dt, tau = 400, 0.01, 0.7
    poses = np.repeat([[1.0, -0.5, 1.8, 0.0, 0.0, 0.0]], n_s, axis=0)
    wr = required_wrench(robot, poses)
    start = solve_statics(robot, poses[:1], wr[:1], model, "centroid").tx_N[0]
    ref = solve_statics(robot, poses[:1], wr[:1], model, "min-norm").tx_N[0]
    res = solve_statics(robot, poses, wr, model, t_s=np.arange(n_s) * dt, tx_start_N=start, smooth_tau_s=tau)
    decay = np.exp(-np.arange(1, n_s + 1) * dt / tau)[:, None]
    # affine model: the closed form exactly; exact catenary: the balance manifold is slightly curved, so the
    # straight segment of the closed form holds to its curvature (measured 0.1 % of the distance)
    span = np.abs(start - ref).max()
    assert span > 20.0
    np.testing.assert_allclose(res.tx_N, ref + decay * (start - ref), atol=1e-6 if model == "paper" else 3e-3 * span)
    assert np.abs(res.tx_N[-1] - ref).max() < 1e-2 * np.abs(start - ref).max()


@pytest.mark.parametrize("name", ["cogiro_sim", "ipanema_sim"])
def test_steps_shrink_with_finer_sampling(name):
    robot = load_robot(ROOT / "robots" / f"{name}.yaml")
    steps = []
    for n in (400, 1600):
        poses = rectangle_poses(n)
        tx = solve_statics(robot, poses, required_wrench(robot, poses), "exact",
                           t_s=np.linspace(0.0, 60.0, n)).tx_N
        steps.append(np.abs(np.diff(tx, axis=0)).max())
    assert steps[1] < 0.35 * steps[0]                    # 4x finer: ~4x smaller steps (no jumps)


@pytest.mark.parametrize("name", ["cogiro_sim", "ipanema_sim"])
def test_closed_path_returns_near_its_start(name):
    """Around the closed rectangle the tracker comes back to its starting tensions; the pure Eq. 55 drifts."""
    robot = load_robot(ROOT / "robots" / f"{name}.yaml")
    poses = rectangle_poses(800)
    poses = np.vstack([poses, poses[:1]])
    t_s = np.linspace(0.0, 80.0, len(poses))
    wr = required_wrench(robot, poses)
    track = solve_statics(robot, poses, wr, "exact", t_s=t_s, smooth_tau_s=0.5)
    pure = solve_statics(robot, poses, wr, "exact", t_s=t_s, smooth_tau_s=np.inf)
    for res in (track, pure):
        assert res.wrench_residual.max() < 1e-6
    assert np.abs(track.tx_N[-1] - track.tx_N[0]).max() < 5.0
    assert np.abs(pure.tx_N[-1] - pure.tx_N[0]).max() > 20.0


def test_chunks_continue_the_series():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    poses = rectangle_poses(300)
    t_s = np.arange(300) * 0.02
    wr = required_wrench(robot, poses)
    whole = solve_statics(robot, poses, wr, "paper", t_s=t_s).tx_N
    first = solve_statics(robot, poses[:170], wr[:170], "paper", t_s=t_s[:170]).tx_N
    rest = solve_statics(robot, poses[170:], wr[170:], "paper", t_s=t_s[170:], tx_start_N=first[-1]).tx_N
    np.testing.assert_allclose(np.vstack([first, rest]), whole, atol=1e-8)


def test_bad_time_constant_and_times():
    robot = load_robot(ROOT / "robots" / "cogiro_sim.yaml")
    poses = rectangle_poses(5)
    wr = required_wrench(robot, poses)
    for tau in (0.0, -1.0, np.nan):
        with pytest.raises(InputError, match="smooth_tau_s"):
            solve_statics(robot, poses, wr, "paper", smooth_tau_s=tau)
    with pytest.raises(InputError, match="sample 3"):
        solve_statics(robot, poses, wr, "paper", t_s=np.array([0.0, 0.1, 0.2, 0.1, 0.4]))
    np.testing.assert_allclose(smooth_gains(3, None, np.inf), 0.0)


_SLOW = pytest.mark.slow          # paper_static_poses: 21,459 samples, a truth-simulator solve at every 5th
COMBOS = [("cogiro_sim", "paper_sim"), ("ipanema_sim", "paper_sim"),
          pytest.param("cogiro_sim", "paper_static_poses", marks=_SLOW),
          pytest.param("ipanema_sim", "paper_static_poses", marks=_SLOW),
          pytest.param("paper_prototype", "paper_static_poses", marks=_SLOW)]


@pytest.mark.parametrize("robot_name,traj", COMBOS)
def test_bundled_robots_and_paths_give_stable_equilibria(robot_name, traj):
    """Default objective on the bundled trajectories: every sample balanced, within limits, and an energy minimum
    in the truth simulator (the paper_sim rectangle leaves the prototype's workspace: not part of this set)."""
    robot = load_robot(ROOT / "robots" / f"{robot_name}.yaml")
    samples = generate_quintic(load_trajectory(ROOT / "trajectories" / f"{traj}.yaml"), 100.0)
    poses, t_s = np.asarray(samples.pose), np.asarray(samples.t_s)
    res = solve_statics(robot, poses, required_wrench(robot, poses), "exact", t_s=t_s)
    assert res.wrench_residual.max() < 1e-6
    for t in (res.tension_platform_N, res.tension_anchor_N):
        assert np.all(t >= robot.tension_min_N - 1e-6) and np.all(t <= robot.tension_max_N + 1e-6)
    idx = np.arange(0, len(poses), 5)
    sim = simulate_equilibrium(robot, res.length_m[idx], poses[idx], res.tx_N[idx], res.tz_N[idx],
                               desired_poses=poses[idx])
    assert sim.converged.all() and sim.error_mm.max() < 1e-3
    assert sim.stable.all(), f"unstable at samples {idx[~sim.stable][:5]}"


def test_chunks_continue_the_series_with_uneven_times():
    """t_start_s gives the first sample's dt exactly: a split at any sample, on uneven times, changes nothing."""
    robot = load_robot(ROOT / "robots" / "ipanema_sim.yaml")
    poses = rectangle_poses(300)
    t_s = np.cumsum(np.random.default_rng(2).uniform(0.005, 0.05, 300))
    wr = required_wrench(robot, poses)
    whole = solve_statics(robot, poses, wr, "paper", t_s=t_s).tx_N
    first = solve_statics(robot, poses[:151], wr[:151], "paper", t_s=t_s[:151]).tx_N
    one = solve_statics(robot, poses[151:152], wr[151:152], "paper", t_s=t_s[151:152], tx_start_N=first[-1],
                        t_start_s=t_s[150]).tx_N
    rest = solve_statics(robot, poses[152:], wr[152:], "paper", t_s=t_s[152:], tx_start_N=one[-1],
                         t_start_s=t_s[151]).tx_N
    np.testing.assert_allclose(np.vstack([first, one, rest]), whole, atol=1e-8)
    with pytest.raises(InputError, match="t_start_s"):
        solve_statics(robot, poses[152:], wr[152:], "paper", t_s=t_s[152:], tx_start_N=one[-1], t_start_s=t_s[160])
