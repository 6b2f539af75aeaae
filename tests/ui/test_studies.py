"""The Studies tab as plain functions: validation, runs, views, components, figure builders."""
import flask
import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.ui import cache as C
from qcar_web.ui import figures as fg
from qcar_web.ui import studies as S
from qcar_web.ui import studies_tab as T
from qcar_web.ui import views as V
from tests.helpers import as_go, assert_finite_figure

FULL = V.full_key(P.DEFAULTS)


def _run(*args, **kw):
    """:func:`S.execute` as the tab's callback answers it: (figure, summary, invalid)."""
    return T.outputs(S.execute(*args, **kw))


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
    assert view["summary"] == ["8 runs, 8 valid."] and view["invalid"] == []
    fig, summary, invalid = T.outputs(view)
    assert len(as_go(fig).data) == 2 and invalid == []
    assert "8 runs, 8 valid" in summary[0].children
    assert_finite_figure(fig)
    assert "eps" in as_go(fig).layout.xaxis2.title.text


def test_frequency_sweep_all_four_controllers_on_one_plot():
    r = S.run_study("road-freq", 2.0, 8.0, 4, "smc", FULL)
    assert [s["key"] for s in r["series"]] == list(P.CONTROLLER_KEYS)
    assert r["series"][0]["x"] == [2.0, 4.0, 6.0, 8.0]
    fig, _, _ = T.outputs(S.study_view(r))
    assert len(as_go(fig).data) == 4 and {t.name for t in as_go(fig).data} >= {"Sliding mode"}
    assert_finite_figure(fig)


def test_autotune_respects_the_limit_and_links_the_design():
    r = S.run_study("autotune", 0.0, 0.0, 12, "leadlag", FULL)
    assert r["evaluations"] <= 12 and set(r["changed"]) == {"ll-gain"}
    old, new = r["changed"]["ll-gain"]
    assert old == P.DEFAULTS["ll-gain"] and old / 10 <= new <= old * 10
    assert r["query"].startswith("?controller=leadlag")
    fig, summary, invalid = T.outputs(S.study_view(r))
    assert len(as_go(fig).data) == 2 and invalid == []
    assert any(getattr(c, "href", "").startswith("/?controller=leadlag") for c in summary)
    assert [c.id for c in summary if getattr(c, "href", None)] == ["study-apply"]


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
    assert len(as_go(fig).data) == 2 and "not a number" in texts and "Controller" in texts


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
        low, high, n, hidden, hint = S.form_values(kind)
        assert isinstance(hint, str) and hint and n >= 1 and low <= high
        assert hidden == (kind == "autotune")
    assert S.form_values("garbage") == S.form_values(S.DEFAULT_STUDY)


def test_layout_has_a_studies_tab():
    from qcar_web.ui import ids, layout

    text = str(layout.build_layout())
    for cid in (ids.STUDY_RUN, ids.STUDY_CANCEL, ids.STUDY_PROGRESS, ids.STUDY_GRAPH):
        assert cid in text
    assert "Studies" in text


def test_a_job_that_raised_in_the_worker_shows_a_sentence(caplog):
    from dash.exceptions import BackgroundCallbackError

    out = T.job_failed(BackgroundCallbackError("An error occurred: boom\nTraceback ..."))
    fig, summary, invalid = out
    assert as_go(fig).data == () and "failed in the background worker" in summary[0].children
    assert invalid == [] and "boom" in caplog.text and "Traceback" not in caplog.text


def test_background_manager_follows_the_environment(tmp_path, monkeypatch):
    import sys

    import dash

    from qcar_web.ui import background as B

    m = B.make_manager({"QCAR_JOBS_DIR": str(tmp_path / "jobs")})
    assert isinstance(m, dash.DiskcacheManager) and (tmp_path / "jobs").is_dir()
    m = B.make_manager({"REDIS_URL": "redis://127.0.0.1:1/0"})  # no connection is made yet
    assert isinstance(m, dash.CeleryManager)
    assert m.handle.conf.broker_url == "redis://127.0.0.1:1/0"
    monkeypatch.setitem(sys.modules, "multiprocess", None)  # the embedded extras missing
    assert B.make_manager({"QCAR_JOBS_DIR": str(tmp_path / "j2")}) is None


def test_without_a_manager_studies_run_inline(tmp_path, monkeypatch):
    from qcar_web.ui import background as B
    from qcar_web.ui import create_app

    monkeypatch.setattr(B, "make_manager", lambda environ=None: None)
    monkeypatch.setenv("QCAR_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("REDIS_URL", raising=False)
    app = create_app()
    assert B.manager_of(app) is None and B.celery_app_of(app) is None
    client = app.server.test_client()
    client.get("/")
    outs = ("study-graph.figure", "study-summary.children", "study-invalid.children")
    body = {"output": ".." + "...".join(outs) + "..",
            "outputs": [dict(zip(("id", "property"), o.split("."), strict=True))
                        for o in outs],
            "inputs": [{"id": "study-run", "property": "n_clicks", "value": 1}],
            "state": [{"id": "study-kind", "property": "value", "value": "ll-gain"},
                      {"id": "study-low", "property": "value", "value": 5},
                      {"id": "study-high", "property": "value", "value": 20},
                      {"id": "study-points", "property": "value", "value": 3},
                      {"id": "design-store", "property": "data", "value": None}],
            "changedPropIds": ["study-run.n_clicks"]}
    r = client.post("/_dash-update-component", json=body)
    assert r.status_code == 200
    resp = r.get_json()["response"]
    assert len(resp["study-graph"]["figure"]["data"]) == 2
    assert "3 runs" in str(resp["study-summary"]["children"])
