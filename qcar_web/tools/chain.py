"""The browser's own chain of a slider change, recorded in Chromium and replayed in process:
``python -m qcar_web perf --chain [--before ROOT] [--changes N] [--rounds R] [--json PATH]``.

1. **Record.**  The app of each source tree (this one, and with ``--before`` another checkout,
   e.g. ``main``) is served on loopback (werkzeug, threaded, warm: :func:`qcar_web.ui.warm_up`).
   Debian's Chromium (headless, through Selenium, ``SE_OFFLINE``) opens the page; the Network
   events of Chrome DevTools (``execute_cdp_cmd("Network.enable")`` and the performance log)
   give every ``/_dash-update-component`` request the page sends, with its body and times.
   Recorded: the page's opening (its update requests until the page is quiet, and when the
   readout and the three Tune graphs were first drawn, ``performance.now()`` from navigation,
   by a watcher script added to the document before it loads), then a change of the
   lead-lag gain by its log10 slider (the keyboard, as a user's arrow key) and every update
   request it sends until quiet (no request for :data:`QUIET_S`), several times.
2. **Replay.**  The recorded chain's bodies are posted again, in order, through Flask's test
   client of a fresh app of the same tree (in its own process, ``OPENBLAS_NUM_THREADS=1`` as
   the workers run), each change with a new gain (every ``ll-gain`` of the bodies' design
   stores set to it), so each change's chain is a new design through every request the
   browser sends: the figures, the deferred notes, and whatever else the tree asks for.
   The chain's time is the sum of its requests' times; the rounds alternate the trees, so
   the machine's load falls on both alike.

Written into the JSON file given (``bench-results/perf.json`` by default) under
``browser_chain``, the rest of the file kept.  No time is asserted anywhere.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
UPDATE = "/_dash-update-component"
#: The slider the chain moves and the range of the replay's new values.
SLIDER, SLIDER_RANGE = "ll-gain", (1.0, 30.0)
#: A page is quiet after this long with no update request in flight or sent, s (the notes
#: follow the figures' answer once the page has drawn it: seconds on a loaded machine).
QUIET_S = 5.0
#: The first screen: the readout holds a figure and the three Tune graphs have data.
DRAWN_WATCH = """
(function () {
  function drawn() {
    var r = document.getElementById('attenuation-value');
    if (!r || r.textContent.indexOf('%') < 0) { return false; }
    return ['response-graph', 'current-graph', 'loop-graph'].every(function (id) {
      var g = document.querySelector('#' + id + ' .js-plotly-plot');
      return !!(g && g.data && g.data.length);
    });
  }
  var t = setInterval(function () {
    if (drawn()) { window.__qcarDrawn = performance.now(); clearInterval(t); }
  }, 20);
})();
"""

SERVE = """
import sys
from werkzeug.serving import make_server
from qcar_web.ui import create_app, warm_up
app = create_app(background_callback_manager=None)
warm_up()
srv = make_server("127.0.0.1", int(sys.argv[1]), app.server, threaded=True)
print("ready", flush=True)
srv.serve_forever()
"""

REPLAY = """
import json, random, sys, time
from qcar_web.ui import create_app, warm_up
chain, n, seed, param, lo, hi = json.load(open(sys.argv[1])), int(sys.argv[2]), \\
    int(sys.argv[3]), sys.argv[4], float(sys.argv[5]), float(sys.argv[6])
app = create_app(background_callback_manager=None)
warm_up()
client = app.server.test_client()
client.get("/")

def put(node, value):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == param and isinstance(v, (int, float)) and not isinstance(v, bool):
                node[k] = value
            else:
                put(v, value)
    elif isinstance(node, list):
        for v in node:
            put(v, value)

rng = random.Random(seed)
out = []
for _ in range(n):
    value = round(rng.uniform(lo, hi), 5)
    times, sizes, codes = [], [], []
    for body in chain:
        b = json.loads(json.dumps(body))
        put(b, value)
        data = json.dumps(b)
        t0 = time.perf_counter()
        r = client.post("/_dash-update-component", data=data, content_type="application/json")
        times.append((time.perf_counter() - t0) * 1e3)
        sizes.append(len(r.data))
        codes.append(r.status_code)
    out.append({"ms": times, "bytes": sizes, "status": codes})
print(json.dumps(out))
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(root: Path, cache: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root), QCAR_CACHE_DIR=cache,
               OPENBLAS_NUM_THREADS="1", SE_OFFLINE="true")
    env.pop("REDIS_URL", None)
    return env


