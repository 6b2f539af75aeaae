"""The fuzzy designer in a real browser: a dragged breakpoint and an edited rule change F(e)
and the attenuation, the time cursor moves the rule viewer, a .fis goes out and back in."""
from pathlib import Path

import pytest
from dash.testing.wait import until

from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
# F(e) as drawn on the map: the trace named "F(e)" (typed arrays decoded by Plotly)
MAP_F = ("const g = document.querySelector('#fuzzy-map-graph .js-plotly-plot');"
         "if (!g || !g._fullData) return null;"
         "const t = g._fullData.find(d => d.name === 'F(e)');"
         "return t ? Array.from(t.y).map(v => Math.round(v * 1000)) : null;")


def _open_fuzzy(duo):
    duo.driver.get(duo.server_url + "/?controller=fuzzy")
    until(lambda: duo.find_element("#fuzzy-designer").is_displayed(), timeout=30)
    until(lambda: "%" in _text(duo, READOUT), timeout=30)
    until(lambda: duo.driver.execute_script(MAP_F) is not None, timeout=30)
    until(lambda: "→" in _text(duo, "#fuzzy-fired"), timeout=30)


def _changed(duo, old_map, old_readout):
    until(lambda: "fz-sets=" in duo.driver.current_url, timeout=30)
    until(lambda: duo.driver.execute_script(MAP_F) not in (None, old_map), timeout=30)
    until(lambda: _text(duo, READOUT) not in ("", old_readout), timeout=30)


