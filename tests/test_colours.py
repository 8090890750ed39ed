"""The shared cable palette and tension scale (cdpm_plan.colours)."""
import numpy as np
import pytest

from cdpm_plan.colours import (CABLE_PALETTE, OVER_RGBA, TENSION_STOPS, UNDER_RGBA, cable_hex, cable_rgba,
                               hex_to_rgba, srgb_to_lab, tension_legend, tension_rgba)


def test_lab_conversion_matches_reference_values():
    # CIELAB (D65) of sRGB red and white, published reference values
    assert np.allclose(srgb_to_lab([1.0, 0.0, 0.0]), [53.2408, 80.0925, 67.2032], atol=2e-3)
    assert np.allclose(srgb_to_lab([1.0, 1.0, 1.0]), [100.0, 0.0, 0.0], atol=1e-3)
    assert np.allclose(srgb_to_lab([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0], atol=1e-9)


def test_every_pair_of_cable_colours_is_distinct():
    assert len(CABLE_PALETTE) >= 12 and len(set(CABLE_PALETTE)) == len(CABLE_PALETTE)
    lab = srgb_to_lab(np.array([hex_to_rgba(c)[:3] for c in CABLE_PALETTE]))
    d = np.linalg.norm(lab[:, None] - lab[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 20.0


def test_cable_colour_is_fixed_and_wraps():
    assert cable_hex(0) == CABLE_PALETTE[0] and cable_hex(len(CABLE_PALETTE)) == CABLE_PALETTE[0]
    assert cable_rgba(1) == pytest.approx((0xff / 255, 0x7f / 255, 0x0e / 255, 1.0))
    assert cable_rgba(2, 0.5)[3] == 0.5
    assert len({cable_hex(i) for i in range(8)}) == 8


def test_tension_scale_ends_middle_and_out_of_range():
    lo, hi = 10.0, 110.0
    c = tension_rgba([lo, 60.0, hi, 9.99, 110.01, np.nan], lo, hi)
    assert c.shape == (6, 4)
    assert np.allclose(c[0, :3], TENSION_STOPS[0][1]) and np.allclose(c[2, :3], TENSION_STOPS[-1][1])
    assert np.allclose(c[1, :3], TENSION_STOPS[2][1])       # the middle of the scale is the middle stop
    assert tuple(c[3]) == UNDER_RGBA and tuple(c[4]) == OVER_RGBA and tuple(c[5]) == UNDER_RGBA
    # linear between stops: a quarter of the way from stop 0 to stop 1
    q = tension_rgba(lo + 0.0625 * (hi - lo), lo, hi)
    assert np.allclose(q[:3], 0.75 * np.array(TENSION_STOPS[0][1]) + 0.25 * np.array(TENSION_STOPS[1][1]))


def test_tension_scale_lightness_increases_and_broadcasts_per_cable():
    u = np.linspace(0, 1, 50)
    lightness = srgb_to_lab(tension_rgba(u, 0.0, 1.0)[:, :3])[:, 0]
    assert np.all(np.diff(lightness) > 0)
    per_cable = tension_rgba(np.array([[5.0, 5.0]]), np.array([0.0, 5.0]), np.array([10.0, 15.0]))
    assert np.allclose(per_cable[0, 0, :3], TENSION_STOPS[2][1]) and np.allclose(per_cable[0, 1, :3],
                                                                                   TENSION_STOPS[0][1])
    legend = tension_legend(0.0, 100.0)
    assert [v for v, _ in legend] == [0.0, 25.0, 50.0, 75.0, 100.0]
