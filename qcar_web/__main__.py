"""Command line: ``python -m qcar_web report [--json] [--eps-sweep]``, ``bench``, ``perf``
and ``montecarlo`` (:mod:`qcar_web.tools.montecarlo_bench`).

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
    argv = sys.argv[1:] if argv is None else list(argv)
    # their options belong to their own parsers
    if argv and argv[0] in ("bench", "perf", "montecarlo"):
        args = parser.parse_args(argv[:1])
        args.args = argv[1:]
    else:
        args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
