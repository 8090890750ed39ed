"""The S7 transport's link (python-snap7 ``Client``): bounded connects, reads and writes of the rig DB.

``S7Link`` implements ``rig.link.RigLink``; ``rig.transports.S7Transport`` makes it from a PLC's settings.

Every snap7 or socket failure becomes a one-line ``RigError`` that names the PLC, its address, the DB and the
operation. Connecting is bounded by ``connect_timeout_s`` (a worker thread, because snap7's own connect waits
up to 5 s) and every request afterwards by ``io_timeout_s`` (the socket timeout).
"""
from __future__ import annotations

import logging
import socket
import threading

import numpy as np
import snap7
from snap7.error import S7Error

from ..errors import RigError
from . import protocol as p
from .transports import S7Settings

logging.getLogger("snap7").addHandler(logging.NullHandler())

_ACCESS_HINT = ("; on an S7-1200/1500 enable 'Permit access with PUT/GET communication' and clear "
                "'Optimized block access' on the DB")


_MISSING_HINT = "; check the DB number, and on an S7-1200/1500 clear 'Optimized block access' on the DB"


def _describe(err: BaseException) -> str:
    """One line for a snap7/socket error, with what to change on the PLC where the code tells."""
    text = " ".join(str(err).split()) or type(err).__name__
    low = text.lower()
    if ("access" in low and ("denied" in low or "not allowed" in low or "protection" in low)) or "0x8104" in low:
        text += _ACCESS_HINT
    elif "object does not exist" in low or "(0x0a)" in low:
        text += _MISSING_HINT
    return text


class S7Link:
    """A connection to one S7 PLC's rig DB (a ``RigLink``). ``connect()``, ``handshake()``, traffic, ``close()``."""

    def __init__(self, plc_name: str, settings: S7Settings, *, connect_timeout_s: float = 3.0,
                 io_timeout_s: float = 1.0) -> None:
        self.plc_name = plc_name
        self.plc = settings
        self.connect_timeout_s = float(connect_timeout_s)
        self.io_timeout_s = float(io_timeout_s)
        self._client: snap7.Client | None = None
        self.layout: p.Layout | None = None

    @property
    def where(self) -> str:
        return f"{self.plc_name} ({self.plc.host}:{self.plc.port} DB{self.plc.db})"

    @property
    def max_write_bytes(self) -> int:
        """Payload bytes that fit one write request of the negotiated PDU (snap7 splits larger writes)."""
        return max(self._require().pdu_length - 35, 1)

    @property
    def connected(self) -> bool:
        return self._client is not None

    def connect(self) -> None:
        """Open the connection within ``connect_timeout_s``; raises RigError (refused, timed out, rejected)."""
        client = snap7.Client()
        outcome: dict[str, BaseException | None] = {}

        def attempt() -> None:
            try:
                client.connect(self.plc.host, self.plc.rack, self.plc.slot, self.plc.port)
                outcome["err"] = None
            except BaseException as err:  # noqa: BLE001 -- handed to the waiting thread
                outcome["err"] = err

        worker = threading.Thread(target=attempt, name=f"cdpm-connect-{self.plc_name}", daemon=True)
        worker.start()
        worker.join(self.connect_timeout_s)
        if worker.is_alive():
            sock = getattr(getattr(client, "connection", None), "socket", None)
            if sock is not None:
                try:
                    sock.shutdown(socket.SHUT_RDWR)   # wakes the worker's blocked receive
                except OSError:
                    pass
            worker.join(1.0)
            raise RigError(f"{self.where}: connection timed out after {self.connect_timeout_s:g} s")
        err = outcome.get("err")
        if err is not None:
            raise RigError(f"{self.where}: cannot connect: {_describe(err)}") from err
        sock = getattr(getattr(client, "connection", None), "socket", None)
        if sock is not None:
            sock.settimeout(self.io_timeout_s)
        self._client = client

    def close(self) -> None:
        """Disconnect (never raises). Safe from another thread: a request blocked there fails at once."""
        client, self._client = self._client, None
        if client is not None:
            sock = getattr(getattr(client, "connection", None), "socket", None)
            if sock is not None:
                try:
                    sock.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
            try:
                client.disconnect()
            except Exception:  # noqa: BLE001 -- closing a broken link must not mask the fault being reported
                pass

    def _require(self) -> snap7.Client:
        if self._client is None:
            raise RigError(f"{self.where}: not connected")
        return self._client

    def read(self, offset: int, size: int, what: str = "read") -> bytearray:
        """Read ``size`` bytes at ``offset`` of the DB; raises RigError and drops the link on failure."""
        client = self._require()
        try:
            return client.db_read(self.plc.db, offset, size)
        except (S7Error, OSError, ValueError) as err:
            self.close()
            raise RigError(f"{self.where}: {what} of bytes {offset}..{offset + size - 1} failed: "
                           f"{_describe(err)}") from err

    def write(self, offset: int, data: bytes, what: str = "write") -> None:
        """Write ``data`` at ``offset`` of the DB; raises RigError and drops the link on failure."""
        client = self._require()
        try:
            client.db_write(self.plc.db, offset, bytearray(data))
        except (S7Error, OSError, ValueError) as err:
            self.close()
            raise RigError(f"{self.where}: {what} of bytes {offset}..{offset + len(data) - 1} failed: "
                           f"{_describe(err)}") from err

    def handshake(self) -> p.Layout:
        """Check that the DB speaks this protocol version and is as large as its header says; returns the layout.

        On failure the link is closed: the PC never writes into a DB it did not recognise.
        """
        try:
            ident = p.decode_identity(self.read(0, 8, "identity read (is the DB there?)"))
            if ident.magic != p.MAGIC:
                raise RigError(f"{self.where}: not a cdpm rig DB (magic 0x{ident.magic:04X}, "
                               f"expected 0x{p.MAGIC:04X})")
            if ident.version != p.PROTOCOL_VERSION:
                raise RigError(f"{self.where}: protocol version {ident.version}, this cdpm speaks version "
                               f"{p.PROTOCOL_VERSION}: update the PLC program to version {p.PROTOCOL_VERSION} of "
                               f"docs/plc-protocol.md")
            if ident.n_axes < 1 or ident.ring_slots < 2:
                raise RigError(f"{self.where}: header declares {ident.n_axes} axes and {ident.ring_slots} ring slots")
            layout = p.Layout(ident.n_axes, ident.ring_slots)
            self.read(layout.db_size - 1, 1, f"DB size check (the header needs {layout.db_size} bytes for "
                                             f"{ident.n_axes} axes and {ident.ring_slots} slots)")
        except RigError:
            self.close()
            raise
        self.layout = layout
        return layout

    def read_status(self) -> p.Status:
        """Header and feedback of every axis, in one request."""
        return p.decode_status(self.read(0, self.layout.status_size, "status read"), self.layout)

    def write_control(self, control: p.Control, what: str = "control write") -> None:
        self.write(p.CONTROL_OFFSET, p.encode_control(control), what)

    def max_batch(self) -> int:
        """Ring slots that fit one write request of the negotiated PDU."""
        return max(self.max_write_bytes // self.layout.slot_size, 1)

    def write_slots(self, first_sample: int, counts: np.ndarray, tension_ff_N: np.ndarray) -> int:
        writes = p.encode_slots(self.layout, first_sample, counts, tension_ff_N, self.max_write_bytes)
        last = first_sample + counts.shape[0] - 1
        for offset, payload in writes:
            self.write(offset, payload, f"ring write (samples {first_sample}..{last})")
        return len(writes)

