"""The browser's state bookkeeping (``assets/state_sync.js``) against the Python it copies.

Node runs the asset's pure functions over many random designs and changes; each answer must
equal what :mod:`qcar_web.ui.viewmodels.state` and :func:`qcar_web.ui.viewmodels.views.sync_state`
give for the same
input: the URL query (every number spelled as Python's ``repr``), the classroom keys a link
keeps, a log slider's value, and a whole change (store, search, permalink, the controls that
follow), or a hand-off to the server wherever the server would say something.
"""
import json
import math
import random
import shutil
import struct
import subprocess

import pytest

from qcar_web.controllers import Fuzzy, fuzzytext
from qcar_web.params import ALL_PARAMS, CONTROLLER_KEYS, DEFAULTS, clean_params
from qcar_web.ui import ids
from qcar_web.ui.panels import design_panel
from qcar_web.ui.panels.layout import ASSETS_FOLDER
from qcar_web.ui.panels.state_sync import SEARCH_VIEWS
from qcar_web.ui.viewmodels import designtools as dt
from qcar_web.ui.viewmodels import state, views

ASSET = f"{ASSETS_FOLDER}/state_sync.js"
SPEC = views.client_spec()
RUNNER = """
const fs = require("fs");
const lib = require(process.argv[2]);
const spec = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
const cases = JSON.parse(fs.readFileSync(process.argv[4], "utf8"));
const out = cases.map(function (c) {
  switch (c[0]) {
    case "repr": return lib.pyFloat(c[1]);
    case "query": return lib.toQuery(spec, c[1], c[2], c[3], lib.classroomQuery(spec, c[4]));
    case "keep": return lib.classroomQuery(spec, c[1]);
    case "slider": return lib.fromSlider(spec, c[1], c[2]);
    case "decide": return lib.decide(spec, c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
    case "hrecord": return lib.historyRecord(spec, c[1], c[2], c[3]);
    case "hstep": return lib.historyStep(spec, c[1], c[2]);
    case "tabbed": return lib.tabbed(spec, c[1], c[2], c[3]);
    case "pins": return lib.pinsLink(spec, c[1], c[2], c[3], c[4]);
    case "cleanpins": return lib.cleanPins(spec, c[1]);
    case "why": {
      globalThis.dash_clientside.no_update = "NO_UPDATE";
      return globalThis.dash_clientside.state_sync.why(c[1], c[2], spec);
    }
    case "call": {
      const dc = globalThis.dash_clientside;
      dc.no_update = "NO_UPDATE";
      dc.callback_context = {outputs_list: c[2], triggered: c[4] || []};
      const got = dc.state_sync[c[1]].apply(null, c[3].concat([spec]));
      delete dc.callback_context;
      return got;
    }
    case "fuzzy": {
      globalThis.dash_clientside.no_update = "NO_UPDATE";
      return globalThis.dash_clientside.state_sync.onFuzzy(c[1], c[2]);
    }
    case "ontab": case "qr": {
      const dc = globalThis.dash_clientside;
      dc.no_update = "NO_UPDATE";
      dc.callback_context = {outputs_list: {id: c[1], property: "data"}};
      const got = c[0] === "qr" ? dc.state_sync.qrLink(c[2], c[3])
                                : dc.state_sync.onTab(c[2], c[3], spec);
      delete dc.callback_context;
      return got;
    }
  }
});
process.stdout.write(JSON.stringify(out));
"""


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    """``run(cases) -> answers``: the asset's functions in one node process per batch."""
    exe = shutil.which("node")
    if exe is None:
        pytest.skip("node is not installed (the browser tests exercise the same file)")
    tmp = tmp_path_factory.mktemp("node")
    (tmp / "run.js").write_text(RUNNER)
    (tmp / "spec.json").write_text(json.dumps(SPEC))

    def run(cases):
        (tmp / "cases.json").write_text(json.dumps(cases))
        done = subprocess.run([exe, str(tmp / "run.js"), ASSET, str(tmp / "spec.json"),
                               str(tmp / "cases.json")], capture_output=True, text=True,
                              timeout=120, check=False)
        assert done.returncode == 0, done.stderr[-2000:]
        return json.loads(done.stdout)
    return run