def test_drag_a_breakpoint_and_edit_a_rule(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _open_fuzzy(dash_duo)
    old_map, old = dash_duo.driver.execute_script(MAP_F), _text(dash_duo, READOUT)
    # drag PSF's right foot (output:PSF:2) from 19.17 N to the 30 N edge, as Plotly's shape
    # drag reports it (relayoutData with the shape's new anchor)
    dash_duo.driver.execute_script(
        "const g = document.querySelector('#fuzzy-sets-graph .js-plotly-plot');"
        "const i = g.layout.shapes.findIndex(s => s.name === 'output:PSF:2');"
        "Plotly.relayout(g, {['shapes[' + i + '].xanchor']: 30.0, "
        "['shapes[' + i + '].yanchor']: 0.0});")
    _changed(dash_duo, old_map, old)
    until(lambda: "Moved output:PSF:2" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    assert "PSF_0_0.1_1~" in dash_duo.driver.current_url
    # the rules table: rule 5 (PSE -> PSF) now -> PMF, through the grid's own editing API
    old_map, old = dash_duo.driver.execute_script(MAP_F), _text(dash_duo, READOUT)
    dash_duo.driver.execute_script(
        "dash_ag_grid.getApi('fuzzy-rules-grid').getDisplayedRowAtIndex(4)"
        ".setDataValue('output', 'PMF');")
    until(lambda: dash_duo.driver.execute_script(MAP_F) not in (None, old_map), timeout=30)
    until(lambda: _text(dash_duo, READOUT) not in ("", old), timeout=30)
    assert "PSE_PMF" in dash_duo.driver.current_url
    # a rule naming a set that does not exist is refused, naming it; the design stays
    url = dash_duo.driver.current_url
    dash_duo.driver.execute_script(
        "dash_ag_grid.getApi('fuzzy-rules-grid').getDisplayedRowAtIndex(0)"
        ".setDataValue('output', 'XXF');")
    until(lambda: "no output set named 'XXF'" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    assert dash_duo.driver.current_url == url


def test_time_cursor_moves_the_rule_viewer(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _open_fuzzy(dash_duo)
    before = _text(dash_duo, "#fuzzy-fired")
    assert before.startswith("t = 2.000 s")
    # the cursor is a slider (its number box went with issue 27): set it as a drag does
    dash_duo.driver.execute_script(
        "window.dash_clientside.set_props('time-cursor', {value: 2.1});")
    until(lambda: _text(dash_duo, "#fuzzy-fired").startswith("t = 2.100 s"), timeout=20)
    after = _text(dash_duo, "#fuzzy-fired")
    fired = [line.split(":")[0] for line in after.splitlines()[1:]]
    assert fired and fired != [line.split(":")[0] for line in before.splitlines()[1:]]
    # a click on the velocity graph moves the cursor there (Plotly's click event, as a click)
    dash_duo.driver.execute_script(
        "const g = document.querySelector('#response-graph .js-plotly-plot');"
        "g.emit('plotly_click', {points: [{x: 3.0, y: 0.0, curveNumber: 0, pointNumber: 0}]});")
    until(lambda: _text(dash_duo, "#fuzzy-fired").startswith("t = 3.000 s"), timeout=20)
    # the cursor is drawn on the velocity graph, where the graph's own axis puts t = 3 s
    until(lambda: dash_duo.driver.execute_script(
        "const box = document.getElementById('response-graph');"
        "const c = box.querySelector('.rule-cursor');"
        "const ax = box.querySelector('.js-plotly-plot')._fullLayout.xaxis;"
        "return !!c && c.style.display !== 'none' &&"
        " Math.abs(parseFloat(c.style.left) - (ax._offset + ax.l2p(3.0))) < 1.5;"), timeout=20)
    # another controller: the designer is hidden and so is its cursor
    dash_duo.find_element("#controller input[value=leadlag]").click()
    until(lambda: dash_duo.driver.execute_script(
        "const c = document.querySelector('#response-graph .rule-cursor');"
        "return !c || c.style.display === 'none';"), timeout=20)


def test_fis_export_reimports_to_the_same_design(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    try:
        dash_duo.driver.execute_cdp_cmd("Page.setDownloadBehavior", {
            "behavior": "allow", "downloadPath": dash_duo.download_path})
    except Exception:  # older drivers: the prefs already allow downloads
        pass
    _open_fuzzy(dash_duo)
    dash_duo.driver.execute_script(
        "const g = document.querySelector('#fuzzy-sets-graph .js-plotly-plot');"
        "const i = g.layout.shapes.findIndex(s => s.name === 'output:NSF:0');"
        "Plotly.relayout(g, {['shapes[' + i + '].xanchor']: -12.0});")
    until(lambda: "fz-sets=" in dash_duo.driver.current_url, timeout=30)
    edited = dash_duo.driver.current_url
    dash_duo.find_element("#fuzzy-export-fis").click()
    until(lambda: any(Path(dash_duo.download_path).glob("qcar-fuzzy-*.fis")), timeout=20)
    fis = next(Path(dash_duo.download_path).glob("qcar-fuzzy-*.fis"))
    text = fis.read_text()
    assert "MF3='NSF':'trimf',[-12 -3 0]" in text and "AggMethod='sum'" in text
    dash_duo.find_element("#reset").click()
    until(lambda: "fz-sets" not in dash_duo.driver.current_url, timeout=20)
    dash_duo.find_element("#fuzzy-upload-fis input[type=file]").send_keys(str(fis))
    until(lambda: "Loaded the .fis" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    until(lambda: dash_duo.driver.current_url == edited, timeout=20)


SETS_ROW = "#fuzzy-sets-grid .ag-center-cols-container .ag-row[row-index='{}'] [col-id='variable']"
RULE_COUNT = "return dash_ag_grid.getApi('fuzzy-rules-grid').getDisplayedRowCount();"


def test_add_and_remove_a_set_on_screen(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _open_fuzzy(dash_duo)
    old_map, old = dash_duo.driver.execute_script(MAP_F), _text(dash_duo, READOUT)
    # click NSE's row (the third), then add a set beside it: a new input set and its rule
    dash_duo.find_element(SETS_ROW.format(2)).click()
    dash_duo.find_element("#fuzzy-add-set").click()
    until(lambda: "Added input set E1" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    _changed(dash_duo, old_map, old)
    assert "E1_" in dash_duo.driver.current_url
    until(lambda: dash_duo.driver.execute_script(RULE_COUNT) == 8, timeout=20)
    # ESE (now the fifth row) alone covers e = 0: removing it is refused, the design kept
    url = dash_duo.driver.current_url
    until(lambda: "E1" in _text(dash_duo, SETS_ROW.format(3).replace("variable", "name")),
          timeout=20)
    dash_duo.find_element(SETS_ROW.format(4)).click()
    dash_duo.find_element("#fuzzy-remove-set").click()
    until(lambda: "without input set ESE" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    assert dash_duo.driver.current_url == url
    # removing E1 takes its rule with it: the thesis's system again
    dash_duo.find_element(SETS_ROW.format(3)).click()
    dash_duo.find_element("#fuzzy-remove-set").click()
    until(lambda: "Removed input set E1" in _text(dash_duo, "#fuzzy-message"), timeout=20)
    until(lambda: dash_duo.driver.execute_script(MAP_F) == old_map, timeout=30)
    until(lambda: dash_duo.driver.execute_script(RULE_COUNT) == 7, timeout=20)


def test_the_sets_table_shows_every_column_at_1280(dash_duo, dash_app):
    """Issue 27: at 1280 px the sets table hid its columns c and d behind a scroll."""
    from tests.e2e.test_classroom_views import viewport

    dash_duo.start_server(dash_app)
    viewport(dash_duo, 1280, 720)
    _open_fuzzy(dash_duo)
    cols = ("variable", "name", "shape", "a", "b", "c", "d")
    rects = "#fuzzy-sets-grid"

    def shown():
        return dash_duo.driver.execute_script(
            "const g = document.querySelector(arguments[0]);"
            "const v = g && g.querySelector('.ag-header-viewport, .ag-header');"
            "if (!v) return null; const box = v.getBoundingClientRect();"
            "return arguments[1].map(c => { const h = g.querySelector("
            "  '.ag-header-cell[col-id=\"' + c + '\"]'); if (!h) return false;"
            "  const r = h.getBoundingClientRect();"
            "  return r.width > 20 && r.left >= box.left - 1 && r.right <= box.right + 1; });",
            rects, list(cols))
    until(lambda: shown() == [True] * len(cols), timeout=20,
          msg="a column of the sets table is not on screen")
