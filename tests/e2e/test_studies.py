"""Browser test of the Studies tab: a background eps sweep (DiskcacheManager) and cancel."""
import time

import psutil
import pytest
from dash.testing.wait import until

from tests.helpers import graph_title as _graph_title
from tests.helpers import set_number, text_of

pytestmark = pytest.mark.browser


@pytest.fixture
def studies_app(isolated_env):
    """A dashboard with a fresh cache and job store (nothing memoized from earlier runs)."""
    import dash

    from qcar_web.ui import background, create_app

    app = create_app()
    assert isinstance(background.manager_of(app), dash.DiskcacheManager)
    return app


def _traces(duo, gid):
    return duo.driver.execute_script(
        "const g = document.getElementById(arguments[0]).querySelector('.js-plotly-plot');"
        "return g && g.data ? g.data.length : 0;", gid)


def _open_studies(duo, query):
    duo.driver.get(duo.server_url + query)
    until(lambda: "%" in text_of(duo, "#attenuation-value"), timeout=30)
    tabs = duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")
    tabs[2].click()
    until(lambda: duo.find_element("#study-run").is_displayed(), timeout=10)


def _choose(duo, label_part):
    duo.find_element("#study-kind").click()
    until(lambda: any(label_part in o.text for o in duo.driver.find_elements(
        "css selector", "[role=option]")), timeout=10)
    for o in duo.driver.find_elements("css selector", "[role=option]"):
        if label_part in o.text:
            o.click()
            break


def _job_processes():
    """Live Python children of this process: the DiskcacheManager's job processes."""
    out = []
    for p in psutil.Process().children(recursive=False):
        try:
            if "python" in p.name() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def _watch_progress(duo, done_when, timeout):
    """Poll the progress text until ``done_when()``; the texts seen on the way."""
    seen, deadline = set(), time.monotonic() + timeout
    while time.monotonic() < deadline:
        seen.add(text_of(duo, "#study-progress-text"))
        if done_when():
            return seen
        time.sleep(0.1)
    raise AssertionError(f"timed out; progress seen: {sorted(seen)}")


def test_eps_sweep_in_the_background_and_cancel(dash_duo, studies_app):
    dash_duo.start_server(studies_app)
    # a 30 s run per point: the 150-point sweep takes a few seconds, long enough to watch
    _open_studies(dash_duo, "/?controller=smc&duration=30&switch-off=15")
    assert "Figs. 20-22" in text_of(dash_duo, "#study-kind")
    assert dash_duo.find_element("#study-cancel").get_attribute("disabled")
    set_number(dash_duo, "#study-low", "0")
    set_number(dash_duo, "#study-high", "0.02")
    set_number(dash_duo, "#study-points", "150")
    dash_duo.find_element("#study-run").click()
    seen = _watch_progress(dash_duo, lambda: "150 runs" in text_of(dash_duo, "#study-summary"),
                           timeout=90)
    partial = [s for s in seen if s.endswith("/ 150 runs") and not s.startswith("150 ")]
    assert partial, f"no intermediate progress seen: {sorted(seen)}"
    until(lambda: _traces(dash_duo, "study-graph") == 2, timeout=10)
    assert "eps" in _graph_title(dash_duo, "study-graph")
    until(lambda: not dash_duo.find_element("#study-run").get_attribute("disabled"), timeout=10)
    assert dash_duo.find_element("#study-progress-box").get_attribute("hidden")

    # the road-frequency sweep (400 runs of 30 s): start it, then cancel it
    _choose(dash_duo, "Road frequency")
    until(lambda: dash_duo.find_element("#study-low").get_attribute("value") == "2", timeout=10)
    set_number(dash_duo, "#study-points", "100")
    dash_duo.find_element("#study-run").click()
    until(lambda: "/ 400 runs" in text_of(dash_duo, "#study-progress-text"), timeout=30)
    assert _job_processes(), "the study should be running in a job process"
    dash_duo.find_element("#study-cancel").click()
    until(lambda: "cancelled" in text_of(dash_duo, "#study-note"), timeout=10)
    until(lambda: not dash_duo.find_element("#study-run").get_attribute("disabled"), timeout=20)
    until(lambda: not _job_processes(), timeout=20)  # the job process was killed
    assert "eps" in _graph_title(dash_duo, "study-graph")  # the eps plot stayed
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs
