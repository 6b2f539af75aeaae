"""Service-level benchmarks, in one run: ``python -m qcar_web perf [--json PATH]``.

Rows measured (printed beside their targets and written as JSON; nothing here asserts a time):

1. one 10 s, 1 kHz run, every controller, full actuator and sensor model (median, ms);
2. a slider change: what the browser sends for it, with a new value each time, against
   gunicorn with 1 worker over loopback.  The page writes the design store, the URL and the
   permalink itself (``assets/state_sync.js``; emulated here with
   :func:`qcar_web.ui.viewmodels.views.sync_state`, the logic it copies): one request, the figures'
   callback with the new store (design + run + loop analysis + figures).  Its server time
   (gunicorn's access log, ``%(D)s``) and the client's wall time (the emulated store update
   included), p50/p95 ms.  Until issue 16's clientside state a change cost two requests, a
   state callback (p50 1.8 ms on the server) before the figures;
3. the bytes of that answer;
4. load: ``users`` locust users each changing a slider once a second against gunicorn with 2
   workers, locust on the same machine, for ``load_s`` seconds after all users started:
   locust's own p50/p95 of the chain, and its failures (:func:`measure_load`,
   ``bench/locustfile.py``, run from ``.venv-load``: ``bin/setup --load``).  Each user
   changes the slider at its own random moment of the second, as independent students; a
   second run has them all change it at the same moment every second, the worst case (what
   locust's batch spawning and ``constant_pacing`` did to every earlier run of this row);
5. ``python app.py`` to the first full page (page, layout, dependencies, first figures) with
   warm compiled caches, and the first-ever start (empty numba cache).

The clients speak Dash's own protocol: they read ``/_dash-layout`` and ``/_dash-dependencies``
and post ``/_dash-update-component`` bodies as the renderer does (:mod:`qcar_web.ui.server.dashreq`,
which imports no Dash).  Only the figures' callback is driven here; the browser also asks,
once the design has settled, for the parameter notes (:mod:`.ui.notes`, a run per live
control).  ``perf --chain`` (:mod:`.chain`) records the whole chain the browser sends in
Chromium (the figures and the deferred notes; the undo history, the pins link and the
closed *why* box are written in the page) and replays it in process, before and after.
"""
from __future__ import annotations

import csv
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
import time
from pathlib import Path

import numpy as np

from ..params import ALL_PARAMS
from ..ui import ids
from ..ui.server import dashreq
from ..ui.viewmodels import state, views
from .bench import bench, write_figures

ROOT = Path(__file__).resolve().parents[2]     # the repository (app.py, bench-results)