def serve(root: Path, cache: str) -> tuple[subprocess.Popen, int]:
    """The app of source tree ``root`` on a free loopback port, warm (waits for it)."""
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-c", SERVE, str(port)], cwd=root,
                            env=_env(root, cache), stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, start_new_session=True)
    line = proc.stdout.readline()
    if "ready" not in line:
        proc.kill()
        raise RuntimeError(f"the app of {root} did not start")
    return proc, port


def _driver():
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options

    options = Options()
    options.binary_location = os.environ.get("CHROMIUM_BINARY", "/usr/bin/chromium")
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--window-size=1600,1200"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    driver = webdriver.Chrome(options=options)
    driver.set_script_timeout(120)
    driver.execute_cdp_cmd("Network.enable", {})
    driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": DRAWN_WATCH})
    return driver


class Network:
    """The update requests of a page, from its Network events (performance log)."""

    def __init__(self, driver):
        self.driver = driver
        self.requests = {}              # request id -> {body, sent, done}
        self.order = []

    def poll(self) -> None:
        for entry in self.driver.get_log("performance"):
            msg = json.loads(entry["message"])["message"]
            p = msg.get("params", {})
            if msg["method"] == "Network.requestWillBeSent" and UPDATE in p["request"]["url"]:
                body = p["request"].get("postData")
                if body is None:
                    try:
                        body = self.driver.execute_cdp_cmd(
                            "Network.getRequestPostData", {"requestId": p["requestId"]}
                        )["postData"]
                    except Exception:       # gone already: body unknown
                        body = "{}"
                self.requests[p["requestId"]] = {"body": json.loads(body),
                                                 "sent": p["timestamp"], "done": None}
                self.order.append(p["requestId"])
            elif msg["method"] in ("Network.loadingFinished", "Network.loadingFailed"):
                r = self.requests.get(p.get("requestId"))
                if r is not None:
                    r["done"] = p["timestamp"]
                    r["failed"] = msg["method"] == "Network.loadingFailed"

    def in_flight(self) -> int:
        return sum(1 for r in self.requests.values() if r["done"] is None)

    def quiet(self, timeout_s: float = 300.0) -> None:
        """Wait (bounded) until no request is in flight and none was sent for QUIET_S."""
        seen, since = -1, time.monotonic()
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            self.poll()
            if len(self.order) != seen or self.in_flight():
                seen, since = len(self.order), time.monotonic()
            elif time.monotonic() - since >= QUIET_S:
                return
            time.sleep(0.1)
        raise TimeoutError("the page did not become quiet")

    def take(self) -> list[dict]:
        out = [self.requests[i] for i in self.order]
        self.requests, self.order = {}, []
        return out


def _script(driver, js, default=None):
    try:
        return driver.execute_script(js)
    except Exception:                       # the page is busy or reloading
        return default


def _outputs(reqs) -> list[str]:
    return [str(r["body"].get("output", ""))[:80] for r in reqs]


def record(port: int, changes: int = 3) -> dict:
    """The page's opening and ``changes`` slider changes, as Chromium sends them."""
    from selenium.webdriver.common.keys import Keys

    driver = _driver()
    net = Network(driver)
    try:
        driver.get(f"http://127.0.0.1:{port}/")
        t_end = time.monotonic() + 300
        while _script(driver, "return window.__qcarDrawn || null") is None:
            if time.monotonic() > t_end:
                raise TimeoutError("the first screen was not drawn")
            net.poll()
            time.sleep(0.1)
        drawn_ms = float(_script(driver, "return window.__qcarDrawn"))
        net.quiet()
        opened = net.take()
        sel = ("[id='" + json.dumps({"name": SLIDER, "type": "param-log"},
                                    separators=(",", ":")) + "'] [role=slider]")
        chains = []
        for _ in range(changes):
            thumb = driver.find_element("css selector", sel)
            thumb.send_keys(Keys.ARROW_RIGHT)
            net.quiet()
            reqs = net.take()
            span = (max(r["done"] or r["sent"] for r in reqs) - min(r["sent"] for r in reqs)
                    if reqs else 0.0)
            chains.append({"requests": _outputs(reqs), "bodies": [r["body"] for r in reqs],
                           "browser_span_ms": 1e3 * span,
                           "failed": sum(bool(r.get("failed")) for r in reqs)})
    finally:
        driver.quit()
    return {"open": {"update_requests": len(opened), "requests": _outputs(opened),
                     "drawn_ms": drawn_ms},
            "changes": chains}


