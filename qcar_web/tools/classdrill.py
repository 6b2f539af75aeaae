"""The class drill: ``python -m qcar_web classdrill [--students 40] [--json PATH]``.

Starts on loopback, all in a temp folder: the two Redis servers of the deployment (rooms:
``noeviction``, append-only; cache: ``allkeys-lru``, no persistence; Debian's
``redis-server``), two gunicorn masters started separately on two ports (the project's
gunicorn.conf.py, 2 sync workers each, one ``QCAR_SECRET_KEY``, ``QCAR_BEHIND_PROXY=1``) and
Debian's nginx with ``deploy/nginx.conf`` (its ``listen``, upstream list and cache folder
pointed at the drill's).  Then, through nginx only, as HTTP clients replaying the page's
callbacks (:mod:`qcar_web.ui.server.dashreq`), all from 127.0.0.1:

1. the teacher opens a room; ``students`` students join it by code (each gets its own token),
   retrying what the page would retry (a sentence that says "try again");
2. the teacher pushes a design; every student polls until it arrives;
3. every student submits under a name; an acknowledged submission is one the server said
   "Submitted as" to; the teacher's board is read at the end;

and meanwhile: one gunicorn worker of instance A is killed (SIGKILL) during the joins, the
rooms Redis is restarted once (SIGTERM, then the same port and folder: its append-only file
brings the room back) between the push and the submissions, and ``slow`` connections send a
request body to nginx at one byte a second for the whole drill while a probe loads the page
every 0.5 s.  A celery worker (prefork, as compose's ``worker``) serves the studies; after
the class, each instance asked by its own port (:mod:`.crosshost`): a study started on A is
polled to its end and a second one cancelled through B, a permalink made on A opens with the
same design on B, and two pages, one on each instance, run the same study at once.

Writes ``bench-results/classdrill.json``: joined, pushes received, acknowledged submissions
and those on the board, every 5xx with its time against the kill, the probe's page loads
(max, p95) while the slow bodies were held, the phases' durations and ``several_hosts``
(:func:`.crosshost.run`'s outcome).  Asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from ..ui.server import dashreq
from . import crosshost, perf

#: The repository (app.py, deploy/, bench-results/).
ROOT = Path(__file__).resolve().parents[2]
READY_TIMEOUT_S = 400.0
#: Hang guard of one request, s (not a target).
REQUEST_TIMEOUT_S = 30.0
RETRY_EVERY_S = 1.0
PHASE_TIMEOUT_S = 180.0
#: The rooms Redis stays down this long in its restart, s.
REDIS_DOWN_S = 2.0
#: The drill lasts at least this long, s: the slow bodies outlive nginx's 10 s body timeout.
MIN_DRILL_S = 30.0


def _free_port() -> int:
    return perf.free_port()


class Proc:
    """A subprocess in its own session, its output in a file."""

    def __init__(self, name, argv, env=None, cwd=None, folder: Path | None = None):
        self.name, self.argv, self.env, self.cwd = name, argv, env, cwd
        self.log_path = (folder or Path(tempfile.gettempdir())) / f"{name}.log"
        self.start()

    def start(self):
        self._log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(self.argv, env=self.env, cwd=self.cwd, stdout=self._log,
                                     stderr=subprocess.STDOUT, start_new_session=True)

    def stop(self, sig=signal.SIGTERM, wait_s=20.0):
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
                self.proc.wait(timeout=wait_s)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(timeout=10)
        self._log.close()

    def log_tail(self, n=3000) -> str:
        try:
            return self.log_path.read_text(errors="replace")[-n:]
        except OSError:
            return ""


def _wait_port(port: int, proc: Proc, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.proc.poll() is not None:
            raise RuntimeError(f"{proc.name} exited:\n{proc.log_tail()}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return
        except OSError:
            time.sleep(0.1)
    raise TimeoutError(f"{proc.name} not listening on {port}:\n{proc.log_tail()}")


def redis(folder: Path, name: str, persistent: bool) -> tuple[Proc, int, list]:
    port = _free_port()
    d = folder / name
    d.mkdir(parents=True, exist_ok=True)
    argv = [shutil.which("redis-server") or "redis-server", "--port", str(port), "--bind",
            "127.0.0.1", "--dir", str(d), "--protected-mode", "yes"]
    argv += (["--appendonly", "yes", "--appendfsync", "everysec", "--save", "",
              "--maxmemory", "128mb", "--maxmemory-policy", "noeviction"] if persistent else
             ["--appendonly", "no", "--save", "", "--maxmemory", "256mb",
              "--maxmemory-policy", "allkeys-lru"])
    p = Proc(name, argv, folder=folder)
    _wait_port(port, p, 30)
    return p, port, argv


def gunicorn(folder: Path, name: str, env: dict) -> tuple[Proc, int]:
    port = _free_port()
    env = dict(env, PORT=str(port))
    p = Proc(name, [sys.executable, "-m", "gunicorn", "-c", "gunicorn.conf.py", "-b",
                    f"127.0.0.1:{port}", "app:server"], env=env, cwd=ROOT, folder=folder)
    return p, port


def celery_worker(folder: Path, env: dict) -> Proc:
    """``celery -A app:celery_app worker`` (prefork, one child: a cancel stops the running
    study) on ``env``'s ``REDIS_URL``, as docker-compose.yml's ``worker``."""
    celery = str(Path(sys.executable).with_name("celery"))
    return Proc("celery-worker", [celery, "-A", "app:celery_app", "worker", "--pool=prefork",
                                  "--concurrency=1", "--without-gossip", "--without-mingle",
                                  "--loglevel=INFO", "-n", f"classdrill-{os.getpid()}@127.0.0.1"],
                env=dict(env, QCAR_WARMUP="0"), cwd=ROOT, folder=folder)


def wait_worker(redis_url: str, proc: Proc, timeout_s: float):
    """Until the worker answers a ping."""
    from ..ui.server.background import make_celery

    client = make_celery(redis_url)
    deadline = time.monotonic() + timeout_s
    while not client.control.ping(timeout=0.5):
        if proc.proc.poll() is not None or time.monotonic() > deadline:
            client.close()
            raise RuntimeError(f"the celery worker did not start:\n{proc.log_tail()}")
    return client


def nginx_conf(folder: Path, port: int, upstreams: list[int]) -> Path:
    """``deploy/nginx.conf`` for the drill: listen on ``port``, balance over ``upstreams``,
    its cache and temp folders in ``folder``."""
    text = (ROOT / "deploy" / "nginx.conf").read_text()
    up = folder / "qcar-upstream.conf"
    up.write_text("upstream qcar_web {\n" + "".join(
        f"    server 127.0.0.1:{p} max_fails=1 fail_timeout=5s;\n" for p in upstreams)
        + "    keepalive 16;\n}\n")
    text = text.replace("listen 8080;", f"listen 127.0.0.1:{port};")
    text = text.replace("include qcar-upstream.conf;", f"include {up};")
    text = re.sub(r"proxy_cache_path \S+", f"proxy_cache_path {folder / 'nginx-cache'}", text)
    text = text.replace("access_log /dev/stdout;", f"access_log {folder / 'nginx-access.log'};")
    temp = "".join(f"    {k}_temp_path {folder / ('nginx-' + k)};\n"
                   for k in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
    text = text.replace("http {\n", "http {\n" + temp, 1)
    if os.geteuid() != 0:
        text = re.sub(r"^user .*\n", "", text, flags=re.M)
    else:
        text = re.sub(r"^user .*\n", "user root;\n", text, flags=re.M)
    path = folder / "nginx.conf"
    path.write_text(text)
    return path


class Recorder:
    """Every request's (t, kind, status, seconds), thread-safe."""

    def __init__(self, t0):
        self.t0 = t0
        self.rows: list[tuple[float, str, int, float]] = []
        self.sentences: dict[str, int] = {}
        self._lock = threading.Lock()

    def said(self, what: str):
        with self._lock:
            self.sentences[what] = self.sentences.get(what, 0) + 1

    def add(self, kind, status, seconds, t_start):
        with self._lock:
            self.rows.append((t_start - self.t0, kind, status, seconds))