# --- a minimal Dash client --------------------------------------------------------------------
class DashClient:
    """Holds the page's component values and replays callbacks like the renderer
    (bodies from :mod:`qcar_web.ui.server.dashreq`), over one keep-alive connection."""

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
        # what the page's observer writes at once (assets/onscreen.js): at 1280x720 up to
        # 1920x1080 and on a phone the detail box opens below the first screen
        self.values.setdefault(ids.DETAIL_ON_SCREEN, {})["data"] = False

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

    def _value(self, cid, prop="value"):
        return self.values.get(cid, {}).get(prop)

    def write_store(self, cid: str) -> bool:
        """The page's own bookkeeping of a change of parameter control ``cid`` (page id):
        what ``assets/state_sync.js`` writes (store, URL search, permalink, the control that
        follows), computed with :func:`views.sync_state`, the server's logic it copies.  False
        when the browser hands the change to the server instead (a value the server cleans
        with a notice)."""
        trig = json.loads(cid) if cid.startswith("{") else None
        if not (isinstance(trig, dict) and trig.get("type") in (ids.PARAM, ids.PARAM_LOG)):
            return False
        values = {pid: self._value(ids.dom_id(ids.param_id(pid))) for pid in ALL_PARAMS}
        sliders = {pid: self._value(ids.dom_id(ids.log_slider_id(pid)))
                   for pid in views.LOG_PARAMS}
        controller = self._value(ids.CONTROLLER)
        r = views.sync_state(trig, self._value(ids.URL, "search"), None, controller, values,
                             sliders, self._value(ids.TABS))
        if r["notices"] or r["controller"] != controller:
            return False
        self.values.setdefault(ids.DESIGN_STORE, {})["data"] = r["store"]
        if r["search"] is not None:
            self.values.setdefault(ids.URL, {})["search"] = r["search"]
        self.values.setdefault(ids.PERMALINK, {})["href"] = "/" + state.to_query(
            r["controller"], r["store"]["params"], tab=r["tab"])
        for pid, v in r["values"].items():
            self.values[ids.dom_id(ids.param_id(pid))]["value"] = v
        for pid, v in r["sliders"].items():
            self.values[ids.dom_id(ids.log_slider_id(pid))]["value"] = v
        return True

    def change(self, cid: str, prop: str, value) -> tuple[float, int]:
        """A user's change of page id ``cid``'s ``prop``, as the browser sends it: a parameter
        control's new value is written to the store in the page (:meth:`write_store`) and
        only the figures' callback is posted; any other change (the controller, a value the
        browser hands over) posts the server's state callback first.  Returns (seconds,
        bytes received)."""
        self.values.setdefault(cid, {})[prop] = value
        t0 = time.perf_counter()
        n1 = 0
        if self.write_store(cid):
            written = {ids.DESIGN_STORE: ["data"]}
        else:
            trig = f"{cid}.{prop}"
            if cid.startswith("{"):          # the browser's hand-off of a control's value
                self.values[ids.SYNC_HANDOFF] = {"data": {"trigger": json.loads(cid), "at": 1}}
                trig = f"{ids.SYNC_HANDOFF}.data"
            sync = next(cb for cb in self.callbacks if cb.listens_to(*trig.rsplit(".", 1)))
            written, n1 = self.fire(sync, [trig])
        n2 = 0
        for out_id, props in written.items():
            for p in props:
                for cb in self.callbacks:
                    if cb.listens_to(out_id, p) and "attenuation" in cb.output:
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


#: gunicorn access-log line of :func:`start_gunicorn`'s ``access_log``: method, path, status,
#: response bytes, request time in microseconds.
ACCESS_FORMAT = "%(m)s %(U)s %(s)s %(B)s %(D)s"


