"""The service benchmark's bookkeeping (no server, no timing): access-log parsing, the
locust plan's slots and the targets table."""
from qcar_web.tools import perf
from qcar_web.ui import ids
from qcar_web.ui.server import dashreq


def test_update_times_come_from_the_update_requests_only(tmp_path):
    log = tmp_path / "access.log"
    log.write_text(f"GET / 200 1234 5000\nPOST {dashreq.UPDATE} 200 900 2500\n"
                   f"POST {dashreq.UPDATE} 200 54000 7250\nPOST /other 200 1 99\ngarbage\n")
    assert perf.update_times_ms(str(log)) == [2.5, 7.25]


def test_targets_sit_beside_their_measurements():
    res = {"run_10s_testbed_median_ms_worst_controller": 0.4,
           "slider_change": {"server": {"p95_ms": 12.0}, "client": {"p95_ms": 15.0},
                             "payload_bytes_max": 55_000},
           "load": {"p95_ms": 200.0, "errors": 0},
           "startup_warm": {"first_full_page_s": 3.0},
           "startup_first_ever": {"first_full_page_s": 20.0}}
    rows = {r["what"]: r for r in perf.targets(res)}
    assert rows["answer payload (max)"]["met"] is True
    assert rows["slider change: server time of the chain, p95"]["met"] is False
    assert rows["slider change: client wall time, p95"]["met"] is None
    text = perf.format_perf(res)
    assert "12.0 ms" in text and "<= 10 ms" in text and "NO" in text


def test_tree_cpu_counts_a_process_and_its_children():
    import os
    import subprocess
    import sys
    own = perf.tree_cpu_s(os.getpid())
    assert isinstance(own, float) and own > 0.0
    # a live child that has spent CPU (it reports how much) and then waits
    burn = ("import os, sys\nt = os.times()\nwhile os.times()[0] - t[0] < 0.3: pass\n"
            "print(os.times()[0] + os.times()[1], flush=True)\nsys.stdin.read()")
    child = subprocess.Popen([sys.executable, "-c", burn], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        spent = float(child.stdout.readline())
        assert spent >= 0.3
        # counted in its own tree and in its parent's, live (not yet reaped)
        assert perf.tree_cpu_s(child.pid) >= spent - 0.05
        assert perf.tree_cpu_s(os.getpid()) - own >= spent - 0.05
    finally:
        child.communicate("")
    assert perf.tree_cpu_s(2 ** 22 + 12345) is None          # no such process


def test_the_load_rows_say_where_the_cores_went():
    res = {"load": {"p95_ms": 200.0, "errors": 0, "changes_per_s": 99.5,
                    "cores_used": {"server": 1.25, "locust": 0.4, "wall_s": 65.0}}}
    rows = {r["what"]: r for r in perf.targets(res)}
    assert rows["load: cores used by gunicorn (of 2)"]["measured"] == 1.25
    assert rows["load: cores used by locust (of 2)"]["met"] is None
    assert "1.2" in perf.format_perf(res) or "1.3" in perf.format_perf(res)


class _Local:
    """A :class:`perf.DashClient` over the Flask test client of a fresh app; it counts the
    update requests it posts (by their output)."""

    @staticmethod
    def make(monkeypatch):
        from qcar_web.ui import create_app

        app = create_app(background_callback_manager=None)
        client = app.server.test_client()

        class Local(perf.DashClient):
            def __init__(self, *_):
                self.values, self.callbacks, self.posted = {}, [], []

            def get(self, path):
                return client.get(path).data

            def fire(self, cb, changed):
                body = cb.body(changed=changed[0], values=self.values)
                self.posted.append(cb.output)
                r = client.post(dashreq.UPDATE, json=body)
                answer = r.get_json() if r.status_code == 200 else {}
                dashreq.apply(self.values, answer)
                return answer.get("response", {}), len(r.data)

        monkeypatch.setattr(perf, "DashClient", Local)
        return Local


def test_the_load_plan_names_the_slider_and_the_store(monkeypatch, isolated_env):
    """The plan carries the figures' callback body with the design store the page writes
    (built from the app's own JSON), and the parameter the locust users move."""
    _Local.make(monkeypatch)
    plan = perf.load_plan(0)
    assert plan["param"] == perf.SLIDER and "sync" not in plan
    entry = plan["figures"]["inputs"][plan["figures_slot"]]
    assert entry["id"] == ids.DESIGN_STORE and entry["value"]["controller"] == "leadlag"
    assert perf.SLIDER in entry["value"]["params"]
    # the page as it opens: its observer has found the detail box below the first screen
    flags = [e["value"] for e in plan["figures"]["state"] if e["id"] == ids.DETAIL_ON_SCREEN]
    assert flags == [False]
    # then the deferred request: the notes of the same store (its one input)
    notes = plan["notes"]
    assert [e["id"] for e in notes["inputs"]] == [ids.NOTES_TRIGGER]
    assert notes["inputs"][0]["value"] == entry["value"]


def test_a_change_posts_the_figures_only_and_the_page_writes_the_link(monkeypatch,
                                                                      isolated_env):
    """As the browser does (assets/state_sync.js): a parameter's new value goes into the
    store, the URL and the permalink in the page; one request, the figures'.  The controller
    and a value the server must clean still post the state callback first."""
    from qcar_web.params import ALL_PARAMS, DEFAULTS
    from qcar_web.ui.viewmodels import state

    c = _Local.make(monkeypatch)(None, 0)
    c.load()
    c.change(ids.CONTROLLER, "value", "leadlag")
    assert [o.startswith("..controller.value") for o in c.posted] == [True, False]
    c.posted.clear()
    cid = perf.param_dom_id(perf.SLIDER)
    c.change(cid, "value", 17.5)
    assert len(c.posted) == 1 and "attenuation" in c.posted[0]
    design = dict(DEFAULTS, **{perf.SLIDER: 17.5})
    assert c.values[ids.URL]["search"] == state.to_query("leadlag", design)
    assert c.values[ids.PERMALINK]["href"] == "/" + state.to_query("leadlag", design)
    assert c.values[ids.DESIGN_STORE]["data"]["params"][perf.SLIDER] == 17.5
    c.posted.clear()
    c.change(cid, "value", 1e9)                      # out of range: the server clamps it
    assert [o.startswith("..controller.value") for o in c.posted] == [True, False]
    assert c.values[ids.DESIGN_STORE]["data"]["params"][perf.SLIDER] == \
        ALL_PARAMS[perf.SLIDER].max


def test_the_answer_rows_measure_each_controllers_figures_answer(isolated_env):
    """One row per controller of :data:`perf.ANSWER_SLIDERS`: bytes per output of the
    figures callback, request percentiles and the profiled parts (values not asserted)."""
    res = perf.measure_answers(n=2, profile_n=1)
    for key, (pid, _) in perf.ANSWER_SLIDERS.items():
        row = res[key]
        assert row["slider"] == pid and row["n"] == 2
        assert 0 < row["bytes_median"] <= row["bytes_max"] <= res["bytes_max_any_controller"]
        # the page as it opens: the detail box below the first screen, no detail sent; on
        # screen, and the request that draws it when it scrolls into view, with it
        assert row["detail_on_screen"] is False
        assert f"{ids.DETAIL_GRAPH}.figure" not in row["bytes_per_output"]
        assert f"{ids.DETAIL_GRAPH}.figure" in row["scroll_in"]["bytes_per_output"]
        on = row["on_screen"]
        assert f"{ids.DETAIL_GRAPH}.figure" in on["bytes_per_output"]
        assert 0 < on["bytes_median"] <= on["bytes_max"]
        assert set(row["profiled_ms_per_request"]) == {lab for lab, _, _ in perf.ANSWER_PARTS}
        assert row["request"]["p50_ms"] <= row["request"]["p95_ms"]
    rows = {r["what"]: r for r in perf.targets({"answers": res})}
    assert rows["figures answer, lq: lq-q1 change (max)"]["measured"] == res["lq"]["bytes_max"]
    assert rows["answer payload (max)"]["measured"] is None
    assert "lq-q1" in perf.format_answers(res)
    assert rows["  the same, lq, the detail scrolled on screen"]["measured"] == \
        res["lq"]["on_screen"]["bytes_max"]


def test_an_unknown_load_phase_is_refused():
    import pytest
    with pytest.raises(ValueError, match="phase"):
        perf.measure_load(1, phase="sometimes")
