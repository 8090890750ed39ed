"""The rig transports (``cdpm_plan.registry.TRANSPORTS``): how the PC reaches a PLC's rig DB.

A transport has a ``name`` (the ``kind`` of a ``transport:`` mapping in the robot file), validates its own settings
(``parse``), describes an endpoint for messages and makes a ``RigLink`` (``rig.link``) from them. This module is
imported by the robot loader, so it imports no vendor library: the S7 client (python-snap7) is imported when a
link is made. docs/extending.md shows how to add one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ..registry import TRANSPORTS

Problem = tuple[str, str]          # (key path, what is wrong), e.g. ("plcs[0].transport.port", "= 0 must be ...")


def _integer(node: Mapping, key: str, name: str, low: int, high: int, default: int,
             problems: list[Problem]) -> int | None:
    v = node.get(name, default)
    if isinstance(v, bool) or not isinstance(v, int):
        problems.append((f"{key}.{name}", f"must be an integer, got {type(v).__name__}"))
        return None
    if not low <= v <= high:
        problems.append((f"{key}.{name}", f"= {v} must be within [{low}, {high}]"))
        return None
    return v


@dataclass(frozen=True)
class S7Settings:
    """A Siemens S7 PLC over ISO-on-TCP: host, TCP port, rack, slot and the rig DB's number."""

    host: str
    port: int = 102
    rack: int = 0
    slot: int = 1
    db: int = 10
    kind: str = "s7"


class S7Transport:
    """Siemens S7 (S7-1200/1500, S7-300/400) through python-snap7's client: PUT/GET on one data block."""

    name = "s7"
    keys = frozenset({"kind", "host", "port", "rack", "slot", "db"})
    example: dict[str, Any] = {"kind": "s7", "host": "192.168.0.11", "port": 102, "rack": 0, "slot": 1, "db": 10}

    def parse(self, node: Mapping, key: str) -> tuple[S7Settings | None, list[Problem]]:
        """Settings from a ``transport:`` mapping (``kind`` already read); problems name ``key``'s sub-keys."""
        problems: list[Problem] = []
        for k in node:
            if k not in self.keys:
                problems.append((f"{key}.{k}", f"is not a key of an s7 transport ({', '.join(sorted(self.keys))})"))
        host = node.get("host")
        if not isinstance(host, str) or not host.strip():
            problems.append((f"{key}.host", "is missing" if host is None else "must be a non-empty string"))
        port = _integer(node, key, "port", 1, 65535, 102, problems)
        rack = _integer(node, key, "rack", 0, 7, 0, problems)
        slot = _integer(node, key, "slot", 0, 31, 1, problems)
        db = _integer(node, key, "db", 1, 65535, 10, problems)
        if problems:
            return None, problems
        return S7Settings(host=host, port=port, rack=rack, slot=slot, db=db), []

    def endpoint(self, settings: S7Settings) -> tuple:
        """What two PLCs may not share (the loader refuses a duplicate)."""
        return (settings.host, settings.port)

    def describe(self, settings: S7Settings) -> str:
        return f"{settings.host}:{settings.port} DB{settings.db}"

    def loopback(self, port: int) -> S7Settings:
        """Settings for a PLC served on 127.0.0.1:``port`` (the emulated rig, tests)."""
        return S7Settings(host="127.0.0.1", port=int(port))

    def link(self, plc_name: str, settings: S7Settings, *, connect_timeout_s: float, io_timeout_s: float):
        from .s7 import S7Link

        return S7Link(plc_name, settings, connect_timeout_s=connect_timeout_s, io_timeout_s=io_timeout_s)


TRANSPORTS.register(S7Transport())


def link_for(plc, *, connect_timeout_s: float, io_timeout_s: float):
    """The RigLink to ``plc`` (a description.Plc) through its transport."""
    return TRANSPORTS.get(plc.transport.kind).link(plc.name, plc.transport, connect_timeout_s=connect_timeout_s,
                                                   io_timeout_s=io_timeout_s)
