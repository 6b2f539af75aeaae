"""The detail box is drawn only while on screen (qcar_web/ui/panels/onscreen.py): the figures
callback's answer per flag and signature, the detail drawn alone equal to the one the
evaluation draws, and assets/onscreen.js's observer run in node with stand-ins."""
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui import ids
from qcar_web.ui.panels import callbacks, onscreen
from qcar_web.ui.plots import figpatch
from qcar_web.ui.server.dashreq import UPDATE, component_props, discover
from qcar_web.ui.viewmodels import views
from tests.ui.plots.test_figpatch import _renderer_patch

ASSET = Path(__file__).resolve().parents[3] / "assets" / "onscreen.js"
GRAPHS = (ids.LOOP_GRAPH, ids.RESPONSE_GRAPH, ids.CURRENT_GRAPH)


@pytest.fixture(scope="module")
def post(isolated_env):
    """``post(q1, sigs, flag, changed=store) -> response`` of the figures callback, the LQ
    controller with ``lq-q1 = q1``, the page's signatures ``sigs`` and on-screen ``flag``
    ("absent": a page without the store)."""
    from qcar_web.ui import create_app
    client = create_app(background_callback_manager=None).server.test_client()
    cb = next(c for c in discover(client) if c.listens_to(ids.DESIGN_STORE, "data")
              and "attenuation" in c.output)
    layout = {k: dict(v) for k, v in component_props(client.get("/_dash-layout").get_json())
              .items()}

    def run(q1, sigs, flag, changed=f"{ids.DESIGN_STORE}.data"):
        values = {k: dict(v) for k, v in layout.items()}
        values[ids.DESIGN_STORE] = {"data": {"controller": "lq",
                                             "params": {**DEFAULTS, "lq-q1": q1}}}
        values[ids.FIGURE_SIGNATURES] = {"data": sigs}
        if flag == "absent":
            values.pop(ids.DETAIL_ON_SCREEN, None)
        else:
            values[ids.DETAIL_ON_SCREEN] = {"data": flag}
        values[ids.DETAIL_SHOWN] = {"data": 1}
        r = client.post(UPDATE, json=cb.body(changed=changed, values=values))
        assert r.status_code == 200, r.get_data(as_text=True)[:300]
        return r.get_json()["response"]
    return run


def _sig(q1) -> str:
    return figpatch.split(views.detail_view(views.design_key("lq", {**DEFAULTS,
                                                                    "lq-q1": q1})))[0]


def test_the_layout_starts_on_screen_and_only_false_hides():
    assert [getattr(s, "data", None) for s in onscreen.stores()] == [True, None]
    assert onscreen.on_screen(True) and onscreen.on_screen(None) and onscreen.on_screen("x")
    assert not onscreen.on_screen(False)


