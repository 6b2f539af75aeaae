"""Browser test of the "In the loop" tab: software in the loop for the current design runs in
the background (DiskcacheManager) and its runs are laid over the simulated one."""
import shutil

import pytest
from dash.testing.wait import until

from tests.helpers import text_of
from tests.servers import free_port

pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")]


@pytest.fixture
def inloop_app(isolated_env):
    import dash

    from qcar_web.ui import create_app
    from qcar_web.ui.server import background

    app = create_app()
    assert isinstance(background.manager_of(app), dash.DiskcacheManager)
    return app


def _trace_names(duo, gid):
    return duo.driver.execute_script(
        "const g = document.getElementById(arguments[0]).querySelector('.js-plotly-plot');"
        "return g && g.data ? g.data.map(t => t.name) : [];", gid)


def test_the_loop_run_overlays_the_simulated_one(dash_duo, inloop_app):
    dash_duo.start_server(inloop_app, port=free_port())
    dash_duo.driver.get(dash_duo.server_url + "/?controller=skyhook&duration=3&switch-off=1.5")
    until(lambda: "%" in text_of(dash_duo, "#attenuation-value"), timeout=180)

    def open_tab():
        tabs = dash_duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")
        tab = next(t for t in tabs if t.text.strip() == "In the loop")
        dash_duo.driver.execute_script("arguments[0].scrollIntoView(); arguments[0].click();",
                                       tab)
        return dash_duo.driver.find_elements("css selector", "#inloop-run")

    until(open_tab, timeout=60)
    until(lambda: dash_duo.find_element("#inloop-run").is_displayed(), timeout=30)
    assert dash_duo.find_element("#inloop-cancel").get_attribute("disabled")
    dash_duo.find_element("#inloop-run").click()
    until(lambda: "3000 samples" in text_of(dash_duo, "#inloop-summary"), timeout=180)
    until(lambda: _trace_names(dash_duo, "inloop-graph") == [
        "simulated (qw.simulate)", "C in the loop, double", "C in the loop, fixed point"],
        timeout=20)
    text = text_of(dash_duo, "#inloop-summary")
    assert "D/A codes are those of the simulated run, every one" in text
    assert "Fixed point" in text
    until(lambda: not dash_duo.find_element("#inloop-run").get_attribute("disabled"), timeout=20)
    # the hardware section is offered exactly when the server has a serial port
    from qcar_web.ui.viewmodels.inloop import serial_ports

    hidden = dash_duo.find_element("#inloop-hil-box").get_attribute("hidden")
    assert bool(hidden) == (not serial_ports())
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs
