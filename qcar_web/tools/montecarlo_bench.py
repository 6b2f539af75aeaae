"""Benchmark of the Monte Carlo batch: ``python -m qcar_web montecarlo [--n N] [--json PATH]``.

Times :func:`qcar_web.batch.monte_carlo` with 1000 samples (default) of a 10 s, 1 kHz
test-bed run on the 3.5 Hz cam for every controller, spread ``ms`` 30 %, ``k`` 10 %, ``c_inv``
10 %: the median and best of a few calls after a warm one (compilation is not measured), on
all of numba's threads and on one (the ratio is the parallel speed-up on this machine), with
the CPU seconds each call took over all threads and the machine's load average at the start
(a shared machine inflates the wall times, not the CPU seconds), and beside them one single
10 s test-bed run of the same controller (:func:`qcar_web.simulate`, median of 200): the
ratio is the study's cost in single runs (issue 26's target: at most 400 on 2 threads).
Figures go to stdout and to ``bench-results/montecarlo.json``; nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numba
import numpy as np

from ..batch import DEFAULT_SPREAD, monte_carlo
from ..kinds import CONTROLLERS
from ..simulation import simulate
from .bench import _times_ms


def bench(n: int = 1000, repeat: int = 5) -> dict:
    out = {"n": n, "duration_s": 10.0, "mode": "test bed", "spread": DEFAULT_SPREAD,
           "repeat": repeat, "cpus": os.cpu_count(), "threads": numba.get_num_threads(),
           "threading_layer": None, "machine": platform.machine(),
           "python": platform.python_version(), "load_average_at_start": os.getloadavg(),
           "controllers": {}}
    full = numba.get_num_threads()
    for key, cls in CONTROLLERS.items():
        ctrl = cls()
        row = {}
        for label, threads in (("parallel", full), ("one_thread", 1)):
            numba.set_num_threads(threads)
            c0 = time.process_time()
            med, best = _times_ms(lambda c=ctrl: monte_carlo(c, n=n, seed=0), repeat)
            row[f"{label}_median_s"] = round(med / 1e3, 4)
            row[f"{label}_best_s"] = round(best / 1e3, 4)
            # CPU seconds of all threads per call: the work, whatever else the machine runs
            row[f"{label}_cpu_s"] = round((time.process_time() - c0) / (repeat + 1), 4)
        numba.set_num_threads(full)
        simulate(ctrl, duration_s=10.0)
        one, _ = _times_ms(lambda c=ctrl: simulate(c, duration_s=10.0), 200)
        row["single_run_median_ms"] = round(one, 4)
        row["study_in_single_runs"] = round(row["parallel_median_s"] * 1e3 / one, 0)
        row["speedup"] = round(row["one_thread_median_s"] / row["parallel_median_s"], 2)
        out["controllers"][key] = row
    try:
        out["threading_layer"] = numba.threading_layer()
    except ValueError:
        pass
    return out


def celery_bench(n: int = 100_000, chunk_size: int = 10_000) -> dict:
    """``n`` samples of the lead-lag study through one celery worker (prefork, one child;
    Debian's redis-server, both started here on loopback) against the same study run here in
    chunks of the same size, with the phases of one chunk run here: where the time goes."""
    import shutil
    import tempfile
    from pathlib import Path

    from .. import batch
    from .classdrill import Proc, celery_worker, redis, wait_worker

    ctrl = CONTROLLERS["leadlag"]()
    out = {"n": n, "chunk_size": chunk_size, "controller": "leadlag",
           "numba_threads": numba.get_num_threads(), "load_average_at_start": os.getloadavg()}
    study = batch.make_study(ctrl, n, None, 0)
    phases: dict = {}
    batch.run_study(study, 0, 100)                        # compiled before timing
    t = time.perf_counter()
    batch.run_study(study, 0, chunk_size, timings=phases)
    out["one_chunk_here_s"] = round(time.perf_counter() - t, 3)
    out["one_chunk_phases_s"] = {k: round(v, 4) for k, v in phases.items()}
    t = time.perf_counter()
    local = monte_carlo(ctrl, n=n, seed=0, chunk_size=chunk_size)
    out["here_s"] = round(time.perf_counter() - t, 2)
    folder = Path(tempfile.mkdtemp(prefix="qcar-mc-celery-"))
    procs: list[Proc] = []
    try:
        rp, port, _ = redis(folder, "redis", False)
        procs.append(rp)
        env = dict(os.environ, REDIS_URL=f"redis://127.0.0.1:{port}/0",
                   QCAR_SECRET_KEY="bench-" + "k" * 40, QCAR_CACHE_DIR=str(folder / "cache"),
                   QCAR_JOBS_DIR=str(folder / "jobs"))
        worker = celery_worker(folder, env)
        procs.append(worker)
        client = wait_worker(env["REDIS_URL"], worker, 300)
        batch.monte_carlo_celery(client, ctrl, n=200, chunk_size=100, seed=1)   # warm
        t = time.perf_counter()
        remote = batch.monte_carlo_celery(client, ctrl, n=n, chunk_size=chunk_size, seed=0,
                                          timeout_s=3600)
        out["celery_s"] = round(time.perf_counter() - t, 2)
        client.close()
    finally:
        for p in reversed(procs):
            p.stop()
        shutil.rmtree(folder, ignore_errors=True)
    out["same_arrays"] = bool(
        np.array_equal(remote.attenuation_pct, local.attenuation_pct, equal_nan=True)
        and np.array_equal(remote.peak_current_a, local.peak_current_a))
    chunks = -(-n // chunk_size)
    out["per_sample_here_ms"] = round(out["here_s"] / n * 1e3, 4)
    out["celery_overhead_s"] = round(out["celery_s"] - out["here_s"], 2)
    out["celery_overhead_per_chunk_s"] = round(out["celery_overhead_s"] / chunks, 3)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web montecarlo")
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=os.path.join("bench-results", "montecarlo.json"))
    ap.add_argument("--celery", type=int, default=0, metavar="N",
                    help="also run N samples through one celery worker (e.g. 100000)")
    args = ap.parse_args(argv)
    res = bench(args.n, args.repeat)
    for key, row in res["controllers"].items():
        print(f"{key:8s} {args.n} samples x 10 s bed: median {row['parallel_median_s']:.3f} s "
              f"(best {row['parallel_best_s']:.3f}) on {res['threads']} threads, "
              f"{row['one_thread_median_s']:.3f} s on one ({row['speedup']:.2f}x); "
              f"{row['parallel_cpu_s']:.3f} CPU s per call; one run "
              f"{row['single_run_median_ms']:.3f} ms, so the study costs "
              f"{row['study_in_single_runs']:.0f} single runs")
    print(f"load average at start: {res['load_average_at_start']}")
    if args.celery:
        c = res["celery"] = celery_bench(args.celery)
        print(f"{c['n']} samples through one celery worker: {c['celery_s']:.1f} s, here "
              f"{c['here_s']:.1f} s ({c['per_sample_here_ms']:.3f} ms a sample; same arrays: "
              f"{c['same_arrays']}); one chunk of {c['chunk_size']} here: "
              + ", ".join(f"{k} {v:.3f} s" for k, v in c["one_chunk_phases_s"].items()))
    os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
    with open(args.json, "w") as f:
        json.dump(res, f, indent=2)
    return 0
