"""CALIBRATED.yaml: the input robot file, text and comments kept, with the fitted values put in place.

The file is edited where YAML itself says the values are (the composed nodes' marks), so every comment, key order
and style survives: an anchor's list is replaced; a length offset, density or Young's modulus is replaced where the
cable (or the `cable:` defaults it inherits) defines it, or added to the cable's mapping after its anchor. Fitted
EA is written as Young's modulus = EA / area (the file's cross-section is kept). A comment block on top records
the measurement file's sha256, the fitted and held parameters, the residual statistics and the date. The result is
validated like any robot file before it is written (atomically).
"""
from __future__ import annotations

import datetime as _dt
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ..description import load_robot
from ..description.robot import Robot
from ..errors import InputError
from .fit import Calibration
from .identify import describe_combination


def _num(v: float) -> str:
    return f"{float(v):.12g}"


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


class _Edits:
    """Text replacements and insertions at character offsets, applied back to front."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.ops: list[tuple[int, int, str]] = []

    def replace(self, node: yaml.Node, new: str) -> None:
        self.ops.append((node.start_mark.index, node.end_mark.index, new))

    def insert(self, at: int, new: str) -> None:
        self.ops.append((at, at, new))

    def apply(self) -> str:
        out = self.text
        for start, end, new in sorted(self.ops, key=lambda o: (o[0], o[1]), reverse=True):
            out = out[:start] + new + out[end:]
        return out


def _get(mapping: yaml.MappingNode, key: str) -> tuple[yaml.Node, yaml.Node] | None:
    for k, v in mapping.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key:
            return k, v
    return None


def _set_key(ed: _Edits, cable: yaml.MappingNode, key: str, value: str) -> None:
    """Replace cable[key] or add `key: value` after the cable's anchor."""
    found = _get(cable, key)
    if found is not None:
        ed.replace(found[1], value)
        return
    anchor_key, anchor_val = _get(cable, "anchor")
    if cable.flow_style:
        ed.insert(anchor_val.end_mark.index, f", {key}: {value}")
    else:
        ed.insert(anchor_val.end_mark.index, "\n" + " " * anchor_key.start_mark.column + f"{key}: {value}")


def _set_material(ed: _Edits, root: yaml.MappingNode, cables: list[yaml.MappingNode], key: str,
                  new: np.ndarray, old: np.ndarray) -> None:
    """Write per-cable values of a material key: in the cables that define it, and in `cable:` when every cable
    inheriting it gets one value (else in each of those cables)."""
    changed = ~np.isclose(new, old, rtol=1e-14, atol=0.0)
    if not changed.any():
        return
    inherit = []
    for i, node in enumerate(cables):
        if _get(node, key) is not None:
            if changed[i]:
                _set_key(ed, node, key, _num(new[i]))
        else:
            inherit.append(i)
    if not inherit:
        return
    defaults = _get(root, "cable")
    entry = None if defaults is None else _get(defaults[1], key)
    vals = new[inherit]
    if entry is not None and np.allclose(vals, vals[0], rtol=1e-13, atol=0.0):
        if changed[inherit].any():
            ed.replace(entry[1], _num(vals[0]))
        return
    for i in inherit:
        if changed[i]:
            _set_key(ed, cables[i], key, _num(new[i]))


def calibrated_text(robot_path: str | Path, robot: Robot, cal: Calibration, data_sha256: str, data_name: str,
                    when: _dt.datetime | None = None) -> str:
    """The calibrated robot file's text (see the module docstring)."""
    text = Path(robot_path).read_text(encoding="utf-8")
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    cables_node = _get(root, "cables")[1]
    cables = list(cables_node.value)
    ed = _Edits(text)
    v, nom = cal.values, cal.params.nominal
    groups = cal.params.groups
    free_groups = {p.group for p, f in zip(cal.params.params, cal.free) if f}
    for i, node in enumerate(cables):
        if "anchors" in free_groups and not np.array_equal(v.anchor_m[i], nom.anchor_m[i]):
            ed.replace(_get(node, "anchor")[1], _vec(v.anchor_m[i]))
        if "offsets" in free_groups and v.offset_m[i] != nom.offset_m[i]:
            _set_key(ed, node, "length_offset", _num(v.offset_m[i]))
    if "density" in free_groups:
        _set_material(ed, root, cables, "linear_density", v.rho_kgpm, nom.rho_kgpm)
    if "modulus" in free_groups:
        area = np.array([c.area_m2 for c in robot.cables])
        _set_material(ed, root, cables, "youngs_modulus", v.ea_N / area, nom.ea_N / area)
    body = ed.apply()
    return _header(cal, data_sha256, data_name, groups, when) + body