def _random_float(rng: random.Random) -> float:
    """A finite double from random bits, or one of the spellings Python and JS part on."""
    if rng.random() < 0.5:
        while True:
            x = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0]
            if math.isfinite(x):
                return x
    m = rng.choice([1, 1.5, 2.5, 3.14159, 9.999999, 1.0000001, 7])
    return rng.choice([1, -1]) * m * 10.0 ** rng.randint(-30, 30)


EDGES = [0.0, -0.0, 1e-05, 1e-4, 9.999999999999999e-05, 0.0001, 1e16, 1e15, 9999999999999998.0,
         1e21, 1e22, 0.1 + 0.2, 5e-324, 1.7976931348623157e308, 123456789012345680.0, 1e-07,
         1.5e-07, 100.0, 12.5, -3.0, 2.0 ** 53, 1 / 3]


def test_numbers_are_spelled_as_python_s_repr(node):
    rng = random.Random(7)
    xs = EDGES + [_random_float(rng) for _ in range(3000)]
    assert node([["repr", x] for x in xs]) == [repr(x) for x in xs]


def _random_value(rng, spec):
    if spec.kind == "choice":
        return rng.choice(spec.choices)
    if spec.kind == "text":
        return spec.default
    if spec.kind == "int":
        return rng.randint(int(spec.min), int(spec.max))
    if spec.log:
        x = 10 ** rng.uniform(math.log10(spec.min), math.log10(spec.max))
    else:
        x = rng.uniform(spec.min, spec.max)
    return rng.choice([x, float(f"{x:.4g}"), float(round(x, 2)), spec.default])


def _random_design(rng):
    params = {pid: _random_value(rng, s) for pid, s in ALL_PARAMS.items()}
    params, _ = clean_params(params)
    return rng.choice(CONTROLLER_KEYS), params


def _random_search(rng, controller, params, tab):
    keep = []
    for key in state.CLASSROOM_KEYS:
        if rng.random() < 0.3:
            keep.append((key, rng.choice(["present", "1", "2", "ab-CD_9", "x" * 24])))
    search = state.to_query(controller, params, tab=tab, keep=keep)
    junk = rng.choice(["", "&view=", "&room=a%20b", "&lesson=%7Bx%7D", "&step", "&pins=abc",
                       "&view=pre%73ent", "&x=%zz", "&lesson=2&lesson=", "&=1", "&view=" +
                       "y" * 30, "&room=%E2%82%AC", "&step=3;view=present"])
    return rng.choice([search, search + junk, junk.lstrip("&"), "??" + search.lstrip("?")])


def test_the_query_equals_state_to_query_for_random_designs(node):
    rng = random.Random(11)
    cases, expected = [], []
    for i in range(1500):
        controller, params = _random_design(rng)
        if i % 3 == 0:        # spellings the sliders never make, in and out of range
            for pid, s in ALL_PARAMS.items():
                if s.kind == "float" and rng.random() < 0.3:
                    params[pid] = _random_float(rng)
        tab = rng.choice([*state.TABS, "nope", None])
        search = _random_search(rng, controller, params, tab)
        cases.append(["query", controller, params, tab, search])
        expected.append(state.to_query(controller, params, tab=tab,
                                       keep=state.classroom_query(search)))
    assert node(cases) == expected


def test_the_classroom_keys_of_junk_searches(node):
    rng = random.Random(3)
    alphabet = "view=present&room=AB12lesson1step2%20+?;=&xX_-%E2%82%AC%zz"
    searches = ["".join(rng.choice(alphabet) for _ in range(rng.randint(0, 60)))
                for _ in range(2000)]
    searches += ["?view=present&view=", "?view=x&view=present", "?" + "room=a&" * 1000,
                 "?view=%70resent", "?view=present%", "?__proto__=1&view=present"]
    got = node([["keep", s] for s in searches])
    assert got == [[list(kv) for kv in state.classroom_query(s)] for s in searches]


