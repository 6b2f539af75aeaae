"""The narrowed ("basics") view in the browser: a link with show= keeps only the controls
it names, the controller's own choice and its bar's way out, through a design change."""
import pytest
from dash.testing.wait import until

from tests.helpers import commit_number, param_selector, text_of

pytestmark = pytest.mark.browser


def _visible(drv, sel) -> bool:
    return drv.execute_script(
        "const el = document.querySelector(arguments[0]);"
        "return !!el && el.offsetParent !== null;", sel)


def test_a_basics_link_narrows_the_page_and_keeps_it_through_a_change(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    drv = dash_duo.driver
    drv.get(dash_duo.server_url + "/?controller=leadlag&show=ll-gain.road-freq")
    until(lambda: "Basics view: 2 controls shown." in text_of(dash_duo, "#narrow-text"),
          timeout=40)
    assert _visible(drv, "[id='ll-gain']") and _visible(drv, "[id='road-freq']")
    assert not _visible(drv, "[id='ll-p1']")                 # another lead-lag control
    assert not _visible(drv, "#panel-requirements")
    radios = drv.execute_script(
        "return Array.from(document.querySelectorAll('#controller input[type=radio]'))"
        ".filter(i => (i.closest('label') || i.parentElement).offsetParent !== null)"
        ".map(i => i.value);")
    assert radios == ["leadlag"]
    commit_number(dash_duo, param_selector("ll-gain"), 6)
    until(lambda: "ll-gain=6" in drv.current_url, timeout=40)
    assert "show=ll-gain.road-freq" in drv.current_url            # kept through the change
    assert not _visible(drv, "[id='ll-p1']")
    href = dash_duo.find_element("#narrow-all").get_attribute("href")
    assert "show=" not in href and "ll-gain=6" in href
    drv.get(href)
    until(lambda: _visible(drv, "[id='ll-p1']"), timeout=40)
    assert not _visible(drv, "#narrow-bar")
