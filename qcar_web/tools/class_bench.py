"""The teacher's live view under a class: the server CPU it adds per student.

``python -m qcar_web.tools.class_bench [--students 60] [--seconds 30] [--store
both|sqlite|redis] [--room-lesson] [--json PATH]`` starts gunicorn with 2 workers (the
project's gunicorn.conf.py, loopback) with the room store in a fresh SQLite file or in a
redis-server of its own (``QCAR_ROOMS_REDIS_URL``: only the rooms move to Redis, the cache
stays on disk), and a room of ``students`` students, each with a design of its own; ``both``
(the default) runs SQLite, then Redis.  With ``--room-lesson`` the room has a lesson of its own
near the size cap (:func:`bench_lesson`) and every student's page is on its first step, so each
report reads and checks it (figures under ``<store>+room-lesson``).  Phase 1: every student
posts the push poll once a second (what a page in a room sends without the live view).  Phase
2: the same, plus each student's live poll every 3 s (its report: the room read, the
evaluation's cache hit, the throttle; a new name every 30 s so reports are saved, not only
checked) and the teacher's grid poll every 3 s.  The server's CPU (gunicorn's process tree,
from ``/proc``) is read over each phase, with the redis-server's own CPU counted as the
server's too; the live view's cost per student is the difference over the span, as a share of
one core and as a share of the server's CPU in phase 1.  Writes each store's figures side by
side under ``stores`` in ``bench-results/class-live.json`` (or ``--json``; a store not run
keeps its last figures there); asserts nothing.  The issue's budget: at most 5 % of the
server's CPU per student.
"""
from __future__ import annotations

import argparse
import json
import os
import secrets
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ..params import DEFAULTS
from . import perf

LIVE_S, PUSH_S, RENAME_S = 3.0, 1.0, 30.0


def _callback(client, output: str):
    return next(cb for cb in client.callbacks if output in cb.output)


def _member(port, data, name=None, gain=None):
    client = perf.DashClient("127.0.0.1", port)
    client.load()
    client.values.setdefault("room-store", {})["data"] = data
    if name is not None:
        client.values.setdefault("room-name", {})["value"] = name
    if gain is not None:
        client.values.setdefault("design-store", {})["data"] = {
            "controller": "leadlag", "params": {**DEFAULTS, "ll-gain": gain}}
    return client


def _loop(fire, period_s, stop, record, offset_s=0.0):
    next_t = time.monotonic() + offset_s
    stop.wait(offset_s)
    while not stop.is_set():
        t0 = time.perf_counter()
        try:
            fire()
            record(time.perf_counter() - t0, None)
        except Exception as exc:                         # counted, never raised
            record(time.perf_counter() - t0, repr(exc)[:120])
        next_t += period_s
        stop.wait(max(0.0, next_t - time.monotonic()))


