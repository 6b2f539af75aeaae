"""Software in the loop: the exported C controller, compiled on the host, closes the bed's
loop over the frame protocol (``docs/protocol.md``).

:func:`build_host` writes the export (``qcar_controller.h``/``.c``, float or fixed-point) and
the host program (:func:`qcar_web.export.hostmain.host_main`) into a folder and compiles them
with the system C compiler (C99, ``-Wall -Wextra -Werror -pedantic``).  :func:`run_sil` starts
it, on pipes or on TCP loopback, and steps the bed (:class:`~.bed.SteppedBed`, the same
preparation and arithmetic as :func:`qcar_web.simulate`) in lockstep with it: sample k's
measurement goes out, the bed waits for the answer to k, applies it, and steps.  So the run is
the in-process run of the same design when the C controller computes what the kernel does:
:func:`compare` says how far apart they are.
"""
from __future__ import annotations

import shutil
import socket
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..export.csource import c_source
from ..export.fixedpoint import c_source_fixed
from ..export.hostmain import host_main
from ..simulation import Results, prepare_simulation
from . import protocol as P
from .bed import SteppedBed
from .link import (
    CommandBook,
    LinkError,
    LinkStats,
    end_process,
    goodbye,
    handshake,
    wait_frame,
)
from .transport import FdTransport, TcpTransport, tcp_listener

CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2")
TRANSPORTS = ("pipe", "tcp")
NUMERICS = ("float", "fixed")
#: How long the lockstep bed waits for one answer before it holds (a hang guard only).
ANSWER_TIMEOUT_S = 10.0


def export_files(controller, plant, dt_s: float, numeric: str = "float") -> dict:
    """The files of the controller in the loop: the controller's C (float or fixed-point)
    and the host program."""
    if numeric not in NUMERICS:
        raise ValueError(f"numeric must be one of {', '.join(NUMERICS)}, got {numeric!r}")
    if numeric == "fixed":
        files = c_source_fixed(controller, plant, dt_s)
    else:
        files = c_source(controller, plant, dt_s)
    return {**files, **host_main()}


