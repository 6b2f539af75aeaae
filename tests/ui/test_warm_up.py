"""``qcar_web.ui.warm_up``: what the master process does before gunicorn forks."""
import gc

from qcar_web import simulation
from qcar_web.params import CONTROLLER_KEYS
from qcar_web.ui import warm_up
from qcar_web.ui.viewmodels import views


def test_warm_up_compiles_evaluates_every_controller_then_freezes_what_it_holds(monkeypatch):
    calls = []
    monkeypatch.setattr(simulation, "precompile", lambda: calls.append("precompile"))
    monkeypatch.setattr(views, "evaluate", lambda key, params: calls.append(key))
    monkeypatch.setattr(gc, "collect", lambda *a: calls.append("collect") or 0)
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    warm_up()
    assert calls == ["precompile", *CONTROLLER_KEYS, "collect", "freeze"]
