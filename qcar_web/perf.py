"""Service-level benchmarks of issue 5, in one run: ``python -m qcar_web perf [--json PATH]``.

Rows measured (printed and written as JSON; nothing here asserts a time):

1. one 10 s, 1 kHz run, every controller, full actuator and sensor model (median, ms);
2. a slider change -> server answer: the two Dash requests a change causes (state sync, then
   design + run + figures), with a new value each time, against ``python app.py``-equivalent
   serving (gunicorn, 1 worker) over loopback: p50/p95 ms;
3. the bytes of that answer;
4. load: ``users`` simulated users each changing a slider once a second, gunicorn with 2
   workers, loopback, for ``load_s`` seconds: p50/p95 ms, errors;
5. ``python app.py`` to the first full page (page, layout, dependencies, first figures) with
   warm compiled caches, and the first-ever start (empty numba cache).

The client speaks Dash's own protocol: it reads ``/_dash-layout`` and ``/_dash-dependencies``
and posts ``/_dash-update-component`` bodies as the renderer does (:mod:`qcar_web.ui.dashreq`,
which imports no Dash).
"""
from __future__ import annotations

import http.client
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from .bench import bench, write_figures
from .ui import dashreq, ids

ROOT = Path(__file__).resolve().parent.parent


# --- a minimal Dash client --------------------------------------------------------------------
class DashClient:
    """Holds the page's component values and replays callbacks like the renderer
    (bodies from :mod:`qcar_web.ui.dashreq`), over one keep-alive connection."""

    def __init__(self, host: str, port: int, timeout_s: float = 30.0):
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self.conn = http.client.HTTPConnection(host, port, timeout=timeout_s)
        self.values = {}
        self.callbacks = []

    def get(self, path: str) -> bytes:
        self.conn.request("GET", path)
        r = self.conn.getresponse()
        body = r.read()
        if r.status != 200:
            raise RuntimeError(f"GET {path}: HTTP {r.status}")
        return body

    def load(self):
        self.get("/")
        layout = json.loads(self.get("/_dash-layout"))
        self.callbacks = dashreq.from_json(json.loads(self.get("/_dash-dependencies")), layout)
        self.values = {cid: dict(props) for cid, props in dashreq.component_props(layout).items()}

    def fire(self, cb: dashreq.Callback, changed: list) -> tuple[dict, int]:
        """POST one callback; apply its outputs to the held values; returns (response, bytes)."""
        body = cb.body(changed=changed[0], values=self.values)
        body["changedPropIds"] = list(changed)
        self.conn.request("POST", dashreq.UPDATE, body=json.dumps(body),
                          headers={"Content-Type": "application/json"})
        r = self.conn.getresponse()
        raw = r.read()
        if r.status == 204:
            return {}, len(raw)
        if r.status != 200:
            raise RuntimeError(f"update: HTTP {r.status}: {raw[:200]!r}")
        answer = json.loads(raw)
        dashreq.apply(self.values, answer)
        return answer.get("response", {}), len(raw)

    def change(self, cid: str, prop: str, value) -> tuple[float, int]:
        """A user's change of page id ``cid``'s ``prop``: the sync callback, then whatever its
        outputs trigger that draws the figures.  Returns (seconds, bytes received)."""
        self.values.setdefault(cid, {})[prop] = value
        t0 = time.perf_counter()
        sync = next(cb for cb in self.callbacks if cb.listens_to(cid, prop))
        resp, n1 = self.fire(sync, [f"{cid}.{prop}"])
        n2 = 0
        for out_id, props in resp.items():
            for p in props:
                for cb in self.callbacks:
                    if cb is not sync and cb.listens_to(out_id, p) and "attenuation" in cb.output:
                        _, n = self.fire(cb, [f"{out_id}.{p}"])
                        n2 += n
        return time.perf_counter() - t0, n1 + n2


def param_dom_id(pid: str) -> str:
    """Page id of parameter ``pid``'s control."""
    return ids.dom_id(ids.param_id(pid))


# --- servers ------------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_http(port: int, timeout_s: float = 120.0):
    t_end = time.time() + timeout_s
    while time.time() < t_end:
        try:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
            c.request("GET", "/")
            if c.getresponse().status == 200:
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise TimeoutError(f"no HTTP answer on port {port} within {timeout_s} s")


