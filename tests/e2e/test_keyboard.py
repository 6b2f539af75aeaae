"""Real-browser tests of the keyboard and screen-reader access of issue 27: the loop views'
handles moved by keys (assets/handle_keys.js) the way a drag moves them.  Every wait is a
bounded poll for a state of the page."""
import math

import pytest
from dash.testing.wait import until
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.keys import Keys

from qcar_web.params import ALL_PARAMS
from tests.e2e.test_classroom_views import _axe
from tests.e2e.test_design_tools import _value, _view
from tests.helpers import graph_title
from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
ANNOUNCE = "#handle-announce"


def _start(duo, app):
    duo.start_server(app)
    until(lambda: "%" in _text(duo, READOUT), timeout=40)
    until(lambda: graph_title(duo, "loop-graph") != "", timeout=20)


def _handle(duo, pid) -> str:
    return f"#handle-keys [data-pid='{pid}']"


def _focus(duo, pid) -> None:
    until(lambda: duo.driver.execute_script(
        "const el = document.querySelector(arguments[0]); if (el) { el.focus(); }"
        "return document.activeElement === el && el !== null;", _handle(duo, pid)), timeout=20)


def _focused(duo) -> str | None:
    return duo.driver.execute_script(
        "const el = document.activeElement; return el && el.dataset ? el.dataset.pid : null;")


def _press(duo, *keys) -> None:
    """Press ``keys`` on the focused element, after clearing the announcing line (so the
    next announcement is this press's)."""
    duo.driver.execute_script(
        "document.querySelector(arguments[0]).textContent = '';", ANNOUNCE)
    chain = ActionChains(duo.driver)
    if keys[0] == Keys.SHIFT:
        chain.key_down(Keys.SHIFT).send_keys(*keys[1:]).key_up(Keys.SHIFT)
    else:
        chain.send_keys(*keys)
    chain.perform()


def _moved(duo, pid, before) -> float:
    """Wait until ``pid``'s control leaves ``before`` and the line announces it; the new
    value."""
    until(lambda: _value(duo, pid) not in (before,) and math.isfinite(_value(duo, pid)),
          timeout=30)
    label = ALL_PARAMS[pid].label
    until(lambda: _text(duo, ANNOUNCE).startswith(f"{label} at "), timeout=20)
    return _value(duo, pid)


def test_pole_zero_handles_by_keyboard(dash_duo, dash_app):
    _start(dash_duo, dash_app)
    _view(dash_duo, "pz", "Pole-zero")
    # one focusable slider per handle, named and valued as its parameter
    until(lambda: len(dash_duo.find_elements("#handle-keys [role=slider]")) == 6, timeout=20)
    z1 = dash_duo.find_element(_handle(dash_duo, "ll-z1"))
    assert z1.get_attribute("aria-label").startswith("Zero z1")
    assert float(z1.get_attribute("aria-valuenow")) == 2147.0
    # each sits over its shape as drawn (its focus ring rings the handle)
    until(lambda: dash_duo.driver.execute_script("""
        const gd = document.querySelector('#loop-graph .js-plotly-plot');
        const shapes = gd.layout.shapes;
        return [...document.querySelectorAll('#handle-keys [data-pid]')].every(el => {
          const i = shapes.findIndex(s => s.name === el.dataset.pid);
          const p = gd.querySelector(`.shapelayer path[data-index="${i}"]`);
          if (!p) { return false; }
          const a = el.getBoundingClientRect(), b = p.getBoundingClientRect();
          return Math.abs((a.left + a.right - b.left - b.right) / 2) < 3
            && Math.abs((a.top + a.bottom - b.top - b.bottom) / 2) < 3;
        });"""), timeout=20)
    _focus(dash_duo, "ll-z1")
    v0 = _value(dash_duo, "ll-z1")
    _press(dash_duo, Keys.ARROW_RIGHT)
    v1 = _moved(dash_duo, "ll-z1", v0)
    until(lambda: _text(dash_duo, ANNOUNCE) == f"Zero z1 at {v1:.4g} rad/s", timeout=20)
    # the handle keeps its focus through the redraw; Shift is a finer step
    assert _focused(dash_duo) == "ll-z1"
    _press(dash_duo, Keys.SHIFT, Keys.ARROW_RIGHT)
    v2 = _moved(dash_duo, "ll-z1", v1)
    assert v1 / v0 > v2 / v1 > 1.0
    assert v1 / v0 == pytest.approx(10 ** 0.05, rel=1e-3)
    assert v2 / v1 == pytest.approx(10 ** 0.005, rel=1e-3)
    # the drag's path: the link carries the value as a drag's would (5 significant digits)
    until(lambda: f"ll-z1={v2:.5g}" in dash_duo.driver.current_url, timeout=20)
    # End: the range's top, and pressing on says it is there
    _press(dash_duo, Keys.END)
    top = ALL_PARAMS["ll-z1"].max
    until(lambda: _value(dash_duo, "ll-z1") == top, timeout=30)
    until(lambda: _text(dash_duo, ANNOUNCE) == f"Zero z1 at {top:g} rad/s", timeout=20)
    _press(dash_duo, Keys.ARROW_RIGHT)
    until(lambda: "end of its range" in _text(dash_duo, ANNOUNCE), timeout=20)
    # p1 and p2 sit on top of each other: Tab goes from one to the other, each moves alone
    _focus(dash_duo, "ll-p1")
    p1, p2 = _value(dash_duo, "ll-p1"), _value(dash_duo, "ll-p2")
    _press(dash_duo, Keys.TAB)
    assert _focused(dash_duo) == "ll-p2"
    _press(dash_duo, Keys.ARROW_LEFT)
    new_p2 = _moved(dash_duo, "ll-p2", p2)
    assert new_p2 < p2
    assert _value(dash_duo, "ll-p1") == p1
    _focus(dash_duo, "ll-p1")
    _press(dash_duo, Keys.HOME)
    until(lambda: _value(dash_duo, "ll-p1") == ALL_PARAMS["ll-p1"].min, timeout=30)
    assert _value(dash_duo, "ll-p2") == new_p2
    assert _axe(dash_duo) == []              # the handles' sliders and their live line
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs


def test_bode_gain_handle_by_keyboard(dash_duo, dash_app):
    """The lead-lag's gain handle on |L|: an arrow is 1 dB of gain (the drag's gain of the
    new point, designtools.moves_to_params)."""
    _start(dash_duo, dash_app)
    until(lambda: dash_duo.find_elements(_handle(dash_duo, "ll-gain")), timeout=20)
    _focus(dash_duo, "ll-gain")
    k0 = _value(dash_duo, "ll-gain")
    _press(dash_duo, Keys.ARROW_UP)
    k1 = _moved(dash_duo, "ll-gain", k0)
    assert k1 / k0 == pytest.approx(10 ** 0.05, rel=2e-3)


def test_lq_pole_map_handle_by_keyboard(dash_duo, dash_app):
    """The LQ servo's weight handles move along their drawn pole paths: an arrow sets the
    weight one step (x 1.122) along it, read back by the drop's nearest-path rule."""
    _start(dash_duo, dash_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=lq")
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=40)
    _view(dash_duo, "pz", "LQ")
    until(lambda: dash_duo.find_elements(_handle(dash_duo, "lq-r")), timeout=20)
    _focus(dash_duo, "lq-r")
    r0 = _value(dash_duo, "lq-r")
    _press(dash_duo, Keys.ARROW_RIGHT)
    r1 = _moved(dash_duo, "lq-r", r0)
    assert r1 / r0 == pytest.approx(10 ** 0.05, rel=0.02)
    _press(dash_duo, Keys.SHIFT, Keys.ARROW_LEFT)
    r2 = _moved(dash_duo, "lq-r", r1)
    assert r2 / r1 == pytest.approx(10 ** -0.005, rel=0.005)
    assert _axe(dash_duo) == []


DESCRIPTION = "#loop-description"


def _description(duo) -> str:
    return duo.driver.execute_script(
        "const el = document.querySelector(arguments[0]); return el ? el.textContent : '';",
        DESCRIPTION)


def test_the_loop_in_words_follows_a_slider(dash_duo, dash_app):
    """The live description (ui/viewmodels/describe.py): the loop's crossovers, margins and poles
    and
    the readout, a polite live region out of sight; a slider's change redraws it with the
    readout; a nonlinear controller's says the margins do not apply."""
    _start(dash_duo, dash_app)
    el = dash_duo.find_element(DESCRIPTION)
    assert el.get_attribute("aria-live") == "polite"
    until(lambda: "phase margin" in _description(dash_duo), timeout=20)
    before, att = _description(dash_duo), _text(dash_duo, READOUT)
    assert att in before and "closed-loop poles" in before
    slider = dash_duo.find_element("#ll-gain [role=slider]")
    dash_duo.driver.execute_script("arguments[0].focus()", slider)
    k0 = _value(dash_duo, "ll-gain")
    ActionChains(dash_duo.driver).send_keys(Keys.ARROW_RIGHT).perform()
    until(lambda: _value(dash_duo, "ll-gain") != k0, timeout=20)
    until(lambda: _description(dash_duo) not in ("", before), timeout=30)
    until(lambda: _text(dash_duo, READOUT) in _description(dash_duo), timeout=30)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=fuzzy")
    until(lambda: "do not apply" in _description(dash_duo), timeout=60)


def test_question_mark_opens_the_shortcuts_and_escape_gives_the_focus_back(dash_duo, dash_app):
    from qcar_web.ui.viewmodels.shortcuts import SHORTCUTS

    _start(dash_duo, dash_app)
    drv = dash_duo.driver
    tab = dash_duo.find_element("#tabs [role=tab]")
    drv.execute_script("arguments[0].focus()", tab)
    dialog = dash_duo.find_element("#shortcuts-dialog")
    assert not dialog.is_displayed()
    ActionChains(drv).send_keys("?").perform()
    until(dialog.is_displayed, timeout=10)
    rows = dash_duo.find_elements("#shortcuts-dialog tbody tr")
    assert len(rows) == len(SHORTCUTS)
    assert "loop-view handle" in dialog.text and "Home, End" in dialog.text
    assert _axe(dash_duo) == []
    # modal, the focus inside it and kept there
    assert drv.execute_script("return document.getElementById('shortcuts-dialog').open && "
                              "document.activeElement.id") == "shortcuts-close"
    ActionChains(drv).send_keys(Keys.TAB).perform()
    assert drv.execute_script(
        "return !!document.activeElement.closest('#shortcuts-dialog')")
    ActionChains(drv).send_keys(Keys.ESCAPE).perform()
    until(lambda: not dialog.is_displayed(), timeout=10)
    until(lambda: drv.switch_to.active_element == tab, timeout=10)
    # the header's button opens it too; its Close button closes it
    dash_duo.find_element("#shortcuts-open").click()
    until(dialog.is_displayed, timeout=10)
    dash_duo.find_element("#shortcuts-close").click()
    until(lambda: not dialog.is_displayed(), timeout=10)
    assert drv.switch_to.active_element.get_attribute("id") == "shortcuts-open"
    # typing "?" into a text box types it
    box = dash_duo.find_element("#req-pm-min input")
    drv.execute_script("arguments[0].focus()", box)
    ActionChains(drv).send_keys("?").perform()
    assert not dialog.is_displayed()