class Page:
    """One browser tab: holds its room store and posts the room callbacks through nginx."""

    def __init__(self, base: str, callbacks: dict, rec: Recorder):
        import requests

        self.base, self.cbs, self.rec = base, callbacks, rec
        self.s = requests.Session()
        self.store = None

    def post(self, kind: str, part: str, changed: str, overrides: dict):
        cid, prop = changed.split(".")
        cb = next(c for c in self.cbs if part in c.output and c.listens_to(cid, prop))
        body = cb.body(overrides, changed=changed)
        t = time.monotonic()
        try:
            r = self.s.post(self.base + dashreq.UPDATE, data=json.dumps(body),
                            headers={"Content-Type": "application/json"},
                            timeout=REQUEST_TIMEOUT_S)
            status = r.status_code
        except Exception:
            status, r = 599, None
        self.rec.add(kind, status, time.monotonic() - t, t)
        if r is None or status != 200:
            return {} if status == 204 else None
        if "cannot be reached" in r.text:
            self.rec.said("unreachable")
        return r.json().get("response", {})

    def text(self, out, cid, prop="children"):
        v = (out or {}).get(cid, {}).get(prop)
        return v if isinstance(v, str) else ""


def _retrying(fn, ok, deadline):
    """``fn()`` until ``ok(result)`` or the deadline; the last result."""
    while True:
        out = fn()
        if ok(out) or time.monotonic() > deadline:
            return out
        time.sleep(RETRY_EVERY_S)


