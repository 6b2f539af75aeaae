"""Real-browser tests of the dashboard (dash_duo + Debian Chromium, headless).

The first test takes a screenshot into its temp folder; with ``QCAR_UPDATE_SCREENSHOT=1`` it
also copies it to ``docs/screenshot.png`` (the README's picture; its pixels depend on the
machine's fonts, so a normal run never touches it).
"""
import json
import os
import shutil
import struct
from pathlib import Path

import pytest
from dash.testing.wait import until
from selenium.webdriver.common.keys import Keys

from qcar_web.params import CONTROLLER_KEYS
from tests.helpers import commit_number, param_selector
from tests.helpers import graph_title as _graph_title
from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
#: Set to 1 to refresh the README's docs/screenshot.png from the first test's screenshot.
UPDATE_SCREENSHOT_ENV = "QCAR_UPDATE_SCREENSHOT"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _wait_change(duo, sel, old, timeout=20):
    until(lambda: _text(duo, sel) not in ("", old), timeout=timeout)
    return _text(duo, sel)


def _no_console_errors(duo):
    logs = [entry for entry in duo.get_logs() if entry.get("level") == "SEVERE"]
    assert logs == [], logs


def _png_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` from a PNG's IHDR chunk; AssertionError if it is not a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR", head
    return struct.unpack(">II", head[16:24])


def _screenshot(duo, tmp_path: Path) -> None:
    """Screenshot of the page once its three graphs are drawn: a valid PNG of the window's
    size in device pixels; copied to docs/ only with ``QCAR_UPDATE_SCREENSHOT=1``."""
    until(lambda: duo.driver.execute_script(
        "return document.querySelectorAll('.js-plotly-plot .main-svg').length") >= 3, timeout=20)
    shot = tmp_path / "screenshot.png"
    assert duo.driver.save_screenshot(str(shot))
    width, height = duo.driver.execute_script(
        "return [Math.round(window.innerWidth * window.devicePixelRatio),"
        " Math.round(window.innerHeight * window.devicePixelRatio)];")
    assert _png_size(shot) == (width, height) and width >= 800 and height >= 600
    if os.environ.get(UPDATE_SCREENSHOT_ENV) == "1":
        docs = Path(__file__).resolve().parents[2] / "docs"
        docs.mkdir(exist_ok=True)
        shutil.copyfile(shot, docs / "screenshot.png")


def test_switch_controllers_and_tune(dash_duo, dash_app, tmp_path):
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    until(lambda: _graph_title(dash_duo, "loop-graph") != "", timeout=20)
    _screenshot(dash_duo, tmp_path)
    seen = {key: _select_controller(dash_duo, key) for key in CONTROLLER_KEYS}
    assert len(set(seen.values())) > 1, seen
    if CONTROLLER_KEYS[-1] != "smc":           # the registry ends with a kind of our own
        _select_controller(dash_duo, "smc")
    # the sliding mode is selected: type a new eps into the slider's entry box (found through
    # the public id #smc-epsilon, the element around the parameter's control)
    old_value = _text(dash_duo, READOUT)
    old_title = _graph_title(dash_duo, "response-graph")
    assert dash_duo.find_element("#smc-epsilon " + param_selector("smc-epsilon"))
    commit_number(dash_duo, "#smc-epsilon input[type=number]", "0.012")
    until(lambda: "smc-epsilon=0.012" in dash_duo.driver.current_url, timeout=20)
    new_value = _wait_change(dash_duo, READOUT, old_value)
    assert new_value != old_value
    until(lambda: _graph_title(dash_duo, "response-graph") != old_title, timeout=20)
    # and a log-scale parameter through its slider, by keyboard
    thumb = dash_duo.find_element(param_selector("smc-w1", log=True) + " [role=slider]")
    thumb.send_keys(Keys.ARROW_RIGHT * 10)
    until(lambda: "smc-w1=" in dash_duo.driver.current_url, timeout=20)
    assert float(dash_duo.find_element(param_selector("smc-w1")).get_attribute("value")) > 300.0
    _no_console_errors(dash_duo)


def _select_controller(duo, key) -> str:
    """Click controller ``key``, wait for its panel, figures and thesis line; its readout."""
    before = _graph_title(duo, "loop-graph")
    duo.find_element(f"#controller input[value='{key}']").click()
    until(lambda: f"controller={key}" in duo.driver.current_url, timeout=20)
    until(lambda: duo.find_element(f"#panel-{key}").is_displayed(), timeout=20)
    if key == "lq":  # the loop view changes from lead-lag to the LQ loops
        until(lambda: _graph_title(duo, "loop-graph") != before, timeout=20)
    from qcar_web.kinds import THESIS_ATTENUATION_PCT
    if key in THESIS_ATTENUATION_PCT:        # a kind the thesis ran: its line, its figure
        until(lambda: "thesis" in _text(duo, "#attenuation")
              and f"{_thesis(key)} %" in _text(duo, "#attenuation"), timeout=20)
    else:                                    # a kind of this project's own (skyhook)
        until(lambda: "%" in _text(duo, READOUT), timeout=20)
    for gid in ("loop-graph", "response-graph", "current-graph"):
        assert duo.find_element(f"#{gid} .main-svg")
    return _text(duo, READOUT)


def _thesis(key):
    from qcar_web.kinds import THESIS_ATTENUATION_PCT
    return f"{THESIS_ATTENUATION_PCT[key]:.0f}"


def test_permalink_restores_state(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=smc&smc-epsilon=0.006&lq-r=0.02")
    until(lambda: dash_duo.find_element("#panel-smc").is_displayed(), timeout=20)
    until(lambda: dash_duo.find_element(param_selector("smc-epsilon") + " input[type=number]")
                      .get_attribute("value") == "0.006", timeout=20)
    assert dash_duo.find_element("#controller input[value='smc']").is_selected()
    lq_r = dash_duo.find_element(param_selector("lq-r"))
    assert float(lq_r.get_attribute("value")) == pytest.approx(0.02)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=20)
    assert "55 %" in _text(dash_duo, "#attenuation")
    _no_console_errors(dash_duo)


def test_export_and_reimport_design(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    try:
        dash_duo.driver.execute_cdp_cmd("Page.setDownloadBehavior", {
            "behavior": "allow", "downloadPath": dash_duo.download_path})
    except Exception:  # older drivers: the prefs already allow downloads
        pass
    dash_duo.driver.get(dash_duo.server_url + "/?controller=fuzzy&fz-psf-widening=0.2")
    until(lambda: dash_duo.find_element("#panel-fuzzy").is_displayed(), timeout=20)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=20)
    dash_duo.find_element("#export-menu summary").click()       # the Export menu
    until(lambda: dash_duo.find_element("#export-json").is_displayed(), timeout=10)
    dash_duo.find_element("#export-json").click()
    from qcar_web.params import DEFAULTS
    from qcar_web.ui.viewmodels.state import download_name

    design = dict(DEFAULTS, **{"fz-psf-widening": 0.2})
    target = Path(dash_duo.download_path) / download_name("fuzzy", design, "json")
    assert target.name.startswith("qcar-fuzzy-") and target.name != download_name(
        "fuzzy", DEFAULTS, "json")
    until(lambda: target.exists() and target.stat().st_size > 0, timeout=20)
    doc = json.loads(target.read_text())
    assert doc["controller"] == "fuzzy"
    assert doc["params"]["fz-psf-widening"] == pytest.approx(0.2)
    # reset, then import the file back
    dash_duo.find_element("#reset").click()
    until(lambda: "fz-psf-widening" not in dash_duo.driver.current_url, timeout=20)
    dash_duo.find_element("#upload-design input[type=file]").send_keys(str(target))
    until(lambda: "fz-psf-widening=0.2" in dash_duo.driver.current_url, timeout=20)
    until(lambda: "Design imported" in _text(dash_duo, "#notice"), timeout=20)
    _no_console_errors(dash_duo)


def test_bad_link_gives_notice_not_error(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=nope&smc-epsilon=1e308&ll-gain=abc")
    until(lambda: "clamped" in _text(dash_duo, "#notice"), timeout=30)
    assert "not a number" in _text(dash_duo, "#notice")
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=20)
    _no_console_errors(dash_duo)


def test_compare_view(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    dash_duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")[1].click()
    until(lambda: len(dash_duo.find_elements("#compare-table tbody tr")) == 5,
                      timeout=30)
    text = _text(dash_duo, "#compare-table")
    assert "Sliding mode" in text and "LQ servo" in text
    _no_console_errors(dash_duo)


def test_readout_shows_the_bounds_the_reading_and_why(dash_duo, dash_app):
    """The achievable range [lower, upper] beside the model's figure, the reading in force
    (the library's and the report's default, as printed), and the live breakdown."""
    import re

    from qcar_web import assumptions
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    until(lambda: re.fullmatch(r"\d+\.\d %", _text(dash_duo, "#ceiling")), timeout=20)
    until(lambda: re.fullmatch(r"\d+\.\d %", _text(dash_duo, "#lower-bound")), timeout=20)
    ceiling = float(_text(dash_duo, "#ceiling").rstrip(" %"))
    lower = float(_text(dash_duo, "#lower-bound").rstrip(" %"))
    model = float(_text(dash_duo, READOUT).rstrip(" %"))
    assert 0 < model <= ceiling < 100 and lower < ceiling
    text = _text(dash_duo, "#attenuation")
    assert "lower bound" in text and "upper bound" in text and "ceiling" not in text
    assert assumptions.DEFAULT == "printed" and "reading: as printed" in text
    # the breakdown is computed when the box opens (one click on its summary); read it afresh
    # on every poll instead of holding an element that a redraw of the readout replaces
    dash_duo.find_element("#why-summary").click()
    until(lambda: "current limit removed" in _text(dash_duo, "#why"), timeout=30)
    model = float(_text(dash_duo, READOUT).rstrip(" %"))
    why = _text(dash_duo, "#why")
    assert f"{model:.1f} %" in why and "thesis, measured on the bed" in \
        _text(dash_duo, "#attenuation")
    assert "Under the reading as run" in why and "For: " in why and "Against: " in why
    _no_console_errors(dash_duo)


def test_bump_road_gets_a_measure_that_means_something(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=leadlag&road=bump")
    until(lambda: "vs passive" in _text(dash_duo, "#attenuation"), timeout=30)
    value = _text(dash_duo, READOUT)
    assert value.endswith(" %") and -100.0 <= float(value.rstrip(" %")) <= 100.0
    text = _text(dash_duo, "#attenuation")
    assert "model attenuation" not in text and "measured on the bed" not in text
    assert _text(dash_duo, "#ceiling") == "—"
    _no_console_errors(dash_duo)


def test_eps_either_acts_or_says_why_not(dash_duo, dash_app):
    """Default scenario, sliding mode: eps 0.002 vs 0.009 moves the attenuation by a point, or
    the note beside eps explains why not (polled: the note is its own callback's answer)."""
    from selenium.common.exceptions import StaleElementReferenceException
    dash_duo.start_server(dash_app)

    def load(eps):
        dash_duo.driver.get(dash_duo.server_url + f"/?controller=smc&smc-epsilon={eps}")
        box = param_selector("smc-epsilon") + " input[type=number]"
        until(lambda: dash_duo.find_element("#panel-smc").is_displayed()
              and dash_duo.find_element(box).get_attribute("value") == eps, timeout=30)
        until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)

    def state():
        try:
            return _text(dash_duo, READOUT), _text(dash_duo, "#smc-epsilon-note")
        except StaleElementReferenceException:
            return "", ""

    load("0.002")
    low = float(_text(dash_duo, READOUT).rstrip(" %"))
    load("0.009")

    def settled():
        value, note = state()
        acts = "%" in value and abs(float(value.rstrip(" %")) - low) >= 1.0
        return acts or ("No visible effect" in note and "current limit" in note)
    until(settled, timeout=30)
    _no_console_errors(dash_duo)


def _readout_or_blank(duo):
    from selenium.common.exceptions import StaleElementReferenceException
    try:
        return _text(duo, READOUT)
    except StaleElementReferenceException:   # the readout re-rendered under the read
        return ""


def test_the_two_choices_change_the_result_and_name_the_reading(dash_duo, dash_app):
    """Choosing the force constant and the limit's role apart (issue 24) changes the readout's
    attenuation; the pair of as-run lands in the link as ``assumptions=as-run``."""
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    before = _text(dash_duo, READOUT)
    dash_duo.find_element(param_selector("force-constant")
                          + " input[value='rated-worst']").click()
    until(lambda: "force-constant=rated-worst" in dash_duo.driver.current_url, timeout=20)
    dash_duo.find_element(param_selector("limit-role") + " input[value='guideline']").click()
    until(lambda: "assumptions=as-run" in dash_duo.driver.current_url, timeout=20)
    until(lambda: _readout_or_blank(dash_duo) not in ("", before)
          and "reading: as run" in _text(dash_duo, "#attenuation"), timeout=30)
    after = _readout_or_blank(dash_duo)
    assert abs(float(after.rstrip(" %")) - float(before.rstrip(" %"))) >= 1.0, (before, after)
    _no_console_errors(dash_duo)


@pytest.mark.parametrize("fc", ["measured", "rated-best", "rated-worst"])
@pytest.mark.parametrize("role", ["clamp", "guideline"])
def test_moving_the_current_limit_changes_the_run_or_the_note_says_why(dash_duo, dash_app,
                                                                       fc, role):
    """Under every reading the current-limit slider, moved by keyboard to its lowest value,
    changes the run (the readout) or the note beside it says why not."""
    dash_duo.start_server(dash_app)
    dash_duo.driver.get(dash_duo.server_url
                        + f"/?controller=leadlag&force-constant={fc}&limit-role={role}")
    until(lambda: "%" in _readout_or_blank(dash_duo), timeout=30)
    before = _readout_or_blank(dash_duo)
    thumb = dash_duo.find_element(param_selector("current-limit") + " [role=slider]")
    thumb.send_keys(Keys.HOME)
    until(lambda: "current-limit=0.5" in dash_duo.driver.current_url, timeout=20)

    def settled():
        value = _readout_or_blank(dash_duo)
        changed = "%" in value and value != before
        from selenium.common.exceptions import StaleElementReferenceException
        try:
            note = _text(dash_duo, "#current-limit-note")
        except StaleElementReferenceException:     # a redraw under the read: poll again
            note = ""
        return changed or "No effect on the run here" in note
    until(settled, timeout=40)
    if role == "guideline":
        until(lambda: "guideline" in _text(dash_duo, "#current-limit-note"), timeout=40)
        assert _readout_or_blank(dash_duo) in (before, "")
    _no_console_errors(dash_duo)
