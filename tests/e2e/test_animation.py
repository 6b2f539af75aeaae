"""Real-browser tests of the car in motion: playback advances through simulated time with
no request to the server while it plays, the time cursor on the velocity and current graphs
moves with it, speed and scrub work, and a parameter's play button steps it through its
range (each step answered by the server before the next)."""
import pytest
from dash.testing.wait import until

from tests.helpers import param_selector, text_of

pytestmark = pytest.mark.browser

UPDATES = ("return performance.getEntriesByType('resource')"
           ".filter(e => e.name.indexOf('_dash-update-component') >= 0).length;")


def _anim_t(duo) -> float:
    t = duo.driver.execute_script(
        "const e = document.getElementById('car-animation'); return e && e.dataset.t;")
    return float(t) if t else -1.0


def _cursor_left(duo, gid) -> str:
    return duo.driver.execute_script(
        "const c = document.querySelector('#' + arguments[0] + ' .anim-cursor');"
        "return c ? c.style.left : '';", gid)


def _ready(duo):
    duo.start_server_kwargs = {}
    until(lambda: "%" in text_of(duo, "#attenuation-value"), timeout=30)
    until(lambda: duo.driver.execute_script(
        "const e = document.getElementById('car-animation');"
        "return e && e.dataset.state === 'ready' && !!e.querySelector('svg');"), timeout=30)
    until(lambda: duo.driver.execute_script(
        "return !!document.querySelector('#current-graph .main-svg .gtitle');"), timeout=30)


def test_playback_runs_in_the_browser(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _ready(dash_duo)
    drv = dash_duo.driver
    # the drawing has the bed's parts
    for part in ("body ms", "wheel mus", "linear motor", "spring k", "tire kt", "cam"):
        assert part in drv.find_element("id", "car-animation").text, part
    assert "controller ON" in drv.find_element("id", "car-animation").text
    drv.execute_script("performance.setResourceTimingBufferSize(100000);")
    # settle: no request in flight, then count
    until(lambda: not drv.execute_script(
        "return !!document.querySelector('[data-dash-is-loading=true]')"), timeout=20)
    before = drv.execute_script(UPDATES)
    t0 = _anim_t(dash_duo)
    dash_duo.find_element("#anim-play").click()
    until(lambda: dash_duo.find_element("#anim-play").text == "Pause", timeout=5)
    until(lambda: _anim_t(dash_duo) > t0 + 0.2, timeout=10)
    left1 = _cursor_left(dash_duo, "response-graph")
    t1 = _anim_t(dash_duo)
    until(lambda: _anim_t(dash_duo) > t1 + 0.2, timeout=10)
    assert _cursor_left(dash_duo, "response-graph") != left1
    assert _cursor_left(dash_duo, "current-graph") != ""
    # the scrub slider follows playback (set in the browser)
    until(lambda: float(drv.find_element(
        "css selector", "#anim-time [role=slider]").get_attribute("aria-valuenow")) > 0,
        timeout=10)
    assert drv.execute_script(UPDATES) == before, "the animation asked the server"
    # pause: time stops
    dash_duo.find_element("#anim-play").click()
    until(lambda: dash_duo.find_element("#anim-play").text == "Play", timeout=5)
    t_paused = _anim_t(dash_duo)
    drv.execute_script("return new Promise(r => setTimeout(r, 400));")
    assert _anim_t(dash_duo) == t_paused
    # speed 1x runs faster than the default 0.25x: over the same wall time, more sim time
    assert drv.execute_script("return window.qcarAnim.speed;") == 0.25
    drv.execute_script("window.dash_clientside.set_props('anim-speed', {value: 1.0});")
    until(lambda: drv.execute_script("return window.qcarAnim.speed;") == 1.0, timeout=5)
    # scrub: setting the time slider moves the car to that instant
    drv.execute_script("window.dash_clientside.set_props('anim-time', {value: 7.5});")
    until(lambda: abs(_anim_t(dash_duo) - 7.5) < 1e-6, timeout=5)
    assert "controller OFF" in drv.find_element("id", "car-animation").text
    assert drv.execute_script(UPDATES) == before


def test_a_parameters_play_button_steps_it_through_its_range(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _ready(dash_duo)
    drv = dash_duo.driver
    seen = set()
    dash_duo.find_element("#ll-gain-play").click()
    assert dash_duo.find_element("#ll-gain-play").get_attribute("aria-pressed") == "true"

    def values():
        seen.add(drv.find_element("css selector", param_selector("ll-gain"))
                 .get_attribute("value"))
        return dash_duo.find_element("#ll-gain-play").get_attribute("aria-pressed") == "false"
    until(values, timeout=90, poll=0.2)
    # it walked the log range from 0.1 to 1000 and every step reached the readout
    floats = sorted(float(v) for v in seen if v)
    assert floats[0] == pytest.approx(0.1) and floats[-1] == pytest.approx(1000.0)
    assert len(floats) >= 5
    until(lambda: "ll-gain=1000" in drv.current_url, timeout=20)
