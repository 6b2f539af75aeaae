"""Hostile request *structure* to every callback: bodies the Dash renderer could not send.

For each callback the app declares (``/_dash-dependencies``: the plain ones, the
pattern-matching ones, and the background study's cancel callback, which exists only with a
background manager), :func:`hostile_bodies` derives at least 100 bodies from the one the
renderer would send: fields missing, of the wrong type or doubled, ``inputs``/``state``/
``outputs`` one item short, one too many, reordered, swapped, items that name another
component or property, ``ALL`` lists that are no list or hold foreign, duplicate or
ill-typed ids, ``changedPropIds`` naming nothing, another callback's ``output``, a body that
is no object.  Per controller kind of the registry (:data:`qcar_web.kinds.KINDS`, so a kind
added there is fuzzed too): the renderer's body with that kind's design in the store, cut,
doubled and short, and every ``ALL`` list of parameter controls without that kind's
controls, with one of them twice or renamed.  Every answer must be below 500 (a refusal:
a short JSON sentence), carry no traceback, and nothing may be logged with a traceback (the
server logs one for every 500); the app still answers a normal request correctly
afterwards.  The number of bodies and their statuses per callback are written to
``fuzz-bodies.json`` (temp folder, or ``bench-results/`` with ``QCAR_WRITE_BENCH=1``);
durations are recorded, never asserted.
"""
import copy
import json
import logging
import time

import pytest

from qcar_web.kinds import KINDS
from qcar_web.ui import create_app
from qcar_web.ui.server.dashreq import UPDATE, discover
from tests.helpers import bench_output

#: Bodies per callback, at least.
MIN_BODIES = 100
#: Values put where a field, an item or an id should be.
JUNK = [None, True, 0, -1, 1.5, "", "x", "{", [], [None], [[]], {}, {"id": None},
        {"id": "nope", "property": "value"}, [{"id": "nope", "property": "value"}],
        "x" * 5000]
FIELDS = ("output", "outputs", "inputs", "state", "changedPropIds")
BASE = {"url.href": "http://127.0.0.1:8050/",
        "design-store.data": {"controller": "smc", "params": {"duration": 2.0,
                                                              "switch-off": 1.0}}}


def _items_mutations(body, field):
    """Bodies with ``body[field]`` (a list of items) cut, padded, doubled or reordered, and
    each of its first items replaced by junk or bent."""
    items = body.get(field)
    if not isinstance(items, list):
        return []
    out = []

    def put(value, label):
        b = copy.deepcopy(body)
        b[field] = value
        out.append((f"{field} {label}", b))

    put([], "empty")
    put(items[:-1], "one short")
    put(items[1:], "first missing")
    put(items + items, "doubled")
    put([*items, copy.deepcopy(items[-1])], "last item twice")
    put([*items, {"id": "extra", "property": "value", "value": 1}], "one extra")
    put(list(reversed(items)), "reversed")
    put([items], "nested once more")
    for k, item in enumerate(items[:3]):
        for j, junk in enumerate(JUNK[:8]):
            put([*items[:k], junk, *items[k + 1:]], f"item {k} junk {j}")
        entries = item if isinstance(item, list) else [item]
        bent = []
        for e in entries[:2]:
            for key, value in (("property", "nope"), ("property", None), ("id", "nope"),
                               ("id", 7), ("id", ["x"]), ("id", {"type": "x"})):
                bent.append((f"{key}={value!r}", {**e, key: value}))
            bent.append(("no id", {k2: v for k2, v in e.items() if k2 != "id"}))
            if isinstance(e.get("id"), dict):
                pid = e["id"]
                bent += [("pattern extra key", {**e, "id": {**pid, "extra": 1}}),
                         ("pattern key missing", {**e, "id": dict(list(pid.items())[:1])}),
                         ("pattern name list", {**e, "id": {**pid, "name": ["x"]}}),
                         ("pattern name dict", {**e, "id": {**pid, "name": {"a": 1}}}),
                         ("pattern name bool", {**e, "id": {**pid, "name": True}}),
                         ("pattern wildcard", {**e, "id": {**pid, "name": ["ALL"]}}),
                         ("pattern type", {**e, "id": {**pid, "type": "other"}})]
        for label, e2 in bent:
            if isinstance(item, list):
                new = [e2, *item[1:]]
            else:
                new = e2
            put([*items[:k], new, *items[k + 1:]], f"item {k} {label}")
        if isinstance(item, list):
            put([*items[:k], item + item[:1], *items[k + 1:]], f"item {k} ALL duplicate id")
            put([*items[:k], item[0] if item else {}, *items[k + 1:]], f"item {k} ALL not list")
            put([*items[:k], [], *items[k + 1:]], f"item {k} ALL empty")
    return out


