"""A board emulator: the controller's side of the protocol in Python, with faults injected.

:class:`LoopController` is a design's :class:`~qcar_web.loopform.LoopForm` answering
``MEAS`` frames as the exported C does (the deferred state update of ``docs/protocol.md``).
:func:`serve` answers a link's frames until ``BYE``, injecting what an :class:`Injection`
asks for: a latency and a uniform jitter before each answer, answers dropped, answers with a
corrupted byte, answers delayed past their deadline.  Every injected fault is logged in an
:class:`InjectionLog`, so a test can check the bed's statistics against it.

``python -m qcar_web.loop_in.emulator PORT --controller leadlag [--latency-us ...]`` runs it
on a serial port or pseudo-terminal (what the hardware-in-the-loop test starts); the log is
written as JSON to ``--log``.
"""
from __future__ import annotations

import argparse
import json
import random
import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..loopform import STAGE_LINEAR, STAGE_SWITCH, STAGE_TABLE, LoopForm
from . import protocol as P


class LoopController:
    """``loop``'s output stage and state update, one ``MEAS`` frame at a time (numpy)."""

    def __init__(self, loop: LoopForm, name: str):
        self.loop = loop
        self.name = name
        self.xc = np.zeros(loop.n_states)
        self.m_prev = np.zeros(4)

    def output(self, m) -> float:
        lp = self.loop
        v0 = float(lp.cc[0] @ self.xc + lp.dc[0] @ m)
        v1 = float(lp.cc[1] @ self.xc + lp.dc[1] @ m)
        if lp.stage == STAGE_LINEAR:
            return v0
        if lp.stage == STAGE_TABLE:
            y = lp.table_y_n
            pos = (v0 - lp.table_x0) / lp.table_dx
            if pos <= 0:
                return float(y[0])
            if pos >= y.size - 1:
                return float(y[-1])
            i = int(pos)
            return float(y[i] + (pos - i) * (y[i + 1] - y[i]))
        if lp.stage == STAGE_SWITCH:
            from ..loopform import GUARD_BOUNDARY, GUARD_DEADBAND
            if lp.guard == GUARD_DEADBAND:
                if v1 > lp.eps:
                    return v0 - lp.switch_gain_n
                if v1 < -lp.eps:
                    return v0 + lp.switch_gain_n
                return 0.0
            if lp.guard == GUARD_BOUNDARY and lp.eps > 0:
                return v0 - lp.switch_gain_n * min(1.0, max(-1.0, v1 / lp.eps))
            return v0 - lp.switch_gain_n * float(np.sign(v1))
        return v0

    def answer(self, frame: P.Frame) -> float:
        """The force command for a ``MEAS`` frame (updating the state with the previous one)."""
        _, flags, _, m0, m1, m2, m3, applied = frame.fields
        m = np.array([m0, m1, m2, m3])
        if flags & P.FLAG_FIRST:
            self.xc = np.zeros(self.loop.n_states)
        else:
            lp = self.loop
            self.xc = lp.ac @ self.xc + lp.bc @ self.m_prev + lp.bu * applied
        self.m_prev = m
        return self.output(m)


@dataclass(frozen=True)
class Injection:
    """Faults to inject on the answers: a latency plus a uniform jitter in
    ``[0, jitter_s)`` before each; every ``corrupt_every``-th answer with one payload byte
    flipped, every ``drop_every``-th not sent, every ``late_every``-th sent ``late_s`` late
    (0 = never); the draws from ``seed``."""

    latency_s: float = 0.0
    jitter_s: float = 0.0
    corrupt_every: int = 0
    drop_every: int = 0
    late_every: int = 0
    late_s: float = 0.005
    seed: int = 1


@dataclass
class InjectionLog:
    """What :func:`serve` did: the samples it answered, corrupted, dropped and sent late, and
    each answer's injected delay (s)."""

    answered: list = field(default_factory=list)
    corrupted: list = field(default_factory=list)
    dropped: list = field(default_factory=list)
    late: list = field(default_factory=list)
    delay_s: list = field(default_factory=list)
    bad_seen: int = 0


def _wait(seconds: float) -> None:
    end = time.perf_counter() + seconds
    while True:
        left = end - time.perf_counter()
        if left <= 0:
            return
        if left > 0.002:
            time.sleep(left - 0.001)


NO_FAULTS = Injection()


