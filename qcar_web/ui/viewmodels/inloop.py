"""The "Controller in the loop" tab's views (pure, no Dash): the current design's exported C
run in the loop (:mod:`qcar_web.loop_in`) beside its simulated run.

:func:`execute` builds the design of a design store, simulates it, and runs its exported
controller in software in the loop in double and in fixed point (compiled on the server).  It
returns the overlay figure and the summary's sentences: whether the loop run is the simulated
one (D/A codes, states), and what fixed point changes.  :func:`execute_hil` does the same
against a board on a serial port, in real time, with its timing statistics.
:func:`serial_ports` lists the server's ports.  Every failure is one sentence in the view.
"""
from __future__ import annotations

import shutil

import numpy as np

from ...design import DESIGN_ERRORS, Design
from ...loop_in.link import LinkError
from ...loop_in.sil import compare, run_sil
from ...simulation import simulate
from ..plots import figures as fg


def serial_ports() -> list[str]:
    """The serial ports present on this server (pyserial's list; empty without pyserial)."""
    try:
        from serial.tools import list_ports
    except ImportError:
        return []
    return sorted(p.device for p in list_ports.comports())


def available() -> str | None:
    """None when software in the loop can run here, else why not (a sentence)."""
    if shutil.which("cc") is None:
        return ("Software in the loop needs a C compiler (cc) on the server; there is "
                "none.")
    return None


def error_view(message: str) -> dict:
    return {"error": message, "figure": fg.empty_figure(message), "summary": []}


def _pct(v) -> str:
    return "n/a" if v is None else f"{v:.2f} %"


def execute(data, progress=None) -> dict:
    """Run the design of the store ``data`` in the loop (double and fixed point) beside its
    simulation: ``{"error", "figure", "summary"}``.  ``progress(done, total)``: samples."""
    why = available()
    if why is not None:
        return error_view(why)
    design = Design.from_store(data)
    try:
        ctrl = design.build()
        design.kind.check(ctrl)
        kw = design.scenario().kwargs()
        ref = simulate(ctrl, **kw)
        n = len(ref.t)
        step = (lambda base: (lambda d, _t: progress(base + d, 2 * n))) if progress else None
        fl = run_sil(ctrl, progress=step(0) if step else None, **kw)
        fx = run_sil(ctrl, numeric="fixed", progress=step(n) if step else None, **kw)
    except LinkError as exc:
        return error_view(f"The controller could not run in the loop: {exc}")
    except DESIGN_ERRORS as exc:
        return error_view(f"This design cannot be run: {exc}")
    c = compare(fl.results, ref)
    cf = compare(fx.results, fl.results)
    s = fl.stats
    lines = [f"{design.kind.label}: the exported C, compiled on the server, closed the bed's "
             f"loop over the frame protocol for {len(fl.results.t)} samples "
             f"({s.received} commands, {s.lost} lost, {s.bad_frames} bad frames)."]
    if "dac_codes_identical" in c:
        same = ("The D/A codes are those of the simulated run, every one" if
                c["dac_codes_identical"] else
                f"The D/A codes differ from the simulated run's in "
                f"{c['dac_samples_differing']} samples")
        lines.append(f"{same}; the plant states differ by {c['state_rel_diff']:.2g} of "
                     f"their peak.")
    else:
        lines.append(f"Ideal mode (no converters): the plant states differ from the simulated "
                     f"run's by {c['state_rel_diff']:.2g} of their peak.")
    lines.append(f"Fixed point (Q-format, 32-bit): attenuation {_pct(cf['loop_attenuation_pct'])}"
                 f" against {_pct(cf['simulated_attenuation_pct'])} in double, peak phase "
                 f"current {cf['loop_peak_current_a']:.3f} A against "
                 f"{cf['simulated_peak_current_a']:.3f} A; its force commands differ by "
                 f"{float(np.nanmax(np.abs(fx.commands_n - fl.commands_n))):.2g} N at most, "
                 f"{fx.stats.saturated} samples saturated.")
    nmin = min(len(ref.t), len(fl.results.t), len(fx.results.t))
    fig = fg.inloop_figure(ref.t[:nmin], (
        ("simulated (qw.simulate)", ref.sprung_velocity[:nmin], None),
        ("C in the loop, double", fl.results.sprung_velocity[:nmin], "dash"),
        ("C in the loop, fixed point", fx.results.sprung_velocity[:nmin], "dot")),
        ref.controller_on[:nmin], title="Controller in the loop over the simulated run")
    return {"error": None, "figure": fig, "summary": lines}


def execute_hil(data, port: str, progress=None, baud: int = 1_000_000) -> dict:
    """Run the design of ``data`` in real time against the board on ``port``; its timing."""
    from ...loop_in.hil import run_hil
    from ...loop_in.transport import SerialTransport

    if port not in serial_ports():
        return error_view(f"There is no serial port {port!r} on this server.")
    design = Design.from_store(data)
    try:
        ctrl = design.build()
        kw = design.scenario().kwargs()
        link = SerialTransport(port, baud)
    except DESIGN_ERRORS as exc:
        return error_view(f"This design cannot be run: {exc}")
    except OSError as exc:
        return error_view(f"The port {port} cannot be opened: {exc}")
    try:
        run = run_hil(ctrl, link, progress=None if progress is None else
                      (lambda k, _s, _t: progress(k, round(kw["duration_s"] * 1e3))),
                      **kw)
    except (LinkError, *DESIGN_ERRORS) as exc:
        return error_view(f"The board could not run the loop: {exc}")
    finally:
        link.close()
    ref = simulate(ctrl, **kw)
    s, t = run.stats, run.timing.summary()

    def us(v):
        return "n/a" if v is None else f"{v * 1e6:.0f} us"

    lines = [f"The board on {port} ({s.controller}, {s.numeric}): {s.received} answers in "
             f"time, {s.lost} lost (held), {s.late} late, {s.bad_frames} bad frames, "
             f"{t['missed_ticks']} missed ticks.",
             f"Round trip min {us(t['round_trip_min_s'])}, median "
             f"{us(t['round_trip_p50_s'])}, p99 {us(t['round_trip_p99_s'])}, max "
             f"{us(t['round_trip_max_s'])}."]
    n = min(len(ref.t), len(run.results.t))
    fig = fg.inloop_figure(ref.t[:n], (("simulated", ref.sprung_velocity[:n], None),
                                       ("board in the loop", run.results.sprung_velocity[:n],
                                        "dash")), ref.controller_on[:n],
                           title="Board in the loop over the simulated run")
    return {"error": None, "figure": fig, "summary": lines}
