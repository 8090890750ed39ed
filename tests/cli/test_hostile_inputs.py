"""Hostile inputs through the real `cdpm` process: each case runs in a subprocess bounded in time and address space
and must end with the promised exit status, `error:` lines naming the file (and key or line), no traceback, no
bare Python exception name, and nothing left behind in its output folder."""
from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import pytest
import yaml

from helpers import COGIRO, HOP, PROTO
from helpers.cli import assert_no_traceback, run_cdpm

pytestmark = pytest.mark.slow      # one interpreter start per case

TIME_LIMIT_S = 60.0                 # generous for a loaded 2-core machine; a case takes 1-3 s
MEMORY_MB = 1500


def robot_doc(name: str = "paper_prototype") -> dict:
    return yaml.safe_load((PROTO if name == "paper_prototype" else COGIRO).read_text())


def hop_doc() -> dict:
    return yaml.safe_load(HOP.read_text())


def check_failure(res, *words, code: int = 2, max_lines: int = 1) -> list[str]:
    """The run ended by itself with ``code``, printed 1..max_lines `error:` lines containing ``words`` (the first
    line), and no traceback or bare exception name anywhere."""
    assert not res.timed_out, f"no answer within {TIME_LIMIT_S} s: {res.output[-2000:]}"
    assert_no_traceback(res.output)
    assert res.code == code, res.output[-3000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert 1 <= len(lines) <= max_lines and all(ln.startswith("error: ") for ln in lines), res.stderr[-3000:]
    for w in map(str, words):
        assert w in lines[0], lines[0]
    return lines


def cdpm(*args, **kw):
    return run_cdpm(*args, timeout_s=TIME_LIMIT_S, memory_mb=MEMORY_MB,
                    env={"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}, **kw)


def write(tmp_path: Path, name: str, content: str | bytes | dict) -> Path:
    p = tmp_path / name
    if isinstance(content, dict):
        content = yaml.safe_dump(content, sort_keys=False)
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    return p


def plan_fails(tmp_path, robot: Path, traj: Path, *words, extra=(), code=2, max_lines=1):
    out = tmp_path / "out"
    res = cdpm("plan", robot, traj, "-o", out, *extra, cwd=tmp_path)
    lines = check_failure(res, *words, code=code, max_lines=max_lines)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.tmp")]
    return lines


# ---------------------------------------------------------------- YAML itself

YAML_CASES = {
    "complex_key": ("name: x\n? [1, 2]\n: x\n", ["line 2", "mapping key must be a plain value"]),
    "complex_key_mapping": ("name: x\n? {a: 1}\n: x\n", ["line 2", "plain value"]),
    "nul_byte": (b"name: a\x00b\n", ["line 1, column 8", "#x0000"]),
    "control_byte": (b"name: a\x07b\n", ["line 1", "#x0007"]),
    "deep_flow_nesting": ("name: " + "[" * 5000 + "]" * 5000 + "\n", ["YAML error"]),
    "deep_block_nesting": ("".join(" " * i + f"k{i}:\n" for i in range(1500)) + " " * 1500 + "v\n",
                           ["YAML error"]),
    "huge_integer_400": (re.sub(r"mass: \S+", "mass: " + "9" * 400, PROTO.read_text(), count=1),
                         ["platform.mass", "400 digits, too large"]),
    "huge_integer_5000": ("name: x\nplatform: {mass: " + "9" * 5000 + "}\n", ["YAML error"]),
    "not_utf8": (b"name: \xff\xfe\n", ["not UTF-8"]),
    "duplicate_key": ("name: x\nname: y\n", ["line 2", "duplicate key"]),
    "tab_indent": ("a:\n\tb: 1\n", ["YAML error"]),
}


@pytest.mark.parametrize("case", sorted(YAML_CASES))
def test_hostile_yaml_is_one_line_naming_the_file(tmp_path, case):
    content, words = YAML_CASES[case]
    f = write(tmp_path, "bad.yaml", content)
    check_failure(cdpm("validate", f), f, *words)
    plan_fails(tmp_path, f, HOP, f, *words)


def test_merge_keys_are_supported(tmp_path):
    text = PROTO.read_text().replace("cable:", "cable: &defaults", 1)
    doc = yaml.safe_load(PROTO.read_text())
    assert "cable" in doc
    # the first cable takes the defaults by a merge and overrides one of them
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.strip().startswith("- name: c1"))
    indent = lines[k].index("-") + 2
    lines.insert(k + 1, " " * indent + "<<: *defaults")
    f = write(tmp_path, "merged.yaml", "\n".join(lines) + "\n")
    res = cdpm("validate", f)
    assert res.code == 0, res.output
    assert_no_traceback(res.output)


# ---------------------------------------------------------------- robot files

def _robot_case(mutate) -> dict:
    doc = robot_doc()
    mutate(doc)
    return doc


def _set(path: str, value):
    def mutate(doc):
        node = doc
        keys = path.split(".")
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        last = keys[-1]
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return mutate


def _many_cables(n, empty=False):
    def mutate(doc):
        base = doc["cables"][0]
        doc["cables"] = [{} if empty else {**base, "name": f"k{i}", "winch": None} for i in range(n)]
        for c in doc["cables"]:
            c.pop("winch", None)
    return mutate


def _bad_plc_field(doc):
    doc["plcs"][0]["port"] = "not a port"


ROBOT_CASES = {
    "cable_name_escape": (_set("cables.0.name", "../../escape"), ["cables[0].name", "not a valid name"]),
    "cable_name_long": (_set("cables.0.name", "c" * 300), ["cables[0].name", "not a valid name"]),
    "cable_name_comma": (_set("cables.0.name", "a,b"), ["cables[0].name", "not a valid name"]),
    "cable_name_newline": (_set("cables.0.name", "a\nb"), ["cables[0].name", "not a valid name"]),
    "counts_per_rev_huge": (_set("cables.0.winch.counts_per_rev", 10**21), ["cables[0].winch.counts_per_rev"]),
    "counts_per_rev_float": (_set("cables.0.winch.counts_per_rev", 1e21), ["cables[0].winch.counts_per_rev"]),
    "drum_radius_tiny": (_set("cables.0.winch.drum_radius", 1e-300), ["cables[0].winch", "32-bit"]),
    "anchor_far": (_set("cables.0.anchor", [-1e300, 0.0, 3.0]), ["cables[0].anchor[0]", "limit"]),
    "mass_huge_float": (_set("platform.mass", 1e300), ["platform.mass", "limit"]),
    "thousand_cables": (_many_cables(1000), ["cables", "more than the 64"]),
    "many_empty_cables": (_many_cables(100_000, empty=True), ["cables", "more than the 64"]),
}


@pytest.mark.parametrize("case", sorted(ROBOT_CASES))
def test_hostile_robot_file(tmp_path, case):
    mutate, words = ROBOT_CASES[case]
    f = write(tmp_path, "robot.yaml", _robot_case(mutate))
    check_failure(cdpm("validate", f), f, *words, max_lines=3)
    plan_fails(tmp_path, f, HOP, f, *words, max_lines=3)


def test_a_broken_plc_is_reported_once(tmp_path):
    f = write(tmp_path, "robot.yaml", _robot_case(_bad_plc_field))
    lines = check_failure(cdpm("validate", f), f, "plcs[0].port", max_lines=10)
    assert len(lines) == 1, lines          # its four cables do not each say "names no PLC"


def test_problems_are_capped(tmp_path):
    doc = robot_doc()
    for c in doc["cables"]:
        c["anchor"] = ["x", "y", "z"]
        c["attachment"] = ["x", "y", "z"]
        c["area"] = "big"
    f = write(tmp_path, "robot.yaml", doc)
    lines = check_failure(cdpm("validate", f), f, max_lines=60)
    assert len(lines) == 51 and "more problems" in lines[-1], lines[-3:]


# ---------------------------------------------------------------- trajectory files and options

def _traj(**changes) -> dict:
    doc = hop_doc()
    doc.update(changes)
    return doc


TRAJ_CASES = {
    "start_far": (_traj(start=[1e300, 0, 1.5, 0, 0, 0]), ["start[0]", "limit"]),
    "below_the_floor": (_traj(waypoints=[{"pose": [0.0, 0.0, -0.5, 0, 0, 0], "duration": 1.0}]),
                        ["waypoints[0].pose", "outside the frame"]),
    "rate_tiny": (_traj(rate=1e-12), ["rate", "below"]),
    "name_escape": (_traj(name="../../escape"), ["name", "not a valid name"]),
}


@pytest.mark.parametrize("case", sorted(TRAJ_CASES))
def test_hostile_trajectory_file(tmp_path, case):
    doc, words = TRAJ_CASES[case]
    f = write(tmp_path, "path.yaml", doc)
    if case != "below_the_floor":          # a file of its own is valid; the robot's frame makes it invalid
        check_failure(cdpm("validate", f), f, *words)
    plan_fails(tmp_path, PROTO, f, f, *words)


@pytest.mark.parametrize("args, words", [(("--rate", "1e-300"), ["--rate", "below"]),
                                         (("--verify-every", str(10**23)), None),
                                         (("--rate", "nan"), ["--rate nan", "finite"])])
def test_hostile_plan_options(tmp_path, args, words):
    out = tmp_path / "out"
    res = cdpm("plan", PROTO, HOP, "-o", out, *args, cwd=tmp_path)
    if words is None:      # a huge --verify-every verifies the waypoints and the last sample only
        assert res.code == 0 and not res.timed_out, res.output
        assert_no_traceback(res.output)
        return
    check_failure(res, *words)
    assert not out.exists()


# ---------------------------------------------------------------- special files

@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "fifo.yaml"
    os.mkfifo(p)
    return p


def test_fifo_is_refused_not_waited_for(fifo, tmp_path):
    check_failure(cdpm("validate", fifo), fifo, "not a regular file")
    plan_fails(tmp_path, fifo, HOP, fifo, "not a regular file")
    check_failure(cdpm("cable", "--cases", fifo, "-o", tmp_path / "r.csv"), fifo, "not a regular file")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_device_and_folder_are_refused(tmp_path):
    check_failure(cdpm("validate", "/dev/zero"), "/dev/zero", "not a regular file")
    check_failure(cdpm("cable", "--cases", "/dev/zero", "-o", tmp_path / "r.csv"), "/dev/zero")
    check_failure(cdpm("plan", PROTO, "/dev/null", "-o", tmp_path / "o"), "/dev/null")


def test_a_file_beyond_the_size_limit_is_refused_before_reading(tmp_path):
    f = tmp_path / "huge.yaml"
    with open(f, "wb") as fh:
        fh.truncate(9 * 2**20)          # sparse: costs no disk
    check_failure(cdpm("validate", f), f, "more than the")


def test_a_large_valid_trajectory_validates_in_bounded_time(tmp_path):
    """40,000 waypoints (about 2.8 MB) validate within the time and memory limits (parsing YAML costs about 1 s
    per MB on this shared machine at load 12; the 8 MiB file limit bounds the worst case)."""
    doc = _traj(waypoints=[{"pose": [0.01 * (i % 2), 0.0, 1.5, 0, 0, 0], "duration": 0.5}
                           for i in range(1, 40_001)])
    f = tmp_path / "long.yaml"
    f.write_text(yaml.safe_dump(doc, default_flow_style=None))
    res = run_cdpm("validate", f, timeout_s=2 * TIME_LIMIT_S, memory_mb=MEMORY_MB)
    assert res.code == 0 and not res.timed_out, res.output[-2000:]


# ---------------------------------------------------------------- cable CSV batches

CSV_CASES = {
    "not_utf8": (b"span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N\n\xff\xfe,1,1,1,1,,1\n", ["cannot read"]),
    "no_header": (b"", ["empty file"]),
    "bad_header": (b"a,b,c\n1,2,3\n", ["header must be"]),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_hostile_cable_csv(tmp_path, case):
    content, words = CSV_CASES[case]
    f = write(tmp_path, "cases.csv", content)
    res = cdpm("cable", "--cases", f, "-o", tmp_path / "r.csv")
    check_failure(res, f, *words)
    assert not (tmp_path / "r.csv").exists()
