"""The cdpm rig protocol: the layout of the one data block (DB) on every PLC, and pure encoders/decoders.

No sockets here: everything works on ``bytes``/``bytearray`` in S7 byte order (big-endian). docs/plc-protocol.md
is the human-readable form of this module; keep both in step (``PROTOCOL_VERSION``).

DB layout (offsets in bytes, S7 types)::

    0   WORD  magic            PLC  0xCD9A: this DB speaks the cdpm protocol
    2   UINT  version          PLC  PROTOCOL_VERSION
    4   UINT  n_axes           PLC  axes on this PLC
    6   UINT  ring_slots       PLC  slots of the setpoint ring buffer
    8   UDINT pc_heartbeat     PC   incremented every PC cycle
    12  UINT  command          PC   Command
    14  UINT  watchdog_ms      PC   PLC holds when pc_heartbeat is unchanged this long
    16  UDINT period_us        PC   plan sample period
    20  DINT  start_sample     PC   common first sample of all PLCs
    24  DINT  end_sample       PC   one past the last sample
    28  UDINT run_id           PC   identifies the run in the log
    32  UDINT heartbeat_echo   PLC  last pc_heartbeat seen
    36  UINT  state            PLC  PlcState
    38  UINT  (reserved)
    40  DWORD fault            PLC  Fault bits; 0 = none
    44  DINT  current_sample   PLC  sample being executed, -1 before start
    48  UDINT underruns        PLC  samples due but absent from the ring
    52  UDINT plc_time_ms      PLC  free-running PLC clock, ms
    56  UDINT run_id_echo      PLC  run_id latched when arming
    60  DINT  (reserved)
    64  feedback, 16 bytes per axis a at 64 + 16 a:
        +0 DINT actual_counts, +4 REAL load_N, +8 DINT setpoint_counts, +12 WORD axis_status, +14 WORD reserved
    64 + 16 n_axes  ring, ring_slots slots of 8 + 8 n_axes bytes; sample k lives in slot k mod ring_slots:
        +0 DINT seq (= k + 1; 0 = empty), per axis a: +4 + 8 a DINT counts, +8 + 8 a REAL tension_ff_N,
        +4 + 8 n_axes DINT seq_end (= seq): a slot is valid only when both equal k + 1, so a slot torn by a
        write that the PLC saw half-done is never used
"""
from __future__ import annotations

import functools

import struct
from dataclasses import dataclass
from enum import IntEnum, IntFlag

import numpy as np

MAGIC = 0xCD9A
PROTOCOL_VERSION = 2         # 2: SLACK fault bit, the PLC behaviour pinned down (docs/plc-protocol.md)
HEADER_SIZE = 64
FEEDBACK_SIZE = 16          # bytes per axis
IDENTITY = struct.Struct(">HHHH")               # offset 0: magic, version, n_axes, ring_slots
CONTROL_OFFSET = 8
CONTROL = struct.Struct(">IHHIiiI")             # offset 8: heartbeat, command, watchdog_ms, period_us, start, end, run_id
STATUS_OFFSET = 32
STATUS = struct.Struct(">IHHIiIII")             # offset 32: echo, state, -, fault, current, underruns, time_ms, run_id
FEEDBACK_DTYPE = np.dtype([("actual_counts", ">i4"), ("load_N", ">f4"), ("setpoint_counts", ">i4"),
                           ("axis_status", ">u2"), ("reserved", ">u2")])
assert CONTROL_OFFSET + CONTROL.size == STATUS_OFFSET and STATUS_OFFSET + STATUS.size + 4 == HEADER_SIZE
assert FEEDBACK_DTYPE.itemsize == FEEDBACK_SIZE


class Command(IntEnum):
    """PC -> PLC command word (a level, not an edge: the PLC acts on it at every scan)."""

    NONE = 0
    ARM = 1      # IDLE -> ARMED: latch the configuration, clear the ring, hold the axes
    START = 2    # ARMED -> RUNNING at start_sample
    STOP = 3     # ARMED/RUNNING -> HOLD
    RESET = 4    # ARMED/HOLD/FAULT/DONE -> IDLE


class PlcState(IntEnum):
    IDLE = 0
    ARMED = 1
    RUNNING = 2
    DONE = 3
    HOLD = 4
    FAULT = 5


