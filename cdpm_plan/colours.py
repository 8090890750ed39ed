"""Colours shared by the report and plan.mcap: one fixed colour per cable and one tension colour scale.

Cable i is CABLE_PALETTE[i % len(CABLE_PALETTE)] everywhere (report figures, Foxglove scene, execution log), so a
cable keeps its colour across files and runs. The palette is qualitative: the first ten are Tableau 10 (what the
report has always used), then six darker/saturated ones chosen so that every pair of the 16 differs by at least
CIE76 dE 20 in CIELAB (tested); beyond 16 cables the colours repeat.

Tension scale (`tension_rgba`): linear in tension from a lower to an upper value (the robot's tension_min and
tension_max by default), through a perceptually ordered dark-blue -> teal -> green -> yellow ramp (5 stops, linear
in sRGB between them); below the lower value the cable is UNDER_RGBA (magenta: slack side), above the upper value
OVER_RGBA (red). No heavy import: the Foxglove writer and the CLI use it.
"""
from __future__ import annotations

import numpy as np

CABLE_PALETTE: tuple[str, ...] = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
    "#000075", "#808000", "#800000", "#00e5a0", "#f032e6", "#ffe119",
)

# (position on the scale 0..1, sRGB 0..1): dark blue, blue, teal, green, yellow (monotonic lightness)
TENSION_STOPS: tuple[tuple[float, tuple[float, float, float]], ...] = (
    (0.00, (0.267, 0.005, 0.329)),
    (0.25, (0.231, 0.322, 0.545)),
    (0.50, (0.129, 0.569, 0.549)),
    (0.75, (0.369, 0.788, 0.384)),
    (1.00, (0.992, 0.906, 0.145)),
)
UNDER_RGBA: tuple[float, float, float, float] = (1.0, 0.0, 1.0, 1.0)
OVER_RGBA: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 1.0)


def cable_hex(i: int) -> str:
    """The colour of cable i as "#rrggbb"."""
    return CABLE_PALETTE[int(i) % len(CABLE_PALETTE)]


def hex_to_rgba(code: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """'#rrggbb' -> (r, g, b, a), each 0..1."""
    c = code.lstrip("#")
    return (int(c[0:2], 16) / 255.0, int(c[2:4], 16) / 255.0, int(c[4:6], 16) / 255.0, float(alpha))


def cable_rgba(i: int, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """The colour of cable i as (r, g, b, a), each 0..1 (Foxglove's Color)."""
    return hex_to_rgba(cable_hex(i), alpha)


def tension_rgba(tension_N, lo_N, hi_N) -> np.ndarray:
    """Colours (..., 4) in 0..1 of tensions (N) on the linear scale lo_N..hi_N (broadcast against tension_N):
    the ramp of TENSION_STOPS inside, UNDER_RGBA below lo_N, OVER_RGBA above hi_N. Non-finite tensions are
    UNDER_RGBA (no valid tension is not a safe one)."""
    t = np.asarray(tension_N, dtype=float)
    lo = np.broadcast_to(np.asarray(lo_N, dtype=float), t.shape)
    hi = np.broadcast_to(np.asarray(hi_N, dtype=float), t.shape)
    span = np.where(hi > lo, hi - lo, 1.0)
    with np.errstate(invalid="ignore"):
        u = np.clip((t - lo) / span, 0.0, 1.0)
    u = np.where(np.isfinite(u), u, 0.0)
    pos = np.array([s[0] for s in TENSION_STOPS])
    rgb = np.stack([np.interp(u, pos, [s[1][k] for s in TENSION_STOPS]) for k in range(3)], axis=-1)
    out = np.concatenate([rgb, np.ones(t.shape + (1,))], axis=-1)
    with np.errstate(invalid="ignore"):
        under = ~(t >= lo)          # NaN counts as under
        over = t > hi
    out[under] = UNDER_RGBA
    out[over] = OVER_RGBA
    return out


def tension_legend(lo_N: float, hi_N: float, n: int = 5) -> list[tuple[float, tuple[float, ...]]]:
    """n evenly spaced (tension N, rgba) pairs from lo_N to hi_N: the scale as a legend shows it."""
    values = np.linspace(float(lo_N), float(hi_N), n)
    return [(float(v), tuple(float(c) for c in rgba)) for v, rgba in zip(values, tension_rgba(values, lo_N, hi_N))]


def srgb_to_lab(rgb) -> np.ndarray:
    """CIELAB (D65) of sRGB colours (..., 3) in 0..1: for checking that the palette's colours are distinct."""
    c = np.asarray(rgb, dtype=float)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124564, 0.3575761, 0.1804375], [0.2126729, 0.7151522, 0.0721750],
                  [0.0193339, 0.1191920, 0.9503041]])
    xyz = lin @ m.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)
