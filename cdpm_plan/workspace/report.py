"""The HTML page of a workspace folder (`cdpm report OUT` when OUT holds workspace.json)."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import InputError


def _fmt(v, unit: str = "", digits: int = 4) -> str:
    return "–" if v is None else f"{v:.{digits}g}{unit}"


def build_workspace_report(outdir: str | Path, output: str | Path | None = None) -> Path:
    """Write OUTDIR/report.html for a workspace folder (the slice figures embedded); returns its path."""
    from ..report import html as H

    outdir = Path(outdir)
    try:
        s = json.loads((outdir / "workspace.json").read_text())
    except (OSError, ValueError) as err:
        raise InputError(f"{outdir / 'workspace.json'}: not readable ({err})") from None
    g, c = s["grid"], s["counts"]
    rows = [("robot", f"{s['robot']} ({s['robot_file']})"),
            ("grid", f"{g['points']:,} points, step {g['step_m']:.4g} m, {' × '.join(map(str, g['shape']))}, "
                     f"from {', '.join(f'{v:.3g}' for v in g['origin_m'])} to "
                     f"{', '.join(f'{v:.3g}' for v in g['max_m'])} m"),
            ("orientations (rad)", "; ".join(", ".join(f"{a:g}" for a in o) for o in s["options"]["orientations"])),
            ("cable model", s["options"]["model"]),
            ("feasible", f"{c['feasible']:,} points"),
            ("feasible and stable", f"{c['feasible_stable']:,} points, volume {s['feasible_volume_m3']:.4g} m³"),
            ("no taut balance found", f"{c['unresolved']:,} points (margin reported as its floor)"),
            ("largest tension margin", f"{_fmt(s['margin_N_max']['value'], ' N')} at "
                                       f"{s['margin_N_max']['at_m']} m"),
            ("lowest natural frequency", f"{_fmt(s['f1_hz_min']['value'], ' Hz')} at {s['f1_hz_min']['at_m']} m"),
            ("computed in", f"{s['wall_s']:.1f} s")]
    body = H.key_values(rows)
    body += H.note("Frequencies are those of the platform on the cables' quasi-static stiffness: the cables' own "
                   "mass and vibration are not modelled.")
    figs = ""
    for name, caption in zip(s["figures"], (f"Horizontal slice z = {s['slices']['z_m']:.3g} m",
                                            f"Vertical slice y = {s['slices']['y_m']:.3g} m")):
        try:
            png = (outdir / name).read_bytes()
        except OSError:
            continue
        figs += H.figure(png, f"{caption}: tension margin (left) and feasibility (right); dashed: the frame, "
                              f"triangles: the anchors.", Path(name).stem)
    sections = [("summary", "Workspace", body), ("slices", "Slices", figs)]
    text = H.page(f"cdpm workspace: {s['robot']}", f"model {s['options']['model']}", sections)
    target = Path(output) if output is not None else outdir / "report.html"
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise InputError(f"{target}: cannot write the report ({err.strerror})") from err
    return target
