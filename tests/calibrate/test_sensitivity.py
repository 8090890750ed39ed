"""The analytic derivatives of the rig's equilibria (implicit function theorem) against finite differences of the
whole truth simulator, for every kind of parameter, on a rigid and on a point-mass platform."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cdpm_plan.calibrate.parameters import ParameterSet, RigValues
from cdpm_plan.calibrate.residuals import Residuals, Sigmas
from cdpm_plan.calibrate.sensitivity import equilibria
from cdpm_plan.statics import solve_statics
from cdpm_plan.statics.wrench import required_wrench

from helpers import bundled_robot

POSES = np.array([[0.22, -0.45, 1.43, 0.0, 0.0, 0.0], [-0.13, 1.42, 0.68, 0.0, 0.0, 0.0],
                  [0.30, 1.26, 2.31, 0.02, -0.03, 0.01], [-0.6, -1.2, 1.9, -0.05, 0.04, 0.08]])
STEPS = (1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1.0)    # anchor x, y, z, offset (m), density (kg/m), EA (N)


def _perturb(v: RigValues, i: int, kind: int, h: float) -> RigValues:
    a, o, rho, ea = v.anchor_m.copy(), v.offset_m.copy(), v.rho_kgpm.copy(), v.ea_N.copy()
    if kind < 3:
        a[i, kind] += h
    elif kind == 3:
        o[i] += h
    elif kind == 4:
        rho[i] += h
    else:
        ea[i] += h
    return RigValues(a, o, rho, ea)


def _point(robot):
    return replace(robot, platform=replace(robot.platform, type="point"))


@pytest.mark.parametrize("platform", ["rigid", "point", "pulleys"])
def test_equilibrium_derivatives_match_finite_differences(proto, platform):
    robot = {"rigid": proto, "point": _point(proto), "pulleys": bundled_robot("paper_prototype_pulleys")}[platform]
    assert robot.has_pulleys == (platform == "pulleys")
    poses = POSES.copy()
    if platform == "point":
        poses[:, 3:] = 0.0
    lengths = solve_statics(robot, poses, required_wrench(robot, poses), "exact", "centroid").length_m
    v = RigValues.of(robot)
    # a rig away from the file, so that the poses are not the planned ones
    v = RigValues(v.anchor_m + 0.01, v.offset_m + 0.005, v.rho_kgpm * 1.1, v.ea_N * 0.9)
    eq = equilibria(robot, v, lengths, poses)
    assert eq.converged.all()
    for kind, h in enumerate(STEPS):
        for i in range(robot.n_cables):
            ep = equilibria(robot, _perturb(v, i, kind, h), lengths, eq.poses, eq.tx_N, eq.tz_N, derivatives=False)
            em = equilibria(robot, _perturb(v, i, kind, -h), lengths, eq.poses, eq.tx_N, eq.tz_N, derivatives=False)
            fd_pose = (ep.poses - em.poses) / (2 * h)
            fd_t = (ep.tension_anchor_N - em.tension_anchor_N) / (2 * h)
            an_pose, an_t = eq.d_pose[:, :, i, kind], eq.d_tension[:, :, i, kind]
            assert np.abs(fd_pose - an_pose).max() <= 1e-6 * np.abs(an_pose).max() + 1e-12, (kind, i)
            assert np.abs(fd_t - an_t).max() <= 1e-6 * np.abs(an_t).max() + 1e-9, (kind, i)
    if platform == "point":
        assert not np.any(eq.d_pose[:, 3:])


@pytest.mark.parametrize("per_cable", [False, True])
def test_residual_jacobian_matches_finite_differences(proto, rig, per_cable):
    """The weighted residuals' Jacobian in theta (shared and per-cable density/EA, all kinds of residual)."""
    _, meas, _, _ = rig
    sub = meas.subset(np.arange(6))
    params = ParameterSet(proto, ("anchors", "offsets", "density", "modulus"), per_cable)
    res = Residuals(proto, sub, params, Sigmas())
    theta = np.random.default_rng(0).uniform(-0.5, 0.5, len(params))
    r, jac, _ = res.evaluate(theta)
    h = 1e-5
    fd = np.empty_like(jac)
    for j in range(len(params)):
        e = np.zeros(len(params))
        e[j] = h
        rp, _, _ = res.evaluate(theta + e, derivatives=False)
        rm, _, _ = res.evaluate(theta - e, derivatives=False)
        fd[:, j] = (rp - rm) / (2 * h)
    assert np.abs(fd - jac).max() <= 1e-6 * np.abs(jac).max()
    assert r.shape == (6 * res.per_pose,) and res.per_pose == 3 + 3 + 8
