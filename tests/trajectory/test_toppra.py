"""toppra: zonotope half-spaces against linprog, tension limits held at every sample (linprog), closed forms,
infeasible paths located."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import linprog

from cdpm_plan.description import load_robot, load_trajectory
from cdpm_plan.description.trajectory import Limits, TrajectorySpec, Waypoint
from cdpm_plan.errors import InfeasiblePlanError, TrajectoryFileError
from cdpm_plan.statics.wrench import required_wrench
from cdpm_plan.trajectory import generate
from cdpm_plan.trajectory.tension import straight_structure, zonotope_halfspaces

from helpers.trajectory import FAST, assert_trajectory_ok
from helpers.trajectory import vertical_toppra_spec as _vertical


@pytest.fixture(scope="module")
def robot(cogiro):
    return cogiro


def _member_lp(H, offset, lo, hi, w):
    r = linprog(np.zeros(H.shape[1]), A_eq=H, b_eq=w - offset, bounds=list(zip(lo, hi)), method="highs")
    return r.status == 0


def _check_halfspaces(H, off, lo, hi, points):
    F, g = zonotope_halfspaces(H, off, lo, hi)
    assert np.allclose(np.linalg.norm(F, axis=2), 1.0)
    n_checked = 0
    for p in range(H.shape[0]):
        for w in points[p]:
            margin = (F[p] @ w - g[p]).max()
            if abs(margin) < 1e-7 * (1 + np.abs(g[p]).max()):
                continue  # on the boundary within rounding: either answer is right
            assert (margin <= 0) == _member_lp(H[p], off[p], lo[p], hi[p], w)
            n_checked += 1
    return n_checked


def test_halfspaces_match_linprog_random_structures():
    rng = np.random.default_rng(3)
    for n, dof in ((8, 6), (7, 6), (6, 6), (4, 3), (9, 6)):
        N = 8
        H = rng.normal(size=(N, dof, n))
        off = rng.normal(size=(N, dof))
        lo = rng.uniform(0, 1, (N, n))
        hi = lo + rng.uniform(0.2, 2, (N, n))
        # Points inside (images of the box) and around it (images of a box 30 % larger on each side).
        pts = [[H[p] @ rng.uniform(lo[p] - 0.3 * (hi[p] - lo[p]), hi[p] + 0.3 * (hi[p] - lo[p])) + off[p]
                for _ in range(20)] for p in range(N)]
        assert _check_halfspaces(H, off, lo, hi, pts) > 0.9 * 20 * N


def test_halfspaces_match_linprog_straight_cables(robot):
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(-4, 4, 10), rng.uniform(-3, 3, 10), rng.uniform(1, 4, 10),
                             rng.uniform(-0.2, 0.2, (10, 3))])
    H, off, lo, hi = straight_structure(robot)(poses)
    w0 = required_wrench(robot, poses)
    pts = [[w0[p] * rng.uniform(0.0, 3.0) + rng.normal(size=6) * [200, 200, 200, 50, 50, 50] for _ in range(25)]
           for p in range(10)]
    assert _check_halfspaces(H, off, lo, hi, pts) > 200


def test_tension_limits_hold_at_every_sample(robot):
    spec = _vertical(FAST)
    free = generate(spec)
    s = generate(spec, robot=robot)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    assert s.duration_s > free.duration_s * 1.05          # the tensions bind here
    assert s.acc[:, 2].min() > -robot.gravity_mps2          # cables only pull: no free fall faster than g
    assert free.acc[:, 2].min() < -20.0
    w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
    H, off, lo, hi = straight_structure(robot)(s.pose)
    idx = np.unique(np.concatenate([np.arange(0, s.n_samples, 7), [np.argmin(s.acc[:, 2])]]))
    for k in idx:
        assert _member_lp(H[k], off[k], lo[k], hi[k], w[k]), (k, s.t_s[k])
    # Tight: while descending fastest, the platform is near the largest downward acceleration an LP allows there.
    k = int(np.argmin(s.acc[:, 2]))
    m = robot.platform.mass_kg
    # Unknowns [t (n), a_z]; wrench equation with this sample's pose and other accelerations fixed.
    base = required_wrench(robot, s.pose[[k]], s.vel[[k]], s.acc[[k]] * [1, 1, 0, 1, 1, 1], dynamic=True)[0]
    A_eq = np.column_stack([H[k], -m * np.eye(6)[:, 2]])
    r = linprog(np.r_[np.zeros(robot.n_cables), 1.0], A_eq=A_eq, b_eq=base,
                bounds=list(zip(lo[k], hi[k])) + [(None, None)], method="highs")
    assert r.status == 0 and r.x[-1] <= s.acc[k, 2] <= 0.97 * r.x[-1]


def test_kinematic_closed_form():
    # One axis, v and a limits only: bang-coast-bang, T = d/v + v/a.
    d, v, a = 3.0, 0.5, 0.4
    spec = TrajectorySpec(name="k", generator="toppra", rate_hz=1000.0, start=(0.0,) * 6,
                          waypoints=(Waypoint(pose=(d, 0, 0, 0, 0, 0)),),
                          limits=Limits(velocity=(v,) * 6, acceleration=(a,) * 6))
    s = generate(spec)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    expect = d / v + v / a
    assert expect <= s.duration_s <= expect * 1.01


def test_pass_through_and_stops(root, robot):
    spec = load_trajectory(root / "trajectories" / "paper_static_poses.yaml")
    # toppra's own time law (no jerk limits: those are test_toppra_jerk's)
    spec = dataclasses.replace(spec, generator="toppra", rate_hz=50.0,
                               limits=dataclasses.replace(spec.limits, jerk=None),
                               waypoints=tuple(dataclasses.replace(w, dwell_s=0.0) for w in spec.waypoints))
    stop = generate(spec, robot=load_robot(root / "robots" / "paper_prototype.yaml"))
    assert_trajectory_ok(spec, stop, check_jerk=False, acc_continuous=False)
    go_spec = dataclasses.replace(spec, stop_at_waypoints=False)
    go = generate(go_spec, robot=load_robot(root / "robots" / "paper_prototype.yaml"))
    assert_trajectory_ok(go_spec, go, check_jerk=False, acc_continuous=False)
    # Without a tolerance the path passes each waypoint exactly and never overshoots: where x, y and z all turn
    # (or stay), it must stop there; it keeps moving through the others.
    q = spec.poses()
    d_in, d_out = q[1:-1] - q[:-2], q[2:] - q[1:-1]
    turns = ((d_in * d_out)[:, :3] <= 0).all(axis=1)
    speed = np.linalg.norm(go.vel[go.waypoint_index[:-1], :3], axis=1)
    assert turns.any() and not turns.all()
    np.testing.assert_allclose(speed[turns], 0.0, atol=1e-9)
    assert speed[~turns].min() > 0.01
    # With a tolerance it rounds every corner and stops nowhere on the way.
    tol_spec = dataclasses.replace(go_spec, waypoints=tuple(dataclasses.replace(w, tolerance_m=0.05)
                                                            for w in go_spec.waypoints))
    tol = generate(tol_spec, robot=load_robot(root / "robots" / "paper_prototype.yaml"))
    assert_trajectory_ok(tol_spec, tol, check_jerk=False, acc_continuous=False)
    assert tol.duration_s < min(go.duration_s, stop.duration_s)
    assert np.linalg.norm(tol.vel[tol.waypoint_index[:-1], :3], axis=1).min() > 0.01


def test_infeasible_path_is_located(root, robot):
    # A path through y = 5.18 m, where 8 top cables cannot hold the platform even at rest.
    spec = load_trajectory(root / "trajectories" / "paper_sim.yaml")
    wps = list(dataclasses.replace(w, duration_s=None) for w in spec.waypoints)
    wps.insert(2, Waypoint(pose=(3.0, 5.18, 1.5, 0.0, 0.0, 0.0)))
    spec = dataclasses.replace(spec, generator="toppra", stop_at_waypoints=False, waypoints=tuple(wps))
    with pytest.raises(InfeasiblePlanError) as err:
        generate(spec, robot=robot)
    msg = str(err.value)
    assert "of the way from waypoints[1] to waypoints[2]" in msg and "pose [" in msg and "\n" not in msg
    assert err.value.exit_code == 3
    # Without that detour the rectangle is feasible: without tolerances it stops at its corners (no coordinate
    # may keep moving there without overshooting), with the stops as with stop_at_waypoints.
    spec = dataclasses.replace(spec, waypoints=tuple(wps[:2] + wps[3:]))
    go = generate(spec, robot=robot)
    assert_trajectory_ok(spec, go, check_jerk=False, acc_continuous=False)
    stop = generate(dataclasses.replace(spec, stop_at_waypoints=True), robot=robot)
    np.testing.assert_allclose(go.duration_s, stop.duration_s)


def test_durations(robot):
    spec = _vertical(FAST)
    s = generate(spec, robot=robot)
    slow = dataclasses.replace(spec, waypoints=(dataclasses.replace(spec.waypoints[0], duration_s=3.0),
                                                dataclasses.replace(spec.waypoints[1], duration_s=2.5)))
    t = generate(slow, robot=robot)
    np.testing.assert_allclose(t.waypoint_times_s, [3.0, 5.5], atol=1e-9)
    assert_trajectory_ok(slow, t, check_jerk=False, acc_continuous=False)
    short = dataclasses.replace(spec, waypoints=(dataclasses.replace(spec.waypoints[0], duration_s=0.2),
                                                 spec.waypoints[1]))
    with pytest.raises(TrajectoryFileError, match=r"waypoints\[0\].duration = 0.2 s is too short"):
        generate(short, robot=robot)
    mixed = dataclasses.replace(slow, stop_at_waypoints=False,
                                waypoints=(dataclasses.replace(slow.waypoints[0], tolerance_m=0.1),
                                           dataclasses.replace(slow.waypoints[1], duration_s=None)))
    with pytest.raises(TrajectoryFileError, match=r"waypoints\[1\].duration is missing"):
        generate(mixed)
    assert s.duration_s < 3.0
    with pytest.raises(TrajectoryFileError, match="limits.velocity is missing: generator 'toppra'"):
        generate(dataclasses.replace(spec, limits=Limits(acceleration=FAST.acceleration)))


def test_custom_structure_is_used(robot):
    base = straight_structure(robot)

    def narrow(poses):
        H, off, lo, hi = base(poses)
        return H, off, lo, np.minimum(hi, 400.0)

    spec = _vertical(FAST)
    wide = generate(spec, robot=robot)
    tight = generate(spec, robot=robot, structure_fn=narrow)
    assert tight.duration_s > wide.duration_s
    w = required_wrench(robot, tight.pose, tight.vel, tight.acc, dynamic=True)
    H, off, lo, hi = narrow(tight.pose)
    for k in range(0, tight.n_samples, 23):
        assert _member_lp(H[k], off[k], lo[k], hi[k], w[k])


def test_heavy_libraries_load_only_with_their_generator(root):
    code = ("import sys; from cdpm_plan.description import load_trajectory; from cdpm_plan.trajectory import "
            f"generate; generate(load_trajectory({str(root / 'trajectories' / 'paper_sim.yaml')!r})); "
            "print('toppra' in sys.modules, 'ruckig' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_time_scale_needed_against_linprog():
    from cdpm_plan.trajectory.tension import time_scale_needed
    rng = np.random.default_rng(5)
    N, n, dof = 10, 8, 6
    H = rng.normal(size=(N, dof, n))
    off = np.zeros((N, dof))
    lo = rng.uniform(0, 1, (N, n))
    hi = lo + rng.uniform(0.5, 2, (N, n))
    w_static = np.einsum("pdn,pn->pd", H, rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo)))
    w_motion = rng.normal(size=(N, dof)) * 3.0
    k2, bad = time_scale_needed(H, off, lo, hi, w_static, w_motion)
    assert not bad.any() and (k2 > 1).any()
    for p in range(N):
        if k2[p] > 1e-6:
            assert _member_lp(H[p], off[p], lo[p], hi[p], w_static[p] + w_motion[p] / (k2[p] * 1.001))
            assert not _member_lp(H[p], off[p], lo[p], hi[p], w_static[p] + w_motion[p] / (k2[p] * 0.999))
    # A static wrench outside the zonotope is flagged.
    _, bad = time_scale_needed(H, off, lo, hi, w_static + 100.0, w_motion)
    assert bad.all()


def test_point_mass_platform(root):
    from cdpm_plan.description.load import read_yaml, robot_from_document
    doc, _ = read_yaml(root / "robots" / "cogiro_sim.yaml")
    doc["platform"] = {"type": "point", "mass": 50.0}
    doc["cables"] = doc["cables"][::2]
    for c in doc["cables"]:
        c["attachment"] = [0.0, 0.0, 0.0]
    point = robot_from_document(doc)
    spec = _vertical(FAST, rate=200.0)
    spec = dataclasses.replace(spec, waypoints=(spec.waypoints[0], Waypoint(pose=(1.0, 0.5, 3.0, 0, 0, 0))))
    s = generate(spec, robot=point)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    assert -point.gravity_mps2 < s.acc[:, 2].min() < -8.0
    w = required_wrench(point, s.pose, s.vel, s.acc, dynamic=True)[:, :3]
    H, off, lo, hi = straight_structure(point)(s.pose)
    for k in range(0, s.n_samples, 5):
        assert _member_lp(H[k], off[k], lo[k], hi[k], w[k])


def test_slowdown_repairs_violations_between_grid_points(robot, monkeypatch):
    """Without the margin and on a coarse grid, toppra's solution exceeds the limits between grid points; the
    check of every sample must find it and slow the piece until every sample keeps them."""
    import cdpm_plan.trajectory.time_optimal as to
    monkeypatch.setattr(to, "MARGIN", 0.0)
    monkeypatch.setattr(to, "GRID_STEP", 0.5)
    monkeypatch.setattr(to, "MIN_GRID", 4)
    needs = []
    orig = to._needed_slowdown

    def spy(*args, **kwargs):
        needs.append(orig(*args, **kwargs))
        return needs[-1]

    monkeypatch.setattr(to, "_needed_slowdown", spy)
    spec = _vertical(FAST)
    spec = dataclasses.replace(spec, stop_at_waypoints=False,
                               waypoints=(dataclasses.replace(spec.waypoints[0], tolerance_m=0.3),
                                          spec.waypoints[1]))
    s = generate(spec, robot=robot)
    assert max(needs) > 1.0 + 1e-6 and needs[-1] <= 1.0 + 1e-9
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)
    w = required_wrench(robot, s.pose, s.vel, s.acc, dynamic=True)
    H, off, lo, hi = straight_structure(robot)(s.pose)
    for k in range(0, s.n_samples, 11):
        assert _member_lp(H[k], off[k], lo[k], hi[k], w[k])


def test_rounded_rectangle_is_feasible_within_its_tolerance(root, robot):
    # trajectories/paper_sim_rounded.yaml: the paper_sim rectangle with 0.25 m corner tolerances, toppra
    # pass-through, tension limits of cogiro_sim.
    spec = load_trajectory(root / "trajectories" / "paper_sim_rounded.yaml")
    assert {w.tolerance_m for w in spec.waypoints[:-1]} == {0.25}
    s = generate(spec, robot=robot)
    assert_trajectory_ok(spec, s, check_jerk=False, acc_continuous=False)   # tolerances and ranges included
    stop = generate(dataclasses.replace(spec, stop_at_waypoints=True), robot=robot)
    assert s.duration_s < 0.9 * stop.duration_s
    k = s.waypoint_index[:-1]
    assert np.linalg.norm(s.vel[k, :2], axis=1).min() > 0.1
    # The platform stays inside the rectangle widened by the tolerance (the blends cut the corners inward).
    assert np.abs(s.pose[:, 0]).max() <= 5.0 + 1e-9 and np.abs(s.pose[:, 1]).max() <= 3.5 + 1e-9
