"""A parameter change's state bookkeeping runs in the browser (assets/state_sync.js): a slider
change sends the figures' request and no state request, and the URL and the permalink follow
as the server would write them; a value the browser cannot check goes to the server, which
cleans it and says so."""
from urllib.parse import urlparse

import pytest
from dash.testing.wait import until
from selenium.webdriver.common.keys import Keys

from qcar_web.params import DEFAULTS
from qcar_web.ui.viewmodels import state
from tests.helpers import commit_number, param_selector, record_updates, settle
from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
FIGURES = "..loop-graph.figure"
STATE = "..controller.value"
NOTES = '"param-note"'


def _start(duo, app, path="", ready=None):
    """Serve ``app``, open ``path``, wait for ``ready()`` (default: the permalink of the
    path's design) and for the page's first requests to settle; the request log."""
    log = record_updates(app)
    duo.start_server(app)
    until(lambda: "%" in _text(duo, READOUT), timeout=30)
    if path:
        duo.driver.get(duo.server_url + path)
        search = path.lstrip("/")
        link = "/" + state.to_query(*state.from_query(search)[:2],
                                    tab=state.tab_from_query(search)[0])
        until(ready or (lambda: _permalink(duo) == link), timeout=30)
    settle(log)
    log.clear()
    return log


def _search(duo) -> str:
    return "?" + urlparse(duo.driver.current_url).query


def _box(duo, pid) -> float:
    """The value in a log-scale parameter's number box."""
    return float(duo.find_element(f"#{pid} input[type=number]").get_attribute("value"))


def _permalink(duo) -> str:
    href = duo.find_element("#permalink").get_attribute("href")
    return "/" + href.split("/", 3)[3]


def _figures_and_states(log):
    return ([o for o in log if o.startswith(FIGURES)], [o for o in log if o.startswith(STATE)])


@pytest.mark.parametrize("pid", ["ll-gain", "road-freq"])
def test_a_slider_change_costs_the_figures_request_only(dash_duo, dash_app, pid):
    """``ll-gain`` moves by its log10 slider, ``road-freq`` by its linear slider."""
    log = _start(dash_duo, dash_app)
    before = _text(dash_duo, READOUT)
    log_slider = pid == "ll-gain"
    thumb = dash_duo.find_element(param_selector(pid, log=log_slider) + " [role=slider]")
    thumb.send_keys(Keys.ARROW_RIGHT)
    until(lambda: f"{pid}=" in dash_duo.driver.current_url, timeout=20)
    until(lambda: _text(dash_duo, READOUT) not in ("", before), timeout=20)
    settle(log)
    figures, states = _figures_and_states(log)
    assert len(figures) == 1 and states == [], log
    # the notes may follow once, when the design has settled (the drag gate hands them over)
    assert sum(NOTES in o for o in log) <= 1
    # views off screen (the Compare and Data tabs, the QR code, the fuzzy designer of another
    # controller, the closed why box) are asked nothing, and the undo history and the pins
    # link are written in the page: the figures and the deferred notes are all a change costs
    assert not [o for o in log if any(v in o for v in (
        "compare-table", "data-design", "qr-image", "fuzzy-designer", "fuzzy-rule-view",
        "anim-store.data@", "history-store", "pins-link", "why-list"))], log
    assert len(log) <= 2, log
    value = _box(dash_duo, pid) if log_slider else float(
        dash_duo.find_element(param_selector(pid) + " [role=slider]").get_attribute(
            "aria-valuenow"))
    design = dict(DEFAULTS, **{pid: value})
    assert _search(dash_duo) == state.to_query("leadlag", design)
    assert _permalink(dash_duo) == "/" + state.to_query("leadlag", design)


def test_typed_values_and_junk_that_goes_to_the_server(dash_duo, dash_app):
    """A slider's entry box (``smc-epsilon``) and a log-scale parameter's number box
    (``smc-w1``, whose log10 slider follows): no state request.  A value out of range goes to
    the server's state callback, which clamps it and says so."""
    log = _start(dash_duo, dash_app, "/?controller=smc")
    commit_number(dash_duo, "#smc-epsilon input[type=number]", "0.012")
    until(lambda: "smc-epsilon=0.012" in dash_duo.driver.current_url, timeout=20)
    settle(log)
    figures, states = _figures_and_states(log)
    assert len(figures) == 1 and states == [], log
    design = dict(DEFAULTS, **{"smc-epsilon": 0.012})
    assert _search(dash_duo) == state.to_query("smc", design)
    assert _permalink(dash_duo) == "/" + state.to_query("smc", design)
    log.clear()
    commit_number(dash_duo, "#smc-w1 input[type=number]", "1234.5")
    until(lambda: "smc-w1=1234.5" in dash_duo.driver.current_url, timeout=20)
    thumb = dash_duo.find_element(param_selector("smc-w1", log=True) + " [role=slider]")
    until(lambda: abs(float(thumb.get_attribute("aria-valuenow"))
                      - state.to_slider("smc-w1", 1234.5)) < 0.006, timeout=10)
    settle(log)
    figures, states = _figures_and_states(log)
    assert len(figures) == 1 and states == [], log
    # a value out of range (as a script or a stale page may set it): the server clamps it
    log.clear()
    dash_duo.driver.execute_script(
        "window.dash_clientside.set_props({type: 'param', name: 'smc-w1'}, {value: 99999});")
    top = state.ALL_PARAMS["smc-w1"].max
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=20)
    until(lambda: f"smc-w1={top!r}" in dash_duo.driver.current_url, timeout=20)
    assert _box(dash_duo, "smc-w1") == top
    settle(log)
    figures, states = _figures_and_states(log)
    assert len(states) == 1 and len(figures) == 1, log


def test_presentation_and_lesson_keys_stay_in_the_link(dash_duo, dash_app):
    log = _start(dash_duo, dash_app, "/?controller=lq&view=present&lesson=1&step=1",
                 ready=lambda: "step 1 of" in _text(dash_duo, "#lesson-step"))
    until(lambda: "view=present" in dash_duo.driver.current_url, timeout=20)
    log.clear()
    before = _search(dash_duo)
    dash_duo.driver.execute_script(
        "window.dash_clientside.set_props({type: 'param', name: 'lq-r'}, {value: 0.0123});")
    until(lambda: "lq-r=0.0123" in dash_duo.driver.current_url, timeout=20)
    settle(log)
    figures, states = _figures_and_states(log)
    assert len(figures) == 1 and states == [], log
    keep = state.classroom_query(before)
    assert ("view", "present") in keep and ("lesson", "1") in keep
    assert state.classroom_query(_search(dash_duo)) == keep
    # the lesson does not re-apply its step on the student's change (no lesson request)
    assert not [o for o in log if "lesson-bar" in o], log