def start_gunicorn(port: int, workers: int, env_extra=None,
                   access_log: str | None = None) -> subprocess.Popen:
    env = dict(os.environ, PORT=str(port), WEB_CONCURRENCY=str(workers))
    env.setdefault("GUNICORN_THREADS", "1")
    env.update(env_extra or {})
    log = ["--access-logfile", access_log, "--access-logformat", ACCESS_FORMAT] \
        if access_log else []
    return subprocess.Popen([sys.executable, "-m", "gunicorn", "-c", "gunicorn.conf.py",
                             "--bind", f"127.0.0.1:{port}", *log, "app:server"], cwd=ROOT,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def update_times_ms(access_log: str) -> list[float]:
    """Server times (ms) of the ``/_dash-update-component`` requests in an access log of
    :data:`ACCESS_FORMAT`, in order."""
    out = []
    with open(access_log, encoding="utf-8") as fh:
        for line in fh:
            parts = line.split()
            if len(parts) == 5 and parts[0] == "POST" and parts[1] == dashreq.UPDATE:
                out.append(int(parts[4]) / 1e3)
    return out


def stop(proc: subprocess.Popen):
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


#: The slider every benchmark moves, and the range of its new values.
SLIDER, SLIDER_RANGE = "ll-gain", (1.0, 30.0)


def _stats(values) -> dict:
    return {"p50_ms": float(np.percentile(values, 50)), "p95_ms": float(np.percentile(values, 95)),
            "max_ms": float(np.max(values))}


def measure_changes(port: int, access_log: str, n: int = 100, seed: int = 1) -> dict:
    """``n`` changes of the lead-lag gain, one after the other, as the browser sends them
    (:meth:`DashClient.change`: the store written in the page, one figures request): the
    chain's server time (that request's time from ``access_log``), the client's wall time
    and the answer's bytes."""
    client = DashClient("127.0.0.1", port)
    client.load()
    client.change("controller", "value", "leadlag")
    rng = random.Random(seed)
    times, sizes = [], []
    time.sleep(0.5)                                   # a log line follows its answer
    before = len(update_times_ms(access_log))
    for _ in range(n):
        dt, nbytes = client.change(param_dom_id(SLIDER), "value",
                                   round(rng.uniform(*SLIDER_RANGE), 5))
        times.append(dt * 1e3)
        sizes.append(nbytes)
    time.sleep(0.5)
    server = update_times_ms(access_log)[before:]
    if len(server) != n:
        raise RuntimeError(f"{len(server)} update requests logged for {n} changes of 1")
    return {"n": n, "requests_per_change": 1, "server": _stats(server),
            "figures_server_p50_ms": float(np.median(server)), "client": _stats(times),
            "payload_bytes_median": int(np.median(sizes)), "payload_bytes_max": int(np.max(sizes))}


#: The slider each controller's answer row moves (a default design otherwise) and the range
#: of its new values: the lead-lag gain, an LQ weight, a fuzzy width, the sliding-mode eps.
ANSWER_SLIDERS = {"leadlag": ("ll-gain", (1.0, 30.0)), "lq": ("lq-q1", (50.0, 500.0)),
                  "fuzzy": ("fz-in-width", (0.75, 1.9)), "smc": ("smc-epsilon", (0.002, 0.008))}
#: The figures callback's parts timed by :func:`measure_answers` under cProfile
#: (cumulative time per request): (label, module file suffix, function name).
ANSWER_PARTS = (
    ("design + run + figures (views.evaluate)", "ui/viewmodels/views.py", "evaluate"),
    ("tune outputs (loop view, requirements, scorecard, pins)", "ui/panels/design_panel.py",
     "tune_outputs"),
    ("readout components", "ui/panels/callbacks.py", "readout_children"),
    ("the answer as JSON (dash to_json)", "dash/_utils.py", "to_json"))


def _figures_request(app):
    """``(post(store) -> (seconds, raw bytes), callback)``: the figures callback of ``app``
    (the one writing the readout, fed by the design store) posted through Flask's test
    client, the way the renderer posts it, with the other inputs at their layout values.

    ``post(store, signatures=True, on_screen=False, scrolled_in=False)``: ``on_screen`` is
    the page's detail flag (:mod:`.ui.onscreen`; false: the box below the first screen, as
    a normal layout opens); ``scrolled_in``: the request the box's coming on screen sends
    (the same store)."""
    client = app.server.test_client()
    cbs = dashreq.discover(client)
    figures = next(cb for cb in cbs if cb.listens_to(ids.DESIGN_STORE, "data")
                   and "attenuation" in cb.output)
    values = {cid: dict(props) for cid, props in dashreq.component_props(
        client.get("/_dash-layout").get_json()).items()}

    def post(store, signatures=True, on_screen=False, scrolled_in=False):
        values[ids.DESIGN_STORE] = {"data": store}
        values[ids.DETAIL_ON_SCREEN] = {"data": on_screen}
        if not signatures:                           # a page that holds none: whole figures
            values.pop(ids.FIGURE_SIGNATURES, None)
        changed = f"{ids.DETAIL_SHOWN}.data" if scrolled_in else f"{ids.DESIGN_STORE}.data"
        body = json.dumps(figures.body(changed=changed, values=values))
        t0 = time.perf_counter()
        r = client.post(dashreq.UPDATE, data=body, content_type="application/json")
        dt = time.perf_counter() - t0
        if r.status_code != 200:
            raise RuntimeError(f"figures callback: HTTP {r.status_code}")
        dashreq.apply(values, r.get_json())
        return dt, r.data
    return post, figures


def _per_output(raw: bytes) -> dict:
    """Bytes of each output of one answer (its JSON, compact)."""
    return {f"{cid}.{prop}": len(json.dumps(v, separators=(",", ":")))
            for cid, props in json.loads(raw)["response"].items() for prop, v in props.items()}


def measure_answers(n: int = 40, seed: int = 2, profile_n: int = 10,
                    signatures: bool = True) -> dict:
    """The figures callback's answer to a slider change of each controller, in process
    (Flask's test client, no HTTP): a default design with the slider of
    :data:`ANSWER_SLIDERS` at a new value each time (no cache hits).

    The page as it opens: the detail box below the first screen (at 1280x720 up to
    1920x1080 and on a phone its top is 1300-3300 px down the page), so its flag is false
    and the answers carry no detail figure (:mod:`.ui.onscreen`).  Per controller: the
    answer's bytes (median, max, and per output), the request's time in the process
    (p50/p95 ms: Dash's dispatch, the callback, the JSON; gunicorn and the socket are not
    in it) and, from ``profile_n`` more changes under cProfile, the cumulative time per
    request of each of :data:`ANSWER_PARTS` (cProfile's overhead inflates these; they are
    for their proportions).  Then the box scrolled into view: ``scroll_in`` (the one
    request that draws the detail then: bytes, ms) and ``on_screen`` (``n`` more changes
    with the detail on screen: bytes median/max and per output, request p50/p95).
    ``signatures``: the page sends back the figures' signatures it got (:mod:`.ui.figpatch`,
    as the browser does: Patches where a figure's shape is unchanged); False: it holds none
    (every figure whole).
    """
    import cProfile
    import pstats

    from ..params import DEFAULTS
    from ..ui import create_app
    cache_dir = tempfile.mkdtemp(prefix="qcar-answers-")
    saved = os.environ.get("QCAR_CACHE_DIR")
    os.environ["QCAR_CACHE_DIR"] = cache_dir            # a fresh cache: no hits from before
    try:
        post, _ = _figures_request(create_app(background_callback_manager=None))
    finally:
        if saved is None:
            os.environ.pop("QCAR_CACHE_DIR", None)
        else:
            os.environ["QCAR_CACHE_DIR"] = saved
    rng = random.Random(seed)
    out = {}
    for controller, (pid, (lo, hi)) in ANSWER_SLIDERS.items():
        def store(value, controller=controller, pid=pid):
            return {"controller": controller, "params": {**DEFAULTS, pid: value}}
        post(store(DEFAULTS[pid]))                       # the controller selected, warm

        def changes(on_screen, store=store, lo=lo, hi=hi):
            times, sizes, raw = [], [], b""
            for _ in range(n):
                dt, raw = post(store(round(rng.uniform(lo, hi), 7)), signatures, on_screen)
                times.append(dt * 1e3)
                sizes.append(len(raw))
            return times, sizes, raw
        times, sizes, raw = changes(False)
        prof = cProfile.Profile()
        for _ in range(profile_n):
            v = round(rng.uniform(lo, hi), 7)
            prof.enable()
            post(store(v), signatures)
            prof.disable()
        stats = pstats.Stats(prof).stats
        timed = {label: 1e3 * sum(st[3] for (file, _, fn), st in stats.items()
                                  if file.endswith(suffix) and fn == name) / profile_n
                 for label, suffix, name in ANSWER_PARTS}
        dt_in, raw_in = post(store(v), signatures, True, scrolled_in=True)
        on_times, on_sizes, on_raw = changes(True)
        out[controller] = {"slider": pid, "n": n, "detail_on_screen": False,
                           "bytes_median": int(np.median(sizes)),
                           "bytes_max": int(np.max(sizes)), "bytes_per_output": _per_output(raw),
                           "request": _stats(times), "profiled_ms_per_request": timed,
                           "scroll_in": {"bytes": len(raw_in), "ms": dt_in * 1e3,
                                         "bytes_per_output": _per_output(raw_in)},
                           "on_screen": {"bytes_median": int(np.median(on_sizes)),
                                         "bytes_max": int(np.max(on_sizes)),
                                         "bytes_per_output": _per_output(on_raw),
                                         "request": _stats(on_times)}}
    out["bytes_max_any_controller"] = max(r["bytes_max"] for r in out.values())
    shutil.rmtree(cache_dir, ignore_errors=True)
    return out


#: One OpenBLAS thread, as ``python app.py`` and gunicorn.conf.py ask for (gunicorn's forked
#: workers run without OpenBLAS's threads anyway); it must be set before numpy is loaded.
SERVED_ENV = {"OPENBLAS_NUM_THREADS": "1"}


def answers_as_served(signatures: bool = True) -> dict:
    """:func:`measure_answers` in a fresh process with :data:`SERVED_ENV` (this one has
    numpy loaded already)."""
    with tempfile.TemporaryDirectory(prefix="qcar-answers-") as tmp:
        path = os.path.join(tmp, "answers.json")
        cmd = [sys.executable, "-m", "qcar_web", "perf", "--answers-only", "--json", path,
               *([] if signatures else ["--whole"])]
        subprocess.run(cmd, cwd=ROOT, env=dict(os.environ, **SERVED_ENV), check=True,
                       stdout=subprocess.DEVNULL)
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)


