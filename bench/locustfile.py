"""The classroom load of ``python -m qcar_web perf``: locust users moving a slider once a second.

Run by :func:`qcar_web.tools.perf.measure_load` from its own venv (``bin/setup --load`` makes
``.venv-load`` from ``requirements-load.lock``; locust needs urllib3 2, the dev venv pins 1.26
for Selenium), so this file imports nothing of the project: the requests come from a *plan*,
JSON written by :mod:`qcar_web.tools.perf` with :mod:`qcar_web.ui.server.dashreq` (the path in
``QCAR_LOAD_PLAN``):

- ``figures``: the figures' callback body, with the design store the page holds for the
  lead-lag controller (``figures_slot``: its place in ``inputs``);
- ``notes``: the notes callback's body (its one input, the notes trigger, holds the same
  store), which the page sends once the figures' answer has arrived (the deferred request);
- ``param``: the parameter each change moves (the lead-lag gain, typed into its box);
- ``values``: ``[low, high]`` of the new values (uniform, rounded to 5 digits);
- ``phase``: ``"random"``: each user changes the slider once a second at its own random
  moment of the second, as independent students do; ``"together"``: all users change it at
  the same moment, every whole second of the clock (the worst case).  The users pace
  themselves (:func:`once_a_second`): locust's ``constant_pacing`` counts from the moment a
  user is spawned, and locust spawns ``spawn_rate`` users at once, one batch a second, so
  constantly paced users all fire in the same instant of every second whatever they do in
  ``on_start`` (measured: every change within the same 50 ms).

Each change is what the browser sends for it since the state bookkeeping runs in the page
(``assets/state_sync.js``): the page writes the new value into the design store (a value in
range goes in as it is; :func:`qcar_web.tools.perf.load_plan` checks that against the server's
logic), the URL and the permalink, with no request; then ``figures`` and, once it has
answered, ``notes`` (the undo history, the pins link and the closed *why* box cost no
request).  Locust records each by name and, as ``slider change``, the whole chain (from the
first byte sent to the last byte of the notes received); a non-200 answer fails the change.
Before issue 16, a change was a state callback, then the figures with the store it answered.
"""
from __future__ import annotations

import json
import os
import random
import time

import gevent
from locust import FastHttpUser, events, task

with open(os.environ["QCAR_LOAD_PLAN"], encoding="utf-8") as fh:
    PLAN = json.load(fh)
FIGURES = json.dumps(PLAN["figures"])
NOTES = json.dumps(PLAN.get("notes"))
HEADERS = {"Content-Type": "application/json"}


def once_a_second(user) -> float:
    """The wait before the user's next change: one a second from its own start (a change
    that took longer than a second moves the schedule on; late changes are not made up in
    a burst)."""
    user.next_change = max(user.next_change + 1.0, time.perf_counter())
    return max(0.0, user.next_change - time.perf_counter())


class Student(FastHttpUser):
    """One browser tab: loads the page, then changes the slider once a second at its own
    moment of the second (``PLAN["phase"]``)."""

    wait_time = once_a_second

    def on_start(self):
        self.rng = random.Random()
        self.client.get("/", name="page")
        if PLAN.get("phase", "random") == "random":
            delay = self.rng.random()
        else:                                      # the next whole second, for everyone
            delay = -time.time() % 1.0
        gevent.sleep(delay)
        self.next_change = time.perf_counter()

    def _post(self, body: dict, name: str):
        with self.client.post(PLAN["update_path"], data=json.dumps(body), headers=HEADERS,
                              name=name, catch_response=True) as r:
            if r.status_code != 200:
                r.failure(f"HTTP {r.status_code}")
                return None, 0
            return r, len(r.content or b"")

    @task
    def move_the_slider(self):
        t0 = time.perf_counter()
        figures = json.loads(FIGURES)
        store = figures["inputs"][PLAN["figures_slot"]]["value"]
        store["params"][PLAN["param"]] = round(self.rng.uniform(*PLAN["values"]), 5)
        r, n = self._post(figures, "figures")
        if r is None:
            self._chain(t0, n, "the figures' callback failed")
            return
        if "notes" in PLAN:                      # the deferred request, after the answer
            notes = json.loads(NOTES)
            notes["inputs"][0]["value"] = store
            r, m = self._post(notes, "notes")
            n += m
            if r is None:
                self._chain(t0, n, "the notes' callback failed")
                return
        self._chain(t0, n, None)

    def _chain(self, t0: float, size: int, error: str | None):
        events.request.fire(request_type="CHAIN", name="slider change",
                            response_time=(time.perf_counter() - t0) * 1e3,
                            response_length=size, context={},
                            exception=None if error is None else RuntimeError(error))
