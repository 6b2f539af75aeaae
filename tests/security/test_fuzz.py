"""Fuzz every callback of the app with malformed values, through ``/_dash-update-component``.

The callbacks are discovered from the app's own ``/_dash-dependencies``; each request body is
built like the Dash renderer builds it (output/outputs/inputs/state/changedPropIds), with the
layout's values everywhere except one input or state, which gets a malformed value and is the
trigger.  Every answer must be < 500, carry no traceback, be standard JSON (no NaN/Infinity
literals: a figure never carries them), and come at all (a hang guard stops a request that
never answers; its duration is recorded, never asserted); afterwards the app still answers
normal requests correctly.  The slowest answers go to ``fuzz.json`` in the test's temp folder,
or to ``bench-results/`` with ``QCAR_WRITE_BENCH=1``.
"""
import base64
import json
import re
import threading
import time
from urllib.parse import urlencode

import pytest

from qcar_web.kinds import CONTROLLERS
from qcar_web.params import ALL_PARAMS
from qcar_web.ui import create_app
from qcar_web.ui.server.dashreq import UPDATE, discover
from tests.helpers import bench_output, param_dom_id

#: Hang guard, s: a request with no answer after this long is reported as hung and the test
#: stops.  Only a hang trips it (answers take well under a second); speed is never asserted.
HANG_GUARD_S = 300.0
INF = float("inf")


def _deep(n):
    v = 1
    for _ in range(n):
        v = [v]
    return v


#: (label, value): sent with Python's json (NaN/Infinity as bare literals, as a hostile client
#: may; the renderer itself never sends them).
MALFORMED = [
    ("NaN literal", float("nan")), ("Infinity literal", INF), ("-Infinity literal", -INF),
    ("'NaN'", "NaN"), ("'inf'", "inf"), ("'-Infinity'", "-Infinity"), ("'1e999'", "1e999"),
    ("1e308", 1e308), ("-1e308", -1e308), ("5e-324", 5e-324), ("-1", -1), ("0", 0),
    ("None", None), ("True", True), ("False", False),
    ("[]", []), ("[1, 2, 3]", [1, 2, 3]), ("[NaN]", [float("nan")]),
    ("{}", {}), ("{'a': {'b': 1}}", {"a": {"b": 1}}),
    ("1 MB string", "x" * 1_000_000), ("''", ""), ("markup", "<script>alert(1)</script>"),
    ("400-digit int", 10 ** 400), ("60-deep list", _deep(60)), ("100-deep list", _deep(100)),
]


def _composites():
    """Structured values for the props that carry objects: every field malformed at once."""
    out = []
    for label, v in MALFORMED:
        if label in ("1 MB string",):   # 40 fields x 1 MB would only test the 413
            v = "x" * 20_000
        out.append((f"store all {label}", {"controller": v, "params": {p: v for p in ALL_PARAMS}}))
        doc = {"format": "qcar-web-design", "version": 1, "controller": v,
               "params": {p: v for p in ALL_PARAMS}}
        try:
            text = json.dumps(doc)
        except (ValueError, OverflowError):
            continue
        out.append((f"upload all {label}",
                    "data:application/json;base64," + base64.b64encode(text.encode()).decode()))
    out += [("query junk", "?controller=smc&smc-epsilon=nan&ll-gain=1e999&duration=-inf"
                           "&road=%3Cscript%3E&switch-off=1e308&lq-q0=&x=" + "y" * 3000),
            ("query huge", "?" + "a=1&" * 2000),
            ("upload not base64", "data:application/json;base64,@@@@"),
            ("upload not json", "data:application/json;base64," + base64.b64encode(
                b"\xff\xfe{not json").decode()),
            ("upload 400-digit", "data:application/json;base64," + base64.b64encode(
                b'{"format": "qcar-web-design", "params": {"duration": 1' + b"0" * 400
                + b"}}").decode())]
    return out


COMPOSITES = _composites()
#: Layout values that make a callback do its real work instead of returning no_update.
BASE = {"tabs.value": "compare", "study-run.n_clicks": 1, "compare-run.n_clicks": 1,
        "export-json.n_clicks": 1, "export-csv.n_clicks": 1, "reset.n_clicks": 1,
        "export-python.n_clicks": 1, "export-notebook.n_clicks": 1,
        "export-matlab.n_clicks": 1, "export-c.n_clicks": 1,
        "qr-toggle.n_clicks": 1, "url.href": "http://127.0.0.1:8050/", "permalink.href": "/?a=1",
        # a short run keeps the suite fast where the store is not the fuzzed value
        "design-store.data": {"controller": "smc", "params": {"duration": 2.0,
                                                              "switch-off": 1.0}}}


