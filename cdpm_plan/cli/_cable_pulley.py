"""`cdpm cable` with a swivel pulley at the anchor (docs/cable-models.md, "Swivel pulley"): the anchor at the
origin, the attachment at (span, dz), L counted from the anchor."""
from __future__ import annotations

import numpy as np

from ..cable import get_model, pulley
from ..cable._common import OK


def solve_pulley_cases(model_name: str, span_m, dz_m, w_Npm, ea_N, length_m, tx_N, gravity_mps2: float, radius_m,
                       sign) -> dict[str, np.ndarray]:
    """Like ``cable.solve_cases`` for cables over pulleys (radius 0: a fixed anchor); adds wrap_rad, ex_m, ez_m."""
    model = get_model(model_name).with_gravity(gravity_mps2)
    span, dz, w, ea, length, tx, r, sg = (np.asarray(v, dtype=float) for v in
                                          (span_m, dz_m, w_Npm, ea_N, length_m, tx_N, radius_m, sign))
    by_length = np.isfinite(length)
    tx_all = tx.copy()
    status = np.zeros(span.size, dtype=np.int8)
    if by_length.any():
        i = np.flatnonzero(by_length)
        t, _, st = pulley.tx_from_length(model, length[i], span[i], dz[i], w[i], ea[i], r[i], sg[i])
        tx_all[i], status[i] = t, st
    ok = status == OK
    ps, st = pulley.tz_and_length_status(model, np.where(ok, tx_all, 1.0), span, dz, w, ea, r, sg)
    status[ok] = st[ok]
    ok = status == OK
    nan = np.full(span.size, np.nan)
    sag = nan.copy()
    if ok.any():
        sag[ok] = model.sag_m(tx_all[ok], ps.state.tz_N[ok], ps.hanging_m[ok], span[ok] - ps.exit_h_m[ok],
                              dz[ok] - ps.exit_z_m[ok], w[ok], ea[ok])

    def good(v):
        return np.where(ok, v, nan)

    out_l = np.where(by_length, length, good(ps.state.length_m))
    out_tx = np.where(by_length, good(tx_all), tx)
    tz = good(ps.state.tz_N)
    return {"L_m": out_l, "Tx_N": out_tx, "Tz_N": tz, "Tplat_N": np.hypot(out_tx, tz),
            "Tanchor_N": good(np.hypot(tx_all, ps.tz_exit_N)), "sag_m": sag, "status": status,
            "wrap_rad": good(ps.wrap_rad), "ex_m": good(ps.exit_h_m), "ez_m": good(ps.exit_z_m)}