def build_host(files: dict, folder) -> Path:
    """Write ``files`` into ``folder`` and compile them: the program's path.
    :class:`LinkError` with the compiler's message when it fails or there is none."""
    cc = shutil.which("cc")
    if cc is None:
        raise LinkError("software in the loop needs a C compiler (cc) on this machine")
    folder = Path(folder)
    for name, text in files.items():
        (folder / name).write_text(text)
    exe = folder / "qcar_host"
    sources = [str(folder / n) for n in files if n.endswith(".c")]
    proc = subprocess.run([cc, *CFLAGS, "-o", str(exe), *sources, "-lm"],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        raise LinkError(f"the exported controller did not compile: {proc.stderr.strip()}")
    return exe


@dataclass
class LoopRun:
    """A run with the controller outside the process: the bed's results, the link's counts,
    the command the controller sent for each sample (NaN where none arrived in time) and the
    command the bed applied (N, before its current limit: the sample's own, or the last one
    held, or 0 while switched off)."""

    results: Results
    stats: LinkStats
    transport: str
    numeric: str
    commands_n: np.ndarray = field(default_factory=lambda: np.zeros(0))
    applied_n: np.ndarray = field(default_factory=lambda: np.zeros(0))


def lockstep(bed: SteppedBed, link, stats: LinkStats, timeout_s: float = ANSWER_TIMEOUT_S,
             progress=None, progress_every: int = 1000
             ) -> tuple[int, bool, np.ndarray, np.ndarray]:
    """Step ``bed`` against the controller on ``link``:
    ``(n_done, diverged, commands, applied)`` (as :class:`LoopRun`'s).

    Per sample: sense, send ``MEAS`` k (flags: on, first, held), wait for ``CMD`` k, apply it
    (0 N while off; the last command held when none came within ``timeout_s``), actuate.
    ``progress(done, total)`` is called every ``progress_every`` samples.
    """
    reader = P.FrameReader(accept={P.HELLO_ACK, P.CMD, P.BYE_ACK})
    handshake(link, reader, bed.inp.loop.dt_s, bed.n, stats)
    book = CommandBook(bed.n, bed.inp.on)
    pending: list = []
    applied_prev = 0.0
    n_done, diverged = bed.n, False
    for k in range(bed.n):
        m = bed.sense(k)
        link.write(P.meas(k, book.flags(k), m, applied_prev))
        stats.sent += 1
        got = None
        while got is None:
            f = wait_frame(link, reader, P.CMD, timeout_s, pending)
            if f is None:
                break
            if f.sample == k:
                got = f
            else:
                stats.late += 1
        applied_prev, ok = bed.actuate(k, book.settle(k, got, stats))
        if progress is not None and (k + 1) % progress_every == 0:
            progress(k + 1, bed.n)
        if not ok:
            n_done, diverged = k + 1, True
            break
    goodbye(link, reader, bed.n, stats)
    stats.take_reader(reader)
    return n_done, diverged, book.commands, book.applied


def run_sil(controller, *, transport: str = "pipe", numeric: str = "float",
            timeout_s: float = ANSWER_TIMEOUT_S, progress=None, **sim) -> LoopRun:
    """Run ``controller``'s exported C against the bed; ``sim`` as :func:`qcar_web.simulate`
    (same defaults).  ``transport``: ``"pipe"`` (the program's stdin/stdout) or ``"tcp"``
    (it connects to the bed on loopback).  :class:`LinkError` with the reason when the
    program cannot be built or run the loop; ``ValueError`` for bad arguments.
    ``progress(done, total)``: samples stepped, every 1000."""
    if transport not in TRANSPORTS:
        raise ValueError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
    inp = prepare_simulation(controller, **sim)
    files = export_files(controller, inp.plant, inp.loop.dt_s, numeric)
    stats = LinkStats()
    with tempfile.TemporaryDirectory(prefix="qcar-sil-") as tmp:
        exe = build_host(files, tmp)
        bed = SteppedBed(inp)
        srv = None
        if transport == "tcp":
            srv = tcp_listener()
            srv.settimeout(timeout_s)
            args = [str(exe), "tcp", "127.0.0.1", str(srv.getsockname()[1])]
            proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE)
        else:
            proc = subprocess.Popen([str(exe)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE)
        link = None
        try:
            if srv is not None:
                try:
                    conn, _ = srv.accept()
                except socket.timeout as exc:
                    raise LinkError("the controller program did not connect") from exc
                conn.settimeout(None)
                link = TcpTransport(conn)
            else:
                link = FdTransport(proc.stdout.fileno(), proc.stdin.fileno(), owns=False)
            n_done, diverged, commands, applied = lockstep(bed, link, stats, timeout_s,
                                                           progress)
        finally:
            if link is not None and srv is not None:
                link.close()
            if srv is not None:
                srv.close()
            end_process(proc)
    res = bed.results(n_done, diverged)
    return LoopRun(res, stats, transport, numeric, commands[:n_done], applied[:n_done])


def dac_codes(res: Results) -> np.ndarray:
    """The D/A converters' integer codes of a bed-mode run (n, 3)."""
    return np.rint(res.dac_voltages / res.actuator.dac_lsb_v).astype(np.int64)


def compare(loop_res: Results, ref: Results) -> dict:
    """How a loop run differs from the in-process run: the D/A codes (equal, how many
    samples differ), the plant states' largest difference relative to their peak, and each
    run's attenuation and peak phase current."""
    n = min(len(loop_res.t), len(ref.t))
    a, b = loop_res.state[:n], ref.state[:n]
    peak = np.max(np.abs(b), axis=0)
    peak[peak == 0] = 1.0
    rel = float(np.max(np.abs(a - b) / peak)) if n else 0.0
    out = {"samples": int(n), "same_length": len(loop_res.t) == len(ref.t),
           "state_rel_diff": rel}
    if not ref.ideal:
        diff = np.any(dac_codes(loop_res)[:n] != dac_codes(ref)[:n], axis=1)
        out["dac_codes_identical"] = not bool(diff.any())
        out["dac_samples_differing"] = int(diff.sum())
    for name, r in (("loop", loop_res), ("simulated", ref)):
        try:
            out[f"{name}_attenuation_pct"] = float(r.attenuation_pct)
        except ValueError:
            out[f"{name}_attenuation_pct"] = None
        out[f"{name}_peak_current_a"] = (float(np.max(np.abs(r.phase_currents)))
                                         if len(r.t) else 0.0)
    return out


def main(controller_key: str, *, out=None, transport: str = "pipe", numeric: str = "float",
         duration_s: float = 10.0, ideal: bool = False, as_json: bool = False) -> int:
    """``python -m qcar_web sil``: run the kind's default design in the loop, compare it with
    :func:`qcar_web.simulate`'s run, print the counts; ``out``: the run as traces CSV."""
    import json
    import sys

    from ..kinds import KINDS
    from ..record import traces_text
    from ..simulation import simulate

    if controller_key not in KINDS:
        print(f"qcar_web sil: unknown controller {controller_key!r}; known: "
              f"{', '.join(KINDS)}", file=sys.stderr)
        return 2
    ctrl = KINDS[controller_key].cls()
    try:
        lr = run_sil(ctrl, transport=transport, numeric=numeric, duration_s=duration_s,
                     ideal=ideal)
    except (LinkError, ValueError) as exc:
        print(f"qcar_web sil: {exc}", file=sys.stderr)
        return 2
    cmp = compare(lr.results, simulate(ctrl, duration_s=duration_s, ideal=ideal))
    report = {"controller": controller_key, "transport": transport, "numeric": numeric,
              "duration_s": duration_s, "ideal": ideal, "link": lr.stats.summary(),
              "against_simulate": cmp}
    if out is not None:
        Path(out).write_text(traces_text(lr.results, [
            "software in the loop: " + json.dumps(
                {"controller": controller_key, "transport": transport, "numeric": numeric,
                 "lost": lr.stats.lost, "bad_frames": lr.stats.bad_frames},
                separators=(",", ":")),
            "design: " + json.dumps({"controller": controller_key, "design": repr(ctrl)},
                                    separators=(",", ":"))]))
    if as_json:
        print(json.dumps(report, indent=2))
        return 0
    s = lr.stats
    print(f"{controller_key} ({s.controller}, {s.numeric}) over {transport}: "
          f"{len(lr.results.t)} samples, {s.received} commands, {s.lost} lost, {s.late} late, "
          f"{s.bad_frames} bad frames; the controller counted {s.board_frames} frames, "
          f"{s.board_bad} bad")
    line = f"against qw.simulate: states differ by {cmp['state_rel_diff']:.3g} of their peak"
    if "dac_codes_identical" in cmp:
        line += (", D/A codes identical" if cmp["dac_codes_identical"] else
                 f", D/A codes differ in {cmp['dac_samples_differing']} samples")
    print(line)

    def fmt(v, unit):
        return "n/a" if v is None else f"{v:.2f} {unit}"

    print(f"attenuation {fmt(cmp['loop_attenuation_pct'], '%')} in the loop, "
          f"{fmt(cmp['simulated_attenuation_pct'], '%')} simulated; peak phase current "
          f"{fmt(cmp['loop_peak_current_a'], 'A')} / {fmt(cmp['simulated_peak_current_a'], 'A')}")
    if out is not None:
        print(f"wrote {out}")
    return 0
