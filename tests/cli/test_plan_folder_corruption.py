"""Corrupt plan folders and MCAP files through the CLI: `report` and `execute` give one line naming the file,
exit 2, no traceback, and leave nothing behind (no figures, no report, no temporary file)."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import invoke, one_error
from helpers.paths import HOP, PROTO


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "hop"
    res = invoke("plan", PROTO, HOP, "-o", out, "--rate", "20")
    assert res.exit_code == 0, res.output
    return out


@pytest.fixture
def copy(folder, tmp_path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(folder, dst)
    return dst


def _left_behind(run: Path) -> list[str]:
    """What a failed report may not leave: figures, the page, temporary files."""
    return sorted(p.name for p in run.iterdir() if p.name == "figures" or p.name.startswith(".")
                  or p.name.endswith(".html"))


def _flip_in_chunk(path: Path, which: int = 0) -> None:
    """Flip one bit in the middle of the compressed data of a chunk of an MCAP file."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    c = chunks[which]
    data = bytearray(path.read_bytes())
    data[c.chunk_start_offset + c.chunk_length // 2] ^= 0x10
    path.write_bytes(bytes(data))


def _rewrite(path: Path, edit) -> None:
    lines = path.read_bytes().split(b"\n")
    path.write_bytes(b"\n".join(edit(lines)))


@pytest.mark.parametrize("case", ["non_utf8", "header_only", "all_nan", "nan_column", "bad_summary", "garbage"])
def test_report_refuses_a_corrupt_folder_and_writes_nothing(copy, case):
    plat = copy / "platform.csv"
    if case == "non_utf8":
        _rewrite(plat, lambda ls: ls[:3] + [ls[3].replace(b",", b"\xff\xfe,", 1)] + ls[4:])
        words = ["platform.csv"]
    elif case == "header_only":
        _rewrite(plat, lambda ls: ls[:1] + [b""])
        words = ["platform.csv", "no samples"]
    elif case == "all_nan":
        n = plat.read_text().splitlines()[0].count(",") + 1
        _rewrite(plat, lambda ls: ls[:1] + [b",".join([b"nan"] * n) for _ in ls[1:-1]] + [b""])
        words = ["platform.csv", "line 2", "t_s", "not finite"]
    elif case == "nan_column":
        cab = copy / "cable_c3.csv"
        text = cab.read_text().splitlines()
        k = text[0].split(",").index("Tx_N")
        rows = [r.split(",") for r in text[1:]]
        for r in rows[5:]:
            r[k] = ""
        cab.write_text("\n".join([text[0]] + [",".join(r) for r in rows]) + "\n")
        words = ["cable_c3.csv", "line 7", "Tx_N"]
    elif case == "bad_summary":
        s = json.loads((copy / "plan.json").read_text())
        s["infeasible_samples"] = 3
        (copy / "plan.json").write_text(json.dumps(s))
        words = ["plan.json", "infeasible_samples", "must be a list"]
    else:
        _rewrite(plat, lambda ls: ls[:4] + [b"1,2,abc"] + ls[5:])
        words = ["platform.csv"]
    res = invoke("report", copy)
    one_error(res, *words, code=2)
    assert _left_behind(copy) == []


def test_a_failed_report_keeps_the_previous_one(copy):
    res = invoke("report", copy)
    assert res.exit_code == 0, res.output
    before = {p.name: p.read_bytes() for p in (copy / "figures").iterdir()}
    page = (copy / "report.html").read_bytes()
    s = json.loads((copy / "plan.json").read_text())
    s["rate_hz"] = "fast"
    (copy / "plan.json").write_text(json.dumps(s))
    one_error(invoke("report", copy), "plan.json", "rate_hz", code=2)
    assert {p.name: p.read_bytes() for p in (copy / "figures").iterdir()} == before
    assert (copy / "report.html").read_bytes() == page
    assert not [p for p in copy.iterdir() if p.name.startswith(".")]


def test_execute_refuses_a_corrupt_zstd_chunk(copy, tmp_path):
    _flip_in_chunk(copy / "plan.mcap")
    res = invoke("execute", copy / "plan.mcap", "--target", "sim", "--log", tmp_path / "execute.mcap")
    one_error(res, "plan.mcap", code=2)
    assert not (tmp_path / "execute.mcap").exists()


def test_report_refuses_a_corrupt_chunk_of_the_plan_when_it_reads_it(copy):
    for p in copy.glob("*.csv"):       # without the tables the report reads the samples from plan.mcap
        p.unlink()
    _flip_in_chunk(copy / "plan.mcap")
    one_error(invoke("report", copy), "plan.mcap", code=2)
    assert _left_behind(copy) == []


def test_report_refuses_a_corrupt_execution_log(copy, folder):
    from cdpm_plan.io.mcap_log import read_plan_mcap
    from cdpm_plan.rig.log import ExecutionLogWriter

    plan = read_plan_mcap(folder / "plan.mcap")
    path = copy / "execute.mcap"
    w = ExecutionLogWriter(path, {"cable_names": list(plan.robot.cable_names), "plc_names": ["plc1"]})
    rng = np.random.default_rng(0)
    for c in range(400):   # random numbers: a chunk that zstd cannot shrink to nothing
        w.write("/rig/event", {"wall_s": float(c), "level": "info", "plc": "plc1", "text": str(rng.random())})
    w.close()
    _flip_in_chunk(path)
    one_error(invoke("report", copy), "execute.mcap", code=2)
    assert _left_behind(copy) == []
