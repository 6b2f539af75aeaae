"""Hardware in the loop: the bed in real time at its sample rate against a board on a serial
port, with deadline accounting.

Per sample k the bed waits for tick k (``t0 + k T``), senses, sends ``MEAS`` k and waits for
``CMD`` k until the deadline (``deadline_s`` after sending, default 0.8 of a period).  What
comes in time is applied.  Otherwise the last command is held, and counted lost; an answer after
its deadline is counted late and dropped.  Then the bed steps the plant.  The timing of every
sample is kept: the tick's lateness (when the bed got to send, against the schedule), the
round trip of each answer, a histogram of each.  A tick the bed reached after the next one
was due is an overrun: the periods it passed are missed ticks, and the schedule restarts
from there.  Pacing on a general-purpose OS is best effort,
so these statistics are the measure of a run, not an assumption.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..simulation import Results, prepare_simulation
from . import protocol as P
from .bed import SteppedBed
from .link import CommandBook, LinkError, LinkStats, goodbye, handshake

#: Edges of the timing histograms, s: 0, 50 us, ... 1 ms, then beyond.
HIST_EDGES_S = (*np.round(np.arange(0, 21) * 50e-6, 9).tolist(), float("inf"))
SPIN_S = 0.0005
#: The default answer deadline, as a fraction of the period: the rest is the bed's own step
#: before the next tick.
DEADLINE_FRACTION = 0.8


@dataclass
class Timing:
    """A real-time run's timing: per sample, the tick's lateness and the answer's round trip
    (NaN when none came in time), s; missed ticks (periods the host overran: the schedule
    restarts from the late tick, so one overrun is counted once, not in every later tick)."""

    period_s: float
    deadline_s: float
    tick_late_s: np.ndarray
    round_trip_s: np.ndarray
    missed_ticks: int = 0

    @staticmethod
    def histogram(values) -> list[int]:
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        return [int(c) for c in np.histogram(v, bins=np.asarray(HIST_EDGES_S))[0]]

    def summary(self) -> dict:
        rt = self.round_trip_s[np.isfinite(self.round_trip_s)]

        def pct(a, q):
            return float(np.percentile(a, q)) if a.size else None

        return {"period_s": self.period_s, "deadline_s": self.deadline_s,
                "missed_ticks": self.missed_ticks,
                "tick_late_p50_s": pct(self.tick_late_s, 50),
                "tick_late_p99_s": pct(self.tick_late_s, 99),
                "tick_late_max_s": pct(self.tick_late_s, 100),
                "round_trip_min_s": pct(rt, 0), "round_trip_p50_s": pct(rt, 50),
                "round_trip_p99_s": pct(rt, 99), "round_trip_max_s": pct(rt, 100),
                "histogram_edges_s": [e for e in HIST_EDGES_S if np.isfinite(e)],
                "tick_late_histogram": self.histogram(self.tick_late_s),
                "round_trip_histogram": self.histogram(rt)}


@dataclass
class HilRun:
    """A real-time run: the bed's results, the link's counts, the timing, and per sample the
    command received in time (NaN otherwise) and the command applied (N)."""

    results: Results
    stats: LinkStats
    timing: Timing
    commands_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    applied_n: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _sleep_until(t: float) -> None:
    while True:
        left = t - time.perf_counter()
        if left <= 0:
            return
        if left > SPIN_S * 2:
            time.sleep(left - SPIN_S)


def realtime(bed: SteppedBed, link, stats: LinkStats, deadline_s: float | None = None,
             progress=None, progress_every: int = 1000):
    """Step ``bed`` in real time against the board on ``link``:
    ``(n_done, diverged, commands, applied, timing)``.  ``progress(k, stats, timing)`` is
    called every ``progress_every`` samples (the live report)."""
    inp = bed.inp
    period = inp.loop.dt_s
    deadline_s = DEADLINE_FRACTION * period if deadline_s is None else float(deadline_s)
    reader = P.FrameReader(accept={P.HELLO_ACK, P.CMD, P.BYE_ACK})
    handshake(link, reader, period, bed.n, stats)
    n = bed.n
    book = CommandBook(n, inp.on)
    tick_late = np.zeros(n)
    rtt = np.full(n, np.nan)
    timing = Timing(period, deadline_s, tick_late, rtt)
    applied_prev = 0.0
    n_done, diverged = n, False
    t0 = time.perf_counter() + 0.01
    for k in range(n):
        tick = t0 + k * period
        _sleep_until(tick)
        now = time.perf_counter()
        tick_late[k] = now - tick
        if now - tick >= period:
            # the host overran: the ticks it passed are missed, the schedule starts again
            # from here (the bed's time is its sample count, so nothing is skipped)
            skipped = int((now - tick) // period)
            timing.missed_ticks += skipped
            t0 += skipped * period
        m = bed.sense(k)
        sent = time.perf_counter()
        link.write(P.meas(k, book.flags(k), m, applied_prev))
        stats.sent += 1
        due = sent + deadline_s
        got = None
        waiting = True
        while waiting:
            left = due - time.perf_counter()
            data = link.read(max(0.0, left))
            for f in reader.feed(data, time.perf_counter()) if data else ():
                if f.ftype != P.CMD:
                    continue
                # in time means read by the deadline (the bed may be scheduled late)
                if f.sample == k and f.t_s <= due:
                    got = f
                else:
                    stats.late += 1
                if f.sample == k:
                    waiting = False
            if time.perf_counter() >= due:
                waiting = False
        if got is not None:
            rtt[k] = got.t_s - sent
        applied_prev, ok = bed.actuate(k, book.settle(k, got, stats))
        if progress is not None and (k + 1) % progress_every == 0:
            stats.take_reader(reader)
            progress(k + 1, stats, timing)
        if not ok:
            n_done, diverged = k + 1, True
            break
    # answers still on their way are late
    end = time.perf_counter() + 5 * period + 0.05
    while time.perf_counter() < end:
        data = link.read(max(0.0, end - time.perf_counter()))
        for f in reader.feed(data, time.perf_counter()) if data else ():
            if f.ftype == P.CMD:
                stats.late += 1
    goodbye(link, reader, n, stats)
    stats.take_reader(reader)
    return n_done, diverged, book.commands, book.applied, timing


def run_hil(controller, link, *, deadline_s: float | None = None, progress=None,
            **sim) -> HilRun:
    """Run the bed in real time against the board on ``link`` (a transport), the run set up
    as :func:`qcar_web.simulate` would for ``controller`` (``sim``: its arguments)."""
    inp = prepare_simulation(controller, **sim)
    stats = LinkStats()
    bed = SteppedBed(inp)
    n_done, diverged, commands, applied, timing = realtime(bed, link, stats, deadline_s,
                                                           progress)
    timing.tick_late_s = timing.tick_late_s[:n_done]
    timing.round_trip_s = timing.round_trip_s[:n_done]
    return HilRun(bed.results(n_done, diverged), stats, timing, commands[:n_done],
                  applied[:n_done])


def main(port: str, *, baud: int = 1_000_000, controller_key: str = "leadlag",
         duration_s: float = 10.0, out=None, as_json: bool = False,
         deadline_us: float | None = None) -> int:
    """``python -m qcar_web hil --port PORT``: the run, reported live and at the end."""
    import json
    import sys
    from pathlib import Path

    from ..kinds import KINDS
    from ..record import traces_text
    from .transport import SerialTransport

    if controller_key not in KINDS:
        print(f"qcar_web hil: unknown controller {controller_key!r}; known: "
              f"{', '.join(KINDS)}", file=sys.stderr)
        return 2
    try:
        link = SerialTransport(port, baud)
    except (OSError, ValueError) as exc:  # serial.SerialException is an OSError
        print(f"qcar_web hil: cannot open {port}: {exc}", file=sys.stderr)
        return 2

    def live(k, st, tm):
        done = tm.round_trip_s[:k]
        rt = done[np.isfinite(done)]
        p50 = f"{np.median(rt) * 1e6:.0f} us" if rt.size else "n/a"
        print(f"  {k} samples: {st.lost} lost, {st.late} late, {st.bad_frames} bad, "
              f"{tm.missed_ticks} missed ticks, round trip p50 {p50}", file=sys.stderr)

    try:
        run = run_hil(KINDS[controller_key].cls(), link, progress=None if as_json else live,
                      duration_s=duration_s,
                      deadline_s=None if deadline_us is None else deadline_us * 1e-6)
    except (LinkError, ValueError) as exc:
        print(f"qcar_web hil: {exc}", file=sys.stderr)
        return 2
    finally:
        link.close()
    report = {"port": port, "baud": baud, "controller": controller_key,
              "link": run.stats.summary(), "timing": run.timing.summary()}
    if out is not None:
        Path(out).write_text(traces_text(run.results, [
            "hardware in the loop: " + json.dumps(
                {"port": port, "controller": run.stats.controller, "lost": run.stats.lost,
                 "late": run.stats.late, "bad_frames": run.stats.bad_frames},
                separators=(",", ":"))]))
    if as_json:
        print(json.dumps(report, indent=2))
        return 0
    s, t = run.stats, report["timing"]

    def us(v):
        return "n/a" if v is None else f"{v * 1e6:.0f} us"

    print(f"{s.controller} ({s.numeric}) on {port}: {len(run.results.t)} samples, "
          f"{s.received} in time, {s.lost} lost (held), {s.late} late, {s.bad_frames} bad "
          f"frames, {t['missed_ticks']} missed ticks")
    print(f"round trip min {us(t['round_trip_min_s'])}, p50 {us(t['round_trip_p50_s'])}, "
          f"p99 {us(t['round_trip_p99_s'])}, max {us(t['round_trip_max_s'])}; "
          f"tick lateness p99 {us(t['tick_late_p99_s'])}")
    edges = t["histogram_edges_s"]
    labels = [f"<{e * 1e6:.0f}" for e in edges[1:]] + [f">={edges[-1] * 1e6:.0f}"]
    print("round trip histogram (us): " + ", ".join(
        f"{lab}: {c}" for lab, c in zip(labels, t["round_trip_histogram"], strict=True) if c))
    return 0
