"""Browser tests of issue 11 §4-5: the tab in the permalink, Compare following the design,
a click on a study point applying it, and the auto-tune's link switching to the Tune tab.

The studies run inline here (no background manager): these tests are about what a result
does in the page, not about the job machinery (``test_studies.py``).
"""
import pytest
from dash.testing.wait import until
from selenium.common.exceptions import StaleElementReferenceException
from selenium.webdriver.common.action_chains import ActionChains

from tests.helpers import commit_number, param_selector, set_number, text_of

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"


@pytest.fixture
def inline_app(isolated_env):
    from qcar_web.ui import create_app

    return create_app(background_callback_manager=None)


def _selected_tab(duo) -> str:
    return duo.driver.execute_script(
        "const t = document.querySelector('#tabs .tab--selected');"
        "return t ? t.textContent : '';")


def _tab(duo, index):
    duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")[index].click()


def _search(duo) -> str:
    return duo.driver.execute_script("return window.location.search;")


def _choose_study(duo, label_part):
    """Pick the study whose label contains ``label_part`` in the study dropdown."""
    duo.find_element("#study-kind").click()
    until(lambda: duo.driver.find_elements("css selector", "[role=option]"), timeout=10)
    for o in duo.driver.find_elements("css selector", "[role=option]"):
        if label_part in o.text:
            o.click()
            return
    raise AssertionError(f"no study labelled like {label_part!r}")


def _compare_row(duo, label) -> str:
    """Text of the Compare table's row of controller ``label`` ("" if none, or if the table
    is being replaced while read)."""
    try:
        for tr in duo.find_elements("#compare-table tbody tr"):
            if tr.text.startswith(label):
                return tr.text
    except StaleElementReferenceException:
        pass
    return ""


def test_tab_is_part_of_the_permalink(dash_duo, inline_app):
    dash_duo.start_server(inline_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=smc&tab=compare")
    until(lambda: _selected_tab(dash_duo) == "Compare", timeout=30)
    until(lambda: len(dash_duo.find_elements("#compare-table tbody tr")) == 5, timeout=30)
    assert "tab=compare" in dash_duo.find_element("#permalink").get_attribute("href")
    _tab(dash_duo, 2)
    until(lambda: "tab=studies" in _search(dash_duo), timeout=10)
    assert "controller=smc" in _search(dash_duo)
    until(lambda: "tab=studies" in dash_duo.find_element("#permalink").get_attribute("href"),
          timeout=10)
    _tab(dash_duo, 0)
    until(lambda: "tab=" not in _search(dash_duo), timeout=10)   # Tune: the default
    # a bad value: a notice, the Tune tab, no error
    dash_duo.driver.get(dash_duo.server_url + "/?controller=lq&tab=bogus")
    until(lambda: "not a tab" in text_of(dash_duo, "#notice"), timeout=30)
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=30)   # the readout follows
    assert _selected_tab(dash_duo) == "Tune"
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs


def test_compare_follows_the_design(dash_duo, inline_app):
    dash_duo.start_server(inline_app)
    dash_duo.driver.get(dash_duo.server_url + "/?tab=compare")
    until(lambda: _compare_row(dash_duo, "Modified lead-lag"), timeout=30)
    before = _compare_row(dash_duo, "Modified lead-lag")
    assert "cam 3.5 Hz, 30 mm" in text_of(dash_duo, "#compare-caption")
    # the lead-lag panel is in the sidebar beside the Compare tab: change its gain there
    commit_number(dash_duo, param_selector("ll-gain"), "6")
    until(lambda: _compare_row(dash_duo, "Modified lead-lag") not in ("", before), timeout=30)
    from qcar_web.params import DEFAULTS
    from qcar_web.ui.viewmodels import views

    rows, _ = views.compare(dict(DEFAULTS, **{"ll-gain": 6.0}))
    assert f"{rows[0]['attenuation_pct']:.1f} %" in _compare_row(dash_duo, "Modified lead-lag")
    # the scenario too: another road, and the table says what it compared
    dash_duo.find_element(f"{param_selector('road')} input[value='bump']").click()
    until(lambda: "bump" in text_of(dash_duo, "#compare-caption"), timeout=30)
    until(lambda: "RMS sprung-acceleration" in text_of(dash_duo, "#compare-table"), timeout=30)


def test_clicking_a_study_point_applies_it(dash_duo, inline_app):
    dash_duo.start_server(inline_app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=smc&tab=studies")
    until(lambda: _selected_tab(dash_duo) == "Studies", timeout=30)
    _choose_study(dash_duo, "Lead-lag: gain K")
    until(lambda: dash_duo.find_element("#study-low").get_attribute("value") == "1", timeout=10)
    set_number(dash_duo, "#study-points", "3")
    dash_duo.find_element("#study-run").click()
    until(lambda: "3 runs" in text_of(dash_duo, "#study-summary"), timeout=60)
    # the last point of the attenuation curve: K = 100
    pts = []

    def points():
        layers = dash_duo.driver.find_elements("css selector", "#study-graph .scatterlayer")
        pts[:] = layers[0].find_elements("css selector", ".trace:first-child .points path") \
            if layers else []
        return len(pts) == 3
    until(points, timeout=20)
    ActionChains(dash_duo.driver).move_to_element(pts[2]).click().perform()
    until(lambda: "Applied Gain K = 100" in text_of(dash_duo, "#study-note"), timeout=20)
    until(lambda: "ll-gain=100.0" in _search(dash_duo), timeout=10)
    assert "controller=leadlag" in _search(dash_duo) and "tab=studies" in _search(dash_duo)
    assert _selected_tab(dash_duo) == "Studies"
    _tab(dash_duo, 0)
    until(lambda: dash_duo.find_element(param_selector("ll-gain")).get_attribute("value")
          == "100", timeout=10)
    assert dash_duo.find_element("#panel-leadlag").is_displayed()


def test_the_tuned_design_link_opens_the_tune_tab(dash_duo, inline_app):
    dash_duo.start_server(inline_app)
    dash_duo.driver.get(dash_duo.server_url + "/?tab=studies&duration=4&switch-off=2")
    until(lambda: _selected_tab(dash_duo) == "Studies", timeout=30)
    _choose_study(dash_duo, "gain (current and time at the limit")
    until(lambda: dash_duo.find_element("#study-tune-row").is_displayed(), timeout=10)
    set_number(dash_duo, "#study-points", "5")
    dash_duo.find_element("#study-run").click()
    until(lambda: "Constraint: stable linear loop" in text_of(dash_duo, "#study-summary"),
          timeout=60)
    assert "at most 60 %" in text_of(dash_duo, "#study-summary")
    dash_duo.find_element("#study-apply").click()
    until(lambda: _selected_tab(dash_duo) == "Tune", timeout=20)
    until(lambda: "ll-gain=" in _search(dash_duo), timeout=10)
    assert "tab=" not in _search(dash_duo)