def _header(cal: Calibration, sha: str, data_name: str, groups: tuple[str, ...], when) -> str:
    when = when or _dt.datetime.now(_dt.timezone.utc)
    fitted = [n for n, f in zip(cal.params.names, cal.free) if f]
    lines = [f"cdpm calibrate, {when.strftime('%Y-%m-%dT%H:%M:%SZ')}",
             f"data: {data_name} sha256 {sha}",
             f"fit: {','.join(groups)}{' per cable' if cal.params.per_cable else ''}; {len(fitted)} of "
             f"{len(cal.params)} parameters identified and fitted, {cal.fit_rows.size} poses "
             f"({cal.holdout_rows.size} held out), {cal.n_residuals} residuals, chi2/dof {cal.chi2_reduced:.3g}",
             f"sigmas: position {cal.sigmas.pos_m * 1e3:g} mm, orientation {cal.sigmas.rot_rad:g} rad, "
             f"load cells {cal.sigmas.force_N:g} N"]
    for name, err in (("fit poses", (cal.before, cal.after)), ("held-out poses", (cal.holdout_before,
                                                                                  cal.holdout_after))):
        if err[0] is None:
            continue
        b, a = err[0].stats(), err[1].stats()
        line = (f"{name}: position error max {b['position_mm']['max']:.4g} -> {a['position_mm']['max']:.4g} mm, "
                f"rms {b['position_mm']['rms']:.4g} -> {a['position_mm']['rms']:.4g} mm")
        if a["tension_N"] is not None:
            line += f"; load cells rms {b['tension_N']['rms']:.4g} -> {a['tension_N']['rms']:.4g} N"
        if a["angle_mrad"] is not None:
            line += f"; orientation max {b['angle_mrad']['max']:.4g} -> {a['angle_mrad']['max']:.4g} mrad"
        lines.append(line)
    if cal.ident.held:
        lines.append("held at nominal (not identified): " + ", ".join(n for n, _ in cal.ident.held))
    for sv, comp in cal.ident.combinations[:3]:
        lines.append(f"weak combination (singular value {sv:.3g}): {describe_combination(comp)}")
    lines.append("fitted (value +- standard error):")
    for p, val, se, f in zip(cal.params.params, cal.value, cal.se, cal.free):
        if f:
            lines.append(f"  {p.name} = {val:.9g} +- {se:.2g} {p.unit}")
    return "".join(f"# {ln}\n" for ln in lines) + "#\n"


def write_calibrated(target: str | Path, robot_path: str | Path, robot: Robot, cal: Calibration,
                     data_sha256: str, data_name: str) -> Robot:
    """Write CALIBRATED.yaml atomically after validating it; returns the calibrated Robot loaded from it."""
    target = Path(target)
    text = calibrated_text(robot_path, robot, cal, data_sha256, data_name)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".yaml", dir=str(target.parent))
    except OSError as err:
        raise InputError(f"{target}: cannot write ({err.strerror})", file=str(target)) from err
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        _check_values(load_robot(tmp), cal, target)
        os.replace(tmp, target)
    except OSError as err:
        raise InputError(f"{target}: cannot write ({err.strerror})", file=str(target)) from err
    finally:
        Path(tmp).unlink(missing_ok=True)
    return load_robot(target)


def _check_values(out: Robot, cal: Calibration, target: Path) -> None:
    """The written file must load to the fitted values (to the 12 digits written)."""
    v = cal.values
    got = np.concatenate([out.anchor_world_m.ravel(), out.length_offset_m,
                          [c.linear_density_kgpm for c in out.cables], out.stiffness_N])
    want = np.concatenate([v.anchor_m.ravel(), v.offset_m, v.rho_kgpm, v.ea_N])
    if not np.allclose(got, want, rtol=1e-10, atol=1e-12):
        k = int(np.argmax(np.abs(got - want)))
        raise InputError(f"{target}: the calibrated file does not reproduce the fitted values (entry {k}: "
                         f"{got[k]:.12g} vs {want[k]:.12g})", file=str(target))