def start_gunicorn(port: int, workers: int, env_extra=None) -> subprocess.Popen:
    env = dict(os.environ, PORT=str(port), WEB_CONCURRENCY=str(workers))
    env.setdefault("GUNICORN_THREADS", "1")
    env.update(env_extra or {})
    return subprocess.Popen([sys.executable, "-m", "gunicorn", "-c", "gunicorn.conf.py",
                             "--bind", f"127.0.0.1:{port}", "app:server"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def stop(proc: subprocess.Popen):
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def measure_changes(port: int, n: int = 60, seed: int = 1) -> dict:
    client = DashClient("127.0.0.1", port)
    client.load()
    client.change("controller", "value", "leadlag")
    rng = random.Random(seed)
    times, sizes = [], []
    for _ in range(n):
        dt, nbytes = client.change(param_dom_id("ll-gain"), "value",
                                   round(rng.uniform(1.0, 30.0), 5))
        times.append(dt * 1e3)
        sizes.append(nbytes)
    return {"n": n, "p50_ms": float(np.percentile(times, 50)),
            "p95_ms": float(np.percentile(times, 95)), "max_ms": float(np.max(times)),
            "payload_bytes_median": int(np.median(sizes)), "payload_bytes_max": int(np.max(sizes))}


def measure_load(port: int, users: int = 30, load_s: float = 30.0, seed: int = 2) -> dict:
    lat, errors, lock = [], [], threading.Lock()
    t_end = time.time() + load_s

    def user(k):
        rng = random.Random(seed * 1000 + k)
        try:
            client = DashClient("127.0.0.1", port)
            client.load()
        except Exception as exc:
            with lock:
                errors.append(f"load: {exc}")
            return
        time.sleep(rng.random())
        while time.time() < t_end:
            t0 = time.time()
            try:
                dt, _ = client.change(param_dom_id("ll-gain"), "value",
                                      round(rng.uniform(1.0, 30.0), 5))
                with lock:
                    lat.append(dt * 1e3)
            except Exception as exc:
                with lock:
                    errors.append(str(exc)[:200])
                client = DashClient("127.0.0.1", port)
                try:
                    client.load()
                except Exception:
                    pass
            time.sleep(max(0.0, 1.0 - (time.time() - t0)))

    threads = [threading.Thread(target=user, args=(k,), daemon=True) for k in range(users)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(load_s + 60)
    return {"users": users, "duration_s": load_s, "changes": len(lat),
            "p50_ms": float(np.percentile(lat, 50)) if lat else None,
            "p95_ms": float(np.percentile(lat, 95)) if lat else None,
            "max_ms": float(np.max(lat)) if lat else None,
            "errors": len(errors), "error_samples": errors[:5]}


def measure_startup(numba_cache: str | None) -> dict:
    """``python app.py`` until the page, its layout, dependencies and first figures are served."""
    port = free_port()
    env = dict(os.environ, PORT=str(port), HOST="127.0.0.1")
    if numba_cache:
        env["NUMBA_CACHE_DIR"] = numba_cache
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "app.py"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        wait_http(port)
        t_page = time.perf_counter() - t0
        client = DashClient("127.0.0.1", port)
        client.load()
        client.change("controller", "value", "leadlag")
        t_full = time.perf_counter() - t0
    finally:
        stop(proc)
    return {"page_s": t_page, "first_full_page_s": t_full}


def perf(users: int = 30, load_s: float = 30.0) -> dict:
    out = {"backend": bench(repeat=20)}
    runs = out["backend"]["controllers"]
    out["run_10s_testbed_median_ms_worst_controller"] = max(
        r["simulate_testbed_ms"] for r in runs.values())
    cache_dir = tempfile.mkdtemp(prefix="qcar-perf-cache-")
    env = {"QCAR_CACHE_DIR": cache_dir}
    port = free_port()
    proc = start_gunicorn(port, 1, env)
    try:
        wait_http(port)
        out["slider_change"] = measure_changes(port)
    finally:
        stop(proc)
    port = free_port()
    proc = start_gunicorn(port, 2, env)
    try:
        wait_http(port)
        out["load"] = measure_load(port, users=users, load_s=load_s)
    finally:
        stop(proc)
    fresh = tempfile.mkdtemp(prefix="qcar-numba-fresh-")
    out["startup_first_ever"] = measure_startup(fresh)
    out["startup_warm"] = measure_startup(fresh)
    shutil.rmtree(fresh, ignore_errors=True)
    shutil.rmtree(cache_dir, ignore_errors=True)
    return out


TARGETS = [
    ("one 10 s run, worst controller, test bed (median)",
     "run_10s_testbed_median_ms_worst_controller", 2.0, "ms"),
    ("slider change -> answer p95", ("slider_change", "p95_ms"), 80.0, "ms"),
    ("answer payload (max)", ("slider_change", "payload_bytes_max"), 250_000, "B"),
    ("load p95 (users x 1/s, 2 workers)", ("load", "p95_ms"), 300.0, "ms"),
    ("load errors", ("load", "errors"), 0, ""),
    ("python app.py -> first full page (warm)", ("startup_warm", "first_full_page_s"), 5.0, "s"),
    ("python app.py -> first full page (first ever)", ("startup_first_ever", "first_full_page_s"),
     None, "s"),
]


def format_perf(res: dict) -> str:
    lines = [f"{'what':52s} {'measured':>12s} {'target':>10s}  met"]
    for label, key, target, unit in TARGETS:
        v = res[key] if isinstance(key, str) else res[key[0]][key[1]]
        met = "-" if target is None or v is None else ("yes" if v <= target else "NO")
        vs = "n/a" if v is None else f"{v:.1f} {unit}" if isinstance(v, float) else f"{v} {unit}"
        ts = "-" if target is None else f"<= {target:g} {unit}"
        lines.append(f"{label:52s} {vs:>12s} {ts:>10s}  {met}")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m qcar_web perf", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default="bench-results/perf.json")
    ap.add_argument("--users", type=int, default=30)
    ap.add_argument("--load-s", type=float, default=30.0)
    args = ap.parse_args(argv)
    res = perf(users=args.users, load_s=args.load_s)
    write_figures(args.json, res, format_perf(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