def format_answers(res: dict) -> str:
    """The answers' table: the page as it opens (the detail below the first screen), then
    the detail on screen, and the request that draws it when it scrolls into view."""
    def kb(row):
        return f"{row['bytes_median'] / 1e3:.1f}/{row['bytes_max'] / 1e3:.1f}"
    lines = [f"{'controller':10s} {'slider':12s} {'KB median/max':>14s} {'p50 ms':>7s} "
             f"{'p95 ms':>7s}  profiled ms/request: "
             + ", ".join(lab.split(" (")[0] for lab, _, _ in ANSWER_PARTS)]
    for key in ANSWER_SLIDERS:
        r = res[key]
        lines.append(f"{key:10s} {r['slider']:12s} {kb(r):>14s} "
                     f"{r['request']['p50_ms']:7.1f} {r['request']['p95_ms']:7.1f}  "
                     + ", ".join(f"{v:.1f}" for v in r["profiled_ms_per_request"].values()))
    lines += ["(detail box off screen, as the page opens; with it on screen:)",
              f"{'controller':10s} {'slider':12s} {'KB median/max':>14s} {'p50 ms':>7s} "
              f"{'p95 ms':>7s}  scrolled into view: KB, ms"]
    for key in ANSWER_SLIDERS:
        r = res[key]
        on, sc = r["on_screen"], r["scroll_in"]
        lines.append(f"{key:10s} {r['slider']:12s} {kb(on):>14s} {on['request']['p50_ms']:7.1f} "
                     f"{on['request']['p95_ms']:7.1f}  {sc['bytes'] / 1e3:.1f}, {sc['ms']:.1f}")
    return "\n".join(lines)


