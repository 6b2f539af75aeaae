"""The Studies tab as plain functions: validation, runs, views, components, figure builders."""
import flask
import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.ui.panels import studies_tab as T
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.server import cache as C
from qcar_web.ui.viewmodels import studies as S
from qcar_web.ui.viewmodels import views as V
from tests.helpers import as_go, assert_finite_figure

FULL = V.full_key(P.DEFAULTS)


def _run(*args, **kw):
    """:func:`S.execute` as the tab's callback answers it: (figure, summary, invalid)."""
    return T.outputs(S.execute(*args, **kw))[:3]


def test_clean_study_clamps_and_explains():
    st, lo, hi, n, notes = S.clean_study("smc-eps", 0.009, 0.002, 8)
    assert (st.key, lo, hi, n, notes) == ("smc-eps", 0.002, 0.009, 8, [])
    st, lo, hi, n, notes = S.clean_study("smc-eps", -1, "abc", 10_000)
    assert lo == 0.0 and hi == st.high and n == st.max_points and len(notes) == 3
    st, lo, hi, n, notes = S.clean_study("lq-r", 0.0, 1e9, 5)
    assert lo == P.ALL_PARAMS["lq-r"].min and hi == P.ALL_PARAMS["lq-r"].max
    _, lo, hi, n, notes = S.clean_study("ll-gain", 5.0, 5.0, 7)
    assert n == 1 and notes
    with pytest.raises(ValueError):
        S.clean_study("rm -rf", 0, 1, 2)
    with pytest.raises(ValueError):
        S.clean_study(["smc-eps"], 0, 1, 2)


def test_values_log_and_linear():
    assert np.allclose(S.study_values(S.STUDIES["lq-r"], 1e-4, 1e-2, 3), [1e-4, 1e-3, 1e-2])
    assert np.allclose(S.study_values(S.STUDIES["smc-eps"], 0.0, 0.01, 3), [0, 0.005, 0.01])
    # the bounds keep every study within the backend's budget
    assert S.STUDIES["road-freq"].max_points * 4 <= 400


def test_eps_sweep_runs_with_progress_and_draws():
    calls = []
    r = S.run_study("smc-eps", 0.002, 0.009, 8, "leadlag", FULL,
                    progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (8, 8) and len(calls) == 8
    s = r["series"][0]
    assert s["key"] == "smc" and len(s["x"]) == 8 and all(s["valid"])
    view = S.study_view(r)
    assert view["summary"][0] == "8 runs, 8 valid." and view["invalid"] == []
    assert "Click a point" in view["summary"][1]
    fig, summary, invalid, targets = T.outputs(view)
    # attenuation, peak current, the current design's diamond, the best point's star
    assert [t.name for t in as_go(fig).data] == ["attenuation", "peak phase current",
                                                 "current design", "best point"]
    assert invalid == [] and targets["traces"]["0"]["param"] == "smc-epsilon"
    assert targets["traces"]["0"]["x"] == s["x"] and targets["traces"]["0"]["controller"] == "smc"
    assert "8 runs, 8 valid" in summary[0].children
    assert_finite_figure(fig)
    assert "eps" in as_go(fig).layout.xaxis2.title.text


def test_frequency_sweep_every_controller_on_one_plot():
    r = S.run_study("road-freq", 2.0, 8.0, 4, "smc", FULL)
    assert [s["key"] for s in r["series"]] == list(P.CONTROLLER_KEYS)
    assert r["series"][0]["x"] == [2.0, 4.0, 6.0, 8.0]
    fig, _, _, targets = T.outputs(S.study_view(r))
    names = [t.name for t in as_go(fig).data]
    n = len(P.CONTROLLER_KEYS)
    assert names[:n] == [s["label"] for s in r["series"]]
    assert len(names) == 2 * n and all(name.startswith("best, ") for name in names[n:])
    assert targets["traces"]["3"] == {"controller": "smc", "param": "road-freq",
                                      "x": [2.0, 4.0, 6.0, 8.0], "set": {"road": "cam"}}
    assert_finite_figure(fig)


def test_autotune_respects_the_limit_and_links_the_design():
    r = S.run_study("autotune", 0.0, 0.0, 12, "leadlag", FULL)
    grid = S.STUDIES["ll-gain"]
    assert r["n_seeds"] == grid.points and r["evaluations"] <= 12 + grid.points + 1
    assert set(r["changed"]) == {"ll-gain"} and r["feasible"]
    old, new = r["changed"]["ll-gain"]
    assert old == P.DEFAULTS["ll-gain"] and grid.low <= new <= old * 10
    # no tab= in the link: the Tune tab, the default, is what a link without it selects
    assert r["query"].startswith("?controller=leadlag") and "tab=" not in r["query"]
    assert r["after"]["fraction_at_limit"] <= S.DEFAULT_MAX_AT_LIMIT_PCT / 100
    assert "60 %" in r["constraint"] and "4 A" in r["constraint"]
    fig, summary, invalid, _ = T.outputs(S.study_view(r))
    assert list(as_go(fig).data[0].x) == ["current design", "best sweep point", "auto-tuned"]
    assert invalid == []
    text = " ".join(str(getattr(c, "children", "")) for c in summary)
    assert "Constraint: stable linear loop" in text and "Best point of that sweep" in text
    assert any(getattr(c, "href", "").startswith("/?controller=leadlag") for c in summary)
    assert [c.id for c in summary if getattr(c, "href", None)] == ["study-apply"]


@pytest.mark.parametrize("aset", ["printed", "as-run"])
def test_autotune_is_never_worse_than_the_gain_sweep(aset):
    """Issue 11: the auto-tune returned K = 3.77 at 31.7 % while the sweep's K = 6 gave
    35.4 % (eq. 1 as printed, 4 A clamp; its constraint was the current an unlimited run
    would ask for).  Now it constrains what the run draws (the clamp, or the as-run set's
    4 A guideline) and the time at the limit, and starts from the sweep's grid."""
    from qcar_web import sweeps

    params = dict(P.DEFAULTS, assumptions=aset)
    full = V.full_key(params)
    kw = P.scenario_from_params(params).kwargs()
    base = P.controller_from_params("leadlag", params)
    k6 = sweeps.evaluate(sweeps.with_param(base, "gain", 6.0), **kw)
    if aset == "printed":           # the figures, as measured
        k377 = sweeps.evaluate(sweeps.with_param(base, "gain", 3.77), **kw)
        assert k377.attenuation_pct == pytest.approx(31.70, abs=0.01)
        assert k6.valid and k6.attenuation_pct == pytest.approx(35.44, abs=0.01)
    st = S.STUDIES["ll-gain"]
    sweep = S.run_study("ll-gain", st.low, st.high, st.points, "leadlag", full)["series"][0]
    for pct in (100.0, 60.0, 30.0):
        con = sweeps.Constraint(S.current_limit(P.scenario_from_params(params)), pct / 100)
        ok = [a for a, i, f, v in zip(sweep["attenuation_pct"], sweep["peak_current_a"],
                                      sweep["fraction_at_limit"], sweep["valid"], strict=True)
              if con.admits(sweeps.Point(v, a, i, f))]
        r = S.run_study("autotune", 0.0, 0.0, 20, "leadlag", full, pct)
        assert r["feasible"] and r["after"]["attenuation_pct"] >= max(ok)
        assert con.admits(sweeps.Point(True, r["after"]["attenuation_pct"],
                                       r["after"]["peak_current_a"],
                                       r["after"]["fraction_at_limit"]))
        assert r["after"]["peak_current_a"] <= 4.0 + sweeps.CURRENT_TOL_A
        assert r["seed_best"]["point"]["attenuation_pct"] == pytest.approx(max(ok))
        if con.admits(k6):
            assert r["after"]["attenuation_pct"] >= k6.attenuation_pct


def test_autotune_says_when_the_start_breaks_the_constraint_and_lists_only_changes():
    """Issue 27: the default lead-lag sits at the 4 A limit longer than the constraint
    allows; the view says so rather than reading as a worse design, and a result dict whose
    tuned values equal the start lists no change."""
    r = S.run_study("autotune", 0.0, 0.0, 6, "leadlag", FULL)
    view = S.study_view(r)
    text = " ".join(view["summary"])
    assert r["start_breaks"] and "The starting design breaks this constraint" in text
    assert r["start_breaks"] in text
    same = dict(r, start_breaks="", changed={})
    view = S.study_view(same)
    assert view["changes"] == ["No parameter changed: the starting design is the best found."]
    assert "at least as good" in " ".join(view["summary"])
    assert S._two_values(1.005, 1.0049) == "1.005 -> 1.0049"


def test_autotune_full_moves_the_zeros_and_poles():
    r = S.run_study("autotune-full", 0.0, 0.0, 40, "leadlag", FULL)
    assert "ll-gain" in r["changed"] and set(r["changed"]) <= set(S.AUTOTUNE_FULL_PARAMS["leadlag"])
    assert len(r["changed"]) > 1 and all(old != new for old, new in r["changed"].values())
    assert r["after"]["attenuation_pct"] >= r["seed_best"]["point"]["attenuation_pct"]


def test_clicking_a_point_applies_it():
    from qcar_web.ui.viewmodels import state

    r = S.run_study("ll-gain", 1.0, 100.0, 5, "leadlag", FULL)
    view = S.study_view(r)
    data = {"controller": "smc", "params": dict(P.DEFAULTS, **{"smc-epsilon": 0.006})}
    click = {"points": [{"curveNumber": 0, "pointIndex": 2, "pointNumber": 2,
                         "x": float(np.float32(10.0)), "y": 31.9}]}
    search, note = S.apply_click(click, view["targets"], data)
    controller, params, notices = state.from_query(search)
    assert controller == "leadlag" and params["ll-gain"] == r["series"][0]["x"][2] == 10.0
    assert params["smc-epsilon"] == 0.006 and notices == [] and search.endswith("tab=studies")
    assert "Gain K = 10" in note
    # the frequency study sets the road to the cam at that frequency, for that controller
    fr = S.study_view(S.run_study("road-freq", 2.0, 8.0, 4, "lq", FULL))
    search, _ = S.apply_click({"points": [{"curveNumber": 1, "pointIndex": 3}]},
                              fr["targets"], {"controller": "smc", "params": {"road": "iso"}})
    assert "controller=lq" in search and "road-freq=8.0" in search and "road=" not in search
    for bad in (None, {}, {"points": []}, {"points": [{"curveNumber": 2, "pointIndex": 0}]},
                {"points": [{"curveNumber": 0, "pointIndex": 99}]},
                {"points": [{"curveNumber": True, "pointIndex": 0}]},
                {"points": [{"curveNumber": "0", "pointIndex": 0}]}):
        assert S.apply_click(bad, view["targets"], data)[0] is None
    assert S.apply_click(click, None, data)[0] is None
    evil = {"traces": {"0": {"controller": "x", "param": "nope", "x": [1]}}}
    assert S.apply_click(click, evil, data)[0] is None
    evil = {"traces": {"0": {"controller": "leadlag", "param": "ll-gain", "x": [1e99] * 3}}}
    search, note = S.apply_click(click, evil, data)
    assert "ll-gain=1000.0" in search and "outside" in note


def test_study_axis_never_turns_a_small_change_into_a_cliff():
    r = S.run_study("smc-eps", 0.002, 0.009, 8, "smc", FULL)
    att = r["series"][0]["attenuation_pct"]
    fig = as_go(S.study_view(r)["figure"])
    lo, hi = fig.layout.yaxis.range
    assert hi - lo >= fg.MIN_SPAN_PCT and lo <= min(att) and hi >= max(att)
    assert fg.span_range([30.0, 30.15]) == pytest.approx([25.075, 35.075])
    assert fg.span_range([0.0, 50.0]) == pytest.approx([-4.0, 54.0])
    assert fg.span_range([]) == [0.0, fg.MIN_SPAN_PCT]


def test_invalid_points_are_omitted_and_listed():
    series = {"key": "smc", "label": "Sliding mode", "x": [1.0, 2.0, 3.0, 4.0],
              "attenuation_pct": [10.0, 0.0, 30.0, float("nan")],
              "peak_current_a": [1.0, 0.0, 3.0, 1.0], "fraction_at_limit": [0.0, 0.0, 0.1, 0.0],
              "valid": [True, False, True, True], "reason": ["", "diverged at t = 1.00 s", "", ""]}
    fig = fg.sweep_figure(series, "eps", "Study", limit_a=4.0)
    assert list(as_go(fig).data[0].x) == [1.0, 3.0]
    assert "2 invalid points omitted" in as_go(fig).layout.title.text
    bad = fg.invalid_points([series], "eps")
    assert bad == ["eps = 2: diverged at t = 1.00 s", "eps = 4: no valid result"]
    assert_finite_figure(fig)
    none = dict(series, valid=[False] * 4)
    assert as_go(fg.sweep_figure(none, "eps", "Study")).data == ()
    assert as_go(fg.frequency_figure([none])).data == ()
    assert "omitted" in as_go(fg.frequency_figure([series, none])).layout.title.text
    bad_shape = dict(series, x=[1.0])
    assert as_go(fg.sweep_figure(bad_shape, "eps", "Study")).data == ()


def test_autotune_figure_missing_points():
    ok = {"valid": True, "attenuation_pct": 50.0, "peak_current_a": 3.0}
    bad = {"valid": False, "attenuation_pct": 0.0, "peak_current_a": float("nan")}
    assert len(as_go(fg.autotune_figure(ok, ok)).data) == 2
    assert list(as_go(fg.autotune_figure(ok, ok, sweep_best=ok)).data[0].x) == [
        "current design", "best sweep point", "auto-tuned"]
    fig = fg.autotune_figure(bad, ok)
    assert list(as_go(fig).data[0].x) == ["auto-tuned"]
    assert "current design" in as_go(fig).layout.title.text
    assert as_go(fg.autotune_figure(bad, bad)).data == ()


def test_execute_never_raises_and_uses_the_store():
    fig, summary, invalid = _run("nope", 0, 1, 2, {"controller": "smc"})
    assert as_go(fig).data == () and "could not run" in summary[0].children and invalid == []
    fig, summary, _ = _run("smc-eps", 0.002, 0.004, 2,
                           {"controller": "bogus", "params": {"duration": "x"}})
    texts = " ".join(str(p.children) for p in summary)
    assert len(as_go(fig).data) == 4 and "not a number" in texts and "Controller" in texts
    _, summary, _ = _run("autotune", 0, 0, 2, {"controller": "leadlag",
                                                "params": {"duration": 2.0}},
                         max_at_limit="lots")
    assert "Time at the limit: not a number; using 60 %." in str(summary[0].children)


def test_execute_reports_a_failing_study_as_a_sentence(monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("worker exploded")
    monkeypatch.setattr(S, "run_study", boom)
    fig, summary, _ = _run("smc-eps", 0.002, 0.004, 2, None)
    assert "The study failed: RuntimeError: worker exploded." == summary[0].children
    assert as_go(fig).layout.annotations[0].text == summary[0].children


def test_execute_memoizes_the_study(tmp_path, monkeypatch):
    memo = C.Memo(C.init_cache(flask.Flask("s"), {"CACHE_TYPE": "FileSystemCache",
                                                 "CACHE_DIR": str(tmp_path)}), namespace="t")
    calls = []
    real = S.run_study

    def counting(*a, **k):
        calls.append(a)
        return real(*a, **k)
    monkeypatch.setattr(S, "run_study", counting)
    a = S.execute("ll-gain", 5.0, 20.0, 3, None, memo)
    b = S.execute("ll-gain", 5.0, 20.0, 3, {}, memo)
    S.execute("ll-gain", 5.0, 21.0, 3, {}, memo)
    assert len(calls) == 2 and memo.stats["hits"] == 1
    assert a["figure"] == b["figure"]


def test_form_values_per_kind():
    for kind in S.STUDIES:
        low, high, n, hidden, hint, tune_hidden = S.form_values(kind)
        assert isinstance(hint, str) and hint and n >= 1 and low <= high
        assert (not tune_hidden) == kind.startswith("autotune")
        assert hidden == (kind.startswith("autotune") or S.STUDIES[kind].kind == "robustness")
    assert S.form_values("garbage") == S.form_values(S.DEFAULT_STUDY)


def test_layout_has_a_studies_tab():
    from qcar_web.ui import ids
    from qcar_web.ui.panels import layout

    text = str(layout.build_layout())
    for cid in (ids.STUDY_RUN, ids.STUDY_CANCEL, ids.STUDY_PROGRESS, ids.STUDY_GRAPH):
        assert cid in text
    assert "Studies" in text


def test_a_job_that_raised_in_the_worker_shows_a_sentence(caplog):
    from dash.exceptions import BackgroundCallbackError

    out = T.job_failed(BackgroundCallbackError("An error occurred: boom\nTraceback ..."))
    fig, summary, invalid, targets, box = out
    assert targets is None and as_go(fig).data == () and box == T.CURRENT
    assert "failed in the background worker" in summary[0].children
    assert invalid == [] and "boom" in caplog.text and "Traceback" not in caplog.text


def test_background_manager_follows_the_environment(tmp_path, monkeypatch):
    import sys

    import dash

    from qcar_web.ui.server import background as B

    m = B.make_manager({"QCAR_JOBS_DIR": str(tmp_path / "jobs")})
    assert isinstance(m, dash.DiskcacheManager) and (tmp_path / "jobs").is_dir()
    m = B.make_manager({"REDIS_URL": "redis://127.0.0.1:1/0"})  # no connection is made yet
    assert isinstance(m, dash.CeleryManager)
    assert m.handle.conf.broker_url == "redis://127.0.0.1:1/0"
    monkeypatch.setitem(sys.modules, "multiprocess", None)  # the embedded extras missing
    assert B.make_manager({"QCAR_JOBS_DIR": str(tmp_path / "j2")}) is None


def test_every_run_gets_a_result_key_of_its_own(tmp_path):
    """Two pages running the same study at once (the same arguments) must not share a
    result key: the first to read it deletes it (tests/integration/test_several_hosts.py
    runs both through a celery worker)."""
    import dash

    from qcar_web.ui.server import background as B

    for m in (B.make_manager({"QCAR_JOBS_DIR": str(tmp_path / "jobs")}),
              B.make_manager({"REDIS_URL": "redis://127.0.0.1:1/0"})):
        args = ["smc-eps", 0.002, 0.009, 8, {"controller": "smc"}]
        keys = {m.build_cache_key(B.make_manager, args, [], None) for _ in range(3)}
        assert len(keys) == 3 and all(len(k) == 64 for k in keys)
        assert isinstance(m, (dash.CeleryManager, dash.DiskcacheManager))
        assert m.cache_by is None          # a result read is a result deleted


def test_without_a_manager_studies_run_inline(tmp_path, monkeypatch):
    from qcar_web.ui import create_app
    from qcar_web.ui.server import background as B

    monkeypatch.setattr(B, "make_manager", lambda environ=None: None)
    monkeypatch.setenv("QCAR_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("REDIS_URL", raising=False)
    app = create_app()
    assert B.manager_of(app) is None and B.celery_app_of(app) is None
    client = app.server.test_client()
    client.get("/")
    from qcar_web.ui.server.dashreq import discover

    cb = next(c for c in discover(client)
              if "study-graph.figure" in c.output and c.listens_to("study-run", "n_clicks"))
    body = cb.body({"study-run.n_clicks": 1, "study-kind.value": "ll-gain",
                    "study-low.value": 5, "study-high.value": 20, "study-points.value": 3,
                    "design-store.data": None, "study-max-at-limit.value": 60,
                    "study-req-current.value": 4, "study-req-attenuation.value": 30},
                   changed="study-run.n_clicks")
    r = client.post("/_dash-update-component", json=body)
    assert r.status_code == 200
    resp = r.get_json()["response"]
    assert len(resp["study-graph"]["figure"]["data"]) == 4
    assert resp["study-targets"]["data"]["traces"]["0"]["param"] == "ll-gain"
    assert "3 runs" in str(resp["study-summary"]["children"])
