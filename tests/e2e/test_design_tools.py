"""Real-browser tests of designing on the plots: handle drags, root-locus clicks, the loop
views, the scorecard, pins and undo (issue 13).  Every wait is a bounded poll for a state
or for a request the server recorded."""
import time

import pytest
from dash.testing.wait import until
from selenium.common.exceptions import StaleElementReferenceException

from qcar_web.ui.plots.loopviews import LOOP_VIEWS
from qcar_web.ui.viewmodels.designtools import COALESCE_S
from tests.helpers import commit_number, param_selector
from tests.helpers import graph_title as _graph_title
from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
GD = "document.getElementById('loop-graph').querySelector('.js-plotly-plot')"


def _past_coalescing(duo, change: str) -> None:
    """Wait until the page's link has ``change`` (the page writes the undo history with it,
    assets/state_sync.js), then for the history's coalescing window: a change after this is
    an undo step of its own."""
    until(lambda: change in duo.driver.current_url, timeout=30)
    time.sleep(COALESCE_S + 0.1)


def _start(duo, app):
    duo.start_server(app)
    until(lambda: "%" in _text(duo, READOUT), timeout=40)
    until(lambda: _graph_title(duo, "loop-graph") != "", timeout=20)


def _view(duo, view, title_start):
    def pick() -> bool:                  # the selector may be redrawn under the click: again
        try:
            duo.find_element(f"#loop-view input[value='{view}']").click()
        except StaleElementReferenceException:
            return False
        return True
    until(pick, timeout=10)
    until(lambda: _graph_title(duo, "loop-graph").startswith(title_start), timeout=30)


def _value(duo, pid) -> float:
    try:
        return float(duo.find_element(param_selector(pid)).get_attribute("value"))
    except (StaleElementReferenceException, TypeError, ValueError):
        return float("nan")


def _shape_index(duo, name) -> int:
    return duo.driver.execute_script(
        f"const gd = {GD};"
        "return (gd.layout.shapes || []).findIndex(s => s.name === arguments[0]);", name)


def _trace_names(duo, gid):
    return duo.driver.execute_script(
        "const g = document.getElementById(arguments[0]).querySelector('.js-plotly-plot');"
        "return g && g.data ? g.data.map(t => t.name) : [];", gid)


def test_drag_a_pole_zero_handle_clamp_and_undo(dash_duo, dash_app):
    _start(dash_duo, dash_app)
    att_before = _text(dash_duo, READOUT)
    _view(dash_duo, "pz", "Pole-zero")
    i = _shape_index(dash_duo, "ll-z2")
    assert i >= 0
    # what a drag of the shape does: plotly relayouts the shape's anchor (data units, log x)
    dash_duo.driver.execute_script(
        f"Plotly.relayout({GD}, {{['shapes[' + arguments[0] + '].xanchor']: 30.0}});", i)
    until(lambda: "ll-z2=30.0" in dash_duo.driver.current_url, timeout=30)
    until(lambda: _value(dash_duo, "ll-z2") == 30.0, timeout=20)
    until(lambda: _text(dash_duo, READOUT) not in ("", att_before), timeout=30)
    # the view follows: the handle is redrawn at the new corner
    until(lambda: dash_duo.driver.execute_script(
        f"const gd = {GD}; const s = gd.layout.shapes.find(s => s.name === 'll-z2');"
        "return s && Math.abs(s.xanchor - 30.0) < 1e-6;"), timeout=20)
    # beyond the parameter's range: clamped, with the state path's notice (a second drag, later
    # than the history's coalescing window, so it is an undo step of its own)
    _past_coalescing(dash_duo, "ll-z2=30.0")
    i = _shape_index(dash_duo, "ll-z2")
    dash_duo.driver.execute_script(
        f"Plotly.relayout({GD}, {{['shapes[' + arguments[0] + '].xanchor']: 5e5}});", i)
    until(lambda: _value(dash_duo, "ll-z2") == 10000.0, timeout=30)
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=20)
    # undo twice: back to 30, then to the thesis's value
    until(lambda: dash_duo.find_element("#undo").is_enabled(), timeout=20)
    dash_duo.find_element("#undo").click()
    until(lambda: _value(dash_duo, "ll-z2") == 30.0, timeout=30)
    dash_duo.find_element("#undo").click()
    until(lambda: _value(dash_duo, "ll-z2") == 51.31, timeout=30)
    until(lambda: "ll-z2" not in dash_duo.driver.current_url, timeout=20)
    dash_duo.find_element("#redo").click()
    until(lambda: _value(dash_duo, "ll-z2") == 30.0, timeout=30)


