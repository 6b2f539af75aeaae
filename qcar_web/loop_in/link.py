"""The bed's side of a run against a controller on a link (``docs/protocol.md``).

:func:`handshake` opens a run; :class:`LinkStats` counts what crossed the link; the
software-in-the-loop runner (:mod:`.sil`) and the hardware-in-the-loop one (:mod:`.hil`) step
the bed (:class:`~qcar_web.loop_in.bed.SteppedBed`) against the controller's answers.
"""
from __future__ import annotations

import subprocess
import time
from dataclasses import dataclass, field

import numpy as np

from . import protocol as P


class LinkError(RuntimeError):
    """The controller on the link cannot run this loop (one sentence saying why)."""


@dataclass
class LinkStats:
    """What crossed the link in a run, counted by the bed.

    ``lost``: samples whose command did not arrive by the deadline (the bed held the last
    command); ``late``: commands that came after their deadline (dropped); ``bad_*`` and
    ``junk_bytes``: what the bed's frame reader refused; ``board_*``: the controller's own
    counts from its ``BYE_ACK`` (None without one).  ``saturated``: commands whose status said
    a fixed-point value saturated.
    """

    controller: str = ""
    numeric: str = ""
    n_states: int = 0
    sent: int = 0
    received: int = 0
    applied: int = 0
    lost: int = 0
    late: int = 0
    bad_crc: int = 0
    bad_header: int = 0
    junk_bytes: int = 0
    saturated: int = 0
    board_frames: int | None = None
    board_bad: int | None = None
    board_cmds: int | None = None
    held_samples: list = field(default_factory=list)

    @property
    def bad_frames(self) -> int:
        return self.bad_crc + self.bad_header

    def take_reader(self, reader: P.FrameReader) -> None:
        self.bad_crc = reader.stats.bad_crc
        self.bad_header = reader.stats.bad_header
        self.junk_bytes = reader.stats.junk_bytes

    def summary(self) -> dict:
        """The counts as a plain dict (JSON)."""
        return {"controller": self.controller, "numeric": self.numeric,
                "n_states": self.n_states, "frames_sent": self.sent,
                "commands_received": self.received, "commands_applied": self.applied,
                "lost": self.lost, "late": self.late, "bad_crc": self.bad_crc,
                "bad_header": self.bad_header, "junk_bytes": self.junk_bytes,
                "saturated": self.saturated, "board_frames": self.board_frames,
                "board_bad_frames": self.board_bad, "board_commands": self.board_cmds}


class CommandBook:
    """The commands of a run, sample by sample, as both runners keep them: the one received
    for each sample (NaN where none came in time) and the one applied (N, before the bed's
    current limit: the sample's own, the last one held, or 0 while switched off).

    One place for the rule "no answer in time: hold the last command and count it lost",
    so the lockstep and the real-time runner cannot drift apart.
    """

    def __init__(self, n: int, on: np.ndarray):
        self.commands = np.full(n, np.nan)
        self.applied = np.zeros(n)
        self.on = on
        self.last_cmd = 0.0
        self.held = False

    def flags(self, k: int) -> int:
        """The flags of sample ``k``'s ``MEAS`` frame: on, first, held."""
        return ((P.FLAG_ON if self.on[k] else 0) | (P.FLAG_FIRST if k == 0 else 0)
                | (P.FLAG_HELD if self.held else 0))

    def settle(self, k: int, got, stats: LinkStats) -> float:
        """Account for sample ``k``'s answer (a ``CMD`` frame, or None when none came in
        time) in ``stats``: the command to apply, N."""
        if got is None:
            stats.lost += 1
            stats.held_samples.append(k)
            self.held = True
        else:
            stats.received += 1
            stats.applied += 1
            if got.fields[1] & P.STATUS_SATURATED:
                stats.saturated += 1
            self.last_cmd = got.fields[3]
            self.commands[k] = self.last_cmd
            self.held = False
        self.applied[k] = self.last_cmd if self.on[k] else 0.0
        return float(self.applied[k])


def end_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    """Close a controller program's standard input and wait for it (killed when it does not
    end within ``timeout_s``); its pipes are closed."""
    if proc.stdin is not None:
        proc.stdin.close()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    for f in (proc.stdout, proc.stderr):
        if f is not None:
            f.close()


def wait_frame(link, reader: P.FrameReader, ftype: int, timeout_s: float, pending: list):
    """The next good frame of ``ftype`` within ``timeout_s`` (None when none came); frames
    of other types read meanwhile are kept in ``pending``."""
    deadline = time.monotonic() + timeout_s
    while True:
        for i, f in enumerate(pending):
            if f.ftype == ftype:
                return pending.pop(i)
        left = deadline - time.monotonic()
        if left <= 0:
            return None
        data = link.read(min(left, 0.5))
        if data:
            pending.extend(reader.feed(data, time.monotonic()))


def handshake(link, reader: P.FrameReader, period_s: float, n: int, stats: LinkStats,
              timeout_s: float = 5.0) -> None:
    """HELLO / HELLO_ACK: fills ``stats``' controller fields; :class:`LinkError` when the
    controller does not answer, speaks another version or runs at another period."""
    pending: list = []
    link.write(P.hello(period_s, n))
    stats.sent += 1
    ack = wait_frame(link, reader, P.HELLO_ACK, timeout_s, pending)
    if ack is None:
        raise LinkError(f"the controller did not answer the handshake within {timeout_s:g} s")
    version, numeric, n_states, period, _ = ack.fields
    stats.controller = P.ack_name(ack)
    stats.numeric = P.NUMERIC_NAMES.get(numeric, f"type {numeric}")
    stats.n_states = n_states
    if version != P.VERSION:
        raise LinkError(f"the controller speaks protocol version {version}, the bed "
                        f"version {P.VERSION}")
    if abs(period - period_s) > 1e-9 * period_s:
        raise LinkError(f"the controller was made for a {period * 1e3:g} ms sample period, "
                        f"the bed runs at {period_s * 1e3:g} ms")


def goodbye(link, reader: P.FrameReader, n: int, stats: LinkStats, timeout_s: float = 10.0
            ) -> None:
    """BYE / BYE_ACK: the controller's own counts into ``stats`` (left None without an
    answer).  Commands that come before the answer were too late for their sample: counted
    late."""
    link.write(P.encode(P.BYE, n))
    stats.sent += 1
    pending: list = []
    ack = wait_frame(link, reader, P.BYE_ACK, timeout_s, pending)
    stats.late += sum(f.ftype == P.CMD for f in pending)
    if ack is not None:
        stats.board_frames, stats.board_bad, stats.board_cmds = ack.fields