def serve(link, ctrl: LoopController, inj: Injection = NO_FAULTS,
          timeout_s: float = 30.0) -> InjectionLog:
    """Answer ``link``'s frames with ``ctrl`` until ``BYE`` (or ``timeout_s`` of silence)."""
    rng = random.Random(inj.seed)
    log = InjectionLog()
    reader = P.FrameReader(accept={P.HELLO, P.MEAS, P.BYE})
    n_answers = 0
    while True:
        data = link.read(timeout_s)
        if not data:
            break
        for f in reader.feed(data):
            if f.ftype == P.HELLO:
                link.write(P.hello_ack(ctrl.name, ctrl.loop.dt_s, P.NUMERIC_FLOAT64,
                                       ctrl.loop.n_states))
                continue
            if f.ftype == P.BYE:
                log.bad_seen = reader.stats.bad_frames
                link.write(P.encode(P.BYE_ACK, reader.stats.frames, reader.stats.bad_frames,
                                    n_answers))
                return log
            k = f.sample
            u = ctrl.answer(f)
            n_answers += 1
            delay = inj.latency_s + (rng.random() * inj.jitter_s if inj.jitter_s else 0.0)
            frame = bytearray(P.cmd(k, u))
            i = n_answers
            if inj.drop_every and i % inj.drop_every == 0:
                log.dropped.append(k)
                continue
            if inj.corrupt_every and i % inj.corrupt_every == 0:
                # a payload byte (never the start marker): the CRC must catch it
                frame[P.HEADER_BYTES + rng.randrange(P.SIZES[P.CMD])] ^= 1 << rng.randrange(8)
                log.corrupted.append(k)
            elif inj.late_every and i % inj.late_every == 0:
                delay += inj.late_s
                log.late.append(k)
            _wait(delay)
            link.write(bytes(frame))
            log.answered.append(k)
            log.delay_s.append(delay)
    log.bad_seen = reader.stats.bad_frames
    return log


def main(argv=None) -> int:
    from ..kinds import KINDS
    from ..simulation import design_loop

    ap = argparse.ArgumentParser(prog="python -m qcar_web.loop_in.emulator",
                                 description="a board emulator on a serial port or pty")
    ap.add_argument("port", help="a serial device (the emulator ends at the run's BYE), or "
                    "'pty': make a pseudo-terminal, print 'ready <path>' and keep it until "
                    "stdin closes")
    ap.add_argument("--controller", default="leadlag", choices=tuple(KINDS))
    ap.add_argument("--baud", type=int, default=1_000_000)
    ap.add_argument("--latency-us", type=float, default=0.0)
    ap.add_argument("--jitter-us", type=float, default=0.0)
    ap.add_argument("--corrupt-every", type=int, default=0)
    ap.add_argument("--drop-every", type=int, default=0)
    ap.add_argument("--late-every", type=int, default=0)
    ap.add_argument("--late-us", type=float, default=5000.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--log", help="write the injection log here (JSON)")
    a = ap.parse_args(argv)
    from ..plant import QuarterCar
    from .transport import SerialTransport

    ctrl_obj = KINDS[a.controller].cls()
    ctrl = LoopController(design_loop(ctrl_obj, QuarterCar(), 1e-3), a.controller)
    inj = Injection(a.latency_us * 1e-6, a.jitter_us * 1e-6, a.corrupt_every, a.drop_every,
                    a.late_every, a.late_us * 1e-6, a.seed)
    slave = None
    if a.port == "pty":
        import os
        import tty

        from .transport import FdTransport

        master, slave = os.openpty()
        tty.setraw(slave)  # held open: the bed opening and closing it is no hang-up
        link = FdTransport(master)
        print(f"ready {os.ttyname(slave)}", flush=True)
    else:
        link = SerialTransport(a.port, a.baud)
        print("ready", a.port, flush=True)
    try:
        log = serve(link, ctrl, inj)
        if slave is not None:
            # a board stays on the line after a run: the pty lives until stdin closes, so
            # the bed reads the last answers before any hang-up
            if a.log:
                with open(a.log, "w") as fh:
                    json.dump(asdict(log), fh)
            sys.stdin.read()
    finally:
        link.close()
        if slave is not None:
            os.close(slave)
    if a.log and slave is None:
        with open(a.log, "w") as fh:
            json.dump(asdict(log), fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