def replay(root: Path, chain: list[dict], n: int, seed: int, cache: str) -> list[dict]:
    """``n`` changes through the recorded ``chain`` in a fresh process of tree ``root``."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(chain, fh)
    try:
        done = subprocess.run([sys.executable, "-c", REPLAY, fh.name, str(n), str(seed),
                               SLIDER, *map(str, SLIDER_RANGE)], cwd=root, env=_env(root, cache),
                              capture_output=True, text=True, check=False, timeout=3600)
    finally:
        os.unlink(fh.name)
    if done.returncode != 0:
        raise RuntimeError(f"replay in {root} failed: {done.stderr[-1500:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def typical(chains: list[dict]) -> dict:
    """The chain most of the recorded changes sent (the latest of those): a change whose wait
    ended before a late answer's follower was sent is not the one replayed."""
    kinds = [tuple(c["requests"]) for c in chains]
    best = max(set(kinds), key=lambda k: (kinds.count(k), max(
        i for i, x in enumerate(kinds) if x == k)))
    return [c for c in chains if tuple(c["requests"]) == best][-1]


def _stats(values) -> dict:
    return {"p50_ms": float(np.percentile(values, 50)), "p95_ms": float(np.percentile(values, 95)),
            "max_ms": float(np.max(values)), "n": len(values)}


def measure(trees: dict[str, Path], changes: int = 45, rounds: int = 3,
            recorded_changes: int = 4) -> dict:
    """Record each tree's chain in Chromium, then replay them in alternating rounds."""
    cache = tempfile.mkdtemp(prefix="qcar-chain-cache-")
    out = {}
    try:
        for name, root in trees.items():
            proc, port = serve(root, os.path.join(cache, name))
            try:
                out[name] = {"root": str(root), "recorded": record(port, recorded_changes)}
            finally:
                proc.kill()
                proc.wait()
        runs = {name: [] for name in trees}
        for name in trees:
            out[name]["replayed"] = typical(out[name]["recorded"]["changes"])
        for k in range(rounds):
            for name, root in (trees.items() if k % 2 == 0 else reversed(trees.items())):
                chain = out[name]["replayed"]["bodies"]
                runs[name] += replay(root, chain, changes, seed=100 + k,
                                     cache=os.path.join(cache, f"{name}-replay-{k}"))
        for name in trees:
            rec = out[name]["recorded"]
            last = out[name].pop("replayed")
            per = np.array([r["ms"] for r in runs[name]])
            out[name]["chain"] = {
                "requests_per_change": len(last["bodies"]),
                "requests": last["requests"],
                "whole_change": _stats(per.sum(axis=1)),
                "per_request_p50_ms": [float(x) for x in np.percentile(per, 50, axis=0)],
                "answer_bytes_median": [int(x) for x in np.median(
                    np.array([r["bytes"] for r in runs[name]]), axis=0)],
                "non_200": int(sum(c != 200 for r in runs[name] for c in r["status"])),
                "recorded_chains": [c["requests"] for c in rec["changes"]],
                "browser_span_ms": [c["browser_span_ms"] for c in rec["changes"]]}
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    out["load_average"] = os.getloadavg()
    out["when"] = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    return out


def format_chain(res: dict) -> str:
    lines = []
    for name, r in res.items():
        if not isinstance(r, dict) or "chain" not in r:
            continue
        c, o = r["chain"], r["recorded"]["open"]
        lines.append(f"{name} ({r['root']}): page open {o['update_requests']} update requests, "
                     f"readout + 3 graphs drawn at {o['drawn_ms'] / 1e3:.1f} s; a change "
                     f"{c['requests_per_change']} requests, whole chain in process "
                     f"p50 {c['whole_change']['p50_ms']:.1f} ms, p95 "
                     f"{c['whole_change']['p95_ms']:.1f} ms (n {c['whole_change']['n']})")
        for req, ms, b in zip(c["requests"], c["per_request_p50_ms"], c["answer_bytes_median"],
                              strict=True):
            lines.append(f"    {ms:6.1f} ms {b / 1e3:6.1f} KB  {req[:70]}")
    lines.append(f"load average {res.get('load_average')}")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m qcar_web perf --chain", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default="bench-results/perf.json")
    ap.add_argument("--before", default=None, help="another source tree, e.g. /work/main")
    ap.add_argument("--changes", type=int, default=45, help="changes per replay round")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    trees = {"after": ROOT}
    if args.before:
        trees = {"before": Path(args.before).resolve(), "after": ROOT}
    res = measure(trees, changes=args.changes, rounds=args.rounds)
    try:
        with open(args.json, encoding="utf-8") as fh:
            whole = json.load(fh)
    except (OSError, ValueError):
        whole = {}
    whole["browser_chain"] = res
    from .bench import write_figures
    write_figures(args.json, whole, format_chain(res))
    return 0


if __name__ == "__main__":
    random.seed(0)
    raise SystemExit(main())
