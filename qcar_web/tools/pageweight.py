"""What a phone downloads: ``python -m qcar_web pageweight [--json PATH]``.

Starts ``python app.py`` (what ``bin/serve`` runs: no nginx, no Redis) on a free loopback port
and opens the page in Debian's headless Chromium (Selenium, ``/usr/bin/chromium``), with
Chrome's DevTools network events recorded (``goog:loggingPrefs``).  A *load* is done when the
first figures are drawn (the attenuation readout shows a %) and then no request has been in
flight for :data:`QUIET_S`.  The bytes of a load are the sum of ``encodedDataLength`` over its
``Network.loadingFinished`` events (what crossed the wire: headers and compressed bodies; a
file served from the browser's cache counts 0) and the decoded sizes beside them.

Rows: the first load in a fresh profile, then a reload (the browser's reload button), each
with compression on (as ``bin/serve`` serves) and, for comparison, ``QCAR_COMPRESS=0``.
Targets (issue 25): first load <= 2.5 MB, reload <= 150 KB.  Writes
``bench-results/pageweight.json``; asserts nothing.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from . import perf

#: The repository (app.py, bench-results/).
ROOT = Path(__file__).resolve().parents[2]
QUIET_S = 2.0
LOAD_TIMEOUT_S = 180.0
TARGETS = {"first_load_bytes": 2.5e6, "reload_bytes": 150e3}
READOUT = "attenuation-value"


def chromium(binary: str = "/usr/bin/chromium"):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options

    os.environ.setdefault("SE_OFFLINE", "true")
    options = Options()
    options.binary_location = binary
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--window-size=1280,900"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    return webdriver.Chrome(options=options)


def network_events(driver) -> list[dict]:
    out = []
    for entry in driver.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg.get("method", "").startswith("Network."):
            out.append(msg)
    return out


def _readout_shown(driver) -> bool:
    from selenium.common.exceptions import StaleElementReferenceException

    try:
        found = driver.find_elements("id", READOUT)
        return bool(found) and "%" in found[0].text
    except StaleElementReferenceException:         # redrawn between the find and the read
        return False


def record_load(driver, action) -> dict:
    """Run ``action`` (a get or a reload) and sum its network events until the page is
    drawn and quiet."""
    network_events(driver)                              # drop what came before
    action()
    events, inflight, t_quiet = [], set(), time.monotonic()
    deadline = time.monotonic() + LOAD_TIMEOUT_S
    drawn = False
    while time.monotonic() < deadline:
        new = network_events(driver)
        for e in new:
            rid = e["params"].get("requestId")
            if e["method"] == "Network.requestWillBeSent":
                inflight.add(rid)
            elif e["method"] in ("Network.loadingFinished", "Network.loadingFailed"):
                inflight.discard(rid)
        events += new
        if new or inflight:
            t_quiet = time.monotonic()
        drawn = drawn or _readout_shown(driver)
        if drawn and not inflight and time.monotonic() - t_quiet >= QUIET_S:
            break
        time.sleep(0.1)
    urls, sizes, decoded = {}, {}, {}
    for e in events:
        p = e["params"]
        if e["method"] == "Network.requestWillBeSent":
            urls[p["requestId"]] = p["request"]["url"]
        elif e["method"] == "Network.dataReceived":
            decoded[p["requestId"]] = decoded.get(p["requestId"], 0) + p.get("dataLength", 0)
        elif e["method"] == "Network.loadingFinished":
            sizes[p["requestId"]] = p.get("encodedDataLength", 0)
    rows = sorted(((urls.get(r, "?"), n, decoded.get(r, 0)) for r, n in sizes.items()),
                  key=lambda x: -x[1])
    return {"drawn": drawn, "requests": len(sizes),
            "bytes": int(sum(n for _, n, _ in rows)),
            "decoded_bytes": int(sum(d for _, _, d in rows)),
            "largest": [{"url": u.split("?")[0][-90:], "bytes": int(n), "decoded": int(d)}
                        for u, n, d in rows[:8]]}


def measure(compress: bool) -> dict:
    port = perf.free_port()
    env = dict(os.environ, PORT=str(port), HOST="127.0.0.1",
               QCAR_COMPRESS="1" if compress else "0")
    env.pop("QCAR_BEHIND_PROXY", None)
    proc = subprocess.Popen([sys.executable, "app.py"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        perf.wait_http(port, timeout_s=300.0)
        driver = chromium()
        try:
            url = f"http://127.0.0.1:{port}/"
            first = record_load(driver, lambda: driver.get(url))
            again = record_load(driver, driver.refresh)
        finally:
            driver.quit()
    finally:
        perf.stop(proc)
    return {"first_load": first, "reload": again}


def pageweight() -> dict:
    on, off = measure(True), measure(False)
    return {"served_by": "python app.py (bin/serve), loopback, headless Chromium",
            "targets": TARGETS, "compressed": on, "uncompressed": off,
            "first_load_bytes": on["first_load"]["bytes"],
            "reload_bytes": on["reload"]["bytes"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web pageweight")
    ap.add_argument("--json", default=str(ROOT / "bench-results" / "pageweight.json"))
    args = ap.parse_args(argv)
    res = pageweight()
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    for name, row in (("compressed (bin/serve)", res["compressed"]),
                      ("uncompressed (QCAR_COMPRESS=0)", res["uncompressed"])):
        f, r = row["first_load"], row["reload"]
        print(f"{name}: first load {f['bytes'] / 1e6:.2f} MB in {f['requests']} requests "
              f"({f['decoded_bytes'] / 1e6:.2f} MB decoded), reload {r['bytes'] / 1e3:.1f} KB "
              f"in {r['requests']} requests")
    print(f"targets: first load <= {TARGETS['first_load_bytes'] / 1e6:g} MB, reload <= "
          f"{TARGETS['reload_bytes'] / 1e3:g} KB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
