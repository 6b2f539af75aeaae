"""Browser test of the Data tab: upload a record through the file input and see it drawn over
the simulated run, with the error per channel; a file that is not a record gets its sentence."""
import pytest
from dash.testing.wait import until

from qcar_web.record import Record, parse_csv, to_csv
from qcar_web.ui.viewmodels import views
from tests.helpers import text_of

pytestmark = pytest.mark.browser


def _trace_names(duo):
    return duo.driver.execute_script(
        "const g = document.getElementById('data-graph');"
        "const p = g && g.querySelector('.js-plotly-plot');"
        "return p && p.data ? p.data.map(t => t.name) : [];")


def _open_data_tab(duo):
    tabs = duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")
    next(t for t in tabs if t.text.strip() == "Data").click()
    until(lambda: duo.find_element("#data-upload").is_displayed(), timeout=10)


def test_upload_a_record_and_see_it_overlaid(dash_duo, isolated_env, tmp_path):
    from qcar_web.ui import create_app

    # the default design's run as the bed would log it: three channels, 10 s
    full = parse_csv(views.traces_csv("leadlag", {}))
    rec = Record(t=full.t, channels={k: full[k] for k in ("sprung_velocity", "deflection", "ia")})
    path = tmp_path / "bed-run.csv"
    path.write_text(to_csv(rec))
    bad = tmp_path / "notes.csv"
    bad.write_text("time_of_day,comment\n1,hello\n")

    dash_duo.start_server(create_app())
    until(lambda: "%" in text_of(dash_duo, "#attenuation-value"), timeout=30)
    _open_data_tab(dash_duo)
    upload = dash_duo.find_element("#data-upload input[type=file]")
    upload.send_keys(str(bad))
    until(lambda: "no time column" in text_of(dash_duo, "#data-caption"), timeout=30)
    upload.send_keys(str(path))
    until(lambda: "measured" in _trace_names(dash_duo), timeout=30)
    assert _trace_names(dash_duo).count("simulated") == 3
    until(lambda: "bed-run.csv: 10000 samples" in text_of(dash_duo, "#data-caption"),
          timeout=10)
    table = text_of(dash_duo, "#data-table")
    assert "sprung_velocity" in table and "ia" in table and "RMS error" in table
    assert not dash_duo.get_logs()


def test_the_apps_own_export_loads_and_a_bigger_file_gets_its_sentence(dash_duo, isolated_env,
                                                                       tmp_path):
    """Issue 27: the default 10 s traces CSV (1.65 MB) was over the 1.4 MB cap, and the
    browser dropped it without a word."""
    from qcar_web.ui import create_app
    from qcar_web.ui.viewmodels import dataview

    own = tmp_path / "qcar-traces.csv"
    own.write_text(views.traces_csv("leadlag", {}))
    assert own.stat().st_size > 1_400_000
    big = tmp_path / "huge.csv"
    line = "0.001,0.1\n"
    big.write_text("t,sprung_velocity\n" + line * (dataview.MAX_UPLOAD_BYTES // len(line) + 10))

    dash_duo.start_server(create_app())
    until(lambda: "%" in text_of(dash_duo, "#attenuation-value"), timeout=30)
    _open_data_tab(dash_duo)
    upload = dash_duo.find_element("#data-upload input[type=file]")
    upload.send_keys(str(own))
    until(lambda: "qcar-traces.csv: 10000 samples" in text_of(dash_duo, "#data-caption"),
          timeout=60)
    assert "measured" in _trace_names(dash_duo)
    # one y-axis per channel, each named by a line of its own
    n = len(parse_csv(own.read_text()).names)
    axes = dash_duo.driver.execute_script(
        "const p = document.querySelector('#data-graph .js-plotly-plot');"
        "return Object.keys(p._fullLayout).filter(k => /^yaxis\\d*$/.test(k)).length;")
    assert axes == n
    upload.send_keys(str(big))
    until(lambda: "over the dashboard's 6 MB limit" in text_of(dash_duo, "#data-caption"),
          timeout=30)
    assert "qcar_web.Record.from_csv" in text_of(dash_duo, "#data-caption")
    assert not [e for e in dash_duo.get_logs() if e.get("level") == "SEVERE"]
