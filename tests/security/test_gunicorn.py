"""Faults and load against a real gunicorn (2 workers, the project's gunicorn.conf.py, loopback).

- a worker killed with SIGKILL under load is replaced by gunicorn, and no request fails except
  those the killed worker held (started before it was gone; at most one per client);
- a bounded soak (``QCAR_SOAK_SECONDS``, default 60 s; 10 client threads posting slider
  updates then the evaluation, as the browser does) has zero errors; its figures go to
  ``soak.json`` in the test's temp folder, or to ``bench-results/`` with ``QCAR_WRITE_BENCH=1``.

No timing is asserted: the waits are bounded polls for a state, and the request timeout is a
hang guard only.
"""
import json
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
import requests

from qcar_web.ui.server.dashreq import UPDATE, from_json
from tests.helpers import ROOT, bench_output, param_dom_id
from tests.servers import free_port

pytestmark = pytest.mark.gunicorn
WORKERS, THREADS = 2, 1
#: Hang guard of one request, s: only a request that never answers reaches it (answers take
#: milliseconds to a few seconds under this load); it is not a speed limit.
REQUEST_HANG_GUARD_S = 120
#: Bound of the polls for a state (server up, first success, worker replaced, ...), s.
STATE_WAIT_S = 120.0
SOAK_S = float(os.environ.get("QCAR_SOAK_SECONDS", "60"))
SOAK_CLIENTS = 10


class Gunicorn:
    """``gunicorn -c gunicorn.conf.py -b 127.0.0.1:<free port> app:server`` in its own session."""

    def __init__(self, tmp: Path, port: int | None = None, env: dict | None = None):
        self.port = port or free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        extra = env or {}
        env = dict(os.environ, QCAR_CACHE_DIR=str(tmp / "cache"), QCAR_JOBS_DIR=str(tmp / "jobs"),
                   WEB_CONCURRENCY=str(WORKERS), GUNICORN_THREADS=str(THREADS),
                   PORT=str(self.port), QCAR_SECRET_KEY="test-" + "s" * 40)
        env.pop("REDIS_URL", None)
        env.update(extra)
        self.log_path = tmp / "gunicorn.log"
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gunicorn", "-c", "gunicorn.conf.py",
             "-b", f"127.0.0.1:{self.port}", "app:server"],
            cwd=ROOT, env=env, stdout=self._log, stderr=subprocess.STDOUT,
            start_new_session=True)

    def wait_ready(self, timeout=STATE_WAIT_S):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError("gunicorn exited:\n" + self.log())
            try:
                if requests.get(self.url + "/", timeout=2).status_code == 200 and \
                        len(self.workers()) == WORKERS:
                    return
            except requests.RequestException:
                pass
            time.sleep(0.3)
        raise TimeoutError("gunicorn not ready:\n" + self.log())

    def workers(self) -> list[int]:
        try:
            return sorted(c.pid for c in psutil.Process(self.proc.pid).children()
                          if c.status() != psutil.STATUS_ZOMBIE)
        except psutil.NoSuchProcess:
            return []

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")[-4000:]

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=25)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)   # our own session only
                self.proc.wait(timeout=10)
        self._log.close()


@pytest.fixture
def gunicorn_server(tmp_path):
    server = Gunicorn(tmp_path)
    try:
        server.wait_ready()
        yield server
    finally:
        server.stop()


