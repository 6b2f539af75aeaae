"""Benchmarks of the simulation backend: ``python -m qcar_web bench [--json PATH]``.

Prints the median wall time of a 10 s, 1 kHz run for every controller (test-bed mode with
the full actuator and sensor model, and ideal mode), both for ``simulate`` (design + run) and
for ``run`` on an already designed loop, and the ratio against python-control's
``forced_response`` on the same linear closed loop (lead-lag, ideal mode), measured in the
same process.  Figures go to stdout and to a JSON file; nothing here asserts a time.
"""
from __future__ import annotations

import json
import os
import platform
import time

import control
import numpy as np

from ..engine import discretize
from ..kinds import CONTROLLERS, KINDS
from ..linearloop import closed_loop
from ..loopform import LoopForm
from ..plant import QuarterCar
from ..road import CamRoad
from ..simulation import run, simulate


def _times_ms(fn, repeat: int) -> tuple[float, float]:
    """Median and best of ``repeat`` timed calls, ms, after one warm call (compilation and
    caches are not what is measured).  The best is the figure least disturbed by a shared
    machine; the median what a user sees."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3), float(np.min(times) * 1e3)


def _median_ms(fn, repeat: int) -> float:
    return _times_ms(fn, repeat)[0]


def linear_closed_loop(loop: LoopForm, plant: QuarterCar, dt_s: float) -> control.StateSpace:
    """The ideal-mode sampled loop of plant + linear controller as one python-control system.

    Inputs ``[r_k, r_k+1]`` (road velocity at both ends of a sample, the kernel's first-order
    hold), output xs' (:func:`qcar_web.linearloop.closed_loop`), for timing and checks.
    """
    cl = closed_loop(loop, discretize(plant, dt_s))
    return control.ss(cl.a, cl.b, cl.c, np.zeros((1, 2)), dt_s)


def bench(duration_s: float = 10.0, repeat: int = 30) -> dict:
    """Measure and return the figures (see module docstring)."""
    plant = QuarterCar()
    road = CamRoad()
    out = {"duration_s": duration_s, "repeat": repeat, "machine": platform.machine(),
           "cpus": os.cpu_count(), "python": platform.python_version(), "controllers": {}}
    t0 = time.perf_counter()
    simulate(None, duration_s=0.1)
    out["first_call_s_incl_compile_or_cache_load"] = time.perf_counter() - t0
    for key, cls in CONTROLLERS.items():
        ctrl = cls()
        loop = ctrl.loop(plant, 1e-3)
        row = {}
        for mode, ideal in (("testbed", False), ("ideal", True)):
            lim = KINDS[key].limit_in_ideal
            for what, fn in (
                    ("simulate", lambda c=ctrl, i=ideal, li=lim: simulate(
                        c, road=road, duration_s=duration_s, ideal=i, limit_in_ideal=li)),
                    ("run", lambda lp=loop, i=ideal, li=lim: run(
                        lp, road, plant, duration_s, i, limit_in_ideal=li))):
                row[f"{what}_{mode}_ms"], row[f"{what}_{mode}_best_ms"] = _times_ms(fn, repeat)
        out["controllers"][key] = row
    # reference: python-control on the same linear loop (lead-lag, ideal)
    loop = CONTROLLERS["leadlag"]().loop(plant, 1e-3)
    sys = linear_closed_loop(loop, plant, 1e-3)
    n = round(duration_s / 1e-3)
    t = np.arange(n) * 1e-3
    _, rdot = road.profile(np.arange(n + 1) * 1e-3)
    u = np.vstack([rdot[:-1], rdot[1:]])
    fr_ms = _median_ms(lambda: control.forced_response(sys, T=t, U=u), max(5, repeat // 3))
    ours = _median_ms(lambda: run(loop, road, plant, duration_s, True,
                                  schedule=((0.0, True),)), repeat)
    ref = control.forced_response(sys, T=t, U=u).outputs
    got = run(loop, road, plant, duration_s, True, schedule=((0.0, True),)).sprung_velocity
    out["forced_response"] = {"python_control_ms": fr_ms, "kernel_run_ms": ours,
                              "speedup": fr_ms / ours,
                              "max_abs_difference_m_s": float(np.max(np.abs(ref - got)))}
    return out


def format_bench(res: dict) -> str:
    """Human-readable table of :func:`bench` output."""
    lines = [f"10 s run at 1 kHz, median of {res['repeat']} (ms); "
             f"first call {res['first_call_s_incl_compile_or_cache_load']:.2f} s",
             f"{'controller':10s} {'simulate tb':>12s} {'run tb':>8s} {'simulate id':>12s} "
             f"{'run id':>8s}"]
    for key, r in res["controllers"].items():
        lines.append(f"{key:10s} {r['simulate_testbed_ms']:12.2f} {r['run_testbed_ms']:8.2f} "
                     f"{r['simulate_ideal_ms']:12.2f} {r['run_ideal_ms']:8.2f}")
    fr = res["forced_response"]
    lines.append("python-control forced_response, same lead-lag loop: "
                 f"{fr['python_control_ms']:.2f} ms"
                 f" vs kernel {fr['kernel_run_ms']:.2f} ms -> {fr['speedup']:.1f}x"
                 f" (max |diff| {fr['max_abs_difference_m_s']:.1e} m/s)")
    return "\n".join(lines)


def write_figures(path: str, res: dict, text: str) -> None:
    """Print a benchmark's table and write its figures as JSON to ``path``."""
    print(text)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as fh:
        json.dump(res, fh, indent=2)
    print(f"written {path}")


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m qcar_web bench", description=__doc__)
    ap.add_argument("--json", default="bench-results/backend.json", help="where to write figures")
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args(argv)
    res = bench(repeat=args.repeat)
    write_figures(args.json, res, format_bench(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
