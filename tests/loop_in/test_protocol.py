"""The frame protocol: CRC-16/CCITT-FALSE, frame sizes, round trips, a byte stream in any
pieces, and bad frames (corrupted, truncated, unknown) counted and never returned."""
from __future__ import annotations

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from qcar_web.loop_in import protocol as p

FLOATS = st.floats(allow_nan=False, allow_infinity=False, width=64)


def test_crc_is_ccitt_false():
    assert p.crc16(b"123456789") == 0x29B1
    assert p.crc16(b"") == 0xFFFF


def test_frames_are_fixed_size_and_little_endian():
    f = p.cmd(0x01020304, 1.5, p.STATUS_SATURATED)
    assert len(f) == p.FRAME_BYTES[p.CMD]
    assert f[:2] == p.START and f[2] == p.CMD and f[3] == p.SIZES[p.CMD]
    assert f[4:8] == b"\x04\x03\x02\x01"
    assert struct.unpack("<d", f[12:20])[0] == 1.5
    assert struct.unpack("<H", f[-2:])[0] == p.crc16(f[2:-2])
    # every frame fits the one-byte length field
    assert all(n < 256 for n in p.SIZES.values())


def test_handshake_round_trip():
    r = p.FrameReader()
    (h,) = r.feed(p.hello(1e-3, 10_000))
    assert h.ftype == p.HELLO and h.fields == (p.VERSION, 0, 1000, 10_000)
    (a,) = r.feed(p.hello_ack("leadlag", 1e-3, p.NUMERIC_FIXED, 3))
    assert a.ftype == p.HELLO_ACK
    assert a.fields[:4] == (p.VERSION, p.NUMERIC_FIXED, 3, 1e-3)
    assert p.ack_name(a) == "leadlag"
    # a name too long is cut, still terminated
    (b,) = r.feed(p.hello_ack("x" * 40, 1e-3))
    assert p.ack_name(b) == "x" * (p.NAME_BYTES - 1)


@given(k=st.integers(0, 2**32 - 1), flags=st.integers(0, 0xFFFF),
       m=st.lists(FLOATS, min_size=4, max_size=4), a=FLOATS,
       cuts=st.lists(st.integers(0, 200), max_size=6))
def test_meas_round_trips_exactly_in_any_pieces(k, flags, m, a, cuts):
    data = p.meas(k, flags, m, a) + p.cmd(k, a)
    r = p.FrameReader()
    frames = []
    last = 0
    for c in [*sorted(c % (len(data) + 1) for c in cuts), len(data)]:
        frames += r.feed(data[last:c])
        last = c
    assert [f.ftype for f in frames] == [p.MEAS, p.CMD]
    assert frames[0].fields == (k, flags, 0, *m, a)
    assert frames[1].sample == k and frames[1].fields[3] == a
    assert r.stats.bad_frames == 0 and r.stats.junk_bytes == 0 and r.pending == 0


@given(pos=st.integers(2, p.FRAME_BYTES[p.MEAS] - 1), bit=st.integers(0, 7),
       junk=st.binary(max_size=20))
def test_a_corrupted_frame_is_never_returned_and_counts_once(pos, bit, junk):
    good = [p.meas(k, p.FLAG_ON, (0.1 * k, -0.2, 1e-3, 5e-4), 1.0) for k in range(3)]
    bad = bytearray(good[1])
    bad[pos] ^= 1 << bit
    r = p.FrameReader()
    frames = r.feed(junk.replace(b"\xa5", b"") + good[0] + bytes(bad) + good[2])
    assert [f.sample for f in frames] == [0, 2]
    assert r.stats.bad_frames == 1
    assert r.stats.frames == 2


def test_a_truncated_frame_does_not_hide_the_next():
    whole = p.cmd(7, 2.0)
    r = p.FrameReader()
    frames = r.feed(whole[:9] + p.cmd(8, 3.0))
    assert [f.sample for f in frames] == [8]
    assert r.stats.bad_frames == 1


def test_unknown_or_refused_types_count_as_bad_headers():
    r = p.FrameReader(accept={p.CMD})
    assert r.feed(p.meas(1, 0, (0, 0, 0, 0), 0.0) + p.cmd(1, 0.5))[0].sample == 1
    assert r.stats.bad_header == 1 and r.stats.bad_crc == 0


def test_a_marker_split_across_pieces_is_kept():
    f = p.cmd(3, -1.0)
    r = p.FrameReader()
    assert r.feed(b"\x00\x01" + f[:1]) == []
    assert r.pending == 1 and r.stats.junk_bytes == 2
    assert r.feed(f[1:])[0].sample == 3


@pytest.mark.parametrize("ftype", sorted(p.PAYLOADS))
def test_every_type_has_its_size(ftype):
    assert p.FRAME_BYTES[ftype] == p.HEADER_BYTES + struct.calcsize(p.PAYLOADS[ftype]) + 2