def _strict_json(text):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def _post(client, body, query=""):
    """``(response, seconds)``; fails the test if there is no answer within the hang guard."""
    data = json.dumps(body)  # allow_nan: bare NaN/Infinity on purpose
    answer = []

    def send():
        try:
            answer.append(client.post(UPDATE + query, data=data,
                                      content_type="application/json"))
        except BaseException as exc:
            answer.append(exc)

    worker = threading.Thread(target=send, daemon=True)
    t0 = time.perf_counter()
    worker.start()
    worker.join(HANG_GUARD_S)
    dt = time.perf_counter() - t0        # for the figures only, never asserted
    if worker.is_alive():
        pytest.fail(f"hang guard: no answer after {HANG_GUARD_S:g} s to {data[:200]}")
    if isinstance(answer[0], BaseException):
        raise answer[0]
    return answer[0], dt


def _check(resp, where, failures):
    text = resp.get_data(as_text=True)
    if resp.status_code >= 500:
        failures.append(f"{where}: {resp.status_code} {text[:200]}")
    if "Traceback" in text or 'File "' in text:
        failures.append(f"{where}: traceback text in the answer")
    if resp.status_code == 200:
        try:
            _strict_json(text)
        except ValueError as exc:
            failures.append(f"{where}: answer is not standard JSON ({exc})")


@pytest.fixture(scope="module")
def env(isolated_env):
    return isolated_env


def _normal_requests_work(client, callbacks):
    by_out = {cb.output: cb for cb in callbacks}
    sync = next(cb for o, cb in by_out.items() if o.startswith("..controller.value"))
    resp, _ = _post(client, sync.body({"url.search": "?controller=smc&smc-epsilon=0.006"},
                                      changed="url.search"))
    assert resp.status_code == 200
    store = _strict_json(resp.get_data(as_text=True))["response"]["design-store"]["data"]
    assert store["controller"] == "smc" and store["params"]["smc-epsilon"] == 0.006
    ev = next(cb for o, cb in by_out.items() if "loop-graph.figure" in o)
    resp, _ = _post(client, ev.body({"design-store.data": store}))
    out = _strict_json(resp.get_data(as_text=True))["response"]
    assert "%" in json.dumps(out["attenuation"]["children"])
    assert out["response-graph"]["figure"]["data"], "the response figure has traces"
    cmp_ = next(cb for o, cb in by_out.items() if "compare-table" in o)
    resp, _ = _post(client, cmp_.body({**BASE, "compare-design.data": store}))
    table = json.dumps(_strict_json(resp.get_data(as_text=True))["response"])
    assert table.count('"Tr"') == 1 + len(CONTROLLERS)      # header + a row per kind


def test_fuzz_every_callback_input(env, tmp_path):
    # studies registered as plain callbacks here (no manager): the same validation, in-process;
    # the background path is fuzzed below
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    # a callback on rows drawn later (a board's buttons) as once the page has drawn one
    callbacks = [cb.instance() for cb in discover(client)]
    assert len(callbacks) >= 6 and all(cb.fireable for cb in callbacks)
    _normal_requests_work(client, callbacks)
    failures, timings, n, per_cb = [], [], 0, {}
    for cb in callbacks:
        slots = [("input", c, p) for c, p in cb.inputs] + [("state", c, p) for c, p in cb.state]
        for kind, cid, prop in slots:
            key = f"{cid}.{prop}"
            values = MALFORMED + (COMPOSITES if prop in ("data", "contents", "search") else [])
            trigger = key if kind == "input" else f"{cb.inputs[0][0]}.{cb.inputs[0][1]}"
            for label, value in values:
                body = cb.body({**BASE, key: value}, changed=trigger)
                resp, dt = _post(client, body)
                n += 1
                where = f"{cb.name} <- {key} = {label}"
                timings.append((dt, where, resp.status_code))
                per_cb[cb.name] = per_cb.get(cb.name, 0.0) + dt
                _check(resp, where, failures)
    assert not failures, "\n".join(failures[:30])
    # the pattern-matching state callback was fuzzed through every parameter's control
    sync = next(cb for cb in callbacks if cb.output.startswith("..controller.value"))
    assert {(param_dom_id(p), "value") for p in ALL_PARAMS} <= set(sync.state)
    assert {(param_dom_id(p, log=True), "value") for p, s in ALL_PARAMS.items() if s.log} \
        <= set(sync.state)
    _normal_requests_work(client, callbacks)      # the app still works afterwards
    timings.sort(reverse=True)
    codes = {}
    for _, _, code in timings:
        codes[code] = codes.get(code, 0) + 1
    report = {"requests": n, "callbacks": len(callbacks), "status_counts": codes,
              "total_s": round(sum(t for t, _, _ in timings), 2),
              "seconds_per_callback": {k: round(v, 2) for k, v in per_cb.items()},
              "slowest": [{"s": round(t, 3), "request": w, "status": c}
                          for t, w, c in timings[:10]]}
    out = bench_output("fuzz.json", tmp_path)
    out.write_text(json.dumps(report, indent=2) + "\n")
    assert json.loads(out.read_text())["requests"] == n
    print(f"\nfuzz: {n} requests, slowest {timings[0][0]:.2f} s ({timings[0][1]})")
    assert n > 1000