def test_off_screen_no_detail_on_screen_drawn_and_back(post):
    # a page that never observed (flag true, or no store at all): every answer draws it
    for flag in (True, "absent", "junk"):
        first = post(150.0, None, flag)
        assert "data" in first[ids.DETAIL_GRAPH]["figure"]
        assert first[ids.FIGURE_SIGNATURES]["data"]["detail"] == _sig(150.0)
    sigs = first[ids.FIGURE_SIGNATURES]["data"]
    shown = first[ids.DETAIL_GRAPH]["figure"]
    # off screen: no detail bytes, the graph's signature kept, the box still shown
    off = post(260.0, sigs, False)
    assert ids.DETAIL_GRAPH not in off and "detail-graph" not in json.dumps(off)
    assert off[ids.DETAIL_BOX] == {"hidden": False, "className": onscreen.STALE_CLASS}
    assert first[ids.DETAIL_BOX] == {"hidden": False, "className": onscreen.BOX_CLASS}
    assert off[ids.FIGURE_SIGNATURES]["data"]["detail"] == sigs["detail"]
    assert all("__dash_patch_update" in off[g]["figure"] for g in GRAPHS)
    # another change off screen: still the signature of the figure the graph shows
    sigs2 = off[ids.FIGURE_SIGNATURES]["data"]
    off2 = post(90.0, sigs2, False)
    assert ids.DETAIL_GRAPH not in off2
    assert off2[ids.FIGURE_SIGNATURES]["data"]["detail"] == sigs["detail"]
    # on screen again (the flag's request): the detail of the current design, as a Patch of
    # the figure shown, exactly the whole figure once applied; the other graphs unchanged
    sigs3 = off2[ids.FIGURE_SIGNATURES]["data"]
    back = post(90.0, sigs3, True, changed=f"{ids.DETAIL_SHOWN}.data")
    whole = post(90.0, None, True)
    patch = back[ids.DETAIL_GRAPH]["figure"]
    assert "__dash_patch_update" in patch
    assert _renderer_patch(shown, patch) == whole[ids.DETAIL_GRAPH]["figure"]
    assert back[ids.FIGURE_SIGNATURES]["data"]["detail"] == _sig(90.0)
    assert back[ids.FIGURE_SIGNATURES]["data"] == whole[ids.FIGURE_SIGNATURES]["data"]
    assert all(g not in back for g in GRAPHS)          # shown already: nothing to send
    assert back[ids.DETAIL_BOX] == {"className": onscreen.BOX_CLASS}
    # the page shows this answer's readout, scorecard, pins and animation: only the detail
    assert set(back) == {ids.DETAIL_GRAPH, ids.DETAIL_BOX, ids.FIGURE_SIGNATURES}
    # the page holds an older answer (a change's answer the scroll's request overtook, or
    # junk): everything that moved comes along
    for held in (sigs2, {**sigs3, callbacks.ANSWERED: "junk"}):
        late = post(90.0, held, True, changed=f"{ids.DETAIL_SHOWN}.data")
        assert {ids.ATTENUATION, ids.SCORECARD, ids.ANIM_STORE} <= set(late)
        assert late[ids.FIGURE_SIGNATURES]["data"] == whole[ids.FIGURE_SIGNATURES]["data"]
    # the same again: nothing moved
    again = post(90.0, back[ids.FIGURE_SIGNATURES]["data"], True)
    assert ids.DETAIL_GRAPH not in again


@pytest.mark.parametrize("sent", [None, "junk", {"detail": "a:b"}, {"detail": 3}])
def test_a_stale_or_missing_signature_gets_the_whole_detail(post, sent):
    got = post(175.0, sent, True, changed=f"{ids.DETAIL_SHOWN}.data")
    fig = got[ids.DETAIL_GRAPH]["figure"]
    assert "data" in fig and "__dash_patch_update" not in fig
    # off screen with junk: no detail, and no signature made up for the graph
    got = post(176.0, sent, False)
    assert ids.DETAIL_GRAPH not in got
    kept = got[ids.FIGURE_SIGNATURES]["data"].get("detail")
    assert kept == (sent.get("detail") if isinstance(sent, dict)
                    and isinstance(sent.get("detail"), str) else None)


DIVERGES = {"ll-gain": 1000.0, "ll-p1": 0.1, "ll-p2": 0.1, "ll-p3": 0.1, "mode": "ideal"}
DESIGNS = [("leadlag", {}), ("lq", {"lq-q1": 300.0}), ("fuzzy", {"fz-in-width": 1.3}),
           ("smc", {"smc-epsilon": 0.006}), ("leadlag", DIVERGES), ("lq", DIVERGES),
           ("lq", {"lq-r": 1e-4, "lq-q1": 1e4}), ("smc", {"road": "bump"})]


