"""``RigLink``: what the streamer needs from a connection to one PLC's rig data block, whatever the vendor.

A transport (``cdpm_plan.registry.TRANSPORTS``, provider ``rig.transports``) turns a PLC's ``transport:`` settings
into a RigLink; ``rig.s7.S7Link`` is the Siemens S7 one. Every method raises ``RigError`` (one line naming the PLC,
its endpoint and the operation) on any failure and then leaves the link closed, so that the PC never writes into a
DB it lost track of. The byte layout is the protocol's (``rig.protocol``); a link only moves bytes.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from . import protocol as p


@runtime_checkable
class RigLink(Protocol):
    """A connection to one PLC's rig DB: ``connect``, ``handshake``, then status/control/slot traffic, ``close``."""

    plc_name: str          # the PLC's name in the robot file
    where: str             # "plc1 (127.0.0.1:10201 DB10)": the PLC and its endpoint, for messages
    layout: p.Layout | None  # set by a successful handshake

    @property
    def connected(self) -> bool: ...

    def connect(self) -> None:
        """Open the connection within the link's connect timeout."""

    def handshake(self) -> p.Layout:
        """Check magic, protocol version and DB size (reads only); returns and keeps the layout."""

    def read_status(self) -> p.Status:
        """Read the header and the feedback of every axis (one request)."""

    def write_control(self, control: p.Control, what: str = "control write") -> None:
        """Write the PC's control words (heartbeat, command, configuration; one request)."""

    def write_slots(self, first_sample: int, counts: np.ndarray, tension_ff_N: np.ndarray) -> int:
        """Write samples ``first_sample ...`` ((m, n_axes) counts and tensions) into the ring, split into requests
        of at most ``max_batch()`` slots; returns the number of requests."""

    def max_batch(self) -> int:
        """The largest number of ring slots one write request carries (1 at least)."""

    def close(self) -> None:
        """Disconnect; never raises; idempotent."""