def _kind_of_entry(entry) -> str | None:
    """The controller kind whose parameter an ``ALL`` list's entry is the control of."""
    cid = entry.get("id") if isinstance(entry, dict) else None
    name = cid.get("name") if isinstance(cid, dict) else None
    return next((k for k, kind in KINDS.items() if name in kind.param_ids), None)


def _kind_mutations(cb, body) -> tuple[list, set]:
    """``([(label, body)], kinds covered)``: per kind, a store holding its design with the
    body cut, doubled and short; each ``ALL`` list of ``body`` holding a kind's parameter
    controls without them, with one twice, renamed, or of another type."""
    out, covered = [], set()
    for key in KINDS:
        good = cb.body({**BASE, "controller.value": key,
                        "design-store.data": {"controller": key,
                                              "params": BASE["design-store.data"]["params"]}})
        out += [(f"{key} store: as sent", good),
                (f"{key} store: inputs doubled", {**good, "inputs": good["inputs"] * 2}),
                (f"{key} store: inputs one short", {**good, "inputs": good["inputs"][:-1]}),
                (f"{key} store: no state", {k: v for k, v in good.items() if k != "state"})]
    for field in ("inputs", "state"):
        for k, item in enumerate(body.get(field) or []):
            if not isinstance(item, list):
                continue
            for key in KINDS:
                mine = [e for e in item if _kind_of_entry(e) == key]
                if not mine:
                    continue
                covered.add(key)
                first = mine[0]
                rest = [e for e in item if _kind_of_entry(e) != key]
                for label, new in (
                        ("without its controls", rest),
                        ("one control twice", [*item, copy.deepcopy(first)]),
                        ("only its controls", mine),
                        ("a control renamed", [
                            {**e, "id": {**e["id"], "name": key + "-nope"}} if e is first
                            else e for e in item]),
                        ("a control of another type", [
                            {**e, "id": {**e["id"], "type": "nope"}} if e is first else e
                            for e in item])):
                    b = copy.deepcopy(body)
                    b[field] = [*body[field][:k], new, *body[field][k + 1:]]
                    out.append((f"{field} {k}: {key} {label}", b))
    return out, covered


def hostile_bodies(cb, other_output: str) -> list[tuple[str, object]]:
    """``[(label, body)]``: at least :data:`MIN_BODIES` malformed bodies for callback ``cb``
    (and, per controller kind, a few with its design or its controls: see the docstring)."""
    good = cb.body(BASE)
    out = [("not an object: list", [good]), ("not an object: string", "x"),
           ("not an object: null", None), ("not an object: number", 1)]
    for field in FIELDS:
        b = copy.deepcopy(good)
        b.pop(field, None)
        out.append((f"no {field}", b))
        for j, junk in enumerate(JUNK):
            b = copy.deepcopy(good)
            b[field] = junk
            out.append((f"{field} = junk {j}", b))
    for field in ("inputs", "state"):
        out += _items_mutations(good, field)
    if isinstance(good["outputs"], list):
        out += _items_mutations(good, "outputs")
    else:
        for j, junk in enumerate(JUNK[:8]):
            out.append((f"single output junk {j}", {**good, "outputs": junk}))
    if "state" not in good:
        out.append(("state where the callback has none",
                    {**good, "state": [{"id": "x", "property": "value", "value": 1}]}))
    else:
        out.append(("inputs and state swapped",
                    {**good, "inputs": good["state"], "state": good["inputs"]}))
    first = good["changedPropIds"][0] if good["changedPropIds"] else "x.value"
    for label, changed in (
            ("names nothing", ["nope.value"]), ("no dot", ["nodot"]), ("empty id", [".value"]),
            ("bad pattern", ["{bad.value"]), ("pattern not an object", ["[1].value"]),
            ("doubled", [first, first]), ("a thousand", [first] * 1000),
            ("names an output", [f"{cb.outputs[0][0]}.{cb.outputs[0][1]}"]),
            ("not strings", [1, None]), ("long", ["{" * 5000 + ".value"])):
        out.append((f"changedPropIds {label}", {**good, "changedPropIds": changed}))
    out += [("another callback's output", {**good, "output": other_output}),
            ("output suffixed", {**good, "output": good["output"] + "x"}),
            ("output as dots", {**good, "output": ".." + good["output"] + ".."})]
    out += _kind_mutations(cb, good)[0]
    return out


def _check(resp, where, failures):
    text = resp.get_data(as_text=True)
    if resp.status_code >= 500:
        failures.append(f"{where}: {resp.status_code} {text[:200]}")
    if "Traceback" in text or 'File "' in text:
        failures.append(f"{where}: traceback text in the answer")
    if resp.status_code >= 400:
        doc = resp.get_json(silent=True) or {}
        msg = doc.get("error", "")
        if not (isinstance(msg, str) and 0 < len(msg) < 300 and msg.endswith(".")):
            failures.append(f"{where}: {resp.status_code} without a sentence: {text[:200]}")