def test_a_log_slider_gives_the_server_s_value_at_every_position(node):
    cases, expected = [], []
    rng = random.Random(5)
    for pid, s in ALL_PARAMS.items():
        if not s.log:
            continue
        lo, hi = math.log10(s.min), math.log10(s.max)
        grid = [round(lo + 0.01 * k, 2) for k in range(int((hi - lo) / 0.01) + 1)]
        for pos in grid + [rng.uniform(lo - 1, hi + 1) for _ in range(300)] + [lo, hi]:
            cases.append(["slider", pid, pos])
            expected.append(state.from_slider(pid, pos))
    assert len(cases) > 5000
    assert node(cases) == expected


def _changes(rng, pid, spec, params):
    """``[(trigger, value or slider position, valid)]`` for one parameter."""
    out = []
    if spec.kind == "choice":
        out += [(ids.param_id(pid), rng.choice(spec.choices), True),
                (ids.param_id(pid), rng.choice(["nope", "", None, 1, True]), False)]
    elif spec.kind == "text":
        out += [(ids.param_id(pid), rng.choice(["", "junk", fuzzytext.encode(Fuzzy())]), None)]
    else:
        good = _random_value(rng, spec)
        bad = rng.choice([spec.max * 2 + 1, spec.min - 1, None, "3", True, float(spec.max) + 1e-9,
                          (spec.min + spec.max) / 2 + 0.5 if spec.kind == "int" else -1e30])
        out += [(ids.param_id(pid), good, True), (ids.param_id(pid), bad, False)]
        if spec.log:
            lo, hi = math.log10(spec.min), math.log10(spec.max)
            out += [(ids.log_slider_id(pid), round(rng.uniform(lo, hi), 2), True),
                    (ids.log_slider_id(pid), rng.uniform(lo, hi), True),
                    (ids.log_slider_id(pid), rng.choice([None, "1", hi + 3]), None)]
    return out


def test_a_change_is_written_as_the_server_writes_it_or_handed_over(node):
    rng = random.Random(13)
    sets = fuzzytext.encode(Fuzzy())
    cases, pythons, kinds = [], [], []
    for i in range(300):
        controller, params = _random_design(rng)
        if i % 5 == 0:
            params["fz-sets"] = sets           # an edited fuzzy design in force
        tab = rng.choice(state.TABS)
        keep = [("view", "present")] if i % 4 == 0 else []
        search = state.to_query(controller, params, tab=tab, keep=keep)
        store = {"controller": controller, "params": params}
        sliders = {pid: state.to_slider(pid, params[pid]) for pid in views.LOG_PARAMS}
        for pid in rng.sample(list(ALL_PARAMS), 6):
            for trig, value, valid in _changes(rng, pid, ALL_PARAMS[pid], params):
                values, slid = dict(params), dict(sliders)
                if trig["type"] == ids.PARAM_LOG:
                    slid[pid] = value
                else:
                    values[pid] = value
                r = views.sync_state(trig, search, None, controller, values, slid, tab, None)
                cases.append(["decide", [trig], values, slid, store, search, controller, tab])
                pythons.append(r)
                kinds.append((trig, value, valid, store))
    answers = node(cases)
    handled = handed = 0
    for (trig, value, valid, store), r, js in zip(kinds, pythons, answers, strict=True):
        where = f"{trig} = {value!r}"
        if "handoff" in js:
            handed += 1
            assert js["handoff"] == trig, where
            # only what the server must judge is handed over: a value it cleans with a notice
            # or replaces, a design text, a slider position that is no number
            assert (r["notices"] or valid is not True
                    or (trig["name"] in views.FUZZY_SHAPE_KNOBS and r["store"]["params"][
                        "fz-sets"] != sets)), where
            continue
        handled += 1
        assert r["notices"] == [], where       # no value the server would correct
        if js.get("same") and "store" not in js:
            assert r["store"] == store, where
            continue
        assert js["store"] == r["store"], where
        assert js["search"] == r["search"], where
        assert js["permalink"] == "/" + state.to_query(r["controller"], r["store"]["params"],
                                                       tab=r["tab"]), where
        assert js["values"] == r["values"], where
        assert set(js["sliders"]) == set(r["sliders"]), where
        for pid, pos in js["sliders"].items():
            assert pos == pytest.approx(r["sliders"][pid], abs=1e-12), where
    print(f"{handled} changes written in the browser, {handed} handed over")
    assert handled > 2000 and handed > 1000