def slow_body(port: int, stop: threading.Event, held: list):
    """A POST whose body comes one byte a second (nginx times it out; we reconnect)."""
    while not stop.is_set():
        try:
            s = socket.create_connection(("127.0.0.1", port), timeout=5)
            s.sendall(b"POST /_dash-update-component HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                      b"Content-Type: application/json\r\nContent-Length: 100000\r\n\r\n")
            held.append(1)
            while not stop.is_set():
                s.sendall(b" ")
                stop.wait(1.0)
        except OSError:
            stop.wait(0.5)
        finally:
            try:
                s.close()
            except Exception:
                pass


def probe(base: str, stop: threading.Event, rec: Recorder, times: list):
    import requests

    while not stop.is_set():
        t = time.monotonic()
        try:
            status = requests.get(base + "/", timeout=REQUEST_TIMEOUT_S).status_code
        except Exception:
            status = 599
        dt = time.monotonic() - t
        rec.add("probe", status, dt, t)
        times.append(dt)
        stop.wait(0.5)


def _pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q / 100 * len(xs)))] if xs else None


@dataclass
class _Stack:
    """The drill's servers on loopback, started by :func:`_start_stack`."""

    rooms: Proc
    rooms_port: int
    a: Proc
    a_port: int
    b_port: int
    nginx_port: int
    celery_client: object


