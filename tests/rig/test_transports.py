"""Rig transports: the shared contract of every registered transport, the robot file's two PLC forms, the physical
hash that leaves the transport out by name, and targets read from their registry."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
import time

import pytest
import yaml
from click.testing import CliRunner

from cdpm_plan.description import load_robot
from cdpm_plan.description.robot import Plc
from cdpm_plan.errors import InputError, RigError
from cdpm_plan.registry import TRANSPORTS
from cdpm_plan.rig.fromplan import physical_sha256
from cdpm_plan.rig.link import RigLink
from cdpm_plan.rig.targets import TARGETS
from helpers import PROTO


@pytest.mark.parametrize("name", TRANSPORTS.names())
def test_every_transport_meets_the_contract(name, free_port):
    t = TRANSPORTS.get(name)
    assert t.name == name and t.example["kind"] == name
    settings, problems = t.parse(t.example, "plcs[0].transport")
    assert problems == [] and settings.kind == name
    hash(settings)                                                  # frozen: a Robot stays immutable
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.kind = "other"
    assert isinstance(t.describe(settings), str) and t.describe(settings)
    hash(t.endpoint(settings))
    # its own validation names the key path of a wrong key
    none, problems = t.parse({**t.example, "bogus": 1}, "plcs[2].transport")
    assert none is None and [k for k, _ in problems] == ["plcs[2].transport.bogus"]
    # a link is a RigLink, starts closed, closes twice, names the PLC
    link = t.link("plcX", t.loopback(free_port), connect_timeout_s=1.0, io_timeout_s=0.5)
    assert isinstance(link, RigLink) and not link.connected and link.layout is None
    assert link.where.startswith("plcX ")
    link.close()
    link.close()
    # nothing listens on free_port: connect fails quickly with one line naming the PLC
    t0 = time.monotonic()
    with pytest.raises(RigError) as info:
        link.connect()
    assert time.monotonic() - t0 < 2.0 and str(info.value).startswith("plcX ") and "\n" not in str(info.value)
    assert not link.connected


def test_the_transport_registry_imports_no_vendor_library():
    code = ("import sys\nfrom cdpm_plan.registry import TRANSPORTS\nfrom cdpm_plan.description import load_robot\n"
            f"TRANSPORTS.names(); load_robot({str(PROTO)!r})\n"
            "import cdpm_plan.rig.targets\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('snap7', 'mcap')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"


def _write(tmp_path, edit):
    doc = yaml.safe_load(PROTO.read_text())
    edit(doc)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _to_mapping(doc):
    for p in doc["plcs"]:
        p["transport"] = {"kind": "s7", **{k: p.pop(k) for k in ("host", "port", "rack", "slot", "db") if k in p}}


def test_the_older_plc_form_reads_as_the_s7_transport(tmp_path):
    old = load_robot(PROTO)
    new = load_robot(_write(tmp_path, _to_mapping))
    assert old.plcs == new.plcs
    assert old.plcs[1].transport == TRANSPORTS.get("s7").parse(
        {"kind": "s7", "host": "127.0.0.1", "port": 10202}, "k")[0]
    assert physical_sha256(old) == physical_sha256(new)


@pytest.mark.parametrize("edit, problem", [
    (lambda d: d["plcs"][0].update(transport={"kind": "s7", "host": "h"}),
     "plcs[0].db belongs in `transport:`"),
    (lambda d: (_to_mapping(d), d["plcs"][1]["transport"].update(kind="modbus")),
     "plcs[1].transport.kind = 'modbus' is not a known transport (one of s7"),
    (lambda d: (_to_mapping(d), d["plcs"][1]["transport"].pop("kind")),
     "plcs[1].transport.kind is missing"),
    (lambda d: (_to_mapping(d), d["plcs"][2]["transport"].update(port=0)),
     "plcs[2].transport.port = 0 must be within [1, 65535]"),
    (lambda d: (_to_mapping(d), d["plcs"][2]["transport"].update(speed=9)),
     "plcs[2].transport.speed is not a key of an s7 transport"),
    (lambda d: d["plcs"][3].update(port=70000), "plcs[3].port = 70000 must be within [1, 65535]"),
    (lambda d: [p.pop(k) for p in d["plcs"][:1] for k in ("host", "port", "rack", "slot", "db")],
     "plcs[0].transport is missing"),
    (lambda d: d["plcs"][1].update(port=10201), "plcs[1] uses 127.0.0.1:10201 DB10 like another PLC"),
])
def test_transport_problems_name_the_key(tmp_path, edit, problem):
    path = _write(tmp_path, edit)
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert any(line.startswith(f"{path}: {problem}") for line in info.value.problems), info.value.problems
    assert len(info.value.problems) == 1                 # reported once: the PLC's winches still find it


def test_the_physical_hash_leaves_out_the_transport_by_name():
    """Whatever a transport's settings hold (other fields, other order), the physical hash does not change."""
    robot = load_robot(PROTO)

    @dataclasses.dataclass(frozen=True)
    class Other:
        device: str
        kind: str = "other"

    other = dataclasses.replace(robot, plcs=tuple(Plc(p.name, Other(f"/dev/tty{i}")) for i, p in enumerate(robot.plcs)))
    assert physical_sha256(other) == physical_sha256(robot)
    renamed = dataclasses.replace(robot, plcs=(Plc("plcA", robot.plcs[0].transport),) + robot.plcs[1:])
    assert physical_sha256(renamed) != physical_sha256(robot)


def test_targets_come_from_their_registry(robot, plan_1s, tmp_path):
    from cdpm_plan.cli.main import cli
    from cdpm_plan.rig import execute

    assert set(TARGETS.names()) >= {"sim", "plc"}
    out = CliRunner().invoke(cli, ["execute", "--help"]).output
    for name in TARGETS.names():
        assert f"{name}: {TARGETS.get(name).help}" in " ".join(out.split())
    with pytest.raises(InputError) as info:
        execute(robot, plan_1s, "nowhere", tmp_path / "x.mcap")
    assert info.value.where == {"key": "target"} and not (tmp_path / "x.mcap").exists()