def test_the_table_holds_every_parameter_in_order():
    assert SPEC["order"] == list(ALL_PARAMS)
    assert all(SPEC["params"][p]["default"] == DEFAULTS[p] for p in ALL_PARAMS)
    assert SPEC["param_type"] == ids.PARAM and SPEC["log_type"] == ids.PARAM_LOG
    json.dumps(SPEC, allow_nan=False)


def test_the_tabs_and_the_qr_code_follow_only_while_shown(node):
    """The Compare and Data tabs get the store only while shown; the QR code gets the
    permalink only while open (odd clicks): elsewhere a slider change sends them nothing."""
    store = {"controller": "smc", "params": {}}
    cases, expected = [], []
    for view, tab in ((ids.COMPARE_DESIGN, ids.TAB_COMPARE), (ids.DATA_DESIGN, ids.TAB_DATA)):
        for shown in state.TABS:
            cases.append(["ontab", view, shown, store])
            expected.append(store if shown == tab else "NO_UPDATE")
    for clicks, shown in ((0, False), (1, True), (2, False), (3, True), (None, False)):
        cases.append(["qr", ids.QR_LINK, "/?controller=smc", clicks])
        expected.append("/?controller=smc" if shown else "NO_UPDATE")
    assert node(cases) == expected


def test_the_fuzzy_designer_follows_only_while_the_fuzzy_controller_is_selected(node):
    """The designer's copy of the store is written for the fuzzy controller, and once more when
    it is left (so the designer hides); other controllers' changes send it nothing."""
    fz, ll = {"controller": "fuzzy", "params": {}}, {"controller": "leadlag", "params": {}}
    cases = [["fuzzy", fz, None], ["fuzzy", fz, fz], ["fuzzy", ll, fz], ["fuzzy", ll, ll],
             ["fuzzy", ll, None], ["fuzzy", None, fz], ["fuzzy", "junk", None]]
    assert node(cases) == [fz, fz, ll, "NO_UPDATE", "NO_UPDATE", None, "NO_UPDATE"]


def _history_walk(rng, n):
    """A random walk of designs (one parameter at a time, now and then several), with the
    times of the changes: some within the coalescing span, some not."""
    controller, params = _random_design(rng)
    t, out = rng.uniform(0, 1e9), []
    for _ in range(n):
        pids = rng.sample([p for p, s in ALL_PARAMS.items() if s.kind != "text"],
                          rng.choice([1, 1, 1, 2]))
        for pid in pids:
            params[pid] = _random_value(rng, ALL_PARAMS[pid])
        if rng.random() < 0.05:
            controller = rng.choice(CONTROLLER_KEYS)
        t += rng.choice([0.0, 0.3, dt.COALESCE_S, dt.COALESCE_S + 1e-6, 5.0, -1.0])
        out.append((dt.query_for(controller, params), t))
    return out


JUNK_HISTORIES = [None, 5, "x", [], {"past": "?a"}, {"past": [1, "?a", None], "now": 3},
                  {"now": "?a", "key": "k" * 65, "t": 1.0}, {"now": "?a", "key": "a", "t": True},
                  {"past": ["?" + "a" * 4001, "?b"], "future": ["?c"] * 60, "now": "?d",
                   "key": "a", "t": 1e308}]


