"""The figures callback's Patch decision (:mod:`qcar_web.ui.plots.figpatch`,
:func:`qcar_web.ui.panels.callbacks.figure_answer`): a figure of the shape the page shows travels as
the moves that differ, and the page ends with the new figure exactly; anything else -- a
new shape, no signature, a stale or junk one -- gets the whole figure."""
import copy
import json

import numpy as np
import pytest
from dash import no_update

from qcar_web.params import DEFAULTS
from qcar_web.ui import ids
from qcar_web.ui.panels import callbacks, design_panel
from qcar_web.ui.plots import figpatch
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.server.dashreq import UPDATE, component_props, discover
from qcar_web.ui.viewmodels import designtools, views

#: (controller, slider, two values): a slider change of each controller.
CHANGES = [("leadlag", "ll-gain", 10.0, 14.0), ("lq", "lq-q1", 120.0, 260.0),
           ("fuzzy", "fz-in-width", 1.0, 1.3), ("smc", "smc-epsilon", 0.004, 0.006)]


def _tune(controller, pid, value, view="bode"):
    params = {**DEFAULTS, pid: value}
    out = views.evaluate(controller, params)
    return design_panel.tune_outputs(out, controller, params, view, [], views.evaluate_view,
                                     designtools.loop_view, views.design_key)


@pytest.fixture(scope="module")
def pairs():
    out = {}
    for controller, pid, a, b in CHANGES:
        ta, tb = _tune(controller, pid, a), _tune(controller, pid, b)
        out[controller] = {k: (ta[k], tb[k]) for k in ("loop", "response", "current", "detail")
                           if ta[k] is not None}
    return out


def _renderer_patch(fig: dict, patch: dict) -> dict:
    """Apply a Dash Patch's JSON the way the renderer does (its Assign operations)."""
    assert patch["__dash_patch_update"] == "__dash_patch_update"
    out = copy.deepcopy(fig)
    for op in patch["operations"]:
        assert op["operation"] == "Assign"
        target = out
        for k in op["location"][:-1]:
            target = target[k]
        target[op["location"][-1]] = op["params"]["value"]
    return out


@pytest.mark.parametrize("controller", [c[0] for c in CHANGES])
def test_a_slider_change_patches_only_the_moves_and_gives_the_new_figure(pairs, controller):
    for name, (old, new) in pairs[controller].items():
        sent, _ = figpatch.split(old)
        kind, sig, moves = figpatch.decide(new, sent)
        assert sig == figpatch.split(new)[0]
        assert kind in ("patch", "same"), (controller, name)
        assert figpatch.apply(old, moves) == new
        answer, sig2 = callbacks.figure_answer(new, sent)
        assert sig2 == sig
        if kind == "same":
            assert answer is no_update
            continue
        # only data travels: every assigned path is a move, none of the figure's shape
        for op in answer["operations"]:
            loc = op["location"]
            assert loc[-1] in (*figpatch.TRACE_KEYS, *figpatch.LAYOUT_KEYS,
                               *figpatch.AXIS_KEYS), loc
        assert _renderer_patch(old, answer) == json.loads(json.dumps(new))
        assert len(json.dumps(answer)) < len(json.dumps(new))


def test_the_moves_that_did_not_change_stay_home(pairs):
    old, new = pairs["leadlag"]["loop"]
    _, _, moves = figpatch.decide(new, figpatch.split(old)[0])
    all_moves = figpatch.split(new)[1]
    # the plant's own Bode curves do not move with the controller's gain
    assert 0 < len(moves) < len(all_moves)


def test_the_patch_json_is_dashs_own():
    from dash import Patch
    moves = [(("data", 0, "y"), {"dtype": "f4", "bdata": "AAAA"}), (("layout", "title"),
                                                                     {"text": "t"}),
             (("layout", "xaxis", "range"), [0, 1])]
    p = Patch()
    for path, value in moves:
        target = p
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = value
    assert callbacks.patch_json(moves) == json.loads(json.dumps(p.to_plotly_json()))


def test_the_same_figure_sends_nothing(pairs):
    _, new = pairs["lq"]["detail"]
    sig, _ = figpatch.split(new)
    assert figpatch.decide(new, sig) == ("same", sig, [])
    assert callbacks.figure_answer(new, sig) == (no_update, sig)


JUNK = [None, "", ":", "abc", "a:b", "x" * 5000, 1, 1.5, float("nan"), True, [], {}, [1, 2],
        {"loop": "a:b"}, ["deadbeef:"]]


@pytest.mark.parametrize("sent", JUNK, ids=repr)
def test_junk_or_missing_signatures_get_the_whole_figure(pairs, sent):
    _, new = pairs["smc"]["detail"]
    assert figpatch.decide(new, sent)[0] == "full"
    answer, sig = callbacks.figure_answer(new, sent)
    assert answer is new and sig == figpatch.split(new)[0]


