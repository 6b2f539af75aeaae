"""Designing on the plots, without a browser: loop views, handle moves and clicks as
parameter changes, history, pins and the decorated Tune figures (ui.designtools,
ui.loopviews, ui.design_panel.tune_outputs)."""
import math
from urllib.parse import parse_qsl

import flask
import numpy as np
import pytest

from qcar_web import analysis, loci
from qcar_web.controllers import LeadLag
from qcar_web.params import DEFAULTS, controller_from_params
from qcar_web.plant import QuarterCar
from qcar_web.ui.kinds import UI_KINDS
from qcar_web.ui.panels import design_panel
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.plots import loopviews as lv
from qcar_web.ui.server import cache as C
from qcar_web.ui.viewmodels import designtools as dt
from qcar_web.ui.viewmodels import state, views
from tests.helpers import as_go, assert_finite_figure

KEY = views.design_key("leadlag", DEFAULTS)


def _q(query: str) -> dict:
    return dict(parse_qsl(query.lstrip("?")))


@pytest.mark.parametrize("controller", ["leadlag", "lq", "fuzzy"])
@pytest.mark.parametrize("view", [v for v in lv.LOOP_VIEWS if v != "bode"])
def test_every_loop_view_draws_a_valid_finite_figure(view, controller):
    out = dt.loop_view(view, views.design_key(controller, DEFAULTS), (30.0, 6.0))
    fig = as_go(out["figure"])                          # plotly validates every key
    assert_finite_figure(out["figure"])
    if controller == "fuzzy":
        assert "nonlinear" in fig.layout.annotations[0].text
        return
    assert len(fig.data) >= 2
    shapes = out["figure"]["layout"].get("shapes") or []
    assert shapes[:len(out["handles"])] == out["handles"]     # handles first: shapes[i]
    if (view, controller) == ("pz", "leadlag"):
        assert [h["name"] for h in out["handles"]] == [f"ll-{r}{i}" for r in "zp"
                                                        for i in (1, 2, 3)]
    if view == "rlocus" and controller == "leadlag":
        assert set(out["clicks"].values()) == {"gain"}
    if view in ("pz", "rlocus") and controller == "lq":
        assert set(out["clicks"].values()) == {"lq-r", "lq-xi"}


def test_a_moved_pz_handle_sets_its_corner_and_others_stay():
    handles = dt.loop_view("pz", KEY)["handles"]
    i = [h["name"] for h in handles].index("ll-z2")
    changes = dt.moves_to_params({f"shapes[{i}].xanchor": 80.0, f"shapes[{i}].yanchor": 3.0},
                                 handles, "leadlag", DEFAULTS)
    assert changes == {"ll-z2": 80.0}
    q = dt.changed_query("leadlag", DEFAULTS, changes)
    controller, params, notes = state.from_query(q)
    assert (controller, params["ll-z2"], notes) == ("leadlag", 80.0, [])
    # beyond the range: the link carries the value, the state path clamps it with a notice
    far = dt.changed_query("leadlag", DEFAULTS, dt.moves_to_params(
        {f"shapes[{i}].xanchor": 5e5}, handles, "leadlag", DEFAULTS))
    _, params, notes = state.from_query(far)
    assert params["ll-z2"] == 1e4 and any("clamped" in n for n in notes)
    # zooms, other shapes, junk: nothing
    for junk in ({"xaxis.range[0]": 1}, {"shapes[40].xanchor": 3.0}, None, "x",
                 {f"shapes[{i}].xanchor": -5.0}):
        assert dt.moves_to_params(junk, handles, "leadlag", DEFAULTS) == {}
    assert dt.changed_query("leadlag", DEFAULTS, {}) is None


def test_dragging_the_gain_handle_up_6_db_doubles_the_gain():
    bode = views.evaluate("leadlag", DEFAULTS)["loop"]
    out = lv.bode_tools(bode, UI_KINDS["leadlag"].bode_handles, LeadLag(), 30.0)
    (h,) = out["handles"]
    assert h["name"] == "ll-gain" and out["figure"]["layout"]["shapes"][0] == h
    # the handle sits on |L| at the gain crossover
    assert h["yanchor"] == pytest.approx(0.0, abs=1e-3)
    changes = dt.moves_to_params({"shapes[0].yanchor": h["yanchor"] + 20 * math.log10(2)},
                                 out["handles"], "leadlag", DEFAULTS)
    assert changes["ll-gain"] == pytest.approx(24.0, rel=1e-4)
    # moved sideways onto another frequency: |L| passes through the new point
    changes = dt.moves_to_params({"shapes[0].xanchor": 5.0, "shapes[0].yanchor": 0.0},
                                 out["handles"], "leadlag", DEFAULTS)
    loop = analysis.continuous_loop(QuarterCar(), LeadLag(gain=changes["ll-gain"]))
    assert analysis.loop_gain_at(loop, 5.0) == pytest.approx(0.0, abs=1e-3)
    # every other shape of the Bode view is below the drag surface
    assert all(s.get("layer") == "below" for s in out["figure"]["layout"]["shapes"][1:])


def test_a_root_locus_click_sets_the_gain_of_the_clicked_point():
    out = dt.loop_view("rlocus", KEY)
    fig = as_go(out["figure"])
    curve = next(int(k) for k, v in out["clicks"].items() if v == "gain")
    tr = fig.data[curve]
    k = len(tr.x) // 2
    click = {"points": [{"curveNumber": curve, "pointNumber": k, "x": float(tr.x[k]),
                         "y": float(tr.y[k])}]}
    changes = dt.click_to_params(click, out["clicks"], "leadlag", DEFAULTS)
    # float32 on the wire: the gain of the drawn point to the precision drawn
    assert changes["ll-gain"] == pytest.approx(float(tr.customdata[k]), rel=1e-3)
    loop1 = loci.unit_gain_loop(QuarterCar(), LeadLag())
    assert loci.gain_at_point(loop1, complex(-tr.x[k], tr.y[k])) == pytest.approx(
        changes["ll-gain"], rel=1e-4)
    for junk in (None, {}, {"points": []}, {"points": [{"curveNumber": curve, "x": "a"}]},
                 {"points": [{"curveNumber": 99, "x": 1.0, "y": 0.0}]}):
        assert dt.click_to_params(junk, out["clicks"], "leadlag", DEFAULTS) == {}


def test_lq_pole_map_click_sets_the_weight_of_the_path():
    out = dt.loop_view("rlocus", views.design_key("lq", DEFAULTS))
    curve, pid = next((int(k), v) for k, v in out["clicks"].items() if v == "lq-xi")
    tr = as_go(out["figure"]).data[curve]
    click = {"points": [{"curveNumber": curve, "x": float(tr.x[0]), "y": float(tr.y[0]),
                         "customdata": float(tr.customdata[0])}]}
    assert dt.click_to_params(click, out["clicks"], "lq", DEFAULTS) == {
        pid: pytest.approx(float(tr.customdata[0]), rel=1e-4)}


def _line_paths(weights, xs):
    """A synthetic R path: one branch of real poles at -xs with the given weights."""
    poles = -np.asarray(xs, float)[:, None].astype(complex)
    return loci.PolePaths(feedback_now=poles[1], estimator_now=np.zeros(0, complex),
                          r_values=np.asarray(weights, float), feedback=poles,
                          xi_values=np.zeros(0), estimator=np.zeros((0, 0), complex))


def test_lq_weight_at_interpolates_on_the_path_and_runs_on_past_its_ends():
    paths = _line_paths([1e-2, 1e-1, 1.0], [1.0, 10.0, 100.0])
    at = lambda x, y=0.0: lv.lq_weight_at(lv.lq_branches(paths), "lq-r", x, y)   # noqa: E731
    assert at(10.0) == pytest.approx(0.1, rel=1e-12)                 # on a sample
    assert at(math.sqrt(10.0)) == pytest.approx(math.sqrt(1e-3), rel=1e-12)   # between
    # off the path: the nearest point of it in the log plane, ln(10 + 1j) -> ln|10 + 1j|
    assert at(10.0, 1.0) == pytest.approx(0.1 * math.hypot(10.0, 1.0) / 10.0, rel=1e-12)
    assert at(10.0, -1.0) == at(10.0, 1.0)
    # past the ends: on along the end segment, one segment at most (then the state clamps)
    assert at(1000.0) == pytest.approx(10.0, rel=1e-12)
    assert at(1e6) == pytest.approx(10.0, rel=1e-12)
    assert at(0.1) == pytest.approx(1e-3, rel=1e-12)
    for junk in ((0.0, 0.0), (-3.0, 1.0), (math.nan, 0.0), (3.0, math.inf)):
        assert at(*junk) is None
    assert lv.lq_weight_at(lv.lq_branches(paths), "lq-xi", 10.0, 0.0) is None   # no such path


