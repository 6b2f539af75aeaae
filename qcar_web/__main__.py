"""Command line: ``python -m qcar_web report [--json] [--eps-sweep]``, ``bench``, ``perf``
``montecarlo`` (:mod:`qcar_web.tools.montecarlo_bench`), ``sil`` and ``hil`` (the exported
controller in the loop, :mod:`qcar_web.loop_in`).

``report`` prints the reproduction table of :mod:`qcar_web.report` (``--json``: the data as
JSON; ``--eps-sweep``: also the sliding-mode guard sweep of Figs. 20-22).  ``bench`` runs
:mod:`qcar_web.tools.bench` and ``perf`` :mod:`qcar_web.tools.perf` (service level), imported
only when asked for.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys


def _report(args) -> int:
    from . import report
    data = report.reproduce()
    if args.eps_sweep:
        data["smc_eps_sweep"] = report.eps_sweep()
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
        return 0
    print(report.format_table(data))
    if args.eps_sweep:
        print("\nSliding mode, test-bed mode, eps sweep (Figs. 20-22):")
        print(report.format_eps_table(data["smc_eps_sweep"]))
    return 0


def _bench(args) -> int:
    try:
        bench = importlib.import_module("qcar_web.tools.bench")
    except ModuleNotFoundError as exc:
        if exc.name not in (None, "qcar_web.tools.bench"):
            raise
        print("qcar_web bench: the benchmark module qcar_web.tools.bench is not installed",
              file=sys.stderr)
        return 2
    result = bench.main(args.args)
    return int(result or 0)


def _sil(args) -> int:
    from .loop_in import sil
    return sil.main(args.controller, out=args.out, transport=args.transport,
                    numeric=args.numeric, duration_s=args.duration, ideal=args.ideal,
                    as_json=args.json)


def _hil(args) -> int:
    from .loop_in import hil
    return hil.main(args.port, baud=args.baud, controller_key=args.controller,
                    duration_s=args.duration, out=args.out, as_json=args.json,
                    deadline_us=args.deadline_us)


def main(argv=None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the subcommand, return the exit code."""
    parser = argparse.ArgumentParser(prog="python -m qcar_web",
                                     description="Quarter-car active-suspension test bed.")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="reproduction table: model vs thesis")
    rep.add_argument("--json", action="store_true", help="print the data as JSON")
    rep.add_argument("--eps-sweep", action="store_true",
                     help="add the sliding-mode eps sweep 0.002 ... 0.009")
    rep.set_defaults(func=_report)
    ben = sub.add_parser("bench", help="time each controller's 10 s run")
    ben.add_argument("args", nargs=argparse.REMAINDER, help="passed to qcar_web.tools.bench.main")
    ben.set_defaults(func=_bench)
    prf = sub.add_parser("perf",
                         help="service benchmarks of issue 5 (latency, payload, load, startup)")
    prf.add_argument("args", nargs=argparse.REMAINDER, help="passed to qcar_web.tools.perf.main")
    prf.set_defaults(func=lambda a: int(importlib.import_module(
        "qcar_web.tools.perf").main(a.args) or 0))
    mcb = sub.add_parser("montecarlo", help="time the Monte Carlo batch (1000 samples x 10 s)")
    mcb.add_argument("args", nargs=argparse.REMAINDER,
                     help="passed to qcar_web.tools.montecarlo_bench.main")
    mcb.set_defaults(func=lambda a: int(importlib.import_module(
        "qcar_web.tools.montecarlo_bench").main(a.args) or 0))
    from .kinds import KINDS
    sil = sub.add_parser("sil", help="software in the loop: the exported C controller, "
                         "compiled, closes the simulated bed's loop")
    sil.add_argument("--controller", default="leadlag", choices=tuple(KINDS),
                     help="controller kind (its default design)")
    sil.add_argument("--out", help="write the run as the dashboard's traces CSV")
    sil.add_argument("--transport", default="pipe", choices=("pipe", "tcp"))
    sil.add_argument("--numeric", default="float", choices=("float", "fixed"),
                     help="the export: double or Q-format fixed point")
    sil.add_argument("--duration", type=float, default=10.0, help="run length, s")
    sil.add_argument("--ideal", action="store_true", help="ideal sensors, no converters")
    sil.add_argument("--json", action="store_true", help="print the report as JSON")
    sil.set_defaults(func=_sil)
    hil = sub.add_parser("hil", help="hardware in the loop: the bed in real time against a "
                         "board on a serial port, with deadline accounting")
    hil.add_argument("--port", required=True, help="serial port, e.g. /dev/ttyACM0")
    hil.add_argument("--baud", type=int, default=1_000_000)
    hil.add_argument("--controller", default="leadlag", choices=tuple(KINDS),
                     help="the design the board runs (its sample period, the run's setup)")
    hil.add_argument("--duration", type=float, default=10.0, help="run length, s")
    hil.add_argument("--deadline-us", type=float, default=None,
                     help="answer deadline after each frame, us (default 0.8 of a period)")
    hil.add_argument("--out", help="write the run as the dashboard's traces CSV")
    hil.add_argument("--json", action="store_true", help="print the report as JSON")
    hil.set_defaults(func=_hil)
    for name, module, text in (
            ("pageweight", "pageweight", "bytes of a first page load and a reload (Chromium)"),
            ("classdrill", "classdrill", "a class of 40 on nginx + two app instances")):
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("args", nargs=argparse.REMAINDER,
                         help=f"passed to qcar_web.tools.{module}.main")
        cmd.set_defaults(func=lambda a, m=module: int(importlib.import_module(
            f"qcar_web.tools.{m}").main(a.args) or 0))
    argv = sys.argv[1:] if argv is None else list(argv)
    # their options belong to their own parsers
    if argv and argv[0] in ("bench", "perf", "montecarlo", "pageweight", "classdrill"):
        args = parser.parse_args(argv[:1])
        args.args = argv[1:]
    else:
        args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