def test_another_shape_gets_the_whole_figure(pairs):
    ll, lq = pairs["leadlag"]["detail"][1], pairs["lq"]["detail"][1]
    assert figpatch.decide(lq, figpatch.split(ll)[0])[0] == "full"
    # a stale signature of the same shape with one move fewer or more: whole figure
    sig, _ = figpatch.split(lq)
    shape, moves = sig.split(":")
    assert figpatch.decide(lq, f"{shape}:{moves.rsplit(',', 1)[0]}")[0] == "full"
    assert figpatch.decide(lq, f"{shape}:{moves},abcdef012345")[0] == "full"
    # an extra trace (a pin's ghost) is another shape
    more = dict(lq, data=[*lq["data"], lq["data"][0]])
    assert figpatch.decide(more, sig)[0] == "full"


def test_not_a_figure_has_no_signature():
    for junk in (None, [], {"data": 1, "layout": {}}, {"data": [1], "layout": {}}):
        assert figpatch.split(junk) == (None, [])
    fig = fg.empty_figure("x")
    assert figpatch.decide(fig, None)[0] == "full"


def test_the_detail_figures_keep_the_extrema_of_the_data():
    """The LQ estimates (min/max per column) and the phase plane keep every group's extreme
    samples, whatever the decimation drops."""
    params = dict(DEFAULTS)
    from qcar_web.controllers.lq import ESTIMATE_STATES
    from qcar_web.params import controller_from_params, scenario_from_params
    from qcar_web.simulation import simulate
    ctrl = controller_from_params("lq", params)
    res = simulate(ctrl, **scenario_from_params(params).kwargs())
    fig = fg.decode(fg.estimates_figure(res.t, res.controller_states[:, list(ESTIMATE_STATES)],
                                        res.state[:, :4], ctrl.design().observer_poles,
                                        res.controller_on))
    data = {"truth": res.state[:, :4],
            "estimate": res.controller_states[:, list(ESTIMATE_STATES)]}
    for i, tr in enumerate(fig["data"]):
        k = i // 2
        want = data[tr["name"]][:, k] * fg.ESTIMATED_STATES[k][2]
        assert np.isclose(tr["y"].max(), want.max(), rtol=1e-6, atol=1e-9)
        assert np.isclose(tr["y"].min(), want.min(), rtol=1e-6, atol=1e-9)
    from qcar_web.sliding import OFF, PHASE_NAMES
    rng = np.random.default_rng(3)
    x, v = np.cumsum(rng.normal(size=20000)) * 1e-5, np.cumsum(rng.normal(size=20000)) * 1e-3
    phases = rng.integers(0, 4, 20000)
    at_limit = rng.random(20000) < 0.3
    pp = fg.decode(fg.phase_plane_figure(x, v, np.array([-0.1, 0.1]), np.array([1.0, -1.0]),
                                         0.004, 300.0, 0.1, phases=phases, at_limit=at_limit,
                                         max_points=500))
    names = {"controller off": phases == OFF, "force at the limit": at_limit,
             **{PHASE_NAMES[k]: phases == k for k in range(4) if k != OFF and k in PHASE_NAMES}}
    groups = [tr for tr in pp["data"] if tr.get("mode") == "markers"]
    assert {tr["name"] for tr in groups} == set(names)
    for tr in groups:
        mask = names[tr["name"]]
        assert tr["x"].size <= 500 + 4 < mask.sum()
        for arr, ref in ((tr["x"], x[mask] * 1e3), (tr["y"], v[mask])):
            assert np.isclose(arr.max(), ref.max(), rtol=1e-6)
            assert np.isclose(arr.min(), ref.min(), rtol=1e-6)


def test_the_callback_patches_for_the_signatures_the_page_sends(isolated_env):
    """Through Dash: the first answer is whole and carries signatures; sent back with the
    next slider change, they get Patches (and exactly the new figures once applied); junk
    signatures get whole figures."""
    from qcar_web.ui import create_app
    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    cb = next(c for c in discover(client) if c.listens_to(ids.DESIGN_STORE, "data")
              and "attenuation" in c.output)
    values = {k: dict(v) for k, v in component_props(client.get("/_dash-layout").get_json())
              .items()}

    def post(value, sigs):
        values[ids.DESIGN_STORE] = {"data": {"controller": "lq",
                                             "params": {**DEFAULTS, "lq-q1": value}}}
        values[ids.FIGURE_SIGNATURES] = {"data": sigs}
        body = cb.body(changed=f"{ids.DESIGN_STORE}.data", values=values)
        r = client.post(UPDATE, json=body)
        assert r.status_code == 200
        return r.get_json()["response"]

    first = post(150.0, None)
    graphs = (ids.LOOP_GRAPH, ids.RESPONSE_GRAPH, ids.CURRENT_GRAPH, ids.DETAIL_GRAPH)
    assert all("data" in first[g]["figure"] for g in graphs)
    sigs = first[ids.FIGURE_SIGNATURES]["data"]
    assert set(sigs) == {*callbacks.PATCHED_GRAPHS, callbacks.ANSWERED}
    second = post(210.0, sigs)
    whole = post(210.0, None)
    for g in graphs:
        fig = second[g]["figure"]
        assert "__dash_patch_update" in fig
        assert _renderer_patch(first[g]["figure"], fig) == whole[g]["figure"]
    assert second[ids.FIGURE_SIGNATURES]["data"] == whole[ids.FIGURE_SIGNATURES]["data"]
    for junk in ({"loop": 3, "detail": ["x"]}, "junk", [1], {"response": "a:b"}):
        got = post(175.0, junk)
        assert all("data" in got[g]["figure"] for g in graphs)