class Fault(IntFlag):
    """PLC fault word bits."""

    NONE = 0
    PC_WATCHDOG = 1     # pc_heartbeat unchanged for watchdog_ms
    UNDERRUN = 2        # a due sample was not in the ring
    BAD_CONFIG = 4      # ARM with period_us = 0, watchdog_ms = 0 or start_sample >= end_sample
    DRIVE = 8           # a drive reported a fault
    LOADCELL = 16       # a load cell failed or reads outside its own range
    SETPOINT_STEP = 32  # two consecutive setpoints further apart than the axis can move
    SLACK = 64          # a load cell below slack_fraction x the planned tension or slack_floor_N for slack_samples


class AxisStatus(IntFlag):
    ENABLED = 1
    MOVING = 2
    DRIVE_FAULT = 4
    LIMIT = 8


@dataclass(frozen=True)
class Layout:
    """Byte layout of the rig DB for ``n_axes`` axes and a ring of ``ring_slots`` slots."""

    n_axes: int
    ring_slots: int

    @property
    def feedback_offset(self) -> int:
        return HEADER_SIZE

    @property
    def ring_offset(self) -> int:
        return HEADER_SIZE + FEEDBACK_SIZE * self.n_axes

    @property
    def slot_size(self) -> int:
        return 8 + 8 * self.n_axes

    @property
    def db_size(self) -> int:
        """Smallest DB size in bytes."""
        return self.ring_offset + self.ring_slots * self.slot_size

    @property
    def status_size(self) -> int:
        """Bytes the PC reads every cycle: header and feedback."""
        return self.ring_offset

    def slot_dtype(self) -> np.dtype:
        return _slot_dtype(self.n_axes)


@functools.lru_cache(maxsize=None)
def _slot_dtype(n_axes: int) -> np.dtype:
    """One ring slot (built once per axis count: every emulated PLC scan decodes its ring)."""
    return np.dtype([("seq", ">i4"), ("axes", [("counts", ">i4"), ("tension_ff_N", ">f4")], (n_axes,)),
                     ("seq_end", ">i4")])


@dataclass(frozen=True)
class Identity:
    magic: int
    version: int
    n_axes: int
    ring_slots: int


@dataclass(frozen=True)
class Control:
    """The PC-written part of the header."""

    heartbeat: int = 0
    command: Command = Command.NONE
    watchdog_ms: int = 0
    period_us: int = 0
    start_sample: int = 0
    end_sample: int = 0
    run_id: int = 0


@dataclass(frozen=True)
class Status:
    """The PLC-written part of the header and the feedback of every axis ((n_axes,) arrays)."""

    heartbeat_echo: int
    state: PlcState
    fault: Fault
    current_sample: int
    underruns: int
    plc_time_ms: int
    run_id_echo: int
    actual_counts: np.ndarray
    load_N: np.ndarray
    setpoint_counts: np.ndarray
    axis_status: np.ndarray


def decode_identity(buf: bytes) -> Identity:
    """Identity from the first 8 bytes of the DB."""
    return Identity(*IDENTITY.unpack_from(buf, 0))


def encode_identity(buf: bytearray, layout: Layout, version: int = PROTOCOL_VERSION, magic: int = MAGIC) -> None:
    """Write the identity words (PLC side) into ``buf`` in place."""
    IDENTITY.pack_into(buf, 0, magic, version, layout.n_axes, layout.ring_slots)


def encode_control(control: Control) -> bytes:
    """The 24 bytes the PC writes at CONTROL_OFFSET."""
    return CONTROL.pack(control.heartbeat & 0xFFFFFFFF, int(control.command), control.watchdog_ms,
                        control.period_us, control.start_sample, control.end_sample, control.run_id & 0xFFFFFFFF)


def decode_control(buf: bytes) -> Control:
    """Control from a whole DB image (PLC side)."""
    hb, cmd, wd, per, start, end, run = CONTROL.unpack_from(buf, CONTROL_OFFSET)
    try:
        command = Command(cmd)
    except ValueError:
        command = Command.NONE
    return Control(hb, command, wd, per, start, end, run)


