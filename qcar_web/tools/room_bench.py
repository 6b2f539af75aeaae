"""Class-room load: does a room of polling students slow the teacher's slider down?

``python -m qcar_web.tools.room_bench [--students 60] [--seconds 40] [--json PATH]`` starts gunicorn
with 2 workers (the project's gunicorn.conf.py, loopback, the rooms in a fresh SQLite file),
measures 60 slider changes of the lead-lag gain alone (the client's wall time of the chain:
state sync, then figures, as :class:`qcar_web.tools.perf.DashClient` replays them), then again while
``students`` clients each post the room's poll callback once a second (the fastest the page
polls: no back-off) and the teacher pushes a design every 10 s.  Writes the figures to
``bench-results/room.json`` (or ``--json``); asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import secrets
import shutil
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ..params import DEFAULTS
from . import perf


def measure_chain(port: int, n: int = 60, seed: int = 3) -> dict:
    """``n`` changes of the lead-lag gain, one after the other: the client's wall time of the
    chain (state sync, then figures), which includes any queueing behind the room's polls."""
    client = perf.DashClient("127.0.0.1", port)
    client.load()
    client.change("controller", "value", "leadlag")
    rng = random.Random(seed)
    times = [client.change(perf.param_dom_id(perf.SLIDER), "value",
                           round(rng.uniform(*perf.SLIDER_RANGE), 5))[0] * 1e3
             for _ in range(n)]
    return {"n": n, "p50_ms": float(np.percentile(times, 50)),
            "p95_ms": float(np.percentile(times, 95)), "max_ms": float(np.max(times))}


def _poll_callback(client):
    return next(cb for cb in client.callbacks if "room-board.children" in cb.output)


def _joined(port, code):
    client = perf.DashClient("127.0.0.1", port)
    client.load()
    client.values.setdefault("room-store", {})["data"] = {
        "code": code, "role": "student", "student": secrets.token_urlsafe(16), "seen": 0}
    return client, _poll_callback(client)


def _student(port, code, stop, record):
    client, cb = _joined(port, code)
    next_t = time.monotonic()
    while not stop.is_set():
        t0 = time.perf_counter()
        try:
            client.fire(cb, ["room-poll.n_intervals"])
            record(time.perf_counter() - t0, None)
        except Exception as exc:                       # counted, never raised
            record(time.perf_counter() - t0, repr(exc)[:120])
            try:
                client, cb = _joined(port, code)
            except Exception:                          # the server is gone: stop
                return
        next_t += 1.0
        stop.wait(max(0.0, next_t - time.monotonic()))


def room_bench(students: int = 60, seconds: float = 40.0) -> dict:
    from ..ui.server.rooms import SqliteRooms

    work = tempfile.mkdtemp(prefix="qcar-room-bench-")
    env = {"QCAR_CACHE_DIR": os.path.join(work, "cache"), "QCAR_ROOMS_DIR": work}
    env_saved = os.environ.get("REDIS_URL")
    os.environ.pop("REDIS_URL", None)
    port = perf.free_port()
    proc = perf.start_gunicorn(port, 2, env)
    out = {"students": students, "workers": 2, "poll_period_s": 1.0, "cpus": os.cpu_count(),
           "load_average_1min_at_start": os.getloadavg()[0]}
    try:
        perf.wait_http(port)
        measure_chain(port, n=30, seed=4)              # warm both workers first
        out["alone"] = measure_chain(port)
        rooms = SqliteRooms(os.path.join(work, "rooms.sqlite3"))
        code, key = rooms.create("bench")
        lat, errors, lock = [], [], threading.Lock()

        def record(dt, err):
            with lock:
                lat.append(dt * 1e3)
                if err:
                    errors.append(err)
        stop = threading.Event()
        threads = [threading.Thread(target=_student, args=(port, code, stop, record), daemon=True)
                   for _ in range(students)]
        for t in threads:
            t.start()
        pusher_stop = threading.Event()

        def pusher():
            g = 5.0
            while not pusher_stop.wait(10.0):
                g = 12.0 if g == 5.0 else 5.0
                rooms.push(code, key, "leadlag", dict(DEFAULTS, **{"ll-gain": g}))
        pt = threading.Thread(target=pusher, daemon=True)
        pt.start()
        time.sleep(3.0)
        t0 = time.monotonic()
        with lock:
            n_before = len(lat)
        out["with_students"] = measure_chain(port, seed=5)   # new values: no cache hits
        remaining = seconds - (time.monotonic() - t0)
        if remaining > 0:
            time.sleep(remaining)
        with lock:
            polls = lat[n_before:]
            span = time.monotonic() - t0
        stop.set()
        pusher_stop.set()
        for t in threads:
            t.join(10)
        out["polls"] = {"n": len(polls), "per_s": len(polls) / span,
                        "p50_ms": float(np.percentile(polls, 50)) if polls else None,
                        "p95_ms": float(np.percentile(polls, 95)) if polls else None,
                        "errors": len(errors), "error_samples": errors[:5]}
    finally:
        perf.stop(proc)
        if env_saved is not None:
            os.environ["REDIS_URL"] = env_saved
        shutil.rmtree(work, ignore_errors=True)
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    out["target"] = "slider change p95 <= 100 ms with the room polling"
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web.tools.room_bench")
    ap.add_argument("--students", type=int, default=60)
    ap.add_argument("--seconds", type=float, default=40.0)
    ap.add_argument("--json", default=str(perf.ROOT / "bench-results" / "room.json"))
    args = ap.parse_args(argv)
    res = room_bench(args.students, args.seconds)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    a, w = res["alone"], res["with_students"]
    print(f"slider change alone: p50 {a['p50_ms']:.1f} ms, p95 {a['p95_ms']:.1f} ms")
    print(f"with {res['students']} students polling: p50 {w['p50_ms']:.1f} ms, p95 "
          f"{w['p95_ms']:.1f} ms; polls {res['polls']['per_s']:.1f}/s, p95 "
          f"{res['polls']['p95_ms']:.1f} ms, errors {res['polls']['errors']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
