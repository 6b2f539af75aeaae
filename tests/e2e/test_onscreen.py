"""The detail box is drawn only while on screen (assets/onscreen.js,
qcar_web/ui/panels/onscreen.py):
at 1280x720 the LQ detail sits below the first screen, so a slider change's answer carries
no detail figure; scrolled into view, one request draws it for the current design; scrolled
away and back after more changes, it is drawn again for the design of the moment."""
import json

import pytest
from dash.testing.wait import until

from qcar_web.params import DEFAULTS
from qcar_web.ui import ids
from qcar_web.ui.plots import figpatch
from qcar_web.ui.viewmodels import views
from tests.e2e.test_classroom_views import viewport
from tests.helpers import record_updates, settle, text_of

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
FIGURES = "..loop-graph.figure"
BOX_TOP = ("const b = document.getElementById('detail-box').getBoundingClientRect();"
           "return [b.top, b.bottom, innerHeight];")
#: The drawn traces of the detail graph (Plotly's own: none until a figure is drawn).
TRACES = ("const g = document.getElementById('detail-graph').querySelector('.js-plotly-plot');"
          "return g && g.data ? g.data.length : 0;")


def _figures_answers(body, resp):
    """A figures request's (on-screen flag sent, response outputs); None for the others."""
    if not str(body.get("output", "")).startswith(FIGURES):
        return None
    flag = next((s.get("value") for s in body.get("state", [])
                 if s.get("id") == ids.DETAIL_ON_SCREEN), "absent")
    answer = json.loads(resp.get_data()) if resp.status_code == 200 else {}
    return flag, answer.get("response", {})


def _set(duo, pid, value):
    """A parameter's control set as a user's change is (the page's state sync follows)."""
    duo.driver.execute_script(
        "window.dash_clientside.set_props({type: 'param', name: arguments[0]}, "
        "{value: arguments[1]});", pid, value)


def _stale(duo) -> bool:
    return "detail-stale" in duo.find_element("#detail-box").get_attribute("class")


def _detail_sig(design) -> str:
    return figpatch.split(views.detail_view(views.design_key("lq", design)))[0]


def test_the_lq_detail_is_drawn_only_while_on_screen(dash_duo, dash_app):
    log, every = record_updates(dash_app, _figures_answers), record_updates(dash_app)
    dash_duo.start_server(dash_app)
    viewport(dash_duo, 1280, 720)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=lq")
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=30)
    settle(log)
    top, _, height = dash_duo.driver.execute_script(BOX_TOP)
    assert top > height                   # the default view: the detail below the first screen

    # off screen: a slider change's answer carries no detail figure, the rest as always
    log.clear()
    _set(dash_duo, "lq-q1", 300.0)
    until(lambda: any("response-graph" in r for _, r in log), timeout=30)
    settle(log)
    assert [flag for flag, _ in log] == [False], log
    assert all(ids.DETAIL_GRAPH not in r for _, r in log)
    sigs = log[-1][1][ids.FIGURE_SIGNATURES]["data"]
    design = dict(DEFAULTS, **{"lq-q1": 300.0})
    assert sigs.get("detail") != _detail_sig(design)      # the page keeps the old one's
    assert _stale(dash_duo)                 # marked as not following the design

    # scrolled into view: one request draws the detail of the current design, and only it
    log.clear()
    every.clear()
    dash_duo.driver.execute_script("document.getElementById('detail-box').scrollIntoView();")
    until(lambda: any(ids.DETAIL_GRAPH in r for _, r in log), timeout=30)
    settle(log)
    assert len(log) == 1 and log[0][0] is True, log
    assert len(every) == 1 and ids.ATTENUATION not in log[0][1], every
    assert log[0][1][ids.FIGURE_SIGNATURES]["data"]["detail"] == _detail_sig(design)
    assert dash_duo.driver.execute_script(TRACES) >= 8
    until(lambda: not _stale(dash_duo), timeout=10)

    # scrolled away: no request; two changes off screen, then back: drawn for the last one
    log.clear()
    every.clear()
    dash_duo.driver.execute_script("window.scrollTo(0, 0);")
    settle(log)
    assert log == [] and every == []
    for q1 in (120.0, 80.0):
        _set(dash_duo, "lq-q1", q1)
        until(lambda: len(log) >= 1 and all(r for _, r in log), timeout=30)
        settle(log)
    assert log and all(flag is False and ids.DETAIL_GRAPH not in r for flag, r in log), log
    log.clear()
    dash_duo.driver.execute_script("document.getElementById('detail-box').scrollIntoView();")
    until(lambda: any(ids.DETAIL_GRAPH in r for _, r in log), timeout=30)
    settle(log)
    design = dict(DEFAULTS, **{"lq-q1": 80.0})
    assert log[-1][1][ids.FIGURE_SIGNATURES]["data"]["detail"] == _detail_sig(design)
    assert dash_duo.driver.execute_script(TRACES) >= 8
    # on screen, a change redraws the detail with the rest
    log.clear()
    _set(dash_duo, "lq-q1", 150.0)
    until(lambda: any(ids.DETAIL_GRAPH in r for _, r in log), timeout=30)
    settle(log)
    assert [flag for flag, _ in log] == [True]
    assert log[0][1][ids.FIGURE_SIGNATURES]["data"]["detail"] == _detail_sig(
        dict(DEFAULTS, **{"lq-q1": 150.0}))