def encode_status(buf: bytearray, layout: Layout, *, heartbeat_echo: int, state: PlcState, fault: Fault,
                  current_sample: int, underruns: int, plc_time_ms: int, run_id_echo: int,
                  actual_counts: np.ndarray, load_N: np.ndarray, setpoint_counts: np.ndarray,
                  axis_status: np.ndarray) -> None:
    """Write the PLC status and the feedback arrays (n_axes,) into the DB image ``buf`` in place (PLC side)."""
    STATUS.pack_into(buf, STATUS_OFFSET, heartbeat_echo & 0xFFFFFFFF, int(state), 0, int(fault), current_sample,
                     underruns & 0xFFFFFFFF, plc_time_ms & 0xFFFFFFFF, run_id_echo & 0xFFFFFFFF)
    fb = np.zeros(layout.n_axes, FEEDBACK_DTYPE)
    fb["actual_counts"] = actual_counts
    fb["load_N"] = load_N
    fb["setpoint_counts"] = setpoint_counts
    fb["axis_status"] = axis_status
    buf[layout.feedback_offset:layout.ring_offset] = fb.tobytes()


def decode_status(buf: bytes, layout: Layout) -> Status:
    """Status from the first ``layout.status_size`` bytes of the DB (PC side)."""
    echo, state, _, fault, current, underruns, time_ms, run = STATUS.unpack_from(buf, STATUS_OFFSET)
    fb = np.frombuffer(bytes(buf[layout.feedback_offset:layout.ring_offset]), FEEDBACK_DTYPE)
    try:
        st = PlcState(state)
    except ValueError:
        st = PlcState.FAULT
    return Status(echo, st, Fault(fault), current, underruns, time_ms, run,
                  fb["actual_counts"].astype(np.int64), fb["load_N"].astype(float),
                  fb["setpoint_counts"].astype(np.int64), fb["axis_status"].astype(np.int64))


def encode_slots(layout: Layout, first_sample: int, counts: np.ndarray, tension_ff_N: np.ndarray,
                 max_bytes: int | None = None) -> list[tuple[int, bytes]]:
    """Ring writes for samples ``first_sample ...`` with counts and tensions (m, n_axes).

    Returns (DB byte offset, payload) pairs, split where the samples wrap around the end of the ring and so that
    no payload exceeds ``max_bytes`` (the PDU's room) or splits a slot.
    """
    m = counts.shape[0]
    if m == 0:
        return []
    if m > layout.ring_slots:
        raise ValueError(f"{m} samples do not fit a ring of {layout.ring_slots} slots")
    recs = np.zeros(m, layout.slot_dtype())
    recs["seq"] = np.arange(first_sample + 1, first_sample + 1 + m)
    recs["axes"]["counts"] = counts
    recs["axes"]["tension_ff_N"] = tension_ff_N
    recs["seq_end"] = recs["seq"]
    per = m if max_bytes is None else max(int(max_bytes) // layout.slot_size, 1)
    writes = []
    i = 0
    while i < m:
        slot = (first_sample + i) % layout.ring_slots
        j = min(m, i + per, i + layout.ring_slots - slot)
        writes.append((layout.ring_offset + slot * layout.slot_size, recs[i:j].tobytes()))
        i = j
    return writes


def decode_ring(buf: bytes | bytearray, layout: Layout) -> np.ndarray:
    """The whole ring as a structured array (ring_slots,): seq, axes.counts, axes.tension_ff_N, seq_end.

    A read-only view of ``buf`` (no copy): index it before ``buf`` changes.
    """
    return np.frombuffer(buf, layout.slot_dtype(), count=layout.ring_slots, offset=layout.ring_offset)


def ring_lookup(ring: np.ndarray, layout: Layout, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For samples (m,): (present (m,) bool, counts (m, n_axes), tension_ff_N (m, n_axes)) read from the ring."""
    slots = ring[np.asarray(samples) % layout.ring_slots]
    seq = np.asarray(samples, dtype=np.int64) + 1
    present = (slots["seq"].astype(np.int64) == seq) & (slots["seq_end"].astype(np.int64) == seq)
    return present, slots["axes"]["counts"].astype(np.int64), slots["axes"]["tension_ff_N"].astype(float)
