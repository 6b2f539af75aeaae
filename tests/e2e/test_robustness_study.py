"""Browser test of the robustness study: chosen in the Studies tab, run as a background job
(DiskcacheManager), its histograms, Bode envelope and the share meeting the requirements."""
import pytest
from dash.testing.wait import until

from tests.helpers import set_number, text_of

pytestmark = pytest.mark.browser


def _names(duo):
    return duo.driver.execute_script(
        "const g = document.getElementById('study-graph');"
        "const p = g && (g.classList.contains('js-plotly-plot') ? g :"
        " g.querySelector('.js-plotly-plot'));"
        "return p && p.data ? p.data.map(t => t.type + ':' + (t.name || '')) : [];")


def test_robustness_study_in_the_browser(dash_duo, isolated_env):
    import dash

    from qcar_web.ui import create_app
    from qcar_web.ui.server import background

    app = create_app()
    assert isinstance(background.manager_of(app), dash.DiskcacheManager)
    dash_duo.start_server(app)
    until(lambda: "%" in text_of(dash_duo, "#attenuation-value"), timeout=30)
    tabs = dash_duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")
    next(t for t in tabs if t.text.strip() == "Studies").click()
    until(lambda: dash_duo.find_element("#study-run").is_displayed(), timeout=10)
    assert not dash_duo.find_element("#study-req-row").is_displayed()
    dash_duo.find_element("#study-kind").click()
    until(lambda: any("Robustness" in o.text for o in dash_duo.driver.find_elements(
        "css selector", "[role=option]")), timeout=10)
    next(o for o in dash_duo.driver.find_elements("css selector", "[role=option]")
         if "Robustness" in o.text).click()
    until(lambda: dash_duo.find_element("#study-req-row").is_displayed(), timeout=10)
    set_number(dash_duo, "#study-points", "200")
    set_number(dash_duo, "#study-req-current", "4.5")
    set_number(dash_duo, "#study-req-attenuation", "25")
    dash_duo.find_element("#study-run").click()
    until(lambda: "Meeting the requirements (stable, peak current <= 4.5 A, attenuation >= 25 %)"
          in text_of(dash_duo, "#study-summary"), timeout=240)
    assert "200 beds" in text_of(dash_duo, "#study-summary")
    until(lambda: "scatter:nominal bed" in _names(dash_duo), timeout=10)
    assert _names(dash_duo).count("bar:attenuation (%)") == 1
    assert not dash_duo.find_element("#study-run").get_attribute("disabled")
