"""The classroom load of ``python -m qcar_web perf``: locust users moving a slider once a second.

Run by :func:`qcar_web.perf.measure_load` from its own venv (``bin/setup --load`` makes
``.venv-load`` from ``requirements-load.lock``; locust needs urllib3 2, the dev venv pins 1.26
for Selenium), so this file imports nothing of the project: the requests come from a *plan*,
JSON written by :mod:`qcar_web.perf` with :mod:`qcar_web.ui.dashreq` (the path in
``QCAR_LOAD_PLAN``):

- ``sync``: the state callback's body as the renderer posts it when a parameter's control
  changes (every input with the page's values), the value at ``inputs[i][j]`` (``slot``)
  replaced by each change's new one;
- ``figures``: the figures' callback body; its design-store input replaced by the store the
  sync answered (``store_id``);
- ``values``: ``[low, high]`` of the new values (uniform, rounded to 5 digits).

Each change is the chain the browser sends, one request after the other: ``sync``, then
``figures``.  Locust records both requests and, as ``slider change``, the whole chain
(time from the first byte sent to the last byte of the figures received, size of both
answers); a non-200 answer or an answer without the store fails the change.
"""
from __future__ import annotations

import json
import os
import random
import time

from locust import FastHttpUser, constant_pacing, events, task

with open(os.environ["QCAR_LOAD_PLAN"], encoding="utf-8") as fh:
    PLAN = json.load(fh)
SYNC = json.dumps(PLAN["sync"])
FIGURES = json.dumps(PLAN["figures"])
HEADERS = {"Content-Type": "application/json"}


class Student(FastHttpUser):
    """One browser tab: loads the page, then changes the slider once a second."""

    wait_time = constant_pacing(1.0)

    def on_start(self):
        self.rng = random.Random()
        self.client.get("/", name="page")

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
        i, j = PLAN["slot"]
        sync = json.loads(SYNC)
        sync["inputs"][i][j]["value"] = round(self.rng.uniform(*PLAN["values"]), 5)
        r, n1 = self._post(sync, "sync")
        store = None
        if r is not None:
            try:
                store = r.json()["response"][PLAN["store_id"]]["data"]
            except (ValueError, KeyError, TypeError):
                store = None
        if store is None:
            self._chain(t0, n1, "the state callback's answer carries no design store")
            return
        figures = json.loads(FIGURES)
        figures["inputs"][PLAN["figures_slot"]]["value"] = store
        r, n2 = self._post(figures, "figures")
        self._chain(t0, n1 + n2, None if r is not None else "the figures' callback failed")

    def _chain(self, t0: float, size: int, error: str | None):
        events.request.fire(request_type="CHAIN", name="slider change",
                            response_time=(time.perf_counter() - t0) * 1e3,
                            response_length=size, context={},
                            exception=None if error is None else RuntimeError(error))
