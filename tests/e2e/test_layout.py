"""Layout that never collides (issue 27): the rendered text of every graph (title, axis
titles, legend, annotations, band labels: the SVG text of Plotly's ``.infolayer``) is read
back as bounding boxes; no two intersect and none lies outside its graph, for every
controller kind, at the projector's 1280x720, a wide 1920x1080 and the phone's 390x844, in
normal and presentation mode; the
loop view is on the first screen at 1920x1080 and one click away at 1280x720.  Every wait is
a bounded poll for a state."""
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


def _tune_problems(duo, key, view: str = "") -> list:
    duo.driver.get(duo.server_url + f"/?controller={key}" + (f"&view={view}" if view else ""))
    until(lambda: "%" in text_of(duo, READOUT), timeout=60)
    duo.driver.execute_script("document.getElementById('detail-box').scrollIntoView()")
    until(lambda: _drawn(duo, TUNE_GRAPHS) and _detail_current(duo), timeout=60)
    return [(key, *p) for p in duo.driver.execute_script(COLLISIONS, list(TUNE_GRAPHS))]


@pytest.mark.parametrize("size, view", [((1280, 720), ""), ((1920, 1080), ""), ((390, 844), ""),
                                        ((1280, 720), "present"), ((1920, 1080), "present"),
                                        ((390, 844), "present")])
def test_no_text_collides_or_is_cut_on_the_tune_tab(dash_duo, dash_app, size, view):
    dash_duo.start_server(dash_app)
    dash_duo.driver.set_script_timeout(120)      # a loaded machine: a guard, not a measure
    viewport(dash_duo, *size)
    found = []
    for key in UI_KINDS:
        found += _tune_problems(dash_duo, key, view)
    assert found == [], "\n".join(map(str, found))


@pytest.mark.parametrize("size, view", [((1280, 720), ""), ((1920, 1080), ""), ((390, 844), ""),
                                        ((1280, 720), "present")])
def test_no_text_collides_or_is_cut_on_the_loop_views(dash_duo, dash_app, size, view):
    """The lead-lag's loop views: pole-zero, root locus, Nyquist (its encirclement count),
    Nichols, the titles the issue found cut."""
    from tests.e2e.test_design_tools import _view

    dash_duo.start_server(dash_app)
    dash_duo.driver.set_script_timeout(120)      # a loaded machine: a guard, not a measure
    viewport(dash_duo, *size)
    if view:
        dash_duo.driver.get(dash_duo.server_url + f"/?view={view}")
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


#: Each named element's box in the viewport, and the page's scroll: ``{id: [top, bottom,
#: left, right], "scroll": y, "height": innerHeight}``.
BOXES = """
const out = {scroll: window.scrollY, height: window.innerHeight};
for (const id of arguments[0]) {
  const e = document.getElementById(id);
  const r = e && e.getBoundingClientRect();
  out[id] = r && r.height > 0 ? [r.top, r.bottom, r.left, r.right] : null;
}
return out;
"""
FIRST_SCREEN = ("attenuation", "response-graph", "current-graph", "loop-graph")


def _on_screen(box, height) -> bool:
    return box is not None and box[0] >= 0 and box[1] <= height + 1


def _apart(a, b) -> bool:
    return a[1] <= b[0] or b[1] <= a[0] or a[3] <= b[2] or b[3] <= a[2]


def test_the_loop_view_joins_the_first_screen_at_1920(dash_duo, dash_app):
    """At 1920x1080 the readout, the velocity, the current and the loop view (Bode) are all
    on the first screen, unscrolled, none over another; the toggle is not shown."""
    dash_duo.start_server(dash_app)
    viewport(dash_duo, 1920, 1080)
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
    until(lambda: _drawn(dash_duo, FIRST_SCREEN[1:]), timeout=60)
    b = dash_duo.driver.execute_script(BOXES, list(FIRST_SCREEN))
    assert b["scroll"] == 0
    for gid in FIRST_SCREEN:
        assert _on_screen(b[gid], b["height"]), (gid, b)
    for i, g in enumerate(FIRST_SCREEN):
        for h in FIRST_SCREEN[i + 1:]:
            assert _apart(b[g], b[h]), (g, h, b)
    assert not dash_duo.find_element("#loop-here").is_displayed()


def test_the_loop_view_is_one_click_away_at_1280(dash_duo, dash_app):
    """At 1280x720 the loop view is below the first screen; one press of the toggle puts it
    under the readout, on screen with no scroll by the user, and a second brings the run's
    graphs back."""
    dash_duo.start_server(dash_app)
    viewport(dash_duo, 1280, 720)
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
    until(lambda: _drawn(dash_duo, FIRST_SCREEN[1:]), timeout=60)
    boxes = lambda: dash_duo.driver.execute_script(BOXES, list(FIRST_SCREEN))  # noqa: E731
    b = boxes()
    assert _on_screen(b["response-graph"], b["height"])
    assert not _on_screen(b["loop-graph"], b["height"])
    toggle = dash_duo.find_element("#loop-here")
    assert toggle.get_attribute("aria-pressed") == "false"
    toggle.click()
    until(lambda: toggle.get_attribute("aria-pressed") == "true", timeout=10)
    until(lambda: _on_screen(boxes()["loop-graph"], boxes()["height"]), timeout=10)
    b = boxes()
    assert _apart(b["loop-graph"], b["attenuation"]), b
    # redrawn at its new size (Plotly follows its box), with no text over another
    until(lambda: _drawn(dash_duo, ["loop-graph"])
          and dash_duo.driver.execute_script(COLLISIONS, ["loop-graph"]) == [], timeout=10)
    toggle.click()
    until(lambda: toggle.get_attribute("aria-pressed") == "false", timeout=10)
    until(lambda: _on_screen(boxes()["response-graph"], boxes()["height"]), timeout=10)
    assert not _on_screen(boxes()["loop-graph"], boxes()["height"])