def _start_stack(folder: Path, procs: list, out: dict) -> _Stack:
    """Both Redis, two gunicorn masters, a celery worker and nginx, all in ``folder``;
    each started process is appended to ``procs`` (stopped by the caller)."""
    rooms_p, rooms_port, _ = redis(folder, "rooms-redis", True)
    cache_p, cache_port, _ = redis(folder, "cache-redis", False)
    procs += [rooms_p, cache_p]
    env = dict(os.environ, QCAR_SECRET_KEY=secrets.token_hex(32), QCAR_BEHIND_PROXY="1",
               REDIS_URL=f"redis://127.0.0.1:{cache_port}/0",
               QCAR_ROOMS_REDIS_URL=f"redis://127.0.0.1:{rooms_port}/0",
               QCAR_CACHE_DIR=str(folder / "cache"), QCAR_JOBS_DIR=str(folder / "jobs"),
               WEB_CONCURRENCY="2", GUNICORN_THREADS="1")
    env.pop("QCAR_COMPRESS", None)
    a, a_port = gunicorn(folder, "gunicorn-a", env)
    b, b_port = gunicorn(folder, "gunicorn-b", env)
    worker = celery_worker(folder, env)
    procs += [a, b, worker]
    nginx_port = _free_port()
    conf = nginx_conf(folder, nginx_port, [a_port, b_port])
    nginx_bin = shutil.which("nginx") or "/usr/sbin/nginx"
    ng = Proc("nginx", [nginx_bin, "-c", str(conf), "-p", str(folder), "-g",
                        f"daemon off; pid {folder / 'nginx.pid'};"], folder=folder)
    procs.append(ng)
    t_start = time.monotonic()
    for port in (a_port, b_port):
        perf.wait_http(port, timeout_s=READY_TIMEOUT_S)
    _wait_port(nginx_port, ng, 30)
    celery_client = wait_worker(env["REDIS_URL"], worker, READY_TIMEOUT_S)
    out["startup_s"] = time.monotonic() - t_start
    return _Stack(rooms_p, rooms_port, a, a_port, b_port, nginx_port, celery_client)


def _join_all(pages: list, code: str, victim: list, t0: float, out: dict) -> list:
    """Every student joins room ``code`` at once, retrying as the page would; the worker
    ``victim`` (a pid, or none) is killed halfway: the kill's time, s after ``t0``, as a
    list of zero or one."""
    kill_at: list = []

    def join(p: Page):
        deadline = time.monotonic() + PHASE_TIMEOUT_S

        def once():
            return p.post("join", "room-store.data", "room-join.n_clicks",
                          {"room-join.n_clicks": 1, "room-code.value": code,
                           "room-store.data": p.store})
        res = _retrying(once, lambda r: bool(r and r.get("room-store")), deadline)
        if res and res.get("room-store"):
            p.store = res["room-store"]["data"]

    threads = [threading.Thread(target=join, args=(p,)) for p in pages]
    t_join = time.monotonic()
    for k, t in enumerate(threads):
        t.start()
        if k == len(pages) // 2 and victim:
            os.kill(victim[0], signal.SIGKILL)
            kill_at.append(time.monotonic() - t0)
    for t in threads:
        t.join()
    out["join_s"] = time.monotonic() - t_join
    out["joined"] = sum(1 for p in pages if p.store)
    out["killed_worker"] = {"pid": victim[0] if victim else None,
                            "t_s": kill_at[0] if kill_at else None}
    return kill_at


def _push_and_follow(teacher: Page, pages: list, design: dict, polled: threading.Event,
                     out: dict) -> list:
    """The teacher's push while every student polls once a second (until ``polled`` is
    set): the pollers' threads."""
    got: list = []

    def follow(p: Page):
        n = 0
        while not polled.is_set() and p.store:
            n += 1
            res = p.post("poll", "room-board.children", "room-poll.n_intervals",
                         {"room-poll.n_intervals": n, "room-store.data": p.store,
                          "url.search": ""})
            if res and "controller=smc" in res.get("url", {}).get("search", ""):
                p.store = res["room-store"]["data"]
                got.append(time.monotonic())
            polled.wait(1.0)
    pollers = [threading.Thread(target=follow, args=(p,), daemon=True) for p in pages]
    for t in pollers:
        t.start()
    t_push = time.monotonic()
    res = teacher.post("push", "room-status", "room-push.n_clicks",
                       {"room-push.n_clicks": 1, "room-store.data": teacher.store,
                        "design-store.data": design})
    out["push_said"] = teacher.text(res, "room-status")
    deadline = time.monotonic() + PHASE_TIMEOUT_S
    while len(got) < out["joined"] and time.monotonic() < deadline:
        time.sleep(0.2)
    out["push_s"] = (max(got) - t_push) if got else None
    out["received_push"] = len(got)
    return pollers


