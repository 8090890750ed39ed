"""The planner takes each cable model at the robot's own gravity (the paper model's k_p is in units of g^2).

Reference: the paper's model written out here (Eqs. 30, 45-48 with the errata), not the library's: Tz = a Tx + b,
d = k_p (w/g)^2 cos^4(beta) D^3 / Tx^2, L = (D + d)/(1 + T/EA), T = |(Tx, Tz)|.
"""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from cdpm_plan.cli.main import cli
from cdpm_plan.description import robot_from_document
from cdpm_plan.description.load import read_yaml
from cdpm_plan.statics.geometry import cable_geometry
from cdpm_plan.statics.solve import solve_statics
from cdpm_plan.statics.structure import linear_structure
from cdpm_plan.statics.wrench import required_wrench

from helpers.paths import PROTO

K_P = 4.385          # m^2/s^4, the paper's Eq. 45
G = 5.0              # a robot on a smaller planet: its paper-model lengths differ by mm from those at 9.81
POSES = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.3, -0.8, 1.4, 0.0, 0.0, 0.05], [-0.5, 1.2, 0.8, 0.02, 0, 0]])


def _robot(gravity: float):
    doc, _ = read_yaml(PROTO)
    doc["gravity"] = gravity
    return robot_from_document(doc)


def paper_model(tx, span, dz, w, ea, g):
    """(Tz, L) of the paper's model at gravity g, from its equations."""
    chord = np.hypot(span, dz)
    tz = -dz / span * tx - w * chord / 2
    d = K_P * (w / g) ** 2 * (span / chord) ** 4 * chord ** 3 / tx ** 2
    return tz, (chord + d) / (1 + np.hypot(tx, tz) / ea)


def test_solve_statics_uses_the_robots_gravity_in_the_paper_model():
    robot = _robot(G)
    res = solve_statics(robot, POSES, required_wrench(robot, POSES), "paper", "min-norm")
    geo = cable_geometry(robot, POSES)
    w, ea = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]
    tz, length = paper_model(res.tx_N, geo.span_m, geo.dz_m, w, ea, G)
    np.testing.assert_allclose(res.tz_N, tz, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(res.length_m, length, rtol=0, atol=1e-9)
    # the same forces at 9.81 would give lengths millimetres away: the check above can tell them apart
    _, at_981 = paper_model(res.tx_N, geo.span_m, geo.dz_m, w, ea, 9.81)
    assert np.abs(at_981 - length).max() > 1e-4


def test_linear_structure_limits_use_the_robots_gravity():
    """At the upper bound of Tx one end's tension is tension_max, with the anchor end's T_A = |(Tx, Tz + w L)|
    from the paper's L at the robot's g."""
    robot = _robot(G)
    _, _, lo, hi = linear_structure(robot, POSES, "paper")
    geo = cable_geometry(robot, POSES)
    w, ea = robot.weight_per_length_Npm[None, :], robot.stiffness_N[None, :]
    tz, length = paper_model(hi, geo.span_m, geo.dz_m, w, ea, G)
    t_max = np.maximum(np.hypot(hi, tz), np.hypot(hi, tz + w * length))
    np.testing.assert_allclose(t_max, np.broadcast_to(robot.tension_max_N, hi.shape), rtol=0, atol=1e-9)


def test_cli_cable_gravity_binds_the_paper_model():
    rho, young, area, span, dz, tx = 0.09, 3.5e9, 4e-6, 3.0, -2.0, 150.0
    args = ["cable", "--model", "paper", "--gravity", str(G), "--span", str(span), "--dz", str(dz), "--rho",
            str(rho), "--E", str(young), "--area", str(area), "--tx", str(tx), "--json"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    tz, length = paper_model(tx, span, dz, rho * G, young * area, G)
    np.testing.assert_allclose([out["Tz_N"], out["L_m"]], [tz, length], rtol=1e-12)
