"""Load robot and trajectory YAML files into validated, immutable descriptions.

Safe loading only. Every problem becomes one line ``FILE: KEY.PATH ...`` and all problems of a file are
collected before raising, so that a user fixes a file in one pass.
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import stat
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from ..conventions import STANDARD_GRAVITY
from ..errors import InputError, Problem, RobotFileError, TrajectoryFileError, ValidationError
from ..registry import GENERATORS
from .robot import Cable, Platform, Plc, Pulley, Robot, Winch
from .trajectory import Limits, TrajectorySpec, Waypoint

_MISSING = object()


# libyaml's parser when it is there: about 10 times faster, and it bounds nesting (1000 levels) by itself.
_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

# Stated limits of an input file (docs/robots.md): bigger files are refused before they are parsed.
MAX_FILE_BYTES = 8 * 2**20      # parsing YAML costs about 1 s per MB on a loaded machine
MAX_PROBLEMS = 50            # problems listed per file; the rest are counted
MAX_CABLES = 64              # cables of one robot
MAX_WAYPOINTS = 100_000      # waypoints of one trajectory
MAX_COORDINATE_M = 1e4       # |coordinate| of an anchor, attachment, frame corner or pose position (m)
MAX_MAGNITUDE = 1e15         # |value| of any other number
MIN_RATE_HZ = 1e-3           # sample rate of a trajectory (a plan's times are int64 nanoseconds in plan.mcap)
INT32_MAX = 2**31 - 1        # the PLCs' DINT encoder counts
# Names that become file names (cable_<name>.csv, outputs/<trajectory name>/): a letter or digit, then letters,
# digits, '_', '-' or '.', at most 64 characters.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


class _UniqueKeyLoader(_BaseLoader):  # type: ignore[misc, valid-type]
    """Safe loader that refuses a key given twice in one mapping (PyYAML keeps the last silently) and keys that
    are not scalars (``? [1, 2]``); merge keys (``<<: *base``) work, their keys may be overridden."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        if not isinstance(key_node, yaml.ScalarNode):
            raise yaml.constructor.ConstructorError(
                None, None, "a mapping key must be a plain value, not a list or a mapping", key_node.start_mark)
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    loader.flatten_mapping(node)         # merge keys: own keys after the merged ones, so own keys win
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.2 floats such as 2.0e9 or 1e-6 (YAML 1.1, PyYAML's default, reads them as strings).
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def check_regular_file(path: str | Path, limit: int, what: str = "input file") -> int:
    """The size of ``path`` if it is a regular file of at most ``limit`` bytes; else a ValidationError naming the
    file (a FIFO, a device or a folder would hang or exhaust a run). Costs one stat, reads nothing."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as err:
        raise ValidationError([Problem(f"{p}: cannot read: {err.strerror or err}", {"file": str(p)})]) from err
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, socket or device)"
        raise ValidationError([Problem(f"{p}: cannot read: {kind}", {"file": str(p)})])
    if st.st_size > limit:
        raise ValidationError([Problem(f"{p}: {what} of {st.st_size} bytes, more than the {limit} bytes cdpm "
                                       f"reads", {"file": str(p)})])
    return st.st_size


def read_bytes_checked(path: str | Path, what: str = "input file", limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (check_regular_file), else a ValidationError."""
    p = Path(path)
    check_regular_file(p, limit, what)
    try:
        with open(p, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as err:
        raise ValidationError([Problem(f"{p}: cannot read: {err.strerror or err}", {"file": str(p)})]) from err
    if len(raw) > limit:
        raise ValidationError([Problem(f"{p}: {what} of more than {limit} bytes", {"file": str(p)})])
    return raw


def _mark_of(text: str, position: int) -> tuple[int, int]:
    line = text.count("\n", 0, position)
    return line + 1, position - (text.rfind("\n", 0, position) + 1) + 1


def read_yaml(path: str | Path) -> tuple[Any, str]:
    """Parse a YAML file safely; returns (document, sha256 of the bytes). Raises InputError with line:column."""
    raw = read_bytes_checked(path, "YAML file")
    return parse_yaml(raw, str(path)), hashlib.sha256(raw).hexdigest()


def parse_yaml(raw: bytes, source: str) -> Any:
    """Parse YAML bytes safely (unique keys, scalar keys, merges); a problem is a ValidationError of one line
    naming ``source`` and the line and column."""
    p = source
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValidationError([Problem(f"{p}: not UTF-8 text (byte {err.start})", {"file": p})]) from err
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown place"
        what = (err.problem or err.context or "syntax error").replace("\n", " ")
        loc = {"line": mark.line + 1, "column": mark.column + 1} if mark else {}
        raise ValidationError([Problem(f"{p}: YAML error at {where}: {what}", {"file": p, **loc})]) from err
    except yaml.reader.ReaderError as err:
        line, col = _mark_of(text, err.position)
        what = f"character #x{err.character:04x} is not allowed" if isinstance(err.character, int) \
            else (err.reason or "unreadable character")
        raise ValidationError([Problem(f"{p}: YAML error at line {line}, column {col}: {what}",
                                       {"file": p, "line": line, "column": col})]) from err
    except yaml.YAMLError as err:
        first = str(err).splitlines()[0] if str(err) else "unreadable"
        raise ValidationError([Problem(f"{p}: YAML error: {first}", {"file": p})]) from err
    except RecursionError as err:
        raise ValidationError([Problem(f"{p}: YAML error: nested too deeply", {"file": p})]) from err
    except ValueError as err:      # e.g. an integer beyond Python's 4300-digit conversion limit
        raise ValidationError([Problem(f"{p}: YAML error: {str(err).splitlines()[0]}", {"file": p})]) from err


class _Checker:
    """Collects one-line problems for one file; each helper returns the value or _MISSING."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.details: list[Problem] = []

    @property
    def problems(self) -> list[str]:
        return [p.message for p in self.details]

    def bad(self, key: str, what: str) -> object:
        where = {"file": self.path, "key": key} if key else {"file": self.path}
        self.details.append(Problem(f"{self.path}: {key} {what}" if key else f"{self.path}: {what}", where))
        return _MISSING

    def mapping(self, node: Any, key: str, allowed: set[str], required: set[str] = frozenset()) -> dict | object:
        if not isinstance(node, dict):
            return self.bad(key or "document", f"must be a mapping, got {_kind(node)}")
        for k in node:
            if k not in allowed:
                hint = _close_match(str(k), allowed)
                self.bad(_join(key, str(k)), "is not a known key" + (f" (did you mean '{hint}'?)" if hint else ""))
        for k in sorted(required):
            if k not in node:
                self.bad(_join(key, k), "is missing")
        return node

    def number(self, node: dict, key: str, name: str, *, positive: bool = False, nonneg: bool = False,
               default: object = _MISSING, unit: str = "") -> float | object:
        if name not in node:
            return default
        v = node[name]
        k = _join(key, name)
        v = self._finite(k, v)
        if v is _MISSING:
            return v
        if positive and v <= 0:
            return self.bad(k, f"= {_fmt(v)}{unit} must be positive")
        if nonneg and v < 0:
            return self.bad(k, f"= {_fmt(v)}{unit} must not be negative")
        return v

    def _finite(self, k: str, v: Any, limit: float = MAX_MAGNITUDE) -> float | object:
        """v as a finite float of magnitude at most ``limit``, or a problem."""
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return self.bad(k, f"must be a number, got {_kind(v)}")
        try:
            x = float(v)
        except OverflowError:
            return self.bad(k, f"is an integer of {len(str(abs(v)))} digits, too large for a number")
        if not math.isfinite(x):
            return self.bad(k, f"= {x} is not finite")
        if abs(x) > limit:
            return self.bad(k, f"= {_fmt(x)} is beyond the limit of {_fmt(limit)} in magnitude")
        return x

    def name(self, node: dict, key: str, name: str) -> str | object:
        """A name that may become part of a file name (NAME_PATTERN)."""
        v = self.string(node, key, name)
        if v is not _MISSING and not NAME_PATTERN.fullmatch(v):
            shown = v if len(v) <= 40 else v[:40] + "..."
            return self.bad(_join(key, name), f"= {shown!r} is not a valid name: use 1 to 64 letters, digits, '_', "
                                              f"'-' or '.', starting with a letter or digit (it names files)")
        return v

    def integer(self, node: dict, key: str, name: str, *, low: int | None = None, high: int | None = None,
                default: object = _MISSING) -> int | object:
        if name not in node:
            return default
        v = node[name]
        k = _join(key, name)
        if isinstance(v, bool) or not isinstance(v, int):
            return self.bad(k, f"must be an integer, got {_kind(v)}")
        shown = v if abs(v) < 10**20 else f"(an integer of {len(str(abs(v)))} digits)"
        if low is not None and v < low:
            return self.bad(k, f"= {shown} must be at least {low}")
        if high is not None and v > high:
            return self.bad(k, f"= {shown} must be at most {high}")
        return v

    def string(self, node: dict, key: str, name: str, *, default: object = _MISSING,
               choices: tuple[str, ...] | None = None) -> str | object:
        if name not in node:
            return default
        v = node[name]
        k = _join(key, name)
        if not isinstance(v, str) or not v.strip():
            return self.bad(k, f"must be a non-empty string, got {_kind(v)}")
        if choices is not None and v not in choices:
            return self.bad(k, f"= '{v}' is not one of {', '.join(choices)}")
        return v

    def _typed(self, node: dict, key: str, name: str, types: type, what: str, default: object) -> object:
        if name not in node:
            return default
        v = node[name]
        if not isinstance(v, types):
            return self.bad(_join(key, name), f"must be {what}, got {_kind(v)}")
        return v

    def boolean(self, node: dict, key: str, name: str, *, default: object = _MISSING) -> bool | object:
        return self._typed(node, key, name, bool, "true or false", default)

    def vector(self, node: dict, key: str, name: str, n: int, *, positive: bool = False, nonneg: bool = False,
               default: object = _MISSING, limit: float = MAX_MAGNITUDE) -> tuple[float, ...] | object:
        if name not in node:
            return default
        v = node[name]
        k = _join(key, name)
        if not isinstance(v, list):
            return self.bad(k, f"must be a list of {n} numbers, got {_kind(v)}")
        if len(v) != n:
            return self.bad(k, f"must have {n} numbers, got {len(v)}")
        out = []
        ok = True
        for i, x in enumerate(v):
            x = self._finite(f"{k}[{i}]", x, limit)
            if x is _MISSING:
                ok = False
            elif positive and x <= 0:
                self.bad(f"{k}[{i}]", f"= {_fmt(float(x))} must be positive")
                ok = False
            elif nonneg and x < 0:
                self.bad(f"{k}[{i}]", f"= {_fmt(float(x))} must not be negative")
                ok = False
            else:
                out.append(float(x))
        return tuple(out) if ok else _MISSING

    def items(self, node: dict, key: str, name: str) -> list | object:
        return self._typed(node, key, name, list, "a list", _MISSING)

    def raise_if_any(self, cls: type) -> None:
        if self.details:
            shown = self.details[:MAX_PROBLEMS]
            if len(self.details) > MAX_PROBLEMS:
                shown.append(Problem(f"{self.path}: ... and {len(self.details) - MAX_PROBLEMS} more problems",
                                     {"file": self.path}))
            err = cls("\n".join(p.message for p in shown), **shown[0].where)
            err.details = shown
            raise err


def _join(key: str, name: str) -> str:
    return f"{key}.{name}" if key else name


def _kind(v: Any) -> str:
    if v is None:
        return "nothing"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, str):
        return f"the string '{v}'"
    return f"{type(v).__name__} {v!r}"


def _fmt(v: float) -> str:
    return f"{v:g}"


def _close_match(word: str, allowed: set[str]) -> str | None:
    import difflib

    m = difflib.get_close_matches(word, sorted(allowed), n=1, cutoff=0.6)
    return m[0] if m else None


def _ok(*values: object) -> bool:
    return all(v is not _MISSING for v in values)


# ---------------------------------------------------------------- robot

_CABLE_PROPS = ("linear_density", "youngs_modulus", "area", "tension_min", "tension_max")
_CABLE_OPTIONAL = ("max_strain",)        # may be given in `cable:` or per cable; absent: the default limit
_ROBOT_KEYS = {"name", "description", "gravity", "frame", "platform", "cable", "cables", "plcs"}
_PLATFORM_KEYS = {"type", "mass", "size", "inertia", "com"}
_WINCH_KEYS = {"drum_radius", "counts_per_rev", "gear_ratio", "plc", "axis", "max_speed", "max_acceleration",
               "max_turns"}
_PLC_KEYS = {"name", "transport"}
_LEGACY_S7_KEYS = {"host", "port", "rack", "slot", "db"}    # plcs[i] before `transport:`: an s7 transport


def is_robot_document(doc: Any) -> bool:
    return isinstance(doc, dict) and ("cables" in doc or "platform" in doc or "frame" in doc)


def is_trajectory_document(doc: Any) -> bool:
    return isinstance(doc, dict) and ("waypoints" in doc or "generator" in doc)


def load_robot(path: str | Path) -> Robot:
    """Read and validate a robot YAML file. Raises RobotFileError listing every problem, one per line."""
    doc, digest = read_yaml(path)
    if is_trajectory_document(doc) and not is_robot_document(doc):
        raise RobotFileError(f"{path}: is a trajectory file (it has `waypoints:` or `generator:`), not a robot file",
                             file=str(path))
    return robot_from_document(doc, str(path), digest)


def robot_from_document(doc: Any, path: str = "<robot>", sha256: str = "") -> Robot:
    """Validate a parsed robot document (see load_robot)."""
    c = _Checker(path)
    if c.mapping(doc, "", _ROBOT_KEYS, {"name", "frame", "platform", "cables"}) is _MISSING:
        c.raise_if_any(RobotFileError)
    name = c.string(doc, "", "name")
    if "description" in doc and not isinstance(doc["description"], str):
        c.bad("description", "must be a string")
    gravity = c.number(doc, "", "gravity", positive=True, default=STANDARD_GRAVITY, unit=" m/s^2")

    fmin = fmax = _MISSING
    workspace = True
    frame = doc.get("frame", _MISSING)
    if frame is not _MISSING and c.mapping(frame, "frame", {"min", "max", "workspace"}, {"min", "max"}) is not _MISSING:
        workspace = c.boolean(frame, "frame", "workspace", default=True)
        fmin = c.vector(frame, "frame", "min", 3, limit=MAX_COORDINATE_M)
        fmax = c.vector(frame, "frame", "max", 3, limit=MAX_COORDINATE_M)
        if _ok(fmin, fmax):
            for i, ax in enumerate("xyz"):
                if fmin[i] >= fmax[i]:
                    c.bad("frame", f"is inverted or flat along {ax}: min {_fmt(fmin[i])} m >= max {_fmt(fmax[i])} m")

    platform = _platform(c, doc.get("platform", _MISSING))
    defaults = _cable_defaults(c, doc.get("cable", {}))
    plcs = _plcs(c, doc)
    cables = _cables(c, doc, defaults, plcs)

    if cables is not _MISSING and _ok(fmin, fmax):
        _check_counts_range(c, cables, float(np.linalg.norm(np.subtract(fmax, fmin))))
    if platform is not _MISSING and cables is not _MISSING:
        need = 6 if platform.type == "rigid" else 3
        if len(cables) < need:
            c.bad("cables", f"has {len(cables)} cables; a {platform.type} platform ({platform.dof} DOF) needs at least {need}")
    c.raise_if_any(RobotFileError)
    return Robot(name=name, gravity_mps2=gravity, frame_min_m=fmin, frame_max_m=fmax, platform=platform,
                 cables=tuple(cables), plcs=tuple(plcs), source=path, sha256=sha256, frame_is_workspace=workspace)


def _check_counts_range(c: _Checker, cables: list[Cable], diagonal_m: float) -> None:
    """Encoder counts of a cable up to twice the frame's diagonal long must fit the PLCs' 32-bit DINT."""
    for i, cable in enumerate(cables):
        if cable.winch is None:
            continue
        with np.errstate(over="ignore"):
            top = cable.winch.counts_per_metre() * 2.0 * diagonal_m
        if not top <= INT32_MAX:
            c.bad(f"cables[{i}].winch", f"gives {top:.3g} counts for a cable twice the frame's diagonal "
                                        f"({2 * diagonal_m:g} m) long, more than the {INT32_MAX} of a 32-bit "
                                        f"encoder count: check drum_radius, counts_per_rev and gear_ratio")


def _platform(c: _Checker, node: Any) -> Platform | object:
    if node is _MISSING:
        return _MISSING
    if c.mapping(node, "platform", _PLATFORM_KEYS, {"mass"}) is _MISSING:
        return _MISSING
    ptype = c.string(node, "platform", "type", default="rigid", choices=("rigid", "point"))
    mass = c.number(node, "platform", "mass", positive=True, unit=" kg")
    size = c.vector(node, "platform", "size", 3, nonneg=True, default=(0.0, 0.0, 0.0), limit=MAX_COORDINATE_M)
    com = c.vector(node, "platform", "com", 3, default=(0.0, 0.0, 0.0), limit=MAX_COORDINATE_M)
    inertia = _MISSING
    if "inertia" in node:
        inertia = _inertia(c, node["inertia"])
    elif _ok(mass, size):
        sx, sy, sz = size
        inertia = ((mass * (sy * sy + sz * sz) / 12.0, 0.0, 0.0),
                   (0.0, mass * (sx * sx + sz * sz) / 12.0, 0.0),
                   (0.0, 0.0, mass * (sx * sx + sy * sy) / 12.0))
    if ptype == "rigid" and _ok(size) and "inertia" not in node and min(size) <= 0:
        c.bad("platform.size", "must be positive on every axis for a rigid platform without an inertia")
    if not _ok(ptype, mass, size, com, inertia):
        return _MISSING
    return Platform(type=ptype, mass_kg=mass, size_m=size, inertia_kgm2=inertia, com_m=com)


def _inertia(c: _Checker, v: Any) -> tuple | object:
    key = "platform.inertia"
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) and len(r) == 3 for r in v)):
        return c.bad(key, "must be a 3 x 3 list of numbers")
    rows = []
    for i, r in enumerate(v):
        row = c.vector({"r": r}, key, "r", 3)
        if row is _MISSING:
            return _MISSING
        rows.append(row)
    m = np.array(rows)
    if not np.allclose(m, m.T, rtol=1e-9, atol=1e-12):
        return c.bad(key, "must be symmetric")
    if np.linalg.eigvalsh(m).min() <= 0:
        return c.bad(key, "must be positive definite")
    return tuple(tuple(r) for r in rows)


def _cable_props(c: _Checker, node: dict, key: str, base: dict) -> dict:
    out = dict(base)
    for prop, kw, unit in (("linear_density", {"nonneg": True}, " kg/m"),
                           ("youngs_modulus", {"positive": True}, " Pa"),
                           ("area", {"positive": True}, " m^2"),
                           ("tension_min", {"nonneg": True}, " N"),
                           ("tension_max", {"positive": True}, " N"),
                           ("max_strain", {"positive": True}, "")):
        if prop in node:
            out[prop] = c.number(node, key, prop, unit=unit, **kw)
    return out


def _cable_defaults(c: _Checker, node: Any) -> dict:
    if c.mapping(node, "cable", {*_CABLE_PROPS, *_CABLE_OPTIONAL}) is _MISSING:
        return {}
    return _cable_props(c, node, "cable", {})


def _plcs(c: _Checker, doc: dict) -> list[Plc]:
    items = c.items(doc, "", "plcs")
    if items is _MISSING:
        return []
    if len(items) > MAX_CABLES:
        c.bad("plcs", f"has {len(items)} PLCs, more than the {MAX_CABLES} a robot may have")
        return []
    out: list[Plc] = []
    names: set[str] = set()
    endpoints: set[tuple] = set()
    for i, node in enumerate(items):
        key = f"plcs[{i}]"
        if c.mapping(node, key, _PLC_KEYS | _LEGACY_S7_KEYS, {"name"}) is _MISSING:
            continue
        name = c.name(node, key, "name")
        if name is not _MISSING:
            if name in names:
                c.bad(f"{key}.name", f"= '{name}' is used twice")
            names.add(name)
        parsed = _transport(c, node, key)
        settings = None                   # a bad transport is reported once; its winches still find the PLC
        if parsed is not _MISSING:
            transport, settings = parsed
            endpoint = (settings.kind, transport.endpoint(settings))
            if endpoint in endpoints:
                c.bad(key, f"uses {transport.describe(settings)} like another PLC")
            endpoints.add(endpoint)
        if name is not _MISSING:
            out.append(Plc(name=name, transport=settings))
    return out


def _transport(c: _Checker, node: dict, key: str) -> tuple[Any, Any] | object:
    """(transport, settings) of one ``plcs:`` entry, validated by the transport itself.

    ``transport: {kind: s7, host: ..., ...}``, or the older form with the S7 keys (host, port, rack, slot, db)
    directly in the entry, read as an s7 transport.
    """
    from ..registry import TRANSPORTS

    legacy = sorted(k for k in node if k in _LEGACY_S7_KEYS)
    if "transport" in node:
        if legacy:
            return c.bad(f"{key}.{legacy[0]}", "belongs in `transport:` (give either `transport:` or the s7 keys "
                                               "host/port/rack/slot/db, not both)")
        spec, tkey = node["transport"], f"{key}.transport"
        if not isinstance(spec, dict):
            return c.bad(tkey, f"must be a mapping, got {_kind(spec)}")
        kind = spec.get("kind")
        if not isinstance(kind, str) or kind not in TRANSPORTS:
            return c.bad(f"{tkey}.kind", ("is missing" if kind is None else f"= {kind!r} is not a known transport")
                         + f" (one of {', '.join(TRANSPORTS.names())})")
    elif legacy:
        spec, tkey, kind = {"kind": "s7", **{k: node[k] for k in legacy}}, key, "s7"
    else:
        return c.bad(f"{key}.transport", "is missing")
    transport = TRANSPORTS.get(kind)
    settings, problems = transport.parse(spec, tkey)
    for k, what in problems:
        c.bad(k, what)
    return _MISSING if settings is None else (transport, settings)


def _cables(c: _Checker, doc: dict, defaults: dict, plcs: list[Plc]) -> list[Cable] | object:
    items = c.items(doc, "", "cables")
    if items is _MISSING:
        return _MISSING
    if len(items) > MAX_CABLES:
        return c.bad("cables", f"has {len(items)} cables, more than the {MAX_CABLES} a robot may have")
    plc_names = {p.name for p in plcs}
    out: list[Cable] = []
    names: set[str] = set()
    axes: set[tuple[str, int]] = set()
    ok_all = True
    for i, node in enumerate(items):
        key = f"cables[{i}]"
        if c.mapping(node, key, {"name", "anchor", "attachment", "winch", "pulley", "length_offset",
                                 *_CABLE_PROPS, *_CABLE_OPTIONAL}, {"name", "anchor", "attachment"}) is _MISSING:
            ok_all = False
            continue
        name = c.name(node, key, "name")
        if name is not _MISSING:
            if name in names:
                c.bad(f"{key}.name", f"= '{name}' is used twice")
            names.add(name)
        anchor = c.vector(node, key, "anchor", 3, limit=MAX_COORDINATE_M)
        attach = c.vector(node, key, "attachment", 3, limit=MAX_COORDINATE_M)
        offset = c.number(node, key, "length_offset", default=0.0, unit=" m")
        props = _cable_props(c, node, key, defaults)
        for prop in _CABLE_PROPS:
            if prop not in props:
                c.bad(_join(key, prop), "is missing (and no default in `cable:`)")
        tmin, tmax = props.get("tension_min", _MISSING), props.get("tension_max", _MISSING)
        if _ok(tmin, tmax) and tmin >= tmax:
            c.bad(f"{key}.tension_min", f"= {_fmt(tmin)} N is not below tension_max = {_fmt(tmax)} N")
        winch = None
        if "winch" in node:
            winch = _winch(c, node["winch"], f"{key}.winch", plc_names, axes)
        pulley = _pulley(c, node["pulley"], f"{key}.pulley") if "pulley" in node else None
        values = [name, anchor, attach, winch, pulley, offset, *(props.get(p, _MISSING) for p in _CABLE_PROPS),
                  props.get("max_strain")]
        if not _ok(*values):
            ok_all = False
            continue
        out.append(Cable(name=name, anchor_m=anchor, attachment_m=attach,
                         linear_density_kgpm=props["linear_density"], youngs_modulus_Pa=props["youngs_modulus"],
                         area_m2=props["area"], tension_min_N=props["tension_min"],
                         tension_max_N=props["tension_max"], winch=winch, pulley=pulley,
                         length_offset_m=offset, max_strain=props.get("max_strain")))
    if not items:
        c.bad("cables", "is empty")
    return out if ok_all else _MISSING


def _pulley(c: _Checker, node: Any, key: str) -> Pulley | object:
    if c.mapping(node, key, {"radius", "inlet"}, {"radius", "inlet"}) is _MISSING:
        return _MISSING
    radius = c.number(node, key, "radius", positive=True, unit=" m")
    inlet = c.string(node, key, "inlet", choices=("below", "above"))
    if not _ok(radius, inlet):
        return _MISSING
    return Pulley(radius_m=radius, inlet=inlet)


def _winch(c: _Checker, node: Any, key: str, plc_names: set[str], axes: set) -> Winch | object:
    if c.mapping(node, key, _WINCH_KEYS, {"drum_radius", "counts_per_rev", "gear_ratio", "plc", "axis"}) is _MISSING:
        return _MISSING
    r = c.number(node, key, "drum_radius", positive=True, unit=" m")
    cpr = c.integer(node, key, "counts_per_rev", low=1, high=INT32_MAX)
    gear = c.number(node, key, "gear_ratio", positive=True)
    plc = c.string(node, key, "plc")
    axis = c.integer(node, key, "axis", low=0, high=63)
    vmax = c.number(node, key, "max_speed", positive=True, default=1.0, unit=" m/s")
    amax = c.number(node, key, "max_acceleration", positive=True, default=5.0, unit=" m/s^2")
    turns = c.number(node, key, "max_turns", positive=True, default=None)
    if plc is not _MISSING and plc not in plc_names:
        c.bad(f"{key}.plc", f"= '{plc}' names no PLC in `plcs:`")
        plc = _MISSING
    if _ok(plc, axis):
        if (plc, axis) in axes:
            c.bad(f"{key}.axis", f"= {axis} on PLC '{plc}' is used by another cable")
        axes.add((plc, axis))
    if not _ok(r, cpr, gear, plc, axis, vmax, amax, turns):
        return _MISSING
    return Winch(drum_radius_m=r, counts_per_rev=cpr, gear_ratio=gear, plc=plc, axis=axis,
                 max_speed_mps=vmax, max_acceleration_mps2=amax, max_turns=turns)


# ---------------------------------------------------------------- trajectory

_TRAJ_KEYS = {"name", "description", "generator", "rate", "start", "limits", "waypoints", "stop_at_waypoints"}
_LIMIT_KEYS = {"velocity", "acceleration", "jerk"}
_WAYPOINT_KEYS = {"pose", "duration", "dwell", "tolerance"}
_TOLERANCE_KEYS = {"position", "orientation"}


def load_trajectory(path: str | Path) -> TrajectorySpec:
    """Read and validate a trajectory YAML file. Raises TrajectoryFileError listing every problem."""
    doc, digest = read_yaml(path)
    if is_robot_document(doc) and not is_trajectory_document(doc):
        raise TrajectoryFileError(f"{path}: is a robot file (it has `cables:`, `platform:` or `frame:`), "
                                  f"not a trajectory file", file=str(path))
    return trajectory_from_document(doc, str(path), digest)


def trajectory_from_document(doc: Any, path: str = "<trajectory>", sha256: str = "") -> TrajectorySpec:
    """Validate a parsed trajectory document (see load_trajectory)."""
    c = _Checker(path)
    if c.mapping(doc, "", _TRAJ_KEYS, {"name", "generator", "rate", "start", "waypoints"}) is _MISSING:
        c.raise_if_any(TrajectoryFileError)
    name = c.name(doc, "", "name")
    if "description" in doc and not isinstance(doc["description"], str):
        c.bad("description", "must be a string")
    gen = c.string(doc, "", "generator", choices=GENERATORS.names())
    rate = c.number(doc, "", "rate", positive=True, unit=" Hz")
    if rate is not _MISSING and rate < MIN_RATE_HZ:
        rate = c.bad("rate", f"= {_fmt(rate)} Hz is below the {MIN_RATE_HZ:g} Hz a trajectory may have")
    start = c.vector(doc, "", "start", 6, limit=MAX_COORDINATE_M)
    stop = c.boolean(doc, "", "stop_at_waypoints", default=True)

    lim = {}
    if "limits" in doc and c.mapping(doc["limits"], "limits", _LIMIT_KEYS) is not _MISSING:
        for k in ("velocity", "acceleration", "jerk"):
            lim[k] = c.vector(doc["limits"], "limits", k, 6, positive=True, default=None)
    limits = Limits(**{k: (None if v is _MISSING else v) for k, v in lim.items()})
    generator = GENERATORS.get(gen) if gen in GENERATORS else None    # its own rules: the limits it needs ...
    given = [k for k in _LIMIT_KEYS if isinstance(doc.get("limits"), dict) and k in doc["limits"]]
    for key, what in generator.limit_problems(given) if generator else ():
        c.bad(key, what)

    waypoints: list[Waypoint] = []
    items = c.items(doc, "", "waypoints")
    if items is not _MISSING and not items:
        c.bad("waypoints", "is empty: a trajectory needs at least one waypoint")
    if items is not _MISSING and len(items) > MAX_WAYPOINTS:
        c.bad("waypoints", f"has {len(items)} waypoints, more than the {MAX_WAYPOINTS} a trajectory may have")
        items = _MISSING
    prev = start
    for i, node in enumerate(items if items is not _MISSING else []):
        key = f"waypoints[{i}]"
        if c.mapping(node, key, _WAYPOINT_KEYS, {"pose"}) is _MISSING:
            prev = _MISSING
            continue
        pose = c.vector(node, key, "pose", 6, limit=MAX_COORDINATE_M)
        dur = c.number(node, key, "duration", positive=True, default=None, unit=" s")
        dwell = c.number(node, key, "dwell", nonneg=True, default=0.0, unit=" s")
        tol_m, tol_rad = _tolerance(c, node, key)
        if _ok(pose, prev) and prev is not None and np.allclose(pose, prev, rtol=0, atol=1e-12):
            before = "the start pose" if i == 0 else f"waypoints[{i - 1}]"
            c.bad(f"{key}.pose", f"is identical to {before}: a segment needs distinct poses (use dwell to hold)")
        for k, what in generator.waypoint_problems(i, dur, given) if generator and _ok(dur) else ():
            c.bad(k, what)                                              # ... and what it needs of a waypoint
        if _ok(pose, dur, dwell, tol_m, tol_rad):
            waypoints.append(Waypoint(pose=pose, duration_s=dur, dwell_s=dwell, tolerance_m=tol_m,
                                      tolerance_rad=tol_rad))
        prev = pose
    c.raise_if_any(TrajectoryFileError)
    return TrajectorySpec(name=name, generator=gen, rate_hz=rate, start=start, waypoints=tuple(waypoints),
                          limits=limits, stop_at_waypoints=stop, source=path, sha256=sha256)


def _tolerance(c: _Checker, node: dict, key: str) -> tuple[float | object, float | object]:
    """A waypoint's ``tolerance``: a number (position, m) or ``{position: m, orientation: rad}``, each >= 0."""
    if "tolerance" not in node:
        return 0.0, 0.0
    tol = node["tolerance"]
    k = f"{key}.tolerance"
    if not isinstance(tol, dict):
        m = c.number(node, key, "tolerance", nonneg=True, unit=" m")
        if m is not _MISSING and m > MAX_COORDINATE_M:
            m = c.bad(k, f"= {_fmt(m)} m is beyond the limit of {_fmt(MAX_COORDINATE_M)}")
        return m, 0.0
    if c.mapping(tol, k, _TOLERANCE_KEYS) is _MISSING:
        return _MISSING, _MISSING
    if not tol:
        return c.bad(k, "is empty: give position (m) and/or orientation (rad)"), _MISSING
    out = []
    for name, unit in (("position", " m"), ("orientation", " rad")):
        v = c.number(tol, k, name, nonneg=True, default=0.0, unit=unit)
        if v is not _MISSING and v > MAX_COORDINATE_M:
            v = c.bad(f"{k}.{name}", f"= {_fmt(v)}{unit} is beyond the limit of {_fmt(MAX_COORDINATE_M)}")
        out.append(v)
    return out[0], out[1]


def validate_files(paths: list[str]) -> tuple[list[str], list[Problem]]:
    """Validate robot and trajectory files, telling them apart by their keys.

    Returns (ok lines, problems, one line each with its where); never raises for bad input.
    """
    ok: list[str] = []
    problems: list[Problem] = []
    loaders: list[tuple[Callable[[Any], bool], Callable[..., Any], str]] = [
        (is_robot_document, robot_from_document, "robot"),
        (is_trajectory_document, trajectory_from_document, "trajectory")]
    for p in paths:
        try:
            doc, digest = read_yaml(p)
            for test, build, kind in loaders:
                if test(doc):
                    obj = build(doc, str(p), digest)
                    ok.append(f"{p}: valid {kind} '{obj.name}'")
                    break
            else:
                problems.append(Problem(f"{p}: neither a robot file (needs `cables:`) nor a trajectory file "
                                        f"(needs `waypoints:`)", {"file": str(p)}))
        except InputError as err:
            problems.extend(err.details)
    return ok, problems