class Client:
    """The browser's two requests for a slider move: the state sync, then the evaluation."""

    def __init__(self, url):
        self.url = url
        cbs = from_json(requests.get(url + "/_dash-dependencies", timeout=10).json(),
                        requests.get(url + "/_dash-layout", timeout=10).json())
        self.sync = next(c for c in cbs if c.output.startswith("..controller.value"))
        self.evaluate = next(c for c in cbs if "loop-graph.figure" in c.output)

    def post(self, body):
        # a fresh connection per request (no keep-alive): a failure is the request's own
        return requests.post(self.url + UPDATE, data=json.dumps(body),
                             headers={"Content-Type": "application/json",
                                      "Connection": "close"}, timeout=REQUEST_HANG_GUARD_S)

    @staticmethod
    def slider_move(rng):
        controller = rng.choice(["smc", "leadlag", "lq", "fuzzy"])
        cid, value = {
            "smc": (param_dom_id("smc-epsilon"), round(rng.randrange(0, 41) * 0.0005, 4)),
            "leadlag": (param_dom_id("ll-gain", log=True),
                        round(rng.randrange(-100, 301) * 0.01, 2)),
            "lq": (param_dom_id("lq-r", log=True), round(rng.randrange(-500, 1) * 0.01, 2)),
            "fuzzy": (param_dom_id("fz-psf-widening"), round(rng.randrange(0, 61) * 0.01, 2)),
        }[controller]
        return controller, cid, value

    def one_move(self, rng, record):
        """Post one slider move then its evaluation; ``record(kind, t0, t1, error or None)``."""
        controller, pid, value = self.slider_move(rng)
        body = self.sync.body({"controller.value": controller, f"{pid}.value": value,
                               f"{param_dom_id('duration')}.value": 5.0,
                               f"{param_dom_id('switch-off')}.value": 2.5},
                              changed=f"{pid}.value")
        store = self._timed("sync", body, record,
                            lambda out: out["response"]["design-store"]["data"])
        if store is not None:
            self._timed("evaluate", self.evaluate.body({"design-store.data": store}), record,
                        lambda out: out["response"]["attenuation"]["children"])

    def _timed(self, kind, body, record, pick):
        t0 = time.monotonic()
        try:
            resp = self.post(body)
            if resp.status_code != 200:
                raise RuntimeError(f"HTTP {resp.status_code}: {resp.text[:120]}")
            if "Traceback" in resp.text:
                raise RuntimeError("traceback in the answer")
            value = pick(resp.json())
        except Exception as exc:  # every failure is counted, none is hidden
            record(kind, t0, time.monotonic(), f"{type(exc).__name__}: {str(exc)[:160]}")
            return None
        record(kind, t0, time.monotonic(), None)
        return value


def _run_load(client, n_threads, seconds, seed, records, stop=None):
    lock = threading.Lock()

    def record(kind, t0, t1, err):
        with lock:
            records.append((kind, t0, t1, err))

    def loop(i):
        rng = random.Random(seed * 100 + i)
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (stop and stop.is_set()):
            client.one_move(rng, record)

    threads = [threading.Thread(target=loop, args=(i,), daemon=True) for i in range(n_threads)]
    for t in threads:
        t.start()
    return threads


def _join(threads, timeout=2 * REQUEST_HANG_GUARD_S + 10):
    """Join the load threads (a thread ends its current move: at most two requests)."""
    deadline = time.monotonic() + timeout
    for t in threads:
        t.join(max(0.0, deadline - time.monotonic()))
    assert not any(t.is_alive() for t in threads), "load threads did not finish"