def test_the_undo_history_is_kept_as_the_server_keeps_it(node):
    """Every record and every undo/redo step of random walks (and of junk histories) is what
    designtools.history_record / history_step give; Undo's link keeps the tab and the
    classroom keys as design_panel._tabbed does."""
    rng = random.Random(17)
    cases, expected = [], []
    for _ in range(40):
        h = rng.choice(JUNK_HISTORIES)
        for query, t in _history_walk(rng, 60):
            cases.append(["hrecord", h, query, t])
            h = dt.history_record(h, query, t)
            expected.append(h)
            if rng.random() < 0.3:
                way = rng.choice(["undo", "redo", "junk"])
                cases.append(["hstep", h, way])
                h, q = dt.history_step(h, way)
                expected.append([h, q])
                if q is not None:
                    tab = rng.choice([*state.TABS, None, "nope"])
                    search = _random_search(rng, *_random_design(rng), tab)
                    cases.append(["tabbed", q, tab, search])
                    expected.append(design_panel._tabbed(q, tab, search))
    for junk in JUNK_HISTORIES:
        for way in ("undo", "redo"):
            cases.append(["hstep", junk, way])
            expected.append(list(dt.history_step(junk, way)))
    got = node(cases)
    assert len(got) == len(expected) > 2000
    for c, js, py in zip(cases, got, expected, strict=True):
        assert js == (list(py) if isinstance(py, tuple) else py), c


NAMES = ["", " ", "\u3000x\u3000", "\x1cy\x1f", "\ufeffz", "Müller's ∆", "a\tb\n", "😀" * 45,
         "x" * 50, "\x7f", "\u2028", "<&>\"\\", " pin 1 ", None, 3]


def _random_pins(rng):
    pins = []
    for _ in range(rng.randint(0, 8)):
        q = dt.query_for(*_random_design(rng))
        pins.append(rng.choice([{"name": rng.choice(NAMES), "query": q}, {"query": q},
                                {"name": "n", "query": q.lstrip("?")}, "junk", None,
                                {"name": "big", "query": "?" + "a" * 4000}]))
    return rng.choice([pins, pins, None, "x", {"a": 1}])


def test_the_pins_link_is_written_as_the_server_writes_it(node):
    rng = random.Random(23)
    cases, expected = [], []
    for _ in range(400):
        controller, params = _random_design(rng)
        pins = _random_pins(rng)
        tab = rng.choice([*state.TABS, None, "nope"])
        cases.append(["pins", controller, params, pins, tab])
        expected.append(dt.pins_link(controller, params, pins, tab))
        cases.append(["cleanpins", pins])
        expected.append(dt.clean_pins(pins))
    assert node(cases) == expected
    assert sum("&pins=" in e for e in expected if isinstance(e, str)) > 50


def test_the_why_box_follows_the_design_only_while_open(node):
    """Open (odd clicks) on a road it speaks of: the design goes to the server (its four
    runs); closed or elsewhere: no request, the lines cleared, hidden off those roads."""
    cam = {"controller": "leadlag", "params": dict(DEFAULTS)}
    bump = {"controller": "leadlag", "params": dict(DEFAULTS, road="bump")}
    cases = [["why", 1, cam], ["why", 3, cam], ["why", 0, cam], ["why", 2, cam],
             ["why", None, cam], ["why", True, cam], ["why", 1, bump], ["why", 0, bump],
             ["why", 1, None], ["why", 1, {"controller": "nope", "params": {}}]]
    assert views.why_applies(cam["params"]) and not views.why_applies(bump["params"])
    assert node(cases) == [[cam, "NO_UPDATE", False], [cam, "NO_UPDATE", False],
                           ["NO_UPDATE", [], False], ["NO_UPDATE", [], False],
                           ["NO_UPDATE", [], False], ["NO_UPDATE", [], False],
                           ["NO_UPDATE", [], True], ["NO_UPDATE", [], True],
                           ["NO_UPDATE", [], True], ["NO_UPDATE", [], True]]


def _outs(ids_):
    return [{"id": i, "property": "hidden"} for i in ids_]


