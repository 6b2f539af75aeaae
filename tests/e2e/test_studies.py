"""Browser test of the Studies tab: a background eps sweep (DiskcacheManager) and cancel.

Whether a real sweep outlasts the page's progress poll depends on the machine, so the test
makes it last by construction: the job process (forked from this one, so it inherits the
patch of :func:`gated_studies`) holds after its first intermediate progress report until the
test opens that study's gate, a file.  The page must show that report; a gate never opened
keeps the job running until it is cancelled.
"""
import time
from pathlib import Path

import psutil
import pytest
from dash.testing.wait import until

from tests.helpers import graph_title as _graph_title
from tests.helpers import set_number, text_of

pytestmark = pytest.mark.browser


#: Bound of a held job's wait for its gate, s (a test that fails leaves no job behind).
GATE_WAIT_S = 300.0


@pytest.fixture
def gated_studies(tmp_path, monkeypatch):
    """Patch :func:`studies.run_study` so that a study, after its first progress report short
    of the total, waits until the file ``<gates>/<study key>`` exists.  Returns ``gates``."""
    from qcar_web.ui.viewmodels import studies

    gates = tmp_path / "gates"
    gates.mkdir()
    real = studies.run_study

    def run_study(kind, *args, progress=None):
        gate = gates / kind

        def held(done, total):
            progress(done, total)
            deadline = time.monotonic() + GATE_WAIT_S
            while done < total and not gate.exists() and time.monotonic() < deadline:
                time.sleep(0.05)
        return real(kind, *args, progress=None if progress is None else held)

    monkeypatch.setattr(studies, "run_study", run_study)
    return gates


@pytest.fixture
def studies_app(isolated_env, gated_studies):
    """A dashboard with a fresh cache and job store (nothing memoized from earlier runs)."""
    import dash

    from qcar_web.ui import create_app
    from qcar_web.ui.server import background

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


def _partial_progress(duo, total):
    """The progress text if it shows ``done / total runs`` with ``0 < done < total``, else ""."""
    text = text_of(duo, "#study-progress-text")
    done, sep, rest = text.partition(" / ")
    if sep and rest == f"{total} runs" and done.isdigit() and 0 < int(done) < total:
        return text
    return ""


def test_eps_sweep_in_the_background_and_cancel(dash_duo, studies_app, gated_studies):
    gates: Path = gated_studies
    dash_duo.start_server(studies_app)
    _open_studies(dash_duo, "/?controller=smc&duration=30&switch-off=15")
    assert "Figs. 20-22" in text_of(dash_duo, "#study-kind")
    assert dash_duo.find_element("#study-cancel").get_attribute("disabled")
    set_number(dash_duo, "#study-low", "0")
    set_number(dash_duo, "#study-high", "0.02")
    set_number(dash_duo, "#study-points", "150")
    dash_duo.find_element("#study-run").click()
    # the job holds at its first report: the page shows it, and the study is still running
    until(lambda: _partial_progress(dash_duo, 150), timeout=60)
    assert dash_duo.find_element("#study-run").get_attribute("disabled")
    assert "150 runs" not in text_of(dash_duo, "#study-summary")
    (gates / "smc-eps").touch()
    until(lambda: "150 runs" in text_of(dash_duo, "#study-summary"), timeout=120)
    # attenuation, peak current, the current design's diamond, the best point's star
    until(lambda: _traces(dash_duo, "study-graph") == 4, timeout=10)
    until(lambda: "study-stale" not in dash_duo.find_element("#study-graph-box")
          .get_attribute("class"), timeout=10)
    assert "eps" in _graph_title(dash_duo, "study-graph")
    until(lambda: not dash_duo.find_element("#study-run").get_attribute("disabled"), timeout=10)
    assert dash_duo.find_element("#study-progress-box").get_attribute("hidden")

    # the road-frequency sweep (400 runs of 30 s): start it, then cancel it (its gate is
    # never opened: the job is still running when the cancel arrives)
    _choose(dash_duo, "Road frequency")
    until(lambda: dash_duo.find_element("#study-low").get_attribute("value") == "2", timeout=10)
    set_number(dash_duo, "#study-points", "100")
    dash_duo.find_element("#study-run").click()
    until(lambda: _partial_progress(dash_duo, 400), timeout=60)
    assert _job_processes(), "the study should be running in a job process"
    dash_duo.find_element("#study-cancel").click()
    until(lambda: "cancelled" in text_of(dash_duo, "#study-note"), timeout=10)
    until(lambda: not dash_duo.find_element("#study-run").get_attribute("disabled"), timeout=20)
    until(lambda: not _job_processes(), timeout=20)  # the job process was killed
    assert "eps" in _graph_title(dash_duo, "study-graph")  # the eps plot stayed, marked stale
    assert "study-stale" in dash_duo.find_element("#study-graph-box").get_attribute("class")
    assert "not this study's" in text_of(dash_duo, "#study-note")
    logs = [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
    assert logs == [], logs