LOAD_VENV = ROOT / ".venv-load"
LOCUSTFILE = ROOT / "bench" / "locustfile.py"


def load_plan(port: int) -> dict:
    """The request body ``bench/locustfile.py`` replays (see its docstring), from the served
    app's own layout and dependencies, the lead-lag controller selected: the figures'
    callback with the design store the page writes for a new lead-lag gain, then the notes
    callback the page sends once the figures have answered.  Within
    ``values`` the page writes the value into the store as it is (checked here against
    :meth:`DashClient.write_store` at both ends and the middle)."""
    client = DashClient("127.0.0.1", port)
    client.load()
    client.change("controller", "value", "leadlag")
    cid = param_dom_id(SLIDER)
    for v in (SLIDER_RANGE[0], sum(SLIDER_RANGE) / 2, SLIDER_RANGE[1]):
        client.values[cid]["value"] = v
        if not client.write_store(cid) or client.values[ids.DESIGN_STORE]["data"]["params"][
                SLIDER] != v:
            raise RuntimeError(f"the page would not write {SLIDER} = {v} into the store as is")
    figures = next(cb for cb in client.callbacks if cb.listens_to(ids.DESIGN_STORE, "data")
                   and "attenuation" in cb.output)
    fbody = figures.body(changed=f"{ids.DESIGN_STORE}.data", values=client.values)
    fslot = next(i for i, e in enumerate(fbody["inputs"]) if e["id"] == ids.DESIGN_STORE)
    # the deferred request of the chain: the notes of the settled design (the page copies
    # the store to their trigger when the figures' answer arrives, qcar_web/ui/panels/throttle.py)
    notes = next(cb for cb in client.callbacks if cb.listens_to(ids.NOTES_TRIGGER, "data"))
    nbody = notes.body({f"{ids.NOTES_TRIGGER}.data": client.values[ids.DESIGN_STORE]["data"]},
                       changed=f"{ids.NOTES_TRIGGER}.data", values=client.values)
    return {"update_path": dashreq.UPDATE, "figures": fbody, "figures_slot": fslot,
            "notes": nbody, "param": SLIDER, "values": list(SLIDER_RANGE)}


