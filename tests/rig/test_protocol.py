"""The DB layout: every field at the offset and in the S7 type that docs/plc-protocol.md gives (no sockets)."""
from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cdpm_plan.rig import protocol as p

DOC = Path(__file__).resolve().parents[2] / "docs" / "plc-protocol.md"
S7 = {"WORD": ">H", "UINT": ">H", "UDINT": ">I", "DINT": ">i", "DWORD": ">I", "REAL": ">f"}


def doc_header_fields() -> dict[str, tuple[int, str]]:
    """name -> (offset, S7 type) from the header table of the protocol document."""
    rows = re.findall(r"^\|\s*(\d+)\s*\|\s*([A-Z]+)\s*\|\s*`(\w+)`", DOC.read_text(), re.M)
    return {name: (int(off), typ) for off, typ, name in rows}


def test_doc_table_covers_the_header():
    fields = doc_header_fields()
    for name in ("magic", "version", "n_axes", "ring_slots", "pc_heartbeat", "command", "watchdog_ms", "period_us",
                 "start_sample", "end_sample", "run_id", "heartbeat_echo", "state", "fault", "current_sample",
                 "underruns", "plc_time_ms", "run_id_echo"):
        assert name in fields, name


def test_control_fields_at_documented_offsets():
    f = doc_header_fields()
    ctl = p.Control(heartbeat=4_000_000_001, command=p.Command.START, watchdog_ms=250, period_us=1000,
                    start_sample=7, end_sample=123_456, run_id=99)
    buf = bytearray(p.HEADER_SIZE)
    buf[p.CONTROL_OFFSET:p.CONTROL_OFFSET + p.CONTROL.size] = p.encode_control(ctl)
    want = {"pc_heartbeat": 4_000_000_001, "command": 2, "watchdog_ms": 250, "period_us": 1000, "start_sample": 7,
            "end_sample": 123_456, "run_id": 99}
    for name, value in want.items():
        off, typ = f[name]
        assert struct.unpack_from(S7[typ], buf, off)[0] == value, name
    assert p.decode_control(buf) == ctl


def test_status_and_feedback_at_documented_offsets():
    f = doc_header_fields()
    layout = p.Layout(2, 16)
    buf = bytearray(layout.db_size)
    p.encode_identity(buf, layout)
    p.encode_status(buf, layout, heartbeat_echo=17, state=p.PlcState.RUNNING, fault=p.Fault.UNDERRUN,
                    current_sample=-1, underruns=3, plc_time_ms=2**32 - 1, run_id_echo=5,
                    actual_counts=np.array([-5, 2**31 - 1]), load_N=np.array([12.5, 1499.75]),
                    setpoint_counts=np.array([1, 2]), axis_status=np.array([1, 3]))
    want = {"magic": 0xCD9A, "version": p.PROTOCOL_VERSION, "n_axes": 2, "ring_slots": 16, "heartbeat_echo": 17,
            "state": 2, "fault": 2, "current_sample": -1, "underruns": 3, "plc_time_ms": 2**32 - 1, "run_id_echo": 5}
    for name, value in want.items():
        off, typ = f[name]
        assert struct.unpack_from(S7[typ], buf, off)[0] == value, name
    # feedback of axis 1 at 64 + 16: DINT actual, REAL load, DINT setpoint, WORD status
    assert struct.unpack_from(">ifiH", buf, 64 + 16) == (2**31 - 1, 1499.75, 2, 3)
    s = p.decode_status(buf, layout)
    assert s.state == p.PlcState.RUNNING and s.fault == p.Fault.UNDERRUN and s.current_sample == -1
    np.testing.assert_array_equal(s.actual_counts, [-5, 2**31 - 1])
    np.testing.assert_array_equal(s.load_N, [12.5, 1499.75])   # exact in float32


def test_layout_size_from_the_documented_formula():
    for n, slots in [(1, 2), (2, 512), (3, 100)]:
        layout = p.Layout(n, slots)
        assert layout.ring_offset == 64 + 16 * n
        assert layout.db_size == 64 + 16 * n + slots * (8 + 8 * n)


def apply(buf: bytearray, writes) -> None:
    for off, payload in writes:
        buf[off:off + len(payload)] = payload


def test_ring_wraps_and_stale_slots_are_absent():
    layout = p.Layout(2, 8)
    buf = bytearray(layout.db_size)
    counts = np.arange(12).reshape(6, 2) * 1000 - 3000
    ff = np.arange(12).reshape(6, 2) * 0.5
    writes = p.encode_slots(layout, 5, counts, ff)          # samples 5..10 -> slots 5, 6, 7, 0, 1, 2
    assert [w[0] for w in writes] == [layout.ring_offset + 5 * 24, layout.ring_offset]
    apply(buf, writes)
    # independent decode of slot 0 (sample 8) with struct
    assert struct.unpack_from(">iififi", buf, layout.ring_offset) == (9, counts[3, 0], ff[3, 0], counts[3, 1],
                                                                      ff[3, 1], 9)
    present, c, t = p.ring_lookup(p.decode_ring(buf, layout), layout, np.arange(5, 11))
    assert present.all()
    np.testing.assert_array_equal(c, counts)
    np.testing.assert_allclose(t, ff)
    # sample 0 maps to slot 0 too, but slot 0 holds sample 8: absent; sample 11 (slot 3) was never written
    present, _, _ = p.ring_lookup(p.decode_ring(buf, layout), layout, np.array([0, 3, 11, 16]))
    assert not present.any()


def test_ring_writes_split_at_slot_boundaries_within_the_pdu():
    layout = p.Layout(2, 512)
    writes = p.encode_slots(layout, 0, np.ones((20, 2)), np.ones((20, 2)), max_bytes=240 - 35)
    assert [len(w) // layout.slot_size for _, w in writes] == [8, 8, 4]
    assert all(len(w) % layout.slot_size == 0 and len(w) <= 205 for _, w in writes)
    assert [o for o, _ in writes] == [layout.ring_offset + k * layout.slot_size for k in (0, 8, 16)]


def test_torn_slot_is_absent():
    layout = p.Layout(2, 8)
    buf = bytearray(layout.db_size)
    apply(buf, p.encode_slots(layout, 3, np.array([[1, 2]]), np.array([[3.0, 4.0]])))
    off = layout.ring_offset + 3 * layout.slot_size
    struct.pack_into(">i", buf, off + layout.slot_size - 4, 0)     # the end of the slot not written yet
    present, _, _ = p.ring_lookup(p.decode_ring(buf, layout), layout, np.array([3]))
    assert not present[0]


def test_ring_refuses_more_samples_than_slots():
    with pytest.raises(ValueError):
        p.encode_slots(p.Layout(2, 4), 0, np.zeros((5, 2)), np.zeros((5, 2)))


@settings(max_examples=50, deadline=None)
@given(first=st.integers(0, 10**6), m=st.integers(1, 16),
       data=st.data())
def test_ring_roundtrip(first, m, data):
    layout = p.Layout(3, 16)
    counts = np.array(data.draw(st.lists(st.integers(-2**31, 2**31 - 1), min_size=3 * m, max_size=3 * m))).reshape(m, 3)
    ff = np.array(data.draw(st.lists(st.floats(0, 5000, width=32), min_size=3 * m, max_size=3 * m))).reshape(m, 3)
    buf = bytearray(layout.db_size)
    apply(buf, p.encode_slots(layout, first, counts, ff))
    present, c, t = p.ring_lookup(p.decode_ring(buf, layout), layout, np.arange(first, first + m))
    assert present.all()
    np.testing.assert_array_equal(c, counts)
    np.testing.assert_array_equal(t, ff)
