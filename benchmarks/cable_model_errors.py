"""Error of the approximate cable models against the exact elastic catenary over the paper's ranges.

    python benchmarks/cable_model_errors.py     (prints the markdown tables of docs/cable-models.md)

Grid: chord D 0.5-15 m (30 values), elevation beta -80..80 deg (33 values), Tx 10-3000 N (40 log-spaced values);
the paper's two cable sets. Each model gives L(Tx) at the same end position and Tx; the error is
L_model - L_exact (mm) and Tz_model - Tz_exact (N).
"""
from __future__ import annotations

import numpy as np

from cdpm_plan.cable import _affine, catenary, paper, parabolic, straight

G = 9.81
CABLES = {"experiment (rho 0.09 kg/m, E 3.5 GPa, A 4 mm^2)": (0.09, 3.5e9, 4e-6),
          "simulation (rho 0.067 kg/m, E 2 GPa, A 2 mm^2)": (0.067, 2e9, 2e-6)}
PAPER_FORM_24 = _affine.Form(1.0 / 24.0, 1.0, False)  # the paper's form with only k_p changed to g^2/24


def grid():
    chord = np.linspace(0.5, 15.0, 30)
    beta = np.radians(np.linspace(-80.0, 80.0, 33))
    tx = np.geomspace(10.0, 3000.0, 40)
    c, b, t = np.meshgrid(chord, beta, tx, indexing="ij")
    return c * np.cos(b), -c * np.sin(b), t


def model_states(span, dz, tx, w, ea):
    return {
        "paper (k_p = 4.385)": paper.tz_and_length(tx, span, dz, w, ea),
        "paper form, k_p = g^2/24": _affine.tz_and_length(tx, span, dz, w, ea, PAPER_FORM_24, "paper24"),
        "parabolic": parabolic.tz_and_length(tx, span, dz, w, ea),
        "straight": straight.tz_and_length(tx, span, dz, w, ea),
    }


def error_table() -> str:
    span, dz, tx = grid()
    lines = ["| cable set | model | max abs dL, all Tx | Tx >= 100 N | Tx >= 1000 N | median abs dL | "
             "max abs dTz |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for cable_name, (rho, e, a) in CABLES.items():
        w, ea = rho * G, e * a
        exact = catenary.tz_and_length(tx, span, dz, w, ea)
        for name, st in model_states(span, dz, tx, w, ea).items():
            dl = np.abs(st.length_m - exact.length_m) * 1e3
            dtz = np.abs(st.tz_N - exact.tz_N)
            lines.append(f"| {cable_name} | {name} | {dl.max():.3g} mm | {dl[tx >= 100].max():.3g} mm | "
                         f"{dl[tx >= 1000].max():.3g} mm | {np.median(dl):.3g} mm | {dtz.max():.3g} N |")
    return "\n".join(lines)


def k_eff_table() -> str:
    """Effective k_p = g^2 (L - l) H^2 / (w^2 l^3) of the exact inextensible level catenary vs its sag ratio."""
    lines = ["| sag / span | effective k_p | vs g^2/24 |", "|---:|---:|---:|"]
    w, l = 1.0, 1.0
    k24 = G * G / 24
    for lam in (0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2):
        h = w * l / (2 * lam)
        length = 2 * h / w * np.sinh(lam)
        sag = h / w * (np.cosh(lam) - 1)
        k = G * G * (length - l) * h * h / (w * w * l**3)
        lines.append(f"| {sag / l:.3f} | {k:.3f} | {k / k24 - 1:+.1%} |")
    # where the fitted constant is reached
    lam = np.linspace(0.01, 2.0, 20000)
    h = 1.0 / (2 * lam)
    k = G * G * (2 * h * np.sinh(lam) - 1.0) * h * h
    i = int(np.argmin(np.abs(k - 4.385)))
    sag = h[i] * (np.cosh(lam[i]) - 1)
    lines.append(f"\nk_p = 4.385 is reached at sag/span = {sag:.3f}; 4.385 / (g^2/24) - 1 = {4.385 / k24 - 1:.2%}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(error_table())
    print()
    print(k_eff_table())