def _fuzz(app, callbacks, caplog, failures, report):
    client = app.server.test_client()
    outputs = [cb.output for cb in callbacks]
    for k, cb in enumerate(callbacks):
        bodies = hostile_bodies(cb, outputs[(k + 1) % len(outputs)])
        assert len(bodies) >= MIN_BODIES, (cb.name, len(bodies))
        codes, t0 = {}, time.perf_counter()
        for label, body in bodies:
            caplog.clear()
            resp = client.post(UPDATE, data=json.dumps(body), content_type="application/json")
            where = f"{cb.name} <- {label}"
            _check(resp, where, failures)
            if label.endswith("store: as sent") and resp.status_code >= 400:
                failures.append(f"{where}: the renderer's own body refused "
                                f"({resp.status_code} {resp.get_data(as_text=True)[:120]})")
            logged = [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]
            if logged:
                failures.append(f"{where}: logged {logged[0].getMessage()[:120]}")
            codes[resp.status_code] = codes.get(resp.status_code, 0) + 1
        report[cb.output] = {"bodies": len(bodies), "status_counts": codes,
                             "seconds": round(time.perf_counter() - t0, 2)}


def test_every_callback_refuses_bodies_the_renderer_cannot_send(isolated_env, caplog,
                                                                tmp_path):
    caplog.set_level(logging.WARNING)
    failures, report = [], {}
    inline = create_app(background_callback_manager=None)
    # a callback on rows drawn later (a board's buttons) as once the page has drawn one
    callbacks = [cb.instance() for cb in discover(inline.server.test_client())]
    _fuzz(inline, callbacks, caplog, failures, report)
    # the callbacks that exist only with a background manager (the study's cancel)
    background = create_app()
    extra = [cb.instance() for cb in discover(background.server.test_client())
             if cb.output not in report and not cb.background]
    assert extra, "the background app adds its cancel callback"
    _fuzz(background, extra, caplog, failures, report)
    assert not failures, "\n".join(failures[:30])
    declared = {d["output"] for d in
                background.server.test_client().get("/_dash-dependencies").get_json()
                if not d.get("clientside_function")}
    assert declared <= set(report) | {cb.output for cb in discover(
        background.server.test_client()) if cb.background}
    assert all(r["bodies"] >= MIN_BODIES for r in report.values())
    assert any(any(c == 400 for c in r["status_counts"]) for r in report.values())
    # every kind's parameter controls were cut, doubled and renamed in some ALL list
    covered = set()
    for cb in callbacks:
        covered |= _kind_mutations(cb, cb.body(BASE))[1]
    assert covered == set(KINDS), (sorted(covered), sorted(KINDS))
    # still answering normal requests afterwards, with the values they ask for
    client = inline.server.test_client()
    sync = next(cb for cb in callbacks if cb.output.startswith("..controller.value"))
    resp = client.post(UPDATE, json=sync.body({"url.search": "?controller=smc&smc-epsilon=0.006"},
                                              changed="url.search"))
    assert resp.status_code == 200
    store = resp.get_json()["response"]["design-store"]["data"]
    assert store["controller"] == "smc" and store["params"]["smc-epsilon"] == 0.006
    out = bench_output("fuzz-bodies.json", tmp_path)
    total = sum(r["bodies"] for r in report.values())
    fivexx = sum(n for r in report.values() for c, n in r["status_counts"].items()
                 if c >= 500)
    out.write_text(json.dumps({"callbacks": len(report), "bodies": total, "5xx": fivexx,
                               "kinds": list(KINDS),
                               "min_bodies_per_callback": min(r["bodies"]
                                                              for r in report.values()),
                               "per_callback": report}, indent=2) + "\n")
    print(f"\nbody fuzz: {total} bodies to {len(report)} callbacks, {fivexx} 5xx, at "
          f"least {min(r['bodies'] for r in report.values())} each")


@pytest.mark.parametrize("label, body", [
    ("inputs=[]", lambda b: {**b, "inputs": []}),
    ("outputs=[]", lambda b: {**b, "outputs": []}),
    ("no state", lambda b: {k: v for k, v in b.items() if k != "state"}),
    ("doubled inputs", lambda b: {**b, "inputs": b["inputs"] * 2})])
def test_issue_cases_are_400_sentences(isolated_env, label, body, caplog):
    """Case 6 of the attack pass: these four gave 500s (IndexError, CallbackException) with
    a traceback in the log, on every callback that has state."""
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    caplog.set_level(logging.WARNING)
    for cb in (c.instance() for c in discover(client)):
        good = cb.body(BASE)
        if label == "no state" and "state" not in good:
            continue
        if label == "outputs=[]" and not cb.multi and cb.output.startswith("{"):
            continue    # one ALL output: [] is a list of no components, which is valid
        resp = client.post(UPDATE, json=body(good))
        assert resp.status_code == 400, (cb.name, label, resp.status_code)
        assert resp.get_json()["error"].startswith("Bad request: "), resp.get_json()
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR or r.exc_info]