def _wait_for(condition, what, timeout=STATE_WAIT_S, every=0.1):
    """Poll ``condition()`` until true; fail naming ``what`` after ``timeout`` s (a bound on a
    hang, not a speed requirement)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout:g} s")
        time.sleep(every)


def test_killed_worker_is_replaced_and_only_its_requests_fail(gunicorn_server):
    srv = gunicorn_server
    client = Client(srv.url)
    before = srv.workers()
    assert len(before) == WORKERS
    master = psutil.Process(srv.proc.pid)   # with reuse_port each worker listens too
    listening = {c.laddr for p in [master, *master.children()] for c in p.net_connections("inet")
                 if c.status == psutil.CONN_LISTEN}
    assert listening and all(a.ip == "127.0.0.1" for a in listening), listening   # loopback only
    records, n_clients, stop = [], 10, threading.Event()
    # the load runs until the test has seen what it needs (bounded by the waits below)
    threads = _run_load(client, n_clients, 4 * STATE_WAIT_S, seed=1, records=records,
                        stop=stop)
    try:
        _wait_for(lambda: any(r[3] is None for r in records), "a request succeeding before "
                  "the kill")
        victim = before[0]
        proc = psutil.Process(victim)
        os.kill(victim, signal.SIGKILL)
        t_kill = time.monotonic()
        try:                 # returns once gunicorn has reaped it: its sockets are gone
            proc.wait(timeout=STATE_WAIT_S)
        except psutil.NoSuchProcess:
            pass
        t_gone = time.monotonic()
        _wait_for(lambda: len(srv.workers()) == WORKERS and victim not in srv.workers(),
                  "the killed worker replaced")
        t_replaced = time.monotonic()
        now = srv.workers()
        assert victim not in now and len(now) == WORKERS, (before, now, srv.log())
        _wait_for(lambda: any(r[3] is None and r[1] > t_replaced for r in records),
                  "a request succeeding after the replacement")
    finally:
        stop.set()
        _join(threads)
    failed = [r for r in records if r[3] is not None]
    ok = [r for r in records if r[3] is None]
    # only requests the victim held may fail: started before it was gone (reaped, so its
    # listening socket closed), at most one per client (each client waits for its answer)
    late = [r for r in failed if r[1] > t_gone]
    assert not late, (t_kill, t_gone, late)
    assert len(failed) <= n_clients, failed
    # ... and they fail as dropped connections (or a body cut short by the dying worker:
    # an empty or partial JSON body), never as an HTTP error answer
    odd = [r for r in failed if not any(w in r[3] for w in (
        "ConnectionError", "ChunkedEncodingError", "RemoteDisconnected", "reset by peer",
        "JSONDecodeError", "IncompleteRead"))]
    assert not odd, odd
    after = [r for r in ok if r[1] > t_replaced]
    assert after, "no request succeeded after the replacement"
    assert requests.get(srv.url + "/", timeout=10).status_code == 200
    print(f"\nkill -9 worker {victim}: {len(failed)} request(s) failed (held by it), "
          f"{len(ok)} succeeded; replaced in {t_replaced - t_kill:.2f} s by {now}")


def _pct(values, q):
    if not values:
        return None
    values = sorted(values)
    return values[min(len(values) - 1, round(q / 100 * (len(values) - 1)))]


def test_soak_under_load_has_zero_errors(gunicorn_server, tmp_path):
    srv = gunicorn_server
    client = Client(srv.url)
    records = []
    t0 = time.monotonic()
    threads = _run_load(client, SOAK_CLIENTS, SOAK_S, seed=2, records=records)
    _join(threads, SOAK_S + 2 * REQUEST_HANG_GUARD_S + 10)
    elapsed = time.monotonic() - t0
    errors = [r for r in records if r[3] is not None]
    figures = {"clients": SOAK_CLIENTS, "workers": WORKERS, "threads_per_worker": THREADS,
               "cpus": os.cpu_count(), "seconds": round(elapsed, 1), "requests": len(records),
               "requests_per_s": round(len(records) / elapsed, 1), "errors": len(errors),
               "error_samples": [r[3] for r in errors[:5]]}
    for kind in ("sync", "evaluate", "all"):
        lat = [1e3 * (r[2] - r[1]) for r in records if kind in ("all", r[0]) and r[3] is None]
        figures[kind] = {"n": len(lat), "p50_ms": round(_pct(lat, 50) or 0, 1),
                         "p95_ms": round(_pct(lat, 95) or 0, 1),
                         "max_ms": round(max(lat, default=0), 1)}
    figures["workers_alive_after"] = len(srv.workers())
    out = bench_output("soak.json", tmp_path)
    out.write_text(json.dumps(figures, indent=2) + "\n")
    print("\nsoak:", json.dumps(figures))
    assert errors == [], errors[:5]
    assert "Traceback" not in srv.log()          # nothing failed inside the workers either
    # every client finished at least one move (its sync and its evaluation), and all answered
    assert len(records) >= 2 * SOAK_CLIENTS
    assert figures["sync"]["n"] >= SOAK_CLIENTS and figures["evaluate"]["n"] >= SOAK_CLIENTS
    assert figures["workers_alive_after"] == WORKERS
    assert json.loads(out.read_text())["requests"] == len(records)