def _lq_map():
    out = dt.loop_view("pz", views.design_key("lq", DEFAULTS))
    return out, loci.lq_pole_paths(controller_from_params("lq", DEFAULTS), QuarterCar())


def test_lq_handles_are_the_slowest_poles_each_weight_moves():
    out, paths = _lq_map()
    hs = out["handles"]
    assert [h["name"] for h in hs] == ["lq-r", "lq-xi"]
    assert fg.decode(out["figure"])["layout"]["shapes"][:2] == hs
    for h, now in zip(hs, (paths.feedback_now, paths.estimator_now), strict=True):
        s = complex(-h["xanchor"], h["yanchor"])
        assert np.min(np.abs(now - s)) < 1e-9 and s.imag >= 0       # one of the design's poles
        # the slowest pole the sweep moves: any slower one is the integrator leak
        # (-0.01 rad/s, the same for every R), which no weight moves
        slower = [p for p in now if p.real > s.real + 1e-9]
        assert all(abs(p + 0.01) < 1e-3 for p in slower), slower
    assert abs(hs[0]["xanchor"] - 0.01) > 0.1


def test_a_dropped_lq_handle_sets_the_weight_whose_path_passes_nearest():
    out, paths = _lq_map()
    hs = out["handles"]

    def drop(i, x, y):
        return dt.moves_to_params({f"shapes[{i}].xanchor": x, f"shapes[{i}].yanchor": y},
                                  hs, "lq", DEFAULTS)
    # dropped where it stands: the weight it has (the path passes through the design)
    assert drop(0, hs[0]["xanchor"], hs[0]["yanchor"]) == {"lq-r": DEFAULTS["lq-r"]}
    assert drop(1, hs[1]["xanchor"], hs[1]["yanchor"]) == {"lq-xi": DEFAULTS["lq-xi"]}
    # dropped on another sample of a path: that sample's weight
    k = 3
    for i, (pid, vals, rows) in enumerate((("lq-r", paths.r_values, paths.feedback),
                                           ("lq-xi", paths.xi_values, paths.estimator))):
        p = rows[k][np.argmax(rows[k].imag)]
        assert drop(i, float(-p.real), float(p.imag)) == {pid: pytest.approx(vals[k], rel=1e-4)}
    # off every path: the weight of the nearest point of the drawn R paths (brute force over
    # the segments, finely sampled, in the same log plane)
    x, y = 6.0, 4.0
    z = lv._log_plane(x, y)
    best = (math.inf, None)
    for pid, vals, poles in lv.lq_branches(paths):
        if pid != "lq-r":
            continue
        q = lv._log_plane(-poles.real, poles.imag)
        for j in range(q.size - 1):
            t = np.linspace(0.0, 1.0, 2001)
            d = np.abs(q[j] + t * (q[j + 1] - q[j]) - z)
            m = int(np.argmin(d))
            if d[m] < best[0]:
                best = (d[m], vals[j] * (vals[j + 1] / vals[j]) ** t[m])
    assert drop(0, x, y)["lq-r"] == pytest.approx(best[1], rel=1e-3)
    # a click there sets the same (one mapping for both)
    curve = next(int(c) for c, pid in out["clicks"].items() if pid == "lq-r")
    assert dt.click_to_params({"points": [{"curveNumber": curve, "x": x, "y": y}]},
                              out["clicks"], "lq", DEFAULTS) == drop(0, x, y)
    # past the path's end: a weight past the range, clamped by the state path with its notice
    for i, pid, far in ((0, "lq-r", 1e-3), (1, "lq-xi", 2e3)):
        changes = drop(i, far, 0.0)
        spec_lo, spec_hi = (1e-5, 1.0) if pid == "lq-r" else (1e-5, 10.0)
        assert not spec_lo <= changes[pid] <= spec_hi
        _, params, notes = state.from_query(dt.changed_query("lq", DEFAULTS, changes))
        assert params[pid] in (spec_lo, spec_hi) and any("clamped" in n for n in notes)
    # junk and other controllers: nothing
    for junk in ({"shapes[0].xanchor": -1.0}, {"shapes[0].xanchor": "x"}, None):
        assert dt.moves_to_params(junk, hs, "lq", DEFAULTS) == {}
    assert dt.moves_to_params({"shapes[0].xanchor": 3.0}, hs, "leadlag", DEFAULTS) == {}


