"""The parameter notes are off the slider's path: the figures' request never computes them,
their own request (fed by the settled design, :mod:`qcar_web.ui.panels.throttle`) does, cached per
design; a failure says "notes unavailable", never the notes of the design before; the probes
stop at the first visible effect with the same verdicts as running them all."""
import json

import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.kinds import CONTROLLERS
from qcar_web.ui import ids
from qcar_web.ui.server.dashreq import discover
from qcar_web.ui.viewmodels import notes
from tests.helpers import dash_test_client, post_update


@pytest.fixture
def client(isolated_env):
    return dash_test_client()


def _figures(client):
    return next(cb for cb in discover(client) if f"..{ids.ATTENUATION}." in cb.output)


def _notes_cb(client):
    return next(cb for cb in discover(client) if ids.PARAM_NOTE in cb.output)


def _store(controller="leadlag", **change):
    return {"controller": controller, "params": dict(P.DEFAULTS, **change)}


def test_the_figures_request_computes_no_notes(client, monkeypatch):
    """A new design's figures answer runs no probe and writes no note; the notes callback
    listens to the notes trigger alone (the settled design), not to the design store."""
    calls = []
    monkeypatch.setattr(notes, "control_notes", lambda *a: calls.append(a) or {})
    monkeypatch.setattr(notes, "probe_spread", lambda *a: calls.append(a))
    figs = _figures(client)
    assert not any(ids.PARAM_NOTE in cid for cid, _ in figs.outputs)
    out = post_update(client, figs.body({f"{ids.DESIGN_STORE}.data": _store(**{
        "ll-gain": 7.123})}))
    assert ids.ATTENUATION in out and calls == []
    assert not any(ids.PARAM_NOTE in k for k in out)
    cb = _notes_cb(client)
    assert cb.inputs == [(ids.NOTES_TRIGGER, "data")]


def test_the_notes_request_answers_for_the_settled_design_and_caches_it(client,
                                                                         monkeypatch):
    calls = []
    real = notes.control_notes
    monkeypatch.setattr(notes, "control_notes", lambda *a: calls.append(a) or real(*a))
    cb = _notes_cb(client)
    store = _store("smc", **{"smc-epsilon": 0.0041})
    body = cb.body({f"{ids.NOTES_TRIGGER}.data": store})
    first = post_update(client, body)
    again = post_update(client, body)
    assert first == again and len(calls) == 1           # the second from the cache
    said = {json.loads(k)["name"]: v["children"] for k, v in first.items()}
    assert "No visible effect here" in said["smc-epsilon"]


def test_a_failing_notes_task_says_notes_unavailable(client, monkeypatch):
    """Every note of the design says so (a note left from the design before would be a claim
    about another design); no 500."""
    def broken(*_a):
        raise RuntimeError("worker lost")
    monkeypatch.setattr(notes, "control_notes", broken)
    cb = _notes_cb(client)
    out = post_update(client, cb.body({f"{ids.NOTES_TRIGGER}.data": _store(**{
        "ll-gain": 9.87})}))
    said = {json.loads(k)["name"]: v["children"] for k, v in out.items()}
    mine = {s.id for s in P.CONTROLLER_PARAMS["leadlag"]} | {"current-limit"}
    assert {k for k, v in said.items() if v == notes.UNAVAILABLE} == mine
    assert all(v == "" for k, v in said.items() if k not in mine)


def _exhaustive(key, params, pid, probes, base):
    """The verdict of every probe run (the notes before the early stop)."""
    att0, v0, _ = base
    rms0 = float(np.sqrt(np.mean(v0 * v0))) or 1.0
    atts, moved = [att0], 0.0
    for value in probes:
        out = notes._run(key, {**params, pid: value})
        if out is None:
            return None
        atts.append(out[0])
        n = min(out[1].size, v0.size)
        moved = max(moved, float(np.sqrt(np.mean((out[1][:n] - v0[:n]) ** 2))) / rms0)
    spread = max(atts) - min(atts)
    if not probes or spread >= notes.EFFECT_MIN_PCT or moved >= notes.RESPONSE_MIN_FRACTION:
        return None
    return spread


@pytest.mark.parametrize("key", CONTROLLERS)
@pytest.mark.parametrize("change", [{}, {"mode": "ideal"}, {"limit-role": "guideline"}])
def test_the_early_stop_gives_the_notes_of_every_probe(key, change, monkeypatch):
    p = dict(P.DEFAULTS, **change)
    fast = notes.control_notes(key, p)
    monkeypatch.setattr(notes, "probe_spread", _exhaustive)
    assert notes.control_notes(key, p) == fast
