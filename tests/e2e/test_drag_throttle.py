"""A dragged slider redraws the plots before it is released, one request at a time
(qcar_web/ui/panels/throttle.py): the drag is real pointer input (Chrome DevTools' Input domain)."""
import itertools
import threading
import time

import pytest
from dash.testing.wait import until

from tests.helpers import param_selector, record_updates, settle

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"
MOVES = 25


def _text(duo, sel) -> str:
    """The text of ``sel`` read in one script call (the readout is redrawn under a drag)."""
    return duo.driver.execute_script(
        "const e = document.querySelector(arguments[0]); return e ? e.textContent : '';", sel)


def _mouse(duo, kind, x, y):
    duo.driver.execute_cdp_cmd("Input.dispatchMouseEvent", {
        "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1,
        "buttons": 0 if kind == "mouseReleased" else 1})


def _record_updates(app):
    """``[(start, end, output)]`` of every update request the server answers."""
    from flask import g, request

    log, lock = [], threading.Lock()

    @app.server.before_request
    def _start():
        g.qcar_t0 = time.perf_counter()

    @app.server.after_request
    def _end(resp):
        if request.path.endswith("_dash-update-component"):
            body = request.get_json(silent=True) or {}
            with lock:
                log.append((g.qcar_t0, time.perf_counter(), str(body.get("output", ""))))
        return resp
    return log


@pytest.mark.parametrize("pid", ["ll-gain", "road-freq"])
def test_a_drag_redraws_before_release_one_figures_request_at_a_time(dash_duo, dash_app, pid):
    """``ll-gain`` is a log-scale slider, ``road-freq`` a linear one."""
    log, quiet = _record_updates(dash_app), record_updates(dash_app)
    dash_duo.driver.set_window_size(1400, 1000)
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    settle(quiet)                            # the page's first answers have all arrived
    before = _text(dash_duo, READOUT)
    log.clear()
    sel = param_selector(pid, log=(pid == "ll-gain"))
    x, y = dash_duo.driver.execute_script(
        "const t = document.querySelector(arguments[0] + ' [role=slider]');"
        "t.scrollIntoView({block: 'center'}); const b = t.getBoundingClientRect();"
        "return [b.x + b.width / 2, b.y + b.height / 2];", sel)
    _mouse(dash_duo, "mousePressed", x, y)
    for _ in range(MOVES):                   # small moves, quicker than the answers
        x -= 4
        _mouse(dash_duo, "mouseMoved", x, y)
    # still held: the readout follows the drag
    until(lambda: _text(dash_duo, READOUT) not in ("", before), timeout=20)
    held = _text(dash_duo, READOUT)
    _mouse(dash_duo, "mouseReleased", x, y)
    figures = [(a, b) for a, b, out in log if out.startswith("..loop-graph.figure")]
    syncs = [(a, b) for a, b, out in log if out.startswith("..controller.value")]
    notes = [(a, b) for a, b, out in log if '"param-note"' in out]
    assert figures and held != before
    # never two figures requests of this page on the server at once (stale ones dropped)
    figures.sort()
    assert all(b0 <= a1 for (_, b0), (a1, _) in itertools.pairwise(figures))
    # each position sent waited for the figures' answer to the one before (Dash alone sends
    # a request per pointer move: 25 of them against 6 figures answers when measured), and
    # the positions are written to the store in the browser (assets/state_sync.js): no
    # state request at all
    assert syncs == [] and len(figures) < MOVES
    # the notes (a dozen runs each) follow only answers that found no drag waiting
    assert len(notes) <= len(figures)