def _redis(work: str) -> tuple[subprocess.Popen, str]:
    port = perf.free_port()
    proc = subprocess.Popen(["redis-server", "--port", str(port), "--bind", "127.0.0.1",
                             "--save", "", "--appendonly", "no", "--dir", work],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    import redis

    r = redis.Redis(port=port)
    for _ in range(100):
        try:
            r.ping()
            break
        except redis.ConnectionError:
            time.sleep(0.05)
    return proc, f"redis://127.0.0.1:{port}/0"


def _store_cpu_s(redis_proc) -> float:
    """CPU seconds of the bench's redis-server (0 with the SQLite store, which runs inside
    the workers and is counted with them)."""
    return 0.0 if redis_proc is None else perf.tree_cpu_s(redis_proc.pid) or 0.0


def bench_lesson() -> str:
    """A lesson file near the size cap (:data:`.lessons.MAX_LESSON_BYTES`): as many steps of
    long text, a goal and three hints each, as fit."""
    from ..ui.viewmodels import lessons

    step = {"title": "A step " + "t" * 90, "controller": "leadlag",
            "params": {"ll-gain": 5.0}, "text": "x" * 590,
            "goal": {"check": "attenuation_pct >= 30 and peak_current_a <= 4", "text": "y" * 590,
                     "hints": ["h" * 590] * 3}}
    doc = {"format": lessons.FORMAT, "version": lessons.VERSION, "title": "Bench",
           "steps": [step] * lessons.MAX_STEPS}
    while len(json.dumps(doc).encode("utf-8")) > lessons.MAX_LESSON_BYTES:
        doc["steps"] = doc["steps"][:-1]
    return json.dumps(doc)


def _phase(with_live: bool, pupils: list, teacher, grid, proc, redis_proc, seconds: float,
           recorder) -> dict:
    """One measured phase: every student's push poll (and, ``with_live``, the live report
    and the teacher's grid) for ``seconds``; the server's CPU over it (gunicorn's process
    tree and the redis-server when there is one)."""
    stop = threading.Event()
    threads = []
    for k, (c, lc, push, live) in enumerate(pupils):
        def fire_push(c=c, push=push):
            c.fire(push, ["room-poll.n_intervals"])
        threads.append(threading.Thread(target=_loop, daemon=True, args=(
            fire_push, PUSH_S, stop, recorder("push"), (k % 10) / 10)))
        if with_live:
            def fire_live(lc=lc, live=live, k=k):
                if int(time.monotonic() / RENAME_S) % 2:       # renamed: a save
                    lc.values["room-name"]["value"] = f"S{k:02d}b"
                else:
                    lc.values["room-name"]["value"] = f"S{k:02d}"
                lc.fire(live, ["room-live-poll.n_intervals"])
            threads.append(threading.Thread(target=_loop, daemon=True, args=(
                fire_live, LIVE_S, stop, recorder("live"), (k % 30) / 10)))
    if with_live:
        def fire_grid():
            teacher.fire(grid, ["room-live-poll.n_intervals"])
        threads.append(threading.Thread(target=_loop, daemon=True, args=(
            fire_grid, LIVE_S, stop, recorder("grid"))))
    for t in threads:
        t.start()
    time.sleep(2.0)
    cpu0, t0 = perf.tree_cpu_s(proc.pid), time.monotonic()
    store0 = _store_cpu_s(redis_proc)
    time.sleep(seconds)
    cpu1, span = perf.tree_cpu_s(proc.pid), time.monotonic() - t0
    store1 = _store_cpu_s(redis_proc)
    stop.set()
    for t in threads:
        t.join(10)
    return {"gunicorn_cpu_s": cpu1 - cpu0, "store_cpu_s": store1 - store0,
            "server_cpu_s": cpu1 - cpu0 + store1 - store0, "span_s": span,
            "server_cores_busy": (cpu1 - cpu0 + store1 - store0) / span}


def _live_view_figures(out: dict, lat: dict, students: int) -> None:
    """What the live view adds, from the two phases in ``out``, and the latencies in ``lat``
    (ms by request kind), into ``out``."""
    added = out["with_live_view"]["server_cores_busy"] - \
        out["push_polls_only"]["server_cores_busy"]
    out["live_view_added_cores"] = added
    out["live_view_pct_of_a_core_per_student"] = 100.0 * added / students
    base = out["push_polls_only"]["server_cores_busy"]
    out["live_view_pct_of_push_poll_cpu_per_student"] = (
        100.0 * added / base / students if base > 0 else None)
    for kind, v in lat.items():
        out[f"{kind}_requests"] = {
            "n": len(v), "p50_ms": float(np.percentile(v, 50)) if v else None,
            "p95_ms": float(np.percentile(v, 95)) if v else None}


def class_bench(students: int = 60, seconds: float = 30.0, use_redis: bool = False,
                room_lesson: bool = False) -> dict:
    from ..ui.server.classlive import class_grid
    from ..ui.server.rooms import make_rooms

    work = tempfile.mkdtemp(prefix="qcar-class-bench-")
    env = {"QCAR_CACHE_DIR": os.path.join(work, "cache"), "QCAR_ROOMS_DIR": work}
    store_keys = ("REDIS_URL", "QCAR_ROOMS_REDIS_URL", "QCAR_ROOMS_DIR")
    saved = {k: os.environ.get(k) for k in store_keys}
    redis_proc = None
    for k in ("REDIS_URL", "QCAR_ROOMS_REDIS_URL"):     # the cache stays on disk
        os.environ.pop(k, None)
    if use_redis:
        redis_proc, env["QCAR_ROOMS_REDIS_URL"] = _redis(work)
    os.environ.update({k: v for k, v in env.items() if k in store_keys})
    port = perf.free_port()
    proc = perf.start_gunicorn(port, 2, env)
    out = {"students": students, "workers": 2, "store": "redis" if use_redis else "sqlite",
           "room_lesson": room_lesson,
           "seconds_per_phase": seconds, "live_period_s": LIVE_S, "push_period_s": PUSH_S,
           "cpus": os.cpu_count(), "load_average_1min_at_start": os.getloadavg()[0]}
    try:
        perf.wait_http(port)
        rooms = make_rooms(env)
        code, key = rooms.create("bench")
        if room_lesson:                     # every student on step 1 of the room's own lesson
            out["room_lesson_bytes"] = rooms.set_lesson(code, key, bench_lesson())["bytes"]
        lat = {"push": [], "live": [], "grid": []}
        errors, lock = [], threading.Lock()

        def recorder(kind):
            def record(dt, err):
                with lock:
                    lat[kind].append(dt * 1e3)
                    if err:
                        errors.append(err)
            return record

        pupils = []
        for k in range(students):
            data = {"code": code, "role": "student", "student": secrets.token_urlsafe(16),
                    "seen": 0}
            # the page's two polls on two connections (a browser keeps several open)
            c = _member(port, data, name=f"S{k:02d}", gain=round(3.0 + 0.2 * k, 3))
            lc = _member(port, data, name=f"S{k:02d}", gain=round(3.0 + 0.2 * k, 3))
            if room_lesson:
                lc.values.setdefault("lesson-store", {})["data"] = ["room", 1]
            live = _callback(lc, "room-live-store.data")
            lc.fire(live, ["room-live-poll.n_intervals"])     # its evaluation, made once
            pupils.append((c, lc, _callback(c, "room-board.children"), live))
        teacher = _member(port, {"code": code, "role": "teacher", "key": key, "seen": 0,
                                 "board": -1})
        grid = _callback(teacher, "room-live-store.data")

        out["push_polls_only"] = _phase(False, pupils, teacher, grid, proc, redis_proc, seconds,
                                        recorder)
        with lock:
            for v in lat.values():
                v.clear()
        out["with_live_view"] = _phase(True, pupils, teacher, grid, proc, redis_proc, seconds,
                                       recorder)
        _live_view_figures(out, lat, students)
        out["errors"] = len(errors)
        out["error_samples"] = errors[:5]
        _v, rows = class_grid(rooms, code, key)
        out["students_on_the_grid"] = len(rows)
        if room_lesson:
            out["students_on_the_room_lesson"] = sum(r["lesson"] == "room" for r in rows)
    finally:
        perf.stop(proc)
        if redis_proc is not None:
            redis_proc.terminate()
            redis_proc.wait(10)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        shutil.rmtree(work, ignore_errors=True)
    out["load_average_1min_at_end"] = os.getloadavg()[0]
    out["budget"] = "at most 5 % of the server's CPU per student (issue 29)"
    return out


def _merge(path: Path, runs: dict) -> dict:
    """The results file with ``runs`` (``{store: figures}``) put under ``stores``, beside the
    figures of a store not run now (kept from the file, also from its one-store layout)."""
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {}
    stores = old.get("stores") if isinstance(old.get("stores"), dict) else (
        {old["store"]: old} if isinstance(old.get("store"), str) else {})
    return {"budget": "at most 5 % of the server's CPU per student (issue 29)",
            "stores": {**stores, **runs}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web.tools.class_bench")
    ap.add_argument("--students", type=int, default=60)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--store", choices=("both", "sqlite", "redis"), default="both",
                    help="the room store: SQLite, a redis-server of its own "
                         "(QCAR_ROOMS_REDIS_URL), or both in turn")
    ap.add_argument("--redis", action="store_const", const="redis", dest="store",
                    help="the same as --store redis")
    ap.add_argument("--room-lesson", action="store_true",
                    help="every student on the room's own lesson (a file near the 64 KB cap)")
    ap.add_argument("--json", default=str(perf.ROOT / "bench-results" / "class-live.json"))
    args = ap.parse_args(argv)
    runs = {}
    for store in ("sqlite", "redis") if args.store == "both" else (args.store,):
        res = runs[store + ("+room-lesson" if args.room_lesson else "")] = class_bench(
            args.students, args.seconds, store == "redis", args.room_lesson)
        share = res["live_view_pct_of_push_poll_cpu_per_student"]
        print(f"{res['students']} students, rooms in {res['store']}: the live view adds "
              f"{res['live_view_added_cores']:.3f} cores "
              f"({res['live_view_pct_of_a_core_per_student']:.2f} % of a core per student, "
              f"{'-' if share is None else f'{share:.2f}'} % of the push polls' CPU per "
              f"student); live p95 {res['live_requests']['p95_ms']:.1f} ms, grid p95 "
              f"{res['grid_requests']['p95_ms']:.1f} ms, errors {res['errors']}, "
              f"{res['students_on_the_grid']} on the grid")
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_merge(path, runs), indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