def test_root_locus_click_sets_the_gain_and_every_view_draws(dash_duo, dash_app):
    _start(dash_duo, dash_app)
    _view(dash_duo, "rlocus", "Root locus")
    # a point of the locus (trace 0 is a branch), clicked as plotly reports a click
    x, _ = dash_duo.driver.execute_script(
        f"const gd = {GD}; const t = gd._fullData[0]; const k = Math.floor(t.x.length * 0.7);"
        "gd.emit('plotly_click', {points: [{curveNumber: 0, pointNumber: k, x: t.x[k], "
        "y: t.y[k], customdata: t.customdata[k]}]}); return [t.x[k], t.y[k]];")
    assert x > 0
    until(lambda: "ll-gain=" in dash_duo.driver.current_url, timeout=30)
    until(lambda: _value(dash_duo, "ll-gain") != 12.0, timeout=20)
    gain = _value(dash_duo, "ll-gain")
    until(lambda: f"now {gain:.4g} N s/m" in _graph_title(dash_duo, "loop-graph"), timeout=30)
    titles = {"bode": "Loop", "pz": "Pole-zero", "rlocus": "Root locus", "nyquist": "Nyquist",
              "nichols": "Nichols"}
    assert set(titles) == set(LOOP_VIEWS)
    for view in ("nyquist", "nichols", "pz", "bode"):
        _view(dash_duo, view, titles[view])
        until(lambda: dash_duo.driver.execute_script(
            f"const gd = {GD}; return gd.data.length > 0 && "
            "document.querySelectorAll('#loop-graph .main-svg .trace').length > 0;"), timeout=20)
    # on the Bode view the gain is a handle on |L|: drag it up 6 dB, the gain doubles
    i = _shape_index(dash_duo, "ll-gain")
    assert i >= 0
    dash_duo.driver.execute_script(
        f"const gd = {GD}; const s = gd.layout.shapes[arguments[0]];"
        "Plotly.relayout(gd, {['shapes[' + arguments[0] + '].yanchor']: s.yanchor + 6.0206});",
        i)
    until(lambda: abs(_value(dash_duo, "ll-gain") / gain - 2.0) < 0.01, timeout=30)
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs


def test_a_requirement_out_of_range_is_clamped_with_a_notice(dash_duo, dash_app):
    """Issue 27: a phase margin of 200 used to revert silently to 30 (the browser turned the
    out-of-range number into NaN, read as unset); the server clamps it and says so."""
    _start(dash_duo, dash_app)
    box = "#req-pm-min input"
    commit_number(dash_duo, box, "200")
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=20)
    until(lambda: dash_duo.find_element(box).get_attribute("value") == "90", timeout=20)
    until(lambda: "req-pm-min=90" in dash_duo.driver.current_url, timeout=20)
    # a log-scale parameter's number box likewise (K at most 1000)
    commit_number(dash_duo, param_selector("ll-gain"), "5000")
    until(lambda: "ll-gain=1000" in dash_duo.driver.current_url, timeout=20)
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=20)