def test_lq_drops_read_the_paths_back_from_the_memoized_view_the_page_shows():
    out, paths = _lq_map()
    drawn = lv.view_branches(out)
    computed = list(lv.lq_branches(paths))
    assert [b[0] for b in drawn] == [b[0] for b in computed]
    for (_, w1, p1), (_, w2, p2) in zip(drawn, computed, strict=True):
        np.testing.assert_allclose(w1, w2, rtol=1e-6)
        np.testing.assert_allclose(p1, p2, rtol=1e-6)
    calls = []

    def memoized(*args):
        calls.append(args)
        return dt.loop_view(*args)
    hs = out["handles"]
    move = {"shapes[0].xanchor": 3.0, "shapes[0].yanchor": 1.0}
    assert dt.moves_to_params(move, hs, "lq", DEFAULTS, "rlocus", memoized) == \
        dt.moves_to_params(move, hs, "lq", DEFAULTS)
    # the very key the figures callback draws the view with (tune_outputs): a cache hit
    assert calls == [("rlocus", views.design_key("lq", DEFAULTS),
                      (DEFAULTS["req-pm-min"], DEFAULTS["req-gm-min"]))]
    assert lv.view_branches({"figure": "junk", "clicks": {"0": "lq-r"}}) == []
    assert lv.view_branches({"figure": out["figure"], "clicks": {"99": "lq-r", "x": 1}}) == []


def test_history_undo_redo_bounded():
    h = None
    for g in range(60):
        h = dt.history_record(h, f"?controller=leadlag&ll-gain={g}")
    assert len(h["past"]) == dt.HISTORY_LIMIT and h["now"].endswith("=59")
    assert dt.history_record(h, h["now"]) == h              # the same design: no new step
    h, q = dt.history_step(h, "undo")
    assert q.endswith("=58") and h["future"][0].endswith("=59")
    h, q = dt.history_step(h, "redo")
    assert q.endswith("=59") and not h["future"]
    h2 = dt.history_record(dt.history_step(h, "undo")[0], "?controller=smc")
    assert h2["future"] == []                               # a new step clears redo
    assert dt.history_step("junk", "undo") == ({"past": [], "future": [], "now": None}, None)


def test_history_coalesces_one_parameter_dragged_quickly():
    """A slider dragged through many values is one undo step; another parameter, or the same
    one after a pause, is a step of its own."""
    h = dt.history_record(None, "?controller=leadlag", at_s=0.0)
    for i, g in enumerate((11, 12, 13, 14)):       # a drag: 0.1 s apart
        h = dt.history_record(h, f"?controller=leadlag&ll-gain={g}", at_s=1.0 + 0.1 * i)
    assert h["past"] == ["?controller=leadlag"] and h["now"].endswith("=14")
    later = 1.3 + dt.COALESCE_S + 0.5
    h = dt.history_record(h, "?controller=leadlag&ll-gain=15", at_s=later)
    assert len(h["past"]) == 2                      # the same parameter after a pause
    h = dt.history_record(h, "?controller=leadlag&ll-gain=15&ll-z2=40", at_s=later + 0.1)
    assert len(h["past"]) == 3                      # another parameter at once
    h, q = dt.history_step(h, "undo")
    h, q = dt.history_step(h, "undo")
    assert q == "?controller=leadlag&ll-gain=14"
    h = dt.history_record(h, "?controller=leadlag&ll-gain=16", at_s=later + 0.2)
    assert h["past"][-1].endswith("=14") and not h["future"]  # after an undo: a new step
    # without times (the library call), every change is a step
    h = dt.history_record(None, "?a=1")
    h = dt.history_record(dt.history_record(h, "?a=2"), "?a=3")
    assert h["past"] == ["?a=1", "?a=2"]
    # a forged time or key from the browser store is dropped, not trusted
    assert "t" not in dt.history_record({"now": "?a=1", "key": "a", "t": "x"}, "?a=1")


