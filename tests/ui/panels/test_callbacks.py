"""The registered callbacks: their size, their ids, and the pattern-matching state sync
through the app (requests built by :mod:`qcar_web.ui.server.dashreq`, as the renderer builds
them)."""
import json

import pytest
from dash._utils import stringify_id

from qcar_web import params as P
from qcar_web.ui import ids
from qcar_web.ui.panels import layout
from qcar_web.ui.server.dashreq import discover, parse_outputs
from tests.helpers import dash_test_client, param_dom_id, post_update

#: The issue-10 bound: no callback has more outputs (a pattern-matching ALL output counts one).
MAX_OUTPUTS = 20


@pytest.fixture(scope="module")
def client(isolated_env):
    return dash_test_client()


def _page_ids(node, out):
    if isinstance(node, (list, tuple)):
        for v in node:
            _page_ids(v, out)
    elif hasattr(node, "_prop_names"):
        cid = getattr(node, "id", None)
        if cid is not None:
            out.append(ids.dom_id(cid))
        _page_ids(getattr(node, "children", None), out)


def test_no_callback_has_more_than_twenty_outputs(client):
    deps = client.get("/_dash-dependencies").get_json()
    counts = {d["output"][:50]: len(parse_outputs(d["output"])) for d in deps}
    assert max(counts.values()) <= MAX_OUTPUTS, counts
    sync = next(d for d in deps if d["output"].startswith("..controller.value"))
    # links, reset, import, controller, tab, the fuzzy designer's edits and the browser's
    # hand-off; the controls are its state (assets/state_sync.js handles their changes)
    assert len(parse_outputs(sync["output"])) == 8 and len(sync["inputs"]) == 7
    assert len(sync["state"]) == 3


def test_dom_ids_are_dash_s_and_unique():
    for cid in (ids.param_id("lq-r"), ids.log_slider_id("smc-w1"), ids.CONTROLLER):
        assert ids.dom_id(cid) == stringify_id(cid)
    assert ids.dom_id(ids.param_id("lq-r")) == '{"name":"lq-r","type":"param"}'
    found = []
    _page_ids(layout.build_layout(), found)
    assert len(found) == len(set(found))
    # every parameter: its control, its box under the parameter's own id (#smc-epsilon), and
    # a log slider for the log-scale ones; the public ids of earlier issues are plain strings
    for pid, spec in P.ALL_PARAMS.items():
        assert param_dom_id(pid) in found and ids.param_box_id(pid) == pid and pid in found
        assert (param_dom_id(pid, log=True) in found) == spec.log
    for public in ("controller", "smc-epsilon", "attenuation", "loop-graph", "response-graph",
                   "current-graph"):
        assert public in found


def _sync(client):
    return next(cb for cb in discover(client) if cb.output.startswith("..controller.value"))


def _handoff(trigger):
    return {f"{ids.SYNC_HANDOFF}.data": {"trigger": trigger, "at": 1}}


def test_a_log_slider_sets_its_box_and_the_link(client):
    sync = _sync(client)
    key = f"{param_dom_id('lq-r', log=True)}.value"
    out = post_update(client, sync.body({"controller.value": "lq", key: -1.0,
                                         **_handoff(ids.log_slider_id("lq-r"))},
                                        changed=f"{ids.SYNC_HANDOFF}.data"))
    assert out[param_dom_id("lq-r")] == {"value": 0.1}
    assert param_dom_id("lq-r", log=True) not in out     # the dragged handle is left alone
    assert "lq-r=0.1" in out["url"]["search"]
    assert out["design-store"]["data"]["params"]["lq-r"] == 0.1


def test_a_link_sets_every_control_and_clamps_with_a_notice(client):
    sync = _sync(client)
    out = post_update(client, sync.body({"url.search": "?controller=smc&smc-epsilon=9"},
                                        changed="url.search"))
    assert out["controller"]["value"] == "smc"
    assert out[param_dom_id("smc-epsilon")]["value"] == P.ALL_PARAMS["smc-epsilon"].max
    assert all(param_dom_id(p) in out for p in P.ALL_PARAMS)
    assert "clamped" in json.dumps(out["notice"]["children"])


def test_outputs_follow_the_request_not_the_registry(client):
    """A request naming fewer components (a hostile or stale page) gets an answer of its own
    shape, never a 500."""
    sync = _sync(client)
    body = sync.body({"url.search": "?controller=smc"}, changed="url.search")
    body["outputs"][1] = body["outputs"][1][:3]
    body["state"][1] = body["state"][1][:2]
    out = post_update(client, body)
    assert sum(1 for k in out if k.startswith('{"name"') and '"param"' in k) == 3


def test_the_breakdown_is_computed_only_while_its_box_is_open(client):
    """The *why* box's lines (four extra runs) come from the design the page copies to
    why-design only while the box is open (assets/state_sync.js ``why``,
    tests/ui/panels/test_state_sync.py); off the cam the server answers no lines."""
    why = next(cb for cb in discover(client) if cb.output == f"{ids.WHY_LIST}.children")
    assert why.inputs == [(ids.WHY_DESIGN, "data")]
    store = {"controller": "leadlag", "params": dict(P.DEFAULTS)}
    out = post_update(client, why.body({f"{ids.WHY_DESIGN}.data": store}))
    text = json.dumps(out[ids.WHY_LIST]["children"])
    assert "current limit removed" in text and "Upper bound" in text
    bump = {"controller": "leadlag", "params": dict(P.DEFAULTS, road="bump")}
    out = post_update(client, why.body({f"{ids.WHY_DESIGN}.data": bump}))
    assert out[ids.WHY_LIST]["children"] == []


def test_a_handed_over_value_is_cleaned_with_a_notice(client):
    """The browser hands over what it cannot check (assets/state_sync.js): the server clamps
    it, says so, and writes the store and the link."""
    sync = _sync(client)
    key = f"{param_dom_id('smc-epsilon')}.value"
    out = post_update(client, sync.body({"controller.value": "smc", key: 9.0,
                                         **_handoff(ids.param_id("smc-epsilon"))},
                                        changed=f"{ids.SYNC_HANDOFF}.data"))
    top = P.ALL_PARAMS["smc-epsilon"].max
    assert out[param_dom_id("smc-epsilon")]["value"] == top
    assert out["design-store"]["data"]["params"]["smc-epsilon"] == top
    assert "clamped" in json.dumps(out["notice"]["children"])


@pytest.mark.parametrize("junk", [None, 5, "x", {"trigger": "url"}, {"trigger": {"type": "param"}},
                                  {"trigger": {"type": "reset", "name": "x"}}])
def test_a_forged_hand_off_is_no_link_reload(client, junk):
    """A hand-off naming no control cleans the controls as they are; it never reloads the
    page's link (which would throw the student's design away)."""
    sync = _sync(client)
    body = sync.body({"controller.value": "smc", "url.search": "?controller=lq",
                      f"{ids.SYNC_HANDOFF}.data": junk}, changed=f"{ids.SYNC_HANDOFF}.data")
    out = post_update(client, body)
    assert out["design-store"]["data"]["controller"] == "smc"


def test_a_link_arrives_through_the_page_search(client):
    sync = _sync(client)
    link = "?controller=smc&smc-epsilon=0.006"
    out = post_update(client, sync.body({"url.search": link, f"{ids.PAGE_SEARCH}.data": link},
                                        changed=f"{ids.PAGE_SEARCH}.data"))
    assert out["design-store"]["data"]["params"]["smc-epsilon"] == 0.006
    assert out["controller"]["value"] == "smc"

def test_the_figures_answer_carries_the_animation_on_the_tune_tab_only(client):
    """One request a change: the car's animation of the run comes with the figures while the
    Tune tab shows it (nothing else asks for it then), and stays behind elsewhere."""
    figs = next(cb for cb in discover(client) if f"..{ids.ATTENUATION}." in cb.output)
    anim_cbs = [cb for cb in discover(client) if ids.ANIM_STORE in cb.output]
    assert anim_cbs and all(not cb.listens_to(ids.DETAIL_BOX, "hidden") for cb in anim_cbs)
    store = {"controller": "leadlag", "params": dict(P.DEFAULTS, **{"ll-gain": 7.5})}
    tune = post_update(client, figs.body({f"{ids.DESIGN_STORE}.data": store,
                                          f"{ids.TABS}.value": ids.TAB_TUNE}))
    anim = tune[ids.ANIM_STORE]["data"]
    assert isinstance(anim, dict) and anim
    other = post_update(client, figs.body({f"{ids.DESIGN_STORE}.data": store,
                                           f"{ids.TABS}.value": ids.TAB_COMPARE}))
    assert ids.ANIM_STORE not in other