def test_scorecard_flips_and_a_pin_survives_a_reload(dash_duo, dash_app):
    _start(dash_duo, dash_app)
    row = "#score-req-att-min"
    until(lambda: len(dash_duo.driver.find_elements("css selector",
                                                    "#scorecard tr[data-pass]")) == 6, timeout=20)
    until(lambda: dash_duo.find_element(row).get_attribute("data-pass") == "true", timeout=20)
    att = float(_text(dash_duo, READOUT).rstrip(" %"))
    commit_number(dash_duo, "#req-att-min input", f"{att + 5:.1f}")
    until(lambda: dash_duo.find_element(row).get_attribute("data-pass") == "false", timeout=30)
    until(lambda: "req-att-min=" in dash_duo.driver.current_url, timeout=20)
    commit_number(dash_duo, "#req-att-min input", f"{att - 5:.1f}")
    until(lambda: dash_duo.find_element(row).get_attribute("data-pass") == "true", timeout=30)
    # pin the design: a ghost trace 'pin 1' on the response graph, kept across a reload
    dash_duo.find_element("#pin-design").click()
    until(lambda: "pin 1" in _trace_names(dash_duo, "response-graph"), timeout=30)
    until(lambda: "pin 1" in _trace_names(dash_duo, "current-graph"), timeout=20)
    until(lambda: dash_duo.find_element("#pins input").get_attribute("value") == "pin 1",
          timeout=20)
    dash_duo.driver.refresh()
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=40)
    until(lambda: "pin 1" in _trace_names(dash_duo, "response-graph"), timeout=30)
    # the link with the pins carries them
    href = dash_duo.find_element("#pins-link").get_attribute("href")
    assert "pins=" in href
    # the loop views draw the pin too: its closed-loop poles on the pole-zero map, its curve
    # on the Nyquist plot
    _view(dash_duo, "pz", "Pole-zero")
    until(lambda: "pin 1" in _trace_names(dash_duo, "loop-graph"), timeout=30)
    _view(dash_duo, "nyquist", "Nyquist")
    until(lambda: "pin 1" in _trace_names(dash_duo, "loop-graph"), timeout=30)


def test_a_mouse_drag_moves_a_handle_and_a_hover_links_the_cursor(dash_duo, dash_app):
    from selenium.webdriver.common.action_chains import ActionChains

    _start(dash_duo, dash_app)
    _view(dash_duo, "pz", "Pole-zero")
    i = _shape_index(dash_duo, "ll-z2")
    path = next(e for e in dash_duo.driver.find_elements("css selector",
                                                         "#loop-graph .shapelayer path")
                if e.get_attribute("data-index") == str(i))
    # a real drag to the right on the log -Re axis: a larger corner frequency
    ActionChains(dash_duo.driver).move_to_element(path).click_and_hold() \
        .move_by_offset(40, 0).release().perform()
    until(lambda: "ll-z2=" in dash_duo.driver.current_url, timeout=30)
    until(lambda: _value(dash_duo, "ll-z2") > 51.31, timeout=20)
    # hovering 25 rad/s on the Bode view marks 25 rad/s on the sensitivity plot
    _view(dash_duo, "bode", "Loop")
    dash_duo.driver.execute_script(
        f"{GD}.emit('plotly_hover', {{points: [{{curveNumber: 0, pointNumber: 5, x: 25.0, "
        "y: 0}]});")
    until(lambda: dash_duo.driver.execute_script(
        "const g = document.getElementById('detail-graph').querySelector('.js-plotly-plot');"
        "return (g.layout.shapes || []).some(s => s.name === 'cursor' "
        "&& Math.abs(s.x0 - 25.0) < 1e-9);"), timeout=20)
    # and back: 25 rad/s hovered on the sensitivity plot marks L(j25) on the Nyquist curve
    _view(dash_duo, "nyquist", "Nyquist")
    dash_duo.driver.execute_script(
        "document.getElementById('detail-graph').querySelector('.js-plotly-plot')"
        ".emit('plotly_hover', {points: [{curveNumber: 0, pointNumber: 5, x: 25.0, y: 0}]});")
    until(lambda: dash_duo.driver.execute_script(
        f"return ({GD}.layout.shapes || []).some(s => s.name === 'cursor' "
        "&& isFinite(s.xanchor) && isFinite(s.yanchor));"), timeout=20)


