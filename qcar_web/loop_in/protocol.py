"""The frame protocol between the bed and a controller in the loop (``docs/protocol.md``).

Fixed-size little-endian frames: a two-byte start marker, a type byte, the payload's length,
the payload, and a CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over type, length and
payload.  Per sample the bed sends a ``MEAS`` frame (sample index, flag word, the four
measurements as the controller sees them, the force applied in the previous sample) and the
controller answers a ``CMD`` frame (sample index, status word, force command).  A ``HELLO``
/ ``HELLO_ACK`` handshake carries the protocol version, the sample time and the controller's
name and numeric type; ``BYE`` / ``BYE_ACK`` end a run with the board's own counts.

:class:`FrameReader` takes a byte stream in any pieces, finds the frames (resynchronising on
the start marker after junk) and counts what it refused: a frame whose CRC, length or type is
wrong is never returned.  No Dash, no I/O here (:mod:`.transport` moves the bytes).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

#: Protocol version of this module (``HELLO``'s first field); a peer with another is refused.
VERSION = 1
START = b"\xa5\x5a"
#: Frame types: bed -> controller below 0x80, the controller's answers with 0x80 set.
HELLO, MEAS, BYE = 0x01, 0x02, 0x03
HELLO_ACK, CMD, BYE_ACK = 0x81, 0x82, 0x83
#: ``MEAS`` flag bits: controller switched on (its command is applied), the previous
#: sample's command was lost or late (the bed held the one before), first sample (start
#: the controller from rest).
FLAG_ON, FLAG_HELD, FLAG_FIRST = 0x0001, 0x0002, 0x0004
#: ``CMD`` status bits: a fixed-point value saturated in this sample; the controller saw a
#: bad frame since its last answer.
STATUS_SATURATED, STATUS_BAD_FRAME = 0x0001, 0x0002
#: ``HELLO_ACK`` numeric types.
NUMERIC_FLOAT64, NUMERIC_FIXED = 0, 1
NUMERIC_NAMES = {NUMERIC_FLOAT64: "float64", NUMERIC_FIXED: "fixed-point"}
NAME_BYTES = 24

#: Payload layouts (struct format, little-endian) by frame type.
PAYLOADS = {
    HELLO: "<HHII",          # version, reserved, period (us), samples in the run
    HELLO_ACK: "<HBBd24s",   # version, numeric type, controller states, period (s), name
    MEAS: "<IHH4dd",         # sample, flags, reserved, meas[4], force applied at k-1 (N)
    CMD: "<IHHd",            # sample, status, reserved, force command (N)
    BYE: "<I",               # samples sent
    BYE_ACK: "<III",         # frames taken, bad frames seen, commands sent (board side)
}
SIZES = {t: struct.calcsize(f) for t, f in PAYLOADS.items()}
HEADER_BYTES = len(START) + 2
CRC_BYTES = 2
#: Whole frame length by type.
FRAME_BYTES = {t: HEADER_BYTES + n + CRC_BYTES for t, n in SIZES.items()}


def _crc_table() -> tuple:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


CRC_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``crc16(b"123456789") == 0x29B1``)."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ CRC_TABLE[((crc >> 8) ^ b) & 0xFF]
    return crc


def encode(ftype: int, *fields) -> bytes:
    """One frame of type ``ftype`` with the payload ``fields`` (in :data:`PAYLOADS` order)."""
    payload = struct.pack(PAYLOADS[ftype], *fields)
    body = bytes((ftype, len(payload))) + payload
    return START + body + struct.pack("<H", crc16(body))


def hello(period_s: float, n_samples: int) -> bytes:
    return encode(HELLO, VERSION, 0, round(period_s * 1e6), int(n_samples))


def hello_ack(name: str, period_s: float, numeric: int = NUMERIC_FLOAT64,
              n_states: int = 0) -> bytes:
    raw = name.encode("ascii", "replace")[:NAME_BYTES - 1]
    return encode(HELLO_ACK, VERSION, numeric, n_states, float(period_s), raw)


def meas(k: int, flags: int, m, applied_prev_n: float) -> bytes:
    return encode(MEAS, k, flags, 0, float(m[0]), float(m[1]), float(m[2]), float(m[3]),
                  float(applied_prev_n))


def cmd(k: int, force_n: float, status: int = 0) -> bytes:
    return encode(CMD, k, status, 0, float(force_n))


@dataclass(frozen=True)
class Frame:
    """A frame that passed every check: its type, its fields and when its last byte came
    in (the transport's clock, s; None when not timed)."""

    ftype: int
    fields: tuple
    t_s: float | None = None

    @property
    def sample(self) -> int:
        return self.fields[0]


@dataclass
class ReaderStats:
    """What a :class:`FrameReader` refused: frames with a bad CRC, with an unknown type or
    a length that does not match it, and bytes skipped while looking for a start marker."""

    frames: int = 0
    bad_crc: int = 0
    bad_header: int = 0
    junk_bytes: int = 0

    @property
    def bad_frames(self) -> int:
        return self.bad_crc + self.bad_header


class FrameReader:
    """Frames out of a byte stream fed in any pieces; refuses and counts every bad one.

    ``accept`` limits the frame types taken (others count as bad headers).  After a bad
    frame the search restarts one byte after its start marker, so a marker inside a
    corrupted frame cannot hide the next good one (a good frame found there is taken); a
    bad-looking marker inside the extent of a frame already refused is that frame's junk,
    so one corrupted frame counts as one bad frame.
    """

    def __init__(self, accept=None):
        self.accept = frozenset(PAYLOADS if accept is None else accept)
        self.stats = ReaderStats()
        self._buf = bytearray()
        # bytes left of the last refused frame's extent: a marker inside it is junk of that
        # frame, not another bad frame (one corrupted frame counts once)
        self._shadow = 0

    def _drop(self, n: int) -> None:
        del self._buf[:n]
        self._shadow = max(0, self._shadow - n)

    def _refuse(self, extent: int) -> bool:
        """Drop the marker's first byte; True if this refusal counts as a new bad frame."""
        counts = self._shadow == 0
        if not counts:
            self.stats.junk_bytes += 1
        self._drop(1)
        if counts:
            self._shadow = extent - 1
        return counts

    def feed(self, data: bytes, t_s: float | None = None) -> list[Frame]:
        """Add ``data``; return the complete good frames it finished, in order."""
        self._buf += data
        out = []
        buf = self._buf
        while True:
            i = buf.find(START)
            if i < 0:
                # keep a trailing first marker byte: the second may come next
                keep = 1 if buf.endswith(START[:1]) else 0
                self.stats.junk_bytes += len(buf) - keep
                self._drop(len(buf) - keep)
                break
            if i:
                self.stats.junk_bytes += i
                self._drop(i)
            if len(buf) < HEADER_BYTES:
                break
            ftype, length = buf[2], buf[3]
            if ftype not in self.accept or SIZES.get(ftype) != length:
                if self._refuse(HEADER_BYTES + length + CRC_BYTES):
                    self.stats.bad_header += 1
                continue
            total = HEADER_BYTES + length + CRC_BYTES
            if len(buf) < total:
                break
            body = bytes(buf[2:HEADER_BYTES + length])
            (crc,) = struct.unpack_from("<H", buf, HEADER_BYTES + length)
            if crc != crc16(body):
                if self._refuse(total):
                    self.stats.bad_crc += 1
                continue
            out.append(Frame(ftype, struct.unpack(PAYLOADS[ftype], body[2:]), t_s))
            self.stats.frames += 1
            self._drop(total)
        return out

    @property
    def pending(self) -> int:
        """Bytes held back for a frame not yet complete."""
        return len(self._buf)


def ack_name(frame: Frame) -> str:
    """The controller's name of a ``HELLO_ACK`` frame."""
    return frame.fields[4].split(b"\0", 1)[0].decode("ascii", "replace")