def _submit_all(pages: list, design: dict, stack: _Stack, t0: float, out: dict) -> list:
    """Every joined student submits under a name while the rooms Redis restarts once,
    halfway: the names the server acknowledged."""
    acked = []

    def submit(k: int, p: Page):
        deadline = time.monotonic() + PHASE_TIMEOUT_S

        def once():
            return p.post("submit", "room-submit-status", "room-submit.n_clicks",
                          {"room-submit.n_clicks": 1, "room-name.value": f"Student {k}",
                           "room-store.data": p.store, "design-store.data": design})
        res = _retrying(once, lambda r: p.text(r, "room-submit-status").startswith(
            ("Submitted as", "Not submitted:")), deadline)
        if p.text(res, "room-submit-status").startswith("Submitted as"):
            acked.append(f"Student {k}")
    threads = [threading.Thread(target=submit, args=(k, p))
               for k, p in enumerate(pages) if p.store]
    t_sub = time.monotonic()
    for k, t in enumerate(threads):
        t.start()
        if k == len(threads) // 2:
            # its append-only file brings the room back
            t_r = time.monotonic()
            stack.rooms.stop(signal.SIGTERM)
            time.sleep(REDIS_DOWN_S)
            stack.rooms.start()
            _wait_port(stack.rooms_port, stack.rooms, 30)
            out["rooms_redis_restart"] = {"t_s": t_r - t0, "down_s": time.monotonic() - t_r}
    for t in threads:
        t.join()
    out["submit_s"] = time.monotonic() - t_sub
    return acked


def _summarize(out: dict, rec: Recorder, kill_at: list, held: list, probe_times: list
               ) -> None:
    """The requests' outcomes into ``out``: 5xx (inside and outside the kill's window),
    the probe's page loads while the slow bodies were held, latency by kind."""
    errors = [{"t_s": round(t, 3), "kind": k, "status": s}
              for t, k, s, _ in rec.rows if s >= 500]
    out["requests"] = len(rec.rows)
    out["said_unreachable"] = rec.sentences.get("unreachable", 0)
    out["errors_5xx"] = errors
    out["errors_5xx_outside_kill"] = [
        e for e in errors if not kill_at or not (kill_at[0] - 0.5 <= e["t_s"] <=
                                                 kill_at[0] + 5.0)]
    out["slow_body"] = {"connections_opened": len(held),
                        "probe_page_loads": len(probe_times),
                        "probe_max_s": max(probe_times) if probe_times else None,
                        "probe_p95_s": _pct(probe_times, 95),
                        "probe_over_2s": sum(1 for x in probe_times if x > 2.0)}
    by_kind: dict = {}
    for _, k, _s, dt in rec.rows:
        by_kind.setdefault(k, []).append(dt)
    out["latency_s"] = {k: {"n": len(v), "p50": _pct(v, 50), "p95": _pct(v, 95),
                            "max": max(v)} for k, v in by_kind.items()}


