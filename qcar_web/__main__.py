"""Command line: ``python -m qcar_web report [--json] [--eps-sweep]`` and ``python -m qcar_web bench``.

``report`` prints the reproduction table of :mod:`qcar_web.report` (``--json``: the data as
JSON; ``--eps-sweep``: also the sliding-mode guard sweep of Figs. 20-22).  ``bench`` runs
:mod:`qcar_web.bench`, imported only when asked for.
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
        bench = importlib.import_module("qcar_web.bench")
    except ModuleNotFoundError as exc:
        if exc.name not in (None, "qcar_web.bench"):
            raise
        print("qcar_web bench: the benchmark module qcar_web.bench is not installed",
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
    ben.add_argument("args", nargs=argparse.REMAINDER, help="passed to qcar_web.bench.main")
    ben.set_defaults(func=_bench)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