#: A short list for the background path (each value starts a real job process).
BACKGROUND_VALUES = [("NaN literal", float("nan")), ("-1e308", -1e308), ("1 MB string",
                     "x" * 1_000_000), ("{'a': {'b': 1}}", {"a": {"b": 1}}), ("True", True)]


def test_fuzz_background_callbacks(env):
    app = create_app()
    client = app.server.test_client()
    html = client.get("/").get_data(as_text=True)
    config = json.loads(re.search(r'<script id="_dash-config" type="application/json">'
                                  r'(.*?)</script>', html, re.S).group(1))
    end_id = config["end_id"]
    background = [cb for cb in discover(client) if cb.background]
    if not background:
        pytest.skip("the app has no background callbacks")
    failures = []
    for cb in background:
        trigger = f"{cb.inputs[0][0]}.{cb.inputs[0][1]}"
        slots = [f"{c}.{p}" for c, p in cb.state] + [f"{c}.{p}" for c, p in cb.inputs]
        for label, value in BACKGROUND_VALUES:
            jobs = []                     # one batch: every slot with this value, concurrently
            for key in slots:
                body = cb.body({**BASE, key: value}, changed=trigger)
                resp, _ = _post(client, body, "?" + urlencode({"endId": end_id}))
                where = f"{cb.name} <- {key} = {label}"
                _check(resp, where, failures)
                if resp.status_code == 200 and "job" in (resp.get_json() or {}):
                    jobs.append((where, body, resp.get_json()))
                else:
                    failures.append(f"{where}: no job handle ({resp.status_code})")
            for where, body, handle in jobs:
                query = "?" + urlencode({"cacheKey": handle["cacheKey"], "job": handle["job"],
                                         "endId": end_id})
                deadline = time.monotonic() + HANG_GUARD_S
                while True:
                    resp, _ = _post(client, body, query)
                    _check(resp, where + " (poll)", failures)
                    text = resp.get_data(as_text=True)
                    if resp.status_code != 200 or '"response"' in text:
                        break
                    if time.monotonic() > deadline:
                        failures.append(f"{where}: hang guard: job not finished after "
                                        f"{HANG_GUARD_S:g} s")
                        break
                    time.sleep(0.2)
                if resp.status_code == 200:
                    out = _strict_json(text)["response"]
                    assert out, where
    assert not failures, "\n".join(failures[:30])
    # a forged handle reads and kills nothing, and is no error
    body = background[0].body(BASE)
    resp, _ = _post(client, body, "?" + urlencode({"cacheKey": "x~y", "job": "1~z",
                                                  "oldJob": "1~z", "endId": end_id}))
    assert resp.status_code < 500


#: Malformed triggers: Dash parses a trigger id starting with "{" as JSON.
BAD_TRIGGERS = ["{bad.value", "{.value", '{"name":"x"}junk.value', "{" * 2000 + ".value",
                '["x"].value', "nodot", "", '{"name":[1],"type":"param-log"}.value']


def test_malformed_pattern_ids_and_triggers(env):
    """Hostile request *structure* around the pattern-matching ids: bad trigger ids, ids
    whose ``name`` is not a string, and ALL lists cut short: never a 500."""
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    failures = []
    for cb in (c.instance() for c in discover(client)):
        for changed in BAD_TRIGGERS:
            resp, _ = _post(client, cb.body(BASE, changed=changed))
            _check(resp, f"{cb.name} <- changedPropIds {changed[:30]!r}", failures)
        body = cb.body(BASE)
        for group in (body["outputs"] if isinstance(body["outputs"], list) else [],
                      body["inputs"]):
            for entry in group:
                for e in entry if isinstance(entry, list) else ():
                    e["id"] = dict(e["id"], name=["x"])
        resp, _ = _post(client, body)
        _check(resp, f"{cb.name} <- unhashable pattern names", failures)
        short = cb.body(BASE)
        for key in ("outputs", "inputs"):
            if isinstance(short[key], list):
                short[key] = [e[:1] if isinstance(e, list) else e for e in short[key]]
        resp, _ = _post(client, short)
        _check(resp, f"{cb.name} <- ALL lists cut short", failures)
    assert not failures, "\n".join(failures[:30])
