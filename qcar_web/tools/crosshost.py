"""Two app instances behave as one: a study started on A is polled and cancelled on B, a
permalink made on A opens with the same design on B (issue 25, item 7), and two pages
running the same study at once, one on each instance, both get its result.

HTTP clients replaying what the page sends (:mod:`qcar_web.ui.server.dashreq`), over two
*hosts*: anything with ``get(path) -> (status, text)`` and ``post(path, body) -> (status,
json or None)``; :class:`HttpHost` speaks to a server's port, :class:`FlaskHost` to a Flask
test client.  The background study follows the renderer's protocol: the page's signed
``end_id`` (from the ``_dash-config`` script of the page) on every callback request; Run
answers ``{"cacheKey", "job"}`` (both signed); the page then posts the same callback with
``cacheKey`` and ``job`` in the query and its values nulled, every ``interval`` ms, until the
answer holds ``response`` (or nothing, 204: the job is gone); Cancel posts Dash's cancel
callback with ``cancelJob``.  The instances share ``QCAR_SECRET_KEY``, the Redis of the
celery queue and the worker: that is what makes B accept and answer A's handles.

:func:`run` does both checks and returns their outcome and times (the class drill,
:mod:`.classdrill`, writes it into ``bench-results/classdrill.json``); it asserts nothing.
"""
from __future__ import annotations

import json
import re
import time
from urllib.parse import quote

from ..ui import ids
from ..ui.server import dashreq

#: Points of the study that runs to its end, and the study that is cancelled: the robustness
#: study at its maximum (20000 samples, many seconds of a worker), so it is still running
#: when the cancel comes on any machine (a sweep of 200 points can end first).
POLLED_POINTS = 24
CANCELLED_KIND, CANCELLED_POINTS = "robustness", 20000
#: Points of the same study two pages run at once.
TWIN_POINTS = 12
#: The page's poll interval (the Studies callback's ``interval``), s.
POLL_EVERY_S = 0.5
#: The epsilon of the design the permalink carries (not the default, so the link names it).
PERMALINK_EPSILON = 0.0065
_CONFIG = re.compile(r'<script id="_dash-config" type="application/json">(.*?)</script>', re.S)


class HttpHost:
    """An app instance at ``base`` (``http://127.0.0.1:PORT``), through ``requests``."""

    def __init__(self, base: str, timeout_s: float = 30.0):
        import requests

        self.base, self.timeout_s = base, timeout_s
        self.s = requests.Session()

    def get(self, path: str):
        r = self.s.get(self.base + path, timeout=self.timeout_s)
        return r.status_code, r.text

    def post(self, path: str, body: dict):
        r = self.s.post(self.base + path, data=json.dumps(body), timeout=self.timeout_s,
                        headers={"Content-Type": "application/json"})
        return r.status_code, (r.json() if r.status_code == 200 else None)


class FlaskHost:
    """An app instance as a Flask test ``client``."""

    def __init__(self, client):
        self.c = client

    def get(self, path: str):
        r = self.c.get(path)
        return r.status_code, r.get_data(as_text=True)

    def post(self, path: str, body: dict):
        r = self.c.post(path, data=json.dumps(body), content_type="application/json")
        return r.status_code, (r.get_json() if r.status_code == 200 else None)


def end_id(page_html: str) -> str:
    """The signed ``end_id`` of a page load (its ``_dash-config`` script)."""
    m = _CONFIG.search(page_html)
    if not m:
        raise ValueError("the page has no _dash-config script")
    return json.loads(m.group(1))["end_id"]


def _query(**args) -> str:
    return "?" + "&".join(f"{k}={quote(str(v), safe='~')}" for k, v in args.items())


def _find(cbs, cid: str, prop: str, output: str | None = None, background=None):
    for cb in cbs:
        if cb.listens_to(cid, prop) and (output is None or output in cb.output) and \
                (background is None or cb.background == background):
            return cb
    raise LookupError(f"no callback listens to {cid}.{prop}")


class StudyPage:
    """One page load's Studies tab: its callbacks, its ``end_id``, its design store."""

    def __init__(self, cbs, page_end_id: str, design: dict):
        self.cbs, self.end_id, self.design = cbs, page_end_id, design
        self.run_cb = _find(cbs, ids.STUDY_RUN, "n_clicks", background=True)
        self.cancel_cb = _find(cbs, ids.STUDY_CANCEL, "n_clicks", output=f"{ids.STUDY_CANCEL}.id")

    def start(self, host, points: int, clicks: int = 1, kind: str | None = None
              ) -> tuple[str, str, dict]:
        """Run pressed: ``(cacheKey, job, body)``, the signed handles the instance answered
        and the request that started it (its polls are the same, values nulled).  ``kind``:
        the study chosen (default: the page's first)."""
        values = {f"{ids.STUDY_RUN}.n_clicks": clicks, f"{ids.STUDY_POINTS}.value": points,
                  f"{ids.DESIGN_STORE}.data": self.design}
        if kind is not None:
            values[f"{ids.STUDY_KIND}.value"] = kind
        body = self.run_cb.body(values, changed=f"{ids.STUDY_RUN}.n_clicks")
        status, out = host.post(dashreq.UPDATE + _query(endId=self.end_id), body)
        if status != 200 or not (out or {}).get("job"):
            raise RuntimeError(f"the study did not start: HTTP {status} {str(out)[:300]}")
        return out["cacheKey"], out["job"], body

    def poll(self, host, handles) -> tuple[int, dict | None]:
        """One poll of a running study, as the renderer sends it (values nulled)."""
        key, job, started = handles
        body = json.loads(json.dumps(started))
        for group in body["inputs"] + body.get("state", []):
            for e in (group if isinstance(group, list) else [group]):
                e["value"] = None
        return host.post(dashreq.UPDATE + _query(endId=self.end_id, cacheKey=key, job=job), body)

    def cancel(self, host, handles, clicks: int = 1) -> int:
        """Cancel pressed: Dash's cancel callback with the job's handle; the HTTP status."""
        body = self.cancel_cb.body({f"{ids.STUDY_CANCEL}.n_clicks": clicks},
                                   changed=f"{ids.STUDY_CANCEL}.n_clicks")
        status, _ = host.post(dashreq.UPDATE + _query(endId=self.end_id,
                                                      cancelJob=handles[1]), body)
        return status


def _summary(out: dict) -> str:
    return json.dumps((out.get("response") or {}).get(ids.STUDY_SUMMARY, {}))


def make_permalink(host, cbs) -> tuple[str, dict]:
    """On ``host``: the controller set to SMC and its epsilon to :data:`PERMALINK_EPSILON` (the
    value handed to the server's state callback); ``(permalink, design store)``."""
    sync = _find(cbs, ids.SYNC_HANDOFF, "data", output=f"{ids.PERMALINK}.href")
    eps = ids.dom_id(ids.param_id("smc-epsilon"))
    body = sync.body({f"{ids.SYNC_HANDOFF}.data": {"trigger": {"type": ids.PARAM,
                                                               "name": "smc-epsilon"}, "at": 1},
                      f"{ids.CONTROLLER}.value": "smc", f"{eps}.value": PERMALINK_EPSILON},
                     changed=f"{ids.SYNC_HANDOFF}.data")
    status, out = host.post(dashreq.UPDATE, body)
    resp = (out or {}).get("response", {})
    if status != 200 or ids.PERMALINK not in resp:
        raise RuntimeError(f"no permalink: HTTP {status}")
    return resp[ids.PERMALINK]["href"], resp[ids.DESIGN_STORE]["data"]


def open_permalink(host, cbs, href: str) -> tuple[int, dict | None]:
    """On ``host``: the page at ``href``, then the state callback the link's search fires;
    ``(page status, design store or None)``."""
    status, _ = host.get(href)
    search = href[href.index("?"):] if "?" in href else ""
    sync = _find(cbs, ids.PAGE_SEARCH, "data", output=f"{ids.PERMALINK}.href")
    code, out = host.post(dashreq.UPDATE, sync.body(
        {f"{ids.PAGE_SEARCH}.data": search, f"{ids.URL}.search": search},
        changed=f"{ids.PAGE_SEARCH}.data"))
    store = ((out or {}).get("response", {}).get(ids.DESIGN_STORE) or {}).get("data")
    return (status if code == 200 else code), store


def _poll_until(page, host, handles, done, timeout_s: float):
    """Poll every :data:`POLL_EVERY_S` until ``done(status, out)``; ``(polls, progressed,
    last status, last answer)``."""
    deadline = time.monotonic() + timeout_s
    polls = progressed = 0
    while True:
        status, out = page.poll(host, handles)
        polls += 1
        progressed += bool(status == 200 and (out or {}).get("progress"))
        if done(status, out) or time.monotonic() > deadline:
            return polls, progressed, status, out
        time.sleep(POLL_EVERY_S)


def job_state(celery_client, handles) -> str | None:
    """The celery state of a signed job handle (``id~signature``), or None without a client."""
    if celery_client is None:
        return None
    return celery_client.AsyncResult(handles[1].rpartition("~")[0]).state


def run(a, b, timeout_s: float = 120.0, celery_client=None) -> dict:
    """Both checks between hosts ``a`` and ``b``; the outcome and times (never raises for a
    check that fails: it says so in the result, with ``error``)."""
    out: dict = {}
    try:
        cbs = dashreq.from_json(json.loads(a.get("/_dash-dependencies")[1]),
                                json.loads(a.get("/_dash-layout")[1]))
        # the permalink made on A opens with the same design on B
        t = time.monotonic()
        href, design = make_permalink(a, cbs)
        status, store_b = open_permalink(b, cbs, href)
        out["permalink"] = href
        out["permalink_on_b"] = bool(status == 200 and store_b == design)
        out["permalink_s"] = time.monotonic() - t

        # the page loaded from A; its study started on A, polled on B to its end
        page = StudyPage(cbs, end_id(a.get("/")[1]), design)
        t = time.monotonic()
        handles = page.start(a, POLLED_POINTS)
        polls, progressed, status, res = _poll_until(
            page, b, handles, lambda s, o: s != 200 or "response" in (o or {}), timeout_s)
        summary = _summary(res or {})
        out["study_points"] = POLLED_POINTS
        out["study_polls_on_b"] = polls
        out["study_progress_seen_on_b"] = progressed
        out["study_polled_on_b"] = bool(
            status == 200 and f"{POLLED_POINTS} runs, {POLLED_POINTS} valid" in summary)
        out["study_s"] = time.monotonic() - t

        # a second study started on A, cancelled through B: B's polls stop answering it
        t = time.monotonic()
        handles = page.start(a, CANCELLED_POINTS, clicks=2, kind=CANCELLED_KIND)
        polls, progressed, status, res = _poll_until(
            page, b, handles, lambda s, o: s == 200 and bool((o or {}).get("progress")),
            timeout_s)
        out["cancel_progress_seen_on_b"] = progressed
        t_cancel = time.monotonic()
        out["cancel_status"] = page.cancel(b, handles)
        polls, _, status, res = _poll_until(page, b, handles,
                                            lambda s, o: s == 204 or "response" in (o or {}),
                                            timeout_s)
        out["cancel_stopped_s"] = time.monotonic() - t_cancel
        # stopped, and stays stopped: no result comes later
        time.sleep(2 * POLL_EVERY_S)
        later, _ = page.poll(b, handles)
        out["cancel_job_state"] = job_state(celery_client, handles)
        out["study_cancelled_on_b"] = (out["cancel_status"] in (200, 204) and status == 204
                                       and later == 204
                                       and out["cancel_job_state"] in (None, "REVOKED"))
        out["cancel_s"] = time.monotonic() - t

        # two pages, one loaded from each instance, run the same study at once (a class on
        # the default study), each polled through the other instance: both get the result
        t = time.monotonic()
        twins = [StudyPage(cbs, end_id(h.get("/")[1]), design) for h in (a, b)]
        started = [(p, p.start(h, TWIN_POINTS), other)
                   for p, h, other in ((twins[0], a, b), (twins[1], b, a))]
        answered = 0
        for p, handles, other in started:
            _, _, status, res = _poll_until(
                p, other, handles, lambda s, o: s != 200 or "response" in (o or {}), timeout_s)
            answered += f"{TWIN_POINTS} runs, {TWIN_POINTS} valid" in _summary(res or {})
        out["twin_studies_answered"] = answered
        out["twin_s"] = time.monotonic() - t
    except Exception as exc:   # the drill records what went wrong and carries on
        out["error"] = f"{type(exc).__name__}: {exc}"[:500]
    return out