def test_rename_load_and_remove_a_pin(dash_duo, dash_app):
    from selenium.webdriver.common.keys import Keys

    _start(dash_duo, dash_app)
    dash_duo.find_element("#pin-design").click()
    until(lambda: "pin 1" in _trace_names(dash_duo, "response-graph"), timeout=30)
    box = dash_duo.find_element("#pins input")
    box.send_keys(Keys.CONTROL, "a")
    box.send_keys("thesis", Keys.ENTER)
    until(lambda: "thesis" in _trace_names(dash_duo, "response-graph"), timeout=30)
    # change the live design, then load the pin back
    commit_number(dash_duo, param_selector("ll-gain"), "20")
    until(lambda: "ll-gain=20" in dash_duo.driver.current_url, timeout=30)
    until(lambda: "thesis (leadlag): attenuation" in _text(dash_duo, "#pin-deltas"), timeout=30)
    dash_duo.find_element("#pins button").click()            # the first button: Load
    until(lambda: "ll-gain" not in dash_duo.driver.current_url, timeout=30)
    until(lambda: _value(dash_duo, "ll-gain") == 12.0, timeout=20)
    remove = dash_duo.driver.find_elements("css selector", "#pins li:first-child button")[-1]
    remove.click()
    until(lambda: "thesis" not in _trace_names(dash_duo, "response-graph"), timeout=30)
    until(lambda: not dash_duo.find_element("#pins li").is_displayed(), timeout=20)


def test_drop_the_lq_pole_map_handles_sets_the_weights_clamped(dash_duo, dash_app):
    """The LQ pole map's handles: the slowest state-feedback pole (``lq-r``) dropped on the
    map sets R to the weight of the nearest path (as the pure mapping computes it); the
    estimator's (``lq-xi``) dropped past its path's end is clamped with the state's notice."""
    from qcar_web.params import DEFAULTS
    from qcar_web.ui.viewmodels import designtools as dt
    from qcar_web.ui.viewmodels import views

    dash_duo.start_server(dash_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=lq")
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=40)
    until(lambda: _graph_title(dash_duo, "loop-graph") != "", timeout=20)
    _view(dash_duo, "pz", "LQ poles")
    handles = dt.loop_view("pz", views.design_key("lq", DEFAULTS))["handles"]
    want = dt.moves_to_params({"shapes[0].xanchor": 3.0, "shapes[0].yanchor": 1.0}, handles,
                              "lq", DEFAULTS)["lq-r"]
    i = _shape_index(dash_duo, "lq-r")
    assert i == 0
    dash_duo.driver.execute_script(
        f"Plotly.relayout({GD}, {{['shapes[' + arguments[0] + '].xanchor']: 3.0, "
        "['shapes[' + arguments[0] + '].yanchor']: 1.0});", i)
    until(lambda: f"lq-r={want!r}" in dash_duo.driver.current_url, timeout=30)
    until(lambda: abs(_value(dash_duo, "lq-r") / want - 1.0) < 1e-6, timeout=20)
    # the map follows: redrawn for the new R, its handle on a pole of that design
    until(lambda: dash_duo.driver.execute_script(
        f"const gd = {GD}; const s = (gd.layout.shapes || []).find(s => s.name === 'lq-r');"
        f"return !!s && Math.abs(s.xanchor - {handles[0]['xanchor']}) > 1e-3;"), timeout=30)
    i = _shape_index(dash_duo, "lq-xi")
    dash_duo.driver.execute_script(
        f"Plotly.relayout({GD}, {{['shapes[' + arguments[0] + '].xanchor']: 2000.0, "
        "['shapes[' + arguments[0] + '].yanchor']: 0.0});", i)
    until(lambda: _value(dash_duo, "lq-xi") == 10.0, timeout=30)
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=20)
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs
