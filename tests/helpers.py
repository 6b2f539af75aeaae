"""Helpers shared by the test modules: figure inspection, parameter ids, the app's callbacks
over HTTP, browser input, where a test's benchmark figures go."""
import json
import os
import threading
import time
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from dash.testing.wait import until

from qcar_web.ui import ids
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.server.dashreq import UPDATE

ROOT = Path(__file__).resolve().parents[1]
#: Set to 1 to have the fuzz and soak tests write their figures to ``bench-results/``.
WRITE_BENCH_ENV = "QCAR_WRITE_BENCH"


def bench_output(name: str, tmp_path: Path) -> Path:
    """Where a test writes its figures file ``name``: ``tmp_path`` (a test never modifies the
    repository), or ``bench-results/`` when ``QCAR_WRITE_BENCH=1``."""
    if os.environ.get(WRITE_BENCH_ENV) == "1":
        out = ROOT / "bench-results"
        out.mkdir(exist_ok=True)
        return out / name
    return tmp_path / name


def as_go(fig) -> go.Figure:
    """A figure dict as a plotly Figure, for attribute-style inspection."""
    return go.Figure(fg.decode(fig))


def assert_finite_figure(fig) -> None:
    """Every x and y array of every trace is finite (typed arrays decoded)."""
    for tr in fg.decode(fig)["data"]:
        for axis in ("x", "y"):
            v = tr.get(axis)
            if isinstance(v, np.ndarray):
                assert np.all(np.isfinite(v.astype(float)))


def param_dom_id(pid: str, log: bool = False) -> str:
    """Page id of parameter ``pid``'s control (``log``: of its log10 slider)."""
    return ids.dom_id(ids.log_slider_id(pid) if log else ids.param_id(pid))


def dash_test_client():
    """A Flask test client of a fresh app (no background manager: every callback runs in
    the request), its page already loaded once, as a browser would."""
    from qcar_web.ui import create_app

    client = create_app(background_callback_manager=None).server.test_client()
    client.get("/")
    return client


def post_update(client, body) -> dict:
    """POST a callback request (``CallbackInfo.body``, as the renderer builds it) and return
    the answer's ``response`` (``{}`` for a 204, nothing to update); any other status fails
    with the start of the server's text."""
    r = client.post(UPDATE, data=json.dumps(body), content_type="application/json")
    assert r.status_code in (200, 204), r.get_data(as_text=True)[:300]
    return r.get_json()["response"] if r.status_code == 200 else {}


def param_selector(pid: str, log: bool = False) -> str:
    """CSS selector of parameter ``pid``'s control (``log``: of its log10 slider).

    A pattern-matching id is JSON in the page (``{"name":"lq-r","type":"param"}``), which a
    ``#id`` selector cannot spell: an attribute selector matches it exactly.
    """
    return "[id='" + param_dom_id(pid, log) + "']"


def driver_text(driver, sel) -> str:
    """Text of the first element matching ``sel`` in ``driver``'s page, or "" if there is none
    yet (or it was redrawn between finding and reading it: the caller's poll reads again)."""
    from selenium.common.exceptions import StaleElementReferenceException

    found = driver.find_elements("css selector", sel)
    try:
        return found[0].text if found else ""
    except StaleElementReferenceException:
        return ""


def text_of(duo, sel) -> str:
    """:func:`driver_text` of a dash_duo's page."""
    return driver_text(duo.driver, sel)


def graph_title(duo, gid) -> str:
    """Title of the plotly graph inside the element with id ``gid`` ("" if none yet), its
    lines (a long title wraps, ``<br>``) joined by spaces."""
    return duo.driver.execute_script(
        "const g = document.getElementById(arguments[0]).querySelector('.js-plotly-plot');"
        "return g && g.layout && g.layout.title ? g.layout.title.text : '';", gid
    ).replace("<br>", " ")


def _react_input(duo, box, value) -> None:
    """Set an input's value the way a user's edit reaches React (the native setter + input)."""
    duo.driver.execute_script(
        "const el = arguments[0];"
        "const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;"
        "set.call(el, arguments[1]);"
        "el.dispatchEvent(new Event('input', {bubbles: true}));", box, str(value))


def set_number(duo, sel, value) -> None:
    """Type ``value`` into a React-controlled input the way a user's edit reaches React."""
    _react_input(duo, duo.find_element(sel), value)
    until(lambda: duo.find_element(sel).get_attribute("value") == str(value), timeout=10)


def commit_number(duo, sel, value) -> None:
    """Type ``value`` into a debounced number box and commit it (Enter, then leave the box)."""
    from selenium.webdriver.common.keys import Keys

    box = duo.find_element(sel)
    box.click()
    _react_input(duo, box, value)
    box.send_keys(Keys.ENTER)
    box.send_keys(Keys.TAB)


class UpdateLog(list):
    """What :func:`record_updates` recorded, and how many update requests are in flight."""

    in_flight = 0


def record_updates(app, keep=None) -> UpdateLog:
    """The update requests ``app``'s server answers, in order, recorded as they end: each
    one's output, or ``keep(body, response)`` where that is not None."""
    from flask import request

    log, lock = UpdateLog(), threading.Lock()

    def _is_update():
        return request.path.endswith("_dash-update-component")

    @app.server.before_request
    def _begin():
        if _is_update():
            with lock:
                log.in_flight += 1

    @app.server.after_request
    def _end(resp):
        if _is_update():
            body = request.get_json(silent=True) or {}
            item = str(body.get("output", "")) if keep is None else keep(body, resp)
            with lock:
                log.in_flight -= 1
                if item is not None:
                    log.append(item)
        return resp
    return log


def settle(log: UpdateLog, quiet_s: float = 1.5, timeout_s: float = 30.0) -> None:
    """Wait (bounded) until no update request is in flight and none has joined ``log`` for
    ``quiet_s`` (a slow answer under load does not end the wait early)."""
    seen, since = -1, time.monotonic()
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if len(log) != seen or log.in_flight > 0:
            seen, since = len(log), time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.1)