def _same_detail(controller, params, shown=True):
    """The detail alone equals the one the whole evaluation draws; the cached evaluation
    leaves out the details drawn from a run and keeps the rest."""
    dkey = views.design_key(controller, params)
    full = views.evaluate(controller, params)
    lean = views.evaluate_view(dkey, ())
    alone = views.detail_view(dkey)
    assert lean["detail_shown"] == full["detail_shown"] == (full["detail"] is not None) == shown
    assert figpatch.split(alone) == figpatch.split(full["detail"])
    failed = full["response"]["data"] == []            # nothing run: the box says why
    if controller == "leadlag" or failed:              # |S| comes with the loop analysis
        assert figpatch.split(lean["detail"]) == figpatch.split(full["detail"])
    else:
        assert lean["detail"] is None
    assert lean["headline"] == full["headline"] and lean["lines"] == full["lines"]
    assert lean["warnings"] == full["warnings"]
    # both from one run (the box on screen): the same two values, each as cached apart
    both, det = views.evaluate_parts(dkey, ())
    if full["detail_from_run"]:
        assert figpatch.split(det) == figpatch.split(alone)
    else:                                              # the evaluation carries it
        assert det is None and figpatch.split(both["detail"]) == figpatch.split(alone)
    assert set(both) == set(lean)
    for k, v in lean.items():
        if k in ("loop", "response", "current", "detail"):
            assert figpatch.split(both[k]) == figpatch.split(v), k
        elif k not in ("animation", "measures"):
            assert both[k] == v, k
    return full


@pytest.mark.parametrize(("controller", "change"), DESIGNS)
def test_the_detail_alone_is_the_evaluation_s(controller, change):
    _same_detail(controller, {**DEFAULTS, **change})


def test_failures_give_the_same_sentence_in_the_box(monkeypatch):
    full = _same_detail("leadlag", {**DEFAULTS, **DIVERGES})
    assert "diverged" in json.dumps(full["detail"]["layout"])

    def refuse(key, flat):
        raise ValueError("CARE: no stabilizing solution")
    monkeypatch.setattr(views, "controller_from_params", refuse)
    full = _same_detail("lq", dict(DEFAULTS))
    assert "cannot be built" in json.dumps(full["detail"]["layout"])


def test_a_lead_lag_loop_that_cannot_be_analysed_hides_the_box(monkeypatch):
    def fails(*_a, **_k):
        raise ValueError("no loop")
    monkeypatch.setattr(views, "loop_analysis", fails)
    _same_detail("leadlag", {**DEFAULTS, "ll-gain": 13.0}, shown=False)
    _same_detail("lq", {**DEFAULTS, "lq-q1": 171.0})         # the LQ's detail is its run's


NODE_RUN = r"""
const path = process.argv[2];
const written = [], observed = [];
let ioCallback = null, mutate = null;
const box1 = {id: "box1"}, box2 = {id: "box2"};
let current = box1;
globalThis.window = globalThis;
globalThis.dash_clientside = {no_update: "NO_UPDATE",
                              set_props: (id, props) => written.push([id, props.data])};
const mode = process.argv[3];
if (mode === "io") {
  globalThis.IntersectionObserver = function (cb) {
    ioCallback = cb;
    this.observe = (el) => observed.push(["observe", el.id]);
    this.unobserve = (el) => observed.push(["unobserve", el.id]);
  };
  globalThis.MutationObserver = function (cb) { mutate = cb; this.observe = () => {}; };
  globalThis.document = {readyState: "complete", body: {},
                         getElementById: (id) => (id === "detail-box" ? current : null)};
}
require(path);
const ns = globalThis.dash_clientside.onscreen;
const out = {shown_true: typeof ns.shown(true), shown_false: ns.shown(false),
             shown_junk: ns.shown("yes")};
if (mode === "io") {
  const see = (el, on) => ioCallback([{target: el, isIntersecting: on}]);
  see(box1, true);                 // the first observation agrees with the default: nothing
  see(box1, false); see(box1, false); see(box1, true);
  current = box2; mutate();        // Dash replaced the box
  see(box1, false);                // the old one no longer counts
  current = null; mutate();        // removed (another tab): off screen
  current = box2; mutate(); see(box2, true);
}
out.written = written; out.observed = observed;
console.log(JSON.stringify(out));
"""


