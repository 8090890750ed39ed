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
# `cdpm report` maps matplotlib, numpy's and pyarrow's pools: about 1.6 GB of address space before it reads
# anything (170 MB resident on the prototype hop), so its cases get a larger address-space bound
REPORT_MEMORY_MB = 2500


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
    if args and args[0] == "report":
        kw.setdefault("memory_mb", REPORT_MEMORY_MB)
    return run_cdpm(*args, timeout_s=TIME_LIMIT_S, memory_mb=kw.pop("memory_mb", MEMORY_MB),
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


# ---------------------------------------------------------------- plan.mcap and plan folders (execute, report)

@pytest.fixture(scope="module")
def plan_folder(tmp_path_factory) -> Path:
    """A plan folder of the prototype hop at 20 Hz (plan.mcap, plan.json, the CSV tables)."""
    from helpers.cli import invoke

    out = tmp_path_factory.mktemp("hostile_plan") / "hop"
    res = invoke("plan", PROTO, HOP, "-o", out, "--rate", "20")
    assert res.exit_code == 0, res.output
    return out


def _flip_in_chunk(path: Path, which: int) -> None:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        c = make_reader(f).get_summary().chunk_indexes[which]
    data = bytearray(path.read_bytes())
    data[c.chunk_start_offset + c.chunk_length // 2] ^= 0x10
    path.write_bytes(bytes(data))


def _rewritten(folder: Path, change, robot_yaml: bytes | None = None) -> None:
    """plan.mcap written again by the library from a changed Plan, or with another robot.yaml attached (what a
    buggy or foreign writer could leave)."""
    import dataclasses

    from cdpm_plan.io.mcap_log import read_plan_mcap, write_plan_mcap

    path = folder / "plan.mcap"
    plan = read_plan_mcap(path)
    write_plan_mcap(change(plan, dataclasses), path, robot_yaml or PROTO.read_bytes(), HOP.read_bytes())


def _first_rows(k):
    def change(plan, dc):
        n = plan.n_samples
        return dc.replace(plan, **{f.name: getattr(plan, f.name)[:k] for f in dc.fields(plan)
                                   if getattr(getattr(plan, f.name), "shape", ())[:1] == (n,)})
    return lambda folder: _rewritten(folder, change)


def _mcap(edit):
    def apply(folder: Path) -> None:
        p = folder / "plan.mcap"
        p.write_bytes(edit(p.read_bytes()))
    return apply


def _replace_mcap(make):
    def apply(folder: Path) -> None:
        (folder / "plan.mcap").unlink()
        make(folder / "plan.mcap")
    return apply


# case -> (corruption of the folder, words of execute's line, words of report's line); exit 2 for both
PLAN_MCAP_CASES = {
    "truncated_half": (_mcap(lambda b: b[:len(b) // 2]), ["not a readable MCAP file"], None),
    "truncated_10_bytes": (_mcap(lambda b: b[:10]), ["cannot read"], None),
    "empty": (_mcap(lambda b: b""), ["empty or truncated"], None),
    "wrong_magic": (_mcap(lambda b: b[:1] + b"XYZ" + b[4:]), ["invalid magic"], None),
    "flipped_bit_first_chunk": (lambda f: _flip_in_chunk(f / "plan.mcap", 0), ["corrupt"], None),
    "flipped_bit_last_chunk": (lambda f: _flip_in_chunk(f / "plan.mcap", -1), ["corrupt"], None),
    "missing": (lambda f: (f / "plan.mcap").unlink(), ["no such file"], ["no plan.mcap here"]),
    "a_folder": (_replace_mcap(lambda p: p.mkdir()), ["a folder"], ["not a regular file"]),
    "a_fifo": (_replace_mcap(os.mkfifo), ["not a regular file"], ["not a regular file"]),
    "dev_zero": (_replace_mcap(lambda p: os.symlink("/dev/zero", p)), ["not a regular file"],
                 ["not a regular file"]),
    "zero_samples": (_first_rows(0), ["samples = 0"], ["0 sample(s)"]),
    "one_sample": (_first_rows(1), ["samples = 1"], ["1 sample(s)"]),
    "attached_robot_complex_key": (lambda f: _rewritten(f, lambda plan, dc: plan,
                                                        PROTO.read_bytes() + b"? [1, 2]\n: x\n"),
                                   ["robot.yaml", f"line {len(PROTO.read_text().splitlines()) + 1}",
                                    "mapping key must be a plain value"], None),
    "nan_rate": (lambda f: _rewritten(f, lambda plan, dc: dc.replace(
        plan, options=dc.replace(plan.options, rate_hz=float("nan")))), ["rate_hz = nan"], None),
}


def _report_left_behind(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name == "figures" or p.name.startswith(".")
                  or p.name.endswith(".html"))


@pytest.mark.parametrize("case", sorted(PLAN_MCAP_CASES))
def test_hostile_plan_mcap(plan_folder, tmp_path, case):
    """execute and report on a corrupt or unusable plan.mcap: one line naming plan.mcap, exit 2, no log and no
    report left behind, within the time and memory bounds. The report reads its samples from plan.mcap when the
    tables are gone, as here (with the tables it reads only plan.mcap's header and the tables)."""
    import shutil

    corrupt, words_execute, words_report = PLAN_MCAP_CASES[case]
    folder = tmp_path / "run"
    shutil.copytree(plan_folder, folder)
    for p in folder.glob("*.csv"):        # the report then reads every sample from plan.mcap
        p.unlink()
    corrupt(folder)
    mcap = folder / "plan.mcap"
    log = tmp_path / "log.mcap"
    res = cdpm("execute", mcap, "--virtual-time", "-o", log, cwd=tmp_path)
    check_failure(res, mcap, *words_execute)
    assert not log.exists() and not list(folder.glob("execute*.mcap")) and not list(tmp_path.glob(".*"))
    res = cdpm("report", folder, cwd=tmp_path)
    check_failure(res, mcap if words_report is None or "here" not in words_report[0] else folder,
                  *(words_report or words_execute))
    assert _report_left_behind(folder) == []


def _json(change):
    def apply(folder: Path) -> None:
        import json

        p = folder / "plan.json"
        doc = json.loads(p.read_text())
        p.write_text(json.dumps(change(doc)))
    return apply


def _table(name: str, edit):
    def apply(folder: Path) -> None:
        p = folder / name
        p.write_text("\n".join(edit(p.read_text().splitlines())) + "\n")
    return apply


def _drop_column(lines: list[str], k: int) -> list[str]:
    return [",".join(ln.split(",")[:k] + ln.split(",")[k + 1:]) for ln in lines]


def _swap_rows(lines: list[str]) -> list[str]:
    lines[5], lines[6] = lines[6], lines[5]
    return lines


# case -> (corruption, file named, words); `cdpm report` exit 2, nothing written
PLAN_FOLDER_CASES = {
    "json_not_an_object": (lambda f: (f / "plan.json").write_text("[1, 2]"), "plan.json", ["not a JSON object"]),
    "json_truncated": (lambda f: (f / "plan.json").write_text((f / "plan.json").read_text()[:100]), "plan.json",
                       ["not readable JSON"]),
    "json_samples_a_string": (_json(lambda d: {**d, "samples": "many"}), "plan.json", ["samples", "integer"]),
    "json_cables_a_number": (_json(lambda d: {**d, "cables": 8}), "plan.json", ["cables", "list"]),
    "json_margin_a_list": (_json(lambda d: {**d, "tension_margin_N": [1]}), "plan.json",
                           ["tension_margin_N", "object"]),
    "json_infeasible_a_number": (_json(lambda d: {**d, "infeasible_samples": 3}), "plan.json",
                                 ["infeasible_samples"]),
    "platform_missing_a_column": (_table("platform.csv", lambda ls: _drop_column(ls, 3)), "platform.csv",
                                  ["missing column", "z_m"]),
    "cable_column_renamed": (_table("cable_c2.csv", lambda ls: [ls[0].replace("Tx_N", "Tq_N")] + ls[1:]),
                             "cable_c2.csv", ["Tx_N"]),
    "cable_rows_missing": (_table("cable_c2.csv", lambda ls: ls[:-30]), "cable_c2.csv", ["time base"]),
    "platform_rows_swapped": (_table("platform.csv", _swap_rows), "time base", []),
    "cable_table_empty": (lambda f: (f / "cable_c5.csv").write_bytes(b""), "cable_c5.csv", ["Empty CSV"]),
    "cable_cell_not_a_number": (_table("cable_c1.csv", lambda ls: ls[:4] + [ls[4].replace(",", ",abc,", 1)] +
                                       ls[5:]), "cable_c1.csv", []),
}


@pytest.mark.parametrize("case", sorted(PLAN_FOLDER_CASES))
def test_hostile_plan_folder(plan_folder, tmp_path, case):
    import shutil

    corrupt, named, words = PLAN_FOLDER_CASES[case]
    folder = tmp_path / "run"
    shutil.copytree(plan_folder, folder)
    corrupt(folder)
    check_failure(cdpm("report", folder, cwd=tmp_path), named, *words)
    assert _report_left_behind(folder) == []


@pytest.mark.parametrize("case", ["plan_json_missing", "plan_json_a_fifo", "a_table_missing", "a_table_a_fifo",
                                  "an_extra_column"])
def test_plan_folder_fallbacks_are_stated_and_do_not_hang(plan_folder, tmp_path, case):
    """What the report accepts on purpose (docs/report.md): without plan.json it recomputes the summary from the
    plan; without a complete set of regular-file tables it reads the samples from plan.mcap; a column it does not
    know is ignored. A FIFO is never opened (it would block)."""
    import shutil

    folder = tmp_path / "run"
    shutil.copytree(plan_folder, folder)
    if case == "plan_json_missing":
        (folder / "plan.json").unlink()
    elif case == "plan_json_a_fifo":
        (folder / "plan.json").unlink()
        os.mkfifo(folder / "plan.json")
    elif case == "a_table_missing":
        (folder / "cable_c5.csv").unlink()
    elif case == "a_table_a_fifo":
        (folder / "cable_c5.csv").unlink()
        os.mkfifo(folder / "cable_c5.csv")
    else:
        _table("cable_c2.csv", lambda ls: [ln + (",extra" if i == 0 else ",1") for i, ln in enumerate(ls)])(folder)
    res = cdpm("report", folder, cwd=tmp_path)
    assert res.code == 0 and not res.timed_out, res.output[-2000:]
    assert_no_traceback(res.output)
    assert "Warning" not in res.stderr, res.stderr
    assert (folder / "report.html").is_file()


# ---------------------------------------------------------------- signals, bounded in memory

def _default_signals() -> None:
    import resource
    import signal

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_MB * 2**20, MEMORY_MB * 2**20))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _signal_during(args: list, tmp_path: Path, ready, sig) -> tuple[int, str]:
    """Run `cdpm ARGS` (default signal handlers, its own session, the suite's memory limit), send ``sig`` to its
    process group once ``ready(pid)`` is true, and return (exit status, stderr); bounded by TIME_LIMIT_S."""
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "cdpm_plan", *map(str, args)], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_signals, start_new_session=True,
                            env={**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
    try:
        deadline = time.monotonic() + TIME_LIMIT_S
        while time.monotonic() < deadline and proc.poll() is None and not ready(proc.pid):
            time.sleep(0.005)
        assert proc.poll() is None, "the command finished before the signal could be sent"
        os.killpg(proc.pid, sig)
        _, err = proc.communicate(timeout=TIME_LIMIT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_signal_while_plan_writes(tmp_path, signame):
    """`cdpm plan` interrupted while it writes (the temporary folder holds a table): one line, 128 + signal, no
    traceback, no result, no temporary folder."""
    import signal

    sig = getattr(signal, signame)
    doc = {"name": "long", "generator": "quintic", "rate": 1000, "start": [0, 0, 1.5, 0, 0, 0],
           "waypoints": [{"pose": [2.0, 1.0, 1.5, 0, 0, 0], "duration": 60.0},
                         {"pose": [-2.0, -1.0, 1.8, 0, 0, 0], "duration": 60.0}]}
    traj = write(tmp_path, "long.yaml", doc)
    work = tmp_path / "work"
    work.mkdir()

    def writing(pid: int) -> bool:
        return any((t / "platform.csv").exists() for t in work.glob(".o.tmp-*"))

    code, err = _signal_during(["plan", COGIRO, traj, "-o", work / "o"], tmp_path, writing, sig)
    assert code == 128 + sig, (code, err)
    assert err.strip().splitlines() == [f"error: interrupted by {signame}"], err
    assert sorted(p.name for p in work.iterdir()) == []


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_signal_during_a_cable_batch(tmp_path, signame):
    """`cdpm cable --cases` interrupted while it works on 500,000 rows (it has opened the cases file or is writing
    the results): one line, 128 + signal, no results file, no temporary file."""
    import signal

    sig = getattr(signal, signame)
    rows = "\n".join(f"{1 + (k % 97) * 0.1:.3f},-2,0.067,2e9,2e-6,,{10 + k % 1000}" for k in range(500_000))
    cases = write(tmp_path, "cases.csv", "span_m,dz_m,rho_kgpm,E_Pa,A_m2,L_m,Tx_N\n" + rows + "\n")
    work = tmp_path / "work"
    work.mkdir()

    def working(pid: int) -> bool:
        if list(work.glob(".r.csv.tmp-*")):
            return True
        try:
            return any(os.readlink(fd) == str(cases) for fd in Path(f"/proc/{pid}/fd").iterdir())
        except OSError:
            return False

    code, err = _signal_during(["cable", "--cases", cases, "-o", work / "r.csv"], tmp_path, working, sig)
    assert code == 128 + sig, (code, err)
    assert err.strip().splitlines() == [f"error: interrupted by {signame}"], err
    assert sorted(p.name for p in work.iterdir()) == []