def test_pins_up_to_six_and_one_link_carries_them():
    pins = []
    for g in range(7):
        pins, note = dt.add_pin(pins, "leadlag", dict(DEFAULTS, **{"ll-gain": 10.0 + g}))
    assert len(pins) == dt.MAX_PINS and "remove one" in note
    assert [p["name"] for p in pins] == [f"pin {k}" for k in range(1, 7)]
    link = dt.pins_link("smc", DEFAULTS, pins)
    assert dt.pins_from_query(link) == pins
    controller, _, notes = state.from_query(link)
    assert controller == "smc" and notes == []               # pins= is not an unknown param
    assert dt.pin_design(pins[2])[1]["ll-gain"] == 12.0
    assert dt.pins_from_query("?pins=[[1,2],{}]") == [] and dt.pins_from_query("?x=1") is None
    assert dt.clean_pins([{"name": " ", "query": "?controller=lq"}, 5, {"query": "x"}]) == [
        {"name": "pin 1", "query": "?controller=lq"}]


def test_tune_outputs_draw_requirements_pins_and_the_scorecard():
    out = dict(views.evaluate_view(KEY, ()), detail=views.detail_view(KEY))
    pin_params = dict(DEFAULTS, **{"ll-gain": 20.0})
    pins = [{"name": "pin 1", "query": dt.query_for("leadlag", pin_params)}]
    t = design_panel.tune_outputs(out, "leadlag", DEFAULTS, "bode", pins, views.evaluate_view,
                                  dt.loop_view, views.design_key)
    for which in ("response", "current", "loop"):
        names = [tr.get("name") for tr in t[which]["data"]]
        assert "pin 1" in names, which
        assert_finite_figure(t[which])
        as_go(t[which])
    shapes = {s.get("name") for s in t["response"]["layout"]["shapes"]}
    assert "req-att" in shapes
    assert "req-current" in {s.get("name") for s in t["current"]["layout"]["shapes"]}
    assert "req-s-peak" in {s.get("name") for s in t["detail"]["layout"]["shapes"]}
    assert "req-pm" in {s.get("name") for s in t["loop"]["layout"]["shapes"]}
    assert t["tools"]["handles"][0]["name"] == "ll-gain"
    # the keyboard's data of each handle: its parameter's label, range and value, and how a
    # key moves it (as the drop is read back)
    assert t["tools"]["keys"] == {"ll-gain": {
        "label": "Gain K", "unit": "N s/m", "value": DEFAULTS["ll-gain"], "min": 0.1,
        "max": 1000.0, "log": True, "move": "gain"}}
    rows = t["scorecard"]["props"]["children"][1]["props"]["children"]
    assert len(rows) == 6 and all(r["props"]["data-pass"] in ("true", "false") for r in rows)
    # another view: its own ghosts (below), not the Bode ones; the cached figure is left alone
    n_shapes, n_traces = len(out["loop"]["layout"]["shapes"]), len(out["loop"]["data"])
    t = design_panel.tune_outputs(out, "leadlag", DEFAULTS, "nyquist", pins,
                                  views.evaluate_view, dt.loop_view, views.design_key)
    assert [tr.get("name") for tr in t["loop"]["data"]].count("pin 1") == 1
    assert len(out["loop"]["layout"]["shapes"]) == n_shapes
    assert len(out["loop"]["data"]) == n_traces


# --- pinned designs on the pz, root-locus, Nyquist and Nichols views ---------------------------
PIN_LL = dict(DEFAULTS, **{"ll-gain": 20.0})
LOOP_PINS = [{"name": "pin 1", "query": dt.query_for("leadlag", PIN_LL)},
             {"name": "stiff LQ", "query": dt.query_for("lq", dict(DEFAULTS, **{"lq-r": 0.01}))},
             {"name": "pin 3", "query": dt.query_for("fuzzy", DEFAULTS)}]
S_VIEWS = ("pz", "rlocus")


def _tune(controller, view, pins, loop_view=dt.loop_view, params=DEFAULTS):
    out = views.evaluate_view(views.design_key(controller, params), ())
    return design_panel.tune_outputs(out, controller, params, view, pins, views.evaluate_view,
                                     loop_view, views.design_key)