def drill(students: int = 40, slow: int = 10) -> dict:
    import requests

    folder = Path(tempfile.mkdtemp(prefix="qcar-classdrill-"))
    procs: list[Proc] = []
    out: dict = {"students": students, "slow_body_connections": slow, "folder": str(folder)}
    try:
        stack = _start_stack(folder, procs, out)
        base = f"http://127.0.0.1:{stack.nginx_port}"
        cbs = dashreq.from_json(requests.get(base + "/_dash-dependencies", timeout=30).json(),
                                requests.get(base + "/_dash-layout", timeout=30).json())
        t0 = time.monotonic()
        rec = Recorder(t0)
        stop = threading.Event()
        held: list = []
        probe_times: list = []
        side = [threading.Thread(target=slow_body, args=(stack.nginx_port, stop, held),
                                 daemon=True) for _ in range(slow)]
        side.append(threading.Thread(target=probe, args=(base, stop, rec, probe_times),
                                     daemon=True))
        for t in side:
            t.start()

        # 1. the teacher opens the room; the students join (a worker of A killed meanwhile)
        teacher = Page(base, cbs, rec)
        res = teacher.post("create", "room-store.data", "room-create.n_clicks",
                           {"room-create.n_clicks": 1})
        teacher.store = (res or {}).get("room-store", {}).get("data")
        if not teacher.store:
            raise RuntimeError(f"the teacher could not open a room: {res}")
        pages = [Page(base, cbs, rec) for _ in range(students)]
        kill_at = _join_all(pages, teacher.store["code"], perf_children(stack.a.proc.pid)[:1],
                            t0, out)
        # 2. the push, followed by every student's poll; 3. the submissions
        design = {"controller": "smc", "params": perf_defaults()}
        polled = threading.Event()
        pollers = _push_and_follow(teacher, pages, design, polled, out)
        acked = _submit_all(pages, design, stack, t0, out)
        teacher.store["board"] = -1
        res = teacher.post("board", "room-board.children", "room-poll.n_intervals",
                           {"room-poll.n_intervals": 1, "room-store.data": teacher.store,
                            "url.search": ""})
        board = [o["value"] for o in (res or {}).get("room-pick", {}).get("options", [])]
        out["acknowledged"] = len(acked)
        out["on_board"] = len(set(acked) & set(board))
        out["acknowledged_missing_from_board"] = sorted(set(acked) - set(board))
        # the slow bodies are held at least past nginx's body timeout
        while time.monotonic() - t0 < MIN_DRILL_S:
            time.sleep(0.5)
        polled.set()
        stop.set()
        for t in side + pollers:
            t.join(timeout=REQUEST_TIMEOUT_S)
        out["drill_s"] = time.monotonic() - t0
        _summarize(out, rec, kill_at, held, probe_times)

        # 4. several hosts, each instance by its own port: a study started on A is polled and
        # cancelled on B, a permalink made on A opens on B (after the class: its figures
        # above are the class's alone)
        out["several_hosts"] = crosshost.run(
            crosshost.HttpHost(f"http://127.0.0.1:{stack.a_port}", REQUEST_TIMEOUT_S),
            crosshost.HttpHost(f"http://127.0.0.1:{stack.b_port}", REQUEST_TIMEOUT_S),
            timeout_s=PHASE_TIMEOUT_S, celery_client=stack.celery_client)
        stack.celery_client.close()
        return out
    finally:
        for p in reversed(procs):
            p.stop()


def perf_children(pid: int) -> list[int]:
    import psutil

    try:
        return sorted(c.pid for c in psutil.Process(pid).children())
    except psutil.NoSuchProcess:
        return []


def perf_defaults() -> dict:
    from ..params import DEFAULTS

    return dict(DEFAULTS, **{"smc-epsilon": 0.012})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web classdrill")
    ap.add_argument("--students", type=int, default=40)
    ap.add_argument("--slow", type=int, default=10, help="slow-body connections")
    ap.add_argument("--json", default=str(ROOT / "bench-results" / "classdrill.json"))
    args = ap.parse_args(argv)
    res = drill(args.students, args.slow)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    sb = res["slow_body"]
    print(f"joined {res['joined']}/{res['students']}, push received {res['received_push']}, "
          f"acknowledged {res['acknowledged']}, on the board {res['on_board']}; "
          f"5xx {len(res['errors_5xx'])} ({len(res['errors_5xx_outside_kill'])} outside the "
          f"kill); page probe under {res['slow_body_connections']} slow bodies: max "
          f"{sb['probe_max_s']:.2f} s, {sb['probe_over_2s']} over 2 s")
    sh = res["several_hosts"]
    print("several hosts: " + ", ".join(f"{k} {sh.get(k)}" for k in (
        "study_polled_on_b", "study_cancelled_on_b", "permalink_on_b",
        "twin_studies_answered", "error") if k in sh))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