@pytest.fixture(scope="module")
def node_run(tmp_path_factory):
    exe = shutil.which("node")
    if exe is None:
        pytest.skip("node is not installed (the browser test exercises the same file)")
    run_js = tmp_path_factory.mktemp("node") / "run.js"
    run_js.write_text(NODE_RUN, encoding="utf-8")

    def run(mode):
        done = subprocess.run([exe, str(run_js), str(ASSET), mode], capture_output=True,
                              text=True, timeout=60, check=True)
        return json.loads(done.stdout)
    return run


def test_the_asset_names_the_ids_of_ids_py():
    text = ASSET.read_text(encoding="utf-8")
    assert f'BOX = "{ids.DETAIL_BOX}"' in text and f'FLAG = "{ids.DETAIL_ON_SCREEN}"' in text


def test_the_observer_writes_only_changes_and_follows_the_box(node_run):
    out = node_run("io")
    assert out["shown_true"] == "number" and out["shown_false"] == "NO_UPDATE"
    assert out["shown_junk"] == "NO_UPDATE"
    assert out["written"] == [[ids.DETAIL_ON_SCREEN, False], [ids.DETAIL_ON_SCREEN, True],
                              [ids.DETAIL_ON_SCREEN, False], [ids.DETAIL_ON_SCREEN, True]]
    assert out["observed"] == [["observe", "box1"], ["unobserve", "box1"], ["observe", "box2"],
                               ["unobserve", "box2"], ["observe", "box2"]]


def test_without_intersection_observer_nothing_is_written(node_run):
    out = node_run("none")            # the store keeps its default: the detail is drawn
    assert out["written"] == [] and out["shown_false"] == "NO_UPDATE"


def test_the_flag_s_request_is_the_figures_callback_s_input(isolated_env):
    from qcar_web.ui import create_app
    client = create_app(background_callback_manager=None).server.test_client()
    cbs = discover(client)
    figures = [c for c in cbs if c.listens_to(ids.DETAIL_SHOWN, "data")]
    assert len(figures) == 1 and "attenuation" in figures[0].output
    assert not [c for c in cbs if c.listens_to(ids.DETAIL_ON_SCREEN, "data")
                and "attenuation" in c.output]           # going off screen asks nothing
    assert "detail" in callbacks.PATCHED_GRAPHS


def test_one_run_per_new_design_on_screen_or_off(post, monkeypatch):
    """A new design costs one run whether the detail is drawn or not (on screen the
    evaluation and the detail come from the same run, each cached); scrolled into view
    after changes off screen, the detail's own run is the only one."""
    runs = []
    real = views.simulate

    def counting(*a, **k):
        runs.append(1)
        return real(*a, **k)
    monkeypatch.setattr(views, "simulate", counting)
    first = post(301.0, None, True)
    assert len(runs) == 1 and "data" in first[ids.DETAIL_GRAPH]["figure"]
    off = post(302.0, first[ids.FIGURE_SIGNATURES]["data"], False)
    assert len(runs) == 2
    back = post(302.0, off[ids.FIGURE_SIGNATURES]["data"], True,
                changed=f"{ids.DETAIL_SHOWN}.data")
    assert len(runs) == 3 and ids.DETAIL_GRAPH in back
    post(301.0, None, True)                     # both cached: no run at all
    assert len(runs) == 3


def test_one_run_per_new_design_on_screen_with_the_cache_down(post, monkeypatch):
    """With a cache that stores nothing (down, or the breaker open) the answer still draws
    its detail from the run that made the evaluation: one run, not two."""
    from qcar_web.ui.server import cache
    runs = []
    real = views.simulate

    def counting(*a, **k):
        runs.append(1)
        return real(*a, **k)
    monkeypatch.setattr(views, "simulate", counting)
    monkeypatch.setattr(cache.Memo, "_set", lambda self, key, value: None)
    answer = post(401.0, None, True)
    assert len(runs) == 1 and "data" in answer[ids.DETAIL_GRAPH]["figure"]