def _trace(fig, name):
    return next(tr for tr in fg.decode(fig)["data"] if tr.get("name") == name)


def _points(tr) -> np.ndarray:
    """A trace's s-plane points (x = -Re s, y = Im s) as complex s, sorted."""
    return np.sort_complex(-np.asarray(tr["x"], float) + 1j * np.asarray(tr["y"], float))


@pytest.mark.parametrize("controller", ["leadlag", "lq"])
@pytest.mark.parametrize("view", [v for v in lv.LOOP_VIEWS if v != "bode"])
def test_pins_are_ghosts_on_every_loop_view_after_its_own_traces(view, controller):
    own = dt.loop_view(view, views.design_key(controller, DEFAULTS), (30.0, 6.0))["figure"]
    t = _tune(controller, view, LOOP_PINS)
    data = t["loop"]["data"]
    assert data[:len(own["data"])] == own["data"]        # the click map's indices still hold
    ghosts = data[len(own["data"]):]
    assert {g["legendgroup"] for g in ghosts} == {"pin 1", "stiff LQ"}   # fuzzy: no loop
    assert [g["name"] for g in ghosts if g["showlegend"]] == ["pin 1", "stiff LQ"]
    assert all(g["hoverinfo"] == "skip" and "customdata" not in g for g in ghosts)
    assert_finite_figure(t["loop"])
    as_go(t["loop"])                                     # plotly validates every key
    if view in S_VIEWS:
        assert {g["marker"]["symbol"] for g in ghosts} == {"diamond-open"}   # hollow
    else:
        assert {g["mode"] for g in ghosts} == {"lines"}
        assert all(g["line"]["color"] == lv.GHOST for g in ghosts)           # dimmed


@pytest.mark.parametrize("view", [v for v in lv.LOOP_VIEWS if v != "bode"])
def test_no_pins_no_ghosts(view):
    own = dt.loop_view(view, KEY, (30.0, 6.0))["figure"]
    for pins in ([], None, "junk", [{"name": "pin 1", "query": "?controller=smc"}]):
        assert _tune("leadlag", view, pins)["loop"]["data"] == own["data"], pins


@pytest.mark.parametrize("view", S_VIEWS)
def test_a_pinned_lead_lag_ghosts_its_closed_loop_poles(view):
    ghost = _trace(_tune("lq", view, LOOP_PINS[:1])["loop"], "pin 1")
    # the pin's own view marks the same poles as the live design's closed-loop poles
    pin_view = dt.loop_view(view, views.design_key("leadlag", PIN_LL))["figure"]
    live = next(tr for tr in fg.decode(pin_view)["data"]
                if str(tr.get("name", "")).startswith("closed-loop poles"))
    np.testing.assert_allclose(_points(ghost), _points(live), rtol=1e-6)
    # and they are the poles of 1 + L for the pinned gain, not the live design's
    loop = analysis.continuous_loop(QuarterCar(), controller_from_params("leadlag", PIN_LL))
    cl = np.sort_complex(analysis.closed_loop_poles(loop))
    cl = cl[-cl.real >= lv.S_AXIS_RANGE[0] * 1e-3]
    np.testing.assert_allclose(_points(ghost), cl, rtol=1e-5)
    assert not np.allclose(_points(ghost), _points(_trace(
        dt.loop_view("pz", KEY)["figure"], "closed-loop poles")), rtol=1e-3)


def test_a_pinned_lq_servo_ghosts_its_feedback_and_estimator_poles():
    ghost = _trace(_tune("leadlag", "pz", LOOP_PINS[1:2])["loop"], "stiff LQ")
    pin_map = fg.decode(dt.loop_view("pz", views.design_key("lq", dict(DEFAULTS, **{
        "lq-r": 0.01})))["figure"])["data"]
    now = np.concatenate([_points(tr) for tr in pin_map
                          if str(tr.get("name", "")).endswith("poles now")])
    np.testing.assert_allclose(_points(ghost), np.sort_complex(now), rtol=1e-6)