def test_the_panels_and_the_road_rows_shown_in_the_page(node):
    """The selected controller's panel and the road's rows, as the server showed them
    (anything else: the default controller, the default road)."""
    from qcar_web.kinds import CONTROLLERS
    from qcar_web.params import DEFAULT_CONTROLLER

    panels = [ids.panel_id(k) for k in CONTROLLERS]
    rows = list(views.ROAD_ROWS)
    cases, expected = [], []
    for controller in [*CONTROLLERS, "nope", None]:
        for road in [*ALL_PARAMS["road"].choices, "x", None]:
            cases.append(["call", "panels", _outs(panels + rows), [controller, road]])
            key = controller if controller in CONTROLLERS else DEFAULT_CONTROLLER
            shown = road if road in ALL_PARAMS["road"].choices else ALL_PARAMS["road"].default
            expected.append([k != key for k in CONTROLLERS]
                            + [shown not in roads for roads, _ in views.ROAD_ROWS.values()])
    assert node(cases) == expected


def test_the_pin_rows_follow_the_store_in_the_page(node):
    rng = random.Random(29)
    outs = [[{"id": ids.pin_id(ids.PIN_ROW, i), "property": "hidden"}
             for i in range(dt.MAX_PINS)],
            [{"id": ids.pin_id(ids.PIN_NAME, i), "property": "value"}
             for i in range(dt.MAX_PINS)]]
    cases, expected = [], []
    for _ in range(200):
        pins = _random_pins(rng)
        kept = dt.clean_pins(pins)
        cases.append(["call", "pinRows", outs, [pins]])
        expected.append([[i >= len(kept) for i in range(dt.MAX_PINS)],
                         [kept[i]["name"] if i < len(kept) else ""
                          for i in range(dt.MAX_PINS)]])
    assert node(cases) == expected


def test_the_pins_lesson_and_room_see_only_the_searches_that_name_them(node):
    """A link without their keys costs them no request; the first one after a link with
    them still reaches them (a lesson or a room can be left)."""
    cases, expected = [], []
    for view, keys in {ids.PINS_SEARCH: ["pins"], ids.LESSON_SEARCH: ["lesson", "step"],
                       ids.ROOM_SEARCH: ["room"]}.items():
        out = {"id": view, "property": "data"}
        for key in keys:
            named = f"?controller=lq&{key}=2"
            for search, last, passed in (("?controller=lq", None, False),
                                         ("", "?controller=smc", False),
                                         (named, None, True), ("?controller=lq", named, True),
                                         (None, None, False), ("?x=%zz&" + key + "=", None,
                                                               False)):
                cases.append(["call", "searchFor", out, [search, last]])
                expected.append(search if passed else "NO_UPDATE")
    assert SPEC["search_views"] == {k: list(v) for k, v in SEARCH_VIEWS.items()}
    assert node(cases) == expected


def test_the_room_bar_the_sets_drag_and_the_figures_pins_gates(node):
    store = {"controller": "leadlag", "params": {}}
    pins = [{"name": "a", "query": "?controller=lq"}]
    shape = {"shapes[2].x0": 1.0}
    cases = [["call", "follow", None, [None, None]], ["call", "follow", None, [{"a": 1}, None]],
             ["call", "follow", None, [None, {"a": 1}]],
             ["call", "shapeMoves", None, [{"autosize": True}]],
             ["call", "shapeMoves", None, [shape]], ["call", "shapeMoves", None, [None]],
             # the local store's first write before the page holds a design: nothing
             ["call", "pinsShown", None, [pins, None, None], [{"prop_id": "pins-store.data"}]],
             # the design arrives: the pins go along once, then not again for a design change
             ["call", "pinsShown", None, [pins, store, None],
              [{"prop_id": "design-store.data"}]],
             ["call", "pinsShown", None, [pins, store, pins],
              [{"prop_id": "design-store.data"}]],
             ["call", "pinsShown", None, [[], store, pins], [{"prop_id": "pins-store.data"}]]]
    assert node(cases) == ["NO_UPDATE", {"a": 1}, None, "NO_UPDATE", shape, "NO_UPDATE",
                           "NO_UPDATE", pins, "NO_UPDATE", []]
