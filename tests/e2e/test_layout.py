"""Layout that never collides (issue 27): the rendered text of every graph (title, axis
titles, legend, annotations, band labels: the SVG text of Plotly's ``.infolayer``) is read
back as bounding boxes; no two intersect and none lies outside its graph, for every
controller kind, at the projector's 1280x720 and the phone's 390x844.  Every wait is a
bounded poll for a state."""
import pytest
from dash.testing.wait import until

from qcar_web.ui.kinds import UI_KINDS
from qcar_web.ui.plots.loopviews import LOOP_VIEWS
from tests.e2e.test_classroom_views import viewport
from tests.helpers import graph_title, text_of

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
TUNE_GRAPHS = ("response-graph", "current-graph", "loop-graph", "detail-graph")

#: The text boxes of the graphs named, and what is wrong with them: ``[graph, problem]``.
COLLISIONS = """
const tol = 1.0, out = [];
const hit = (a, b) => a.left + tol < b.right && b.left + tol < a.right
                      && a.top + tol < b.bottom && b.top + tol < a.bottom;
for (const gid of arguments[0]) {
  const host = document.getElementById(gid);
  const gd = host && host.querySelector('.js-plotly-plot');
  if (!gd || !gd._fullLayout) { out.push([gid, 'not drawn']); continue; }
  const svg = gd.querySelector('.main-svg').getBoundingClientRect();
  if (svg.width < 10 || svg.height < 10) continue;
  const seen = new Set(), boxes = [];
  for (const t of gd.querySelectorAll('.infolayer text, .annotation text')) {
    if (seen.has(t)) continue;
    seen.add(t);
    const s = (t.textContent || '').trim();
    const r = t.getBoundingClientRect();
    if (!s || r.width < 1 || r.height < 1 || getComputedStyle(t).display === 'none'
        || getComputedStyle(t).visibility === 'hidden') continue;
    boxes.push([s, r]);
  }
  for (let i = 0; i < boxes.length; i++) {
    const [s, r] = boxes[i];
    if (r.left < svg.left - tol || r.right > svg.right + tol || r.top < svg.top - tol
        || r.bottom > svg.bottom + tol) {
      out.push([gid, 'outside its graph: "' + s + '"']);
    }
    for (let j = i + 1; j < boxes.length; j++) {
      if (hit(r, boxes[j][1])) out.push([gid, '"' + s + '" x "' + boxes[j][0] + '"']);
    }
  }
}
return out;
"""


def _drawn(duo, gids) -> bool:
    return duo.driver.execute_script(
        "return arguments[0].every(g => { const d = document.getElementById(g);"
        "const p = d && d.querySelector('.js-plotly-plot');"
        "return p && p._fullLayout && d.querySelector('.main-svg'); });", list(gids))


def _detail_current(duo) -> bool:
    return "detail-stale" not in duo.find_element("#detail-box").get_attribute("class")


def _tune_problems(duo, key) -> list:
    duo.driver.get(duo.server_url + f"/?controller={key}")
    until(lambda: "%" in text_of(duo, READOUT), timeout=60)
    duo.driver.execute_script("document.getElementById('detail-box').scrollIntoView()")
    until(lambda: _drawn(duo, TUNE_GRAPHS) and _detail_current(duo), timeout=60)
    return [(key, *p) for p in duo.driver.execute_script(COLLISIONS, list(TUNE_GRAPHS))]


@pytest.mark.parametrize("size", [(1280, 720), (390, 844)])
def test_no_text_collides_or_is_cut_on_the_tune_tab(dash_duo, dash_app, size):
    dash_duo.start_server(dash_app)
    dash_duo.driver.set_script_timeout(120)      # a loaded machine: a guard, not a measure
    viewport(dash_duo, *size)
    found = []
    for key in UI_KINDS:
        found += _tune_problems(dash_duo, key)
    assert found == [], "\n".join(map(str, found))


@pytest.mark.parametrize("size", [(1280, 720), (390, 844)])
def test_no_text_collides_or_is_cut_on_the_loop_views(dash_duo, dash_app, size):
    """The lead-lag's loop views: pole-zero, root locus, Nyquist (its encirclement count),
    Nichols, the titles the issue found cut."""
    from tests.e2e.test_design_tools import _view

    dash_duo.start_server(dash_app)
    dash_duo.driver.set_script_timeout(120)      # a loaded machine: a guard, not a measure
    viewport(dash_duo, *size)
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
    until(lambda: graph_title(dash_duo, "loop-graph") != "", timeout=60)
    titles = {"pz": "Pole-zero", "rlocus": "Root locus", "nyquist": "Nyquist",
              "nichols": "Nichols"}
    assert set(titles) == set(LOOP_VIEWS) - {"bode"}
    found = []
    for view, start in titles.items():
        _view(dash_duo, view, start)
        found += [(view, *p) for p in dash_duo.driver.execute_script(COLLISIONS, ["loop-graph"])]
    assert found == [], "\n".join(map(str, found))