def _locust_row(prefix: str, name: str) -> dict:
    with open(f"{prefix}_stats.csv", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            if row["Name"] == name:
                return row
    raise RuntimeError(f"locust wrote no '{name}' row")


def tree_cpu_s(pid: int) -> float | None:
    """CPU seconds (user + system) of process ``pid``, its live descendants and the children
    it has reaped (a restarted gunicorn worker), from ``/proc``; None where there is none."""
    tick = os.sysconf("SC_CLK_TCK")
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        total = sum(int(v) for v in fields[11:15]) / tick    # utime stime cutime cstime
    except (OSError, ValueError, IndexError):
        return None
    kids = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        tasks = []
    for task in tasks:                # a thread gone meanwhile, or no children file: none
        try:
            with open(f"/proc/{pid}/task/{task}/children", encoding="ascii") as fh:
                kids += [int(k) for k in fh.read().split()]
        except (OSError, ValueError):
            pass
    for kid in kids:
        total += tree_cpu_s(kid) or 0.0
    return total


#: How the load's users are phased (``bench/locustfile.py``): at random moments of each
#: second (independent students: the target's row), or all at the same moment (worst case).
LOAD_PHASES = ("random", "together")


def measure_load(port: int, users: int = 100, load_s: float = 60.0, spawn_rate: float = 20.0,
                 workdir: str | None = None, server_pid: int | None = None,
                 phase: str = "random") -> dict:
    """``users`` locust users (headless, from ``.venv-load``), each changing the slider once a
    second for ``load_s`` s after the last one started (statistics reset then): locust's own
    percentiles of the chain, its failures and the requests' counts; and where the two cores
    went over the whole locust run (ramp included): the cores the server (``server_pid``, the
    gunicorn master, and its workers) and locust used on average.  ``phase``: one of
    :data:`LOAD_PHASES`."""
    if phase not in LOAD_PHASES:
        raise ValueError(f"phase must be one of {LOAD_PHASES}, got {phase!r}")
    locust = LOAD_VENV / "bin" / "locust"
    if not locust.exists():
        raise RuntimeError("the load generator's venv is missing: run bin/setup --load")
    work = Path(workdir or tempfile.mkdtemp(prefix="qcar-load-"))
    plan = work / "plan.json"
    plan.write_text(json.dumps({**load_plan(port), "phase": phase}), encoding="utf-8")
    prefix = str(work / "locust")
    ramp_s = users / spawn_rate
    cmd = [str(locust), "-f", str(LOCUSTFILE), "--headless", "-u", str(users), "-r",
           str(spawn_rate), "-t", f"{round(ramp_s + load_s)}s", "--reset-stats",
           "--host", f"http://127.0.0.1:{port}", "--csv", prefix, "--only-summary",
           "--stop-timeout", "10", "--loglevel", "WARNING"]
    env = dict(os.environ, QCAR_LOAD_PLAN=str(plan))
    env.pop("PYTHONPATH", None)
    server0 = tree_cpu_s(server_pid) if server_pid else None
    own0 = os.times()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=work, capture_output=True, text=True,
                          timeout=ramp_s + load_s + 120)
    wall = time.perf_counter() - t0
    own1 = os.times()
    server1 = tree_cpu_s(server_pid) if server_pid else None
    cores = {"wall_s": wall,
             "locust": (own1.children_user + own1.children_system - own0.children_user
                        - own0.children_system) / wall}
    if server0 is not None and server1 is not None:
        cores["server"] = (server1 - server0) / wall
    chain = _locust_row(prefix, "slider change")
    figs = _locust_row(prefix, "figures")
    failures = []
    if os.path.exists(f"{prefix}_failures.csv"):
        with open(f"{prefix}_failures.csv", encoding="utf-8") as fh:
            failures = [f"{r['Name']}: {r['Error']} x{r['Occurrences']}"
                        for r in csv.DictReader(fh)]
    n = int(chain["Request Count"])
    return {"tool": "locust " + LOCUSTFILE.name, "users": users, "duration_s": load_s,
            "phase": phase,
            "spawn_rate_per_s": spawn_rate, "changes": n,
            "changes_per_s": float(chain["Requests/s"]),
            "p50_ms": float(chain["50%"]), "p95_ms": float(chain["95%"]),
            "p99_ms": float(chain["99%"]), "max_ms": float(chain["Max Response Time"]),
            "errors": int(chain["Failure Count"]) + int(figs["Failure Count"]),
            "requests_per_change": 2,
            "figures_p95_ms": float(figs["95%"]),
            "error_samples": failures[:5], "locust_exit_code": done.returncode,
            "cores_used": cores}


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


def perf(users: int = 100, load_s: float = 60.0) -> dict:
    out = {"backend": bench(repeat=60), "answers": answers_as_served()}
    runs = out["backend"]["controllers"]
    out["run_10s_testbed_median_ms_worst_controller"] = max(
        r["simulate_testbed_ms"] for r in runs.values())
    cache_dir = tempfile.mkdtemp(prefix="qcar-perf-cache-")
    env = {"QCAR_CACHE_DIR": cache_dir}
    port = free_port()
    access_log = os.path.join(cache_dir, "access.log")
    proc = start_gunicorn(port, 1, env, access_log=access_log)
    try:
        wait_http(port)
        out["slider_change"] = measure_changes(port, access_log)
    finally:
        stop(proc)
    port = free_port()
    proc = start_gunicorn(port, 2, env)
    try:
        wait_http(port)
        out["load"] = measure_load(port, users=users, load_s=load_s, server_pid=proc.pid)
        out["load_together"] = measure_load(port, users=users, load_s=load_s,
                                            server_pid=proc.pid, phase="together")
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
     "run_10s_testbed_median_ms_worst_controller", 0.5, "ms"),
    ("slider change: server time of the chain, p95", ("slider_change", "server", "p95_ms"),
     10.0, "ms"),
    ("slider change: client wall time, p95", ("slider_change", "client", "p95_ms"), None, "ms"),
    ("answer payload (max)", ("slider_change", "payload_bytes_max"), 60_000, "B"),
    *[(f"figures answer, {key}: {pid} change (max)", ("answers", key, "bytes_max"),
       60_000, "B") for key, (pid, _) in ANSWER_SLIDERS.items()],
    *[(f"  the same, {key}, the detail scrolled on screen", ("answers", key, "on_screen",
                                                           "bytes_max"), 60_000, "B")
      for key in ANSWER_SLIDERS],
    ("figures request in process: ll-gain, p95", ("answers", "leadlag", "request",
                                                        "p95_ms"), 8.0, "ms"),
    ("load p95 (users x 1/s, 2 workers, locust)", ("load", "p95_ms"), 300.0, "ms"),
    ("load errors", ("load", "errors"), 0, ""),
    ("load: slider changes served per s", ("load", "changes_per_s"), None, "/s"),
    ("load: cores used by gunicorn (of 2)", ("load", "cores_used", "server"), None, ""),
    ("load: cores used by locust (of 2)", ("load", "cores_used", "locust"), None, ""),
    ("load, all users in step (worst case): p95", ("load_together", "p95_ms"), None, "ms"),
    ("load, all users in step: errors", ("load_together", "errors"), None, ""),
    ("python app.py -> first full page (warm)", ("startup_warm", "first_full_page_s"), 5.0, "s"),
    ("python app.py -> first full page (first ever)", ("startup_first_ever", "first_full_page_s"),
     None, "s"),
]