def test_a_pinned_loop_ghosts_its_own_nyquist_and_nichols_curves():
    """The pin doubles the gain: its Nyquist curve is the live one scaled by 2 (every point
    on the live curve's grid), its Nichols curve the live one 6.02 dB higher."""
    pins = [{"name": "pin 1", "query": dt.query_for("leadlag", dict(DEFAULTS, **{
        "ll-gain": 2 * DEFAULTS["ll-gain"]}))}]
    loop = analysis.continuous_loop(QuarterCar(), controller_from_params("leadlag", DEFAULTS))
    ny = _trace(_tune("leadlag", "nyquist", pins)["loop"], "pin 1")
    g = np.asarray(ny["x"], float) + 1j * np.asarray(ny["y"], float)
    live = 2.0 * analysis.freq_resp(loop, loci.NYQUIST_OMEGA)
    near = np.min(np.abs(g[:, None] - live[None, :]), axis=1)
    assert 50 <= g.size <= lv.GHOST_POINTS and np.all(near <= 1e-5 * (1 + np.abs(g)))
    ni = _trace(_tune("leadlag", "nichols", pins)["loop"], "pin 1")
    _, ph, mag = loci.nichols_data(loop, analysis.default_omega(n=lv.GHOST_POINTS))
    np.testing.assert_allclose(np.asarray(ni["y"], float), mag + 20 * math.log10(2.0),
                               atol=1e-4)
    np.testing.assert_allclose(np.asarray(ni["x"], float), ph, atol=1e-3)


def test_loop_ghosts_only_while_their_view_is_on_and_memoized(tmp_path):
    """Bode draws no loop-view ghost; each other view asks the memoized loop-view unit for
    each pin's ghost (scalar arguments), so a second change is served from the cache."""
    memo = C.Memo(C.init_cache(flask.Flask("ghosts"), {"CACHE_TYPE": "FileSystemCache",
                                                      "CACHE_DIR": str(tmp_path)}))
    calls = []

    def counted(*args):
        calls.append(args)
        return dt.loop_view(*args)
    cached = memo.wrap("loopview", counted)
    _tune("leadlag", "bode", LOOP_PINS, cached)
    assert calls == []
    for view in ("pz", "nyquist"):
        calls.clear()
        first = _tune("leadlag", view, LOOP_PINS, cached)
        assert sorted(a[-1] for a in calls if len(a) == 4) == ["ghost"] * 3   # three pins
        calls.clear()
        assert _tune("leadlag", view, LOOP_PINS, cached)["loop"] == first["loop"]
        assert calls == []


def test_the_attenuation_band_is_what_the_bound_allows():
    out = views.evaluate_view(KEY, ())
    w = out["measures"]["windows"]
    fig = lv.attenuation_requirement(out["response"], 50.0, w)
    upper, lower = [s for s in fig["layout"]["shapes"] if s.get("name") == "req-att"]
    allowed = upper["y0"] - lower["y1"]
    assert allowed == pytest.approx(0.5 * (w["off"][3] - w["off"][2]))
    assert np.isclose(upper["x0"], w["on"][0]) and np.isclose(upper["x1"], w["on"][1])


def test_handle_keys_name_every_handle_of_every_view_and_kind():
    """Every handle a loop view draws, for every kind, gets keyboard data whose move is the
    one its drop is read back by (:func:`designtools.moves_to_params`)."""
    from qcar_web.kinds import KINDS
    from qcar_web.params import clean_params, params_key
    seen = set()
    for key in KINDS:
        p, _ = clean_params({"controller": key})
        for view in ("pz", "rlocus", "nyquist", "nichols"):
            out = dt.loop_view(view, params_key(key, p), ())
            keys = dt.handle_keys(out["handles"], p)
            assert set(keys) == {h["name"] for h in out["handles"]}, (key, view)
            for pid, k in keys.items():
                assert k["min"] < k["max"] and k["min"] <= k["value"] <= k["max"]
                assert k["move"] == ("path" if pid.startswith("lq-") else "x")
                seen.add(pid)
    assert {"ll-z1", "ll-p1", "ll-p2", "lq-r", "lq-xi"} <= seen
    assert dt.handle_keys([{"name": "nope"}, 3, {"name": "ll-z1"}], {"ll-z1": 5.0}) == {
        "ll-z1": {"label": "Zero z1", "unit": "rad/s", "value": 5.0, "min": 0.1,
                  "max": 1e4, "log": True, "move": "x"}}
