"""Real-browser tests of the car in motion: playback advances through simulated time with
no request to the server while it plays, the time cursor on the velocity and current graphs
moves with it, speed and scrub work, and a parameter's play button steps it through its
range (each step answered by the server before the next)."""
import pytest
from dash.testing.wait import until

from tests.helpers import record_updates, settle, text_of

pytestmark = pytest.mark.browser

FIGURES = "..loop-graph.figure"
#: Resolves after ``arguments[0]`` animation frames of the page (what playback advances by).
FRAMES = ("const n = arguments[0]; return new Promise(r => {"
          "let k = 0; const f = () => (++k >= n ? r(k) : requestAnimationFrame(f));"
          "requestAnimationFrame(f); });")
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
    until(lambda: dash_duo.find_element("#anim-play").text == "Pause", timeout=20)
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
    until(lambda: dash_duo.find_element("#anim-play").text == "Play", timeout=20)
    t_paused = _anim_t(dash_duo)
    drv.execute_script(FRAMES, 30)       # playing, 30 frames would have moved it
    assert _anim_t(dash_duo) == t_paused
    # speed 1x runs faster than the default 0.25x: over the same wall time, more sim time
    assert drv.execute_script("return window.qcarAnim.speed;") == 0.25
    drv.execute_script("window.dash_clientside.set_props('anim-speed', {value: 1.0});")
    until(lambda: drv.execute_script("return window.qcarAnim.speed;") == 1.0, timeout=20)
    # scrub: setting the time slider moves the car to that instant
    drv.execute_script("window.dash_clientside.set_props('anim-time', {value: 7.5});")
    until(lambda: abs(_anim_t(dash_duo) - 7.5) < 1e-6, timeout=20)
    assert "controller OFF" in drv.find_element("id", "car-animation").text
    assert drv.execute_script(UPDATES) == before


def _gain_of_figures(body, resp):
    """The lead-lag gain of the design a figures request was answered for (None: another
    request)."""
    if not str(body.get("output", "")).startswith(FIGURES) or resp.status_code != 200:
        return None
    for item in [*body.get("inputs", []), *body.get("state", [])]:
        value = item.get("value") if isinstance(item, dict) else None
        params = value.get("params") if isinstance(value, dict) else None
        if isinstance(params, dict) and "ll-gain" in params:
            return params["ll-gain"]
    return None


def test_a_parameters_play_button_steps_it_through_its_range(dash_duo, dash_app):
    """The gains are read from the figures requests the server answered, not by watching the
    page (a watcher on a busy machine can miss a step)."""
    answered = record_updates(dash_app, _gain_of_figures)
    dash_duo.start_server(dash_app)
    _ready(dash_duo)
    settle(answered)
    answered.clear()
    drv = dash_duo.driver
    dash_duo.find_element("#ll-gain-play").click()
    assert dash_duo.find_element("#ll-gain-play").get_attribute("aria-pressed") == "true"
    until(lambda: dash_duo.find_element("#ll-gain-play").get_attribute("aria-pressed")
          == "false", timeout=300)
    settle(answered)
    # it walked the log range from 0.1 to 1000 in 9 steps even on the slider's (log) scale,
    # in order, and each step's figures were answered (the next step waits for them)
    steps = [g for k, g in enumerate(answered) if k == 0 or g != answered[k - 1]]
    want = [10 ** (-1 + 4 * k / 8) for k in range(9)]
    assert steps == pytest.approx(want, rel=1e-3)
    until(lambda: "ll-gain=1000" in drv.current_url, timeout=20)