def _value(res: dict, key):
    """``res[key[0]][key[1]]...``, or None when a run did not measure it."""
    v = res
    for k in ((key,) if isinstance(key, str) else key):
        if not isinstance(v, dict) or k not in v:
            return None
        v = v[k]
    return v


def targets(res: dict) -> list[dict]:
    """Each row of :data:`TARGETS` with its measurement and whether it is met (JSON)."""
    out = []
    for label, key, target, unit in TARGETS:
        v = _value(res, key)
        out.append({"what": label, "measured": v, "target": target, "unit": unit,
                    "met": None if target is None or v is None else bool(v <= target)})
    return out


def format_perf(res: dict) -> str:
    lines = [f"{'what':52s} {'measured':>12s} {'target':>10s}  met"]
    for label, key, target, unit in TARGETS:
        v = _value(res, key)
        met = "-" if target is None or v is None else ("yes" if v <= target else "NO")
        vs = "n/a" if v is None else f"{v:.1f} {unit}" if isinstance(v, float) else f"{v} {unit}"
        ts = "-" if target is None else f"<= {target:g} {unit}"
        lines.append(f"{label:52s} {vs:>12s} {ts:>10s}  {met}")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--chain" in argv:             # the browser's own chain (qcar_web.tools.chain)
        from . import chain
        return chain.main([a for a in argv if a != "--chain"])
    ap = argparse.ArgumentParser(prog="python -m qcar_web perf", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default="bench-results/perf.json")
    ap.add_argument("--users", type=int, default=100)
    ap.add_argument("--load-s", type=float, default=60.0)
    ap.add_argument("--answers-only", action="store_true",
                    help="only the figures answer per controller, in process "
                         "(written to bench-results/answers.json unless --json says where)")
    ap.add_argument("--chain", action="store_true",
                    help="the browser's own chain of a slider change, recorded in Chromium and "
                         "replayed in process (qcar_web.tools.chain; --before ROOT, --changes, "
                         "--rounds)")
    ap.add_argument("--whole", action="store_true",
                    help="with --answers-only: a page holding no figure signatures (no Patch)")
    args = ap.parse_args(argv)
    if args.answers_only:
        if any(os.environ.get(k) != v for k, v in SERVED_ENV.items()):
            # measured as the workers run: numpy's threads are fixed when it loads
            args_out = ["--answers-only", "--json", args.json, *(["--whole"] if args.whole
                                                                 else [])]
            env = dict(os.environ, **SERVED_ENV)
            os.execve(sys.executable, [sys.executable, "-m", "qcar_web", "perf", *args_out],
                      env)
        res = measure_answers(signatures=not args.whole)
        path = args.json if args.json != ap.get_default("json") else \
            "bench-results/answers.json"
        write_figures(path, res, format_answers(res))
        return 0
    res = perf(users=args.users, load_s=args.load_s)
    res["targets"] = targets(res)
    write_figures(args.json, res, format_perf(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
