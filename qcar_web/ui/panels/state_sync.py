"""A parameter change's state bookkeeping in the browser (``assets/state_sync.js``).

The common change, a parameter's control set to a value the browser can check (a slider,
its entry box, a log-scale parameter's number box or log10 slider, radio items; in range,
an integer where one is due), costs no state request: the clientside callback ``change``
writes the design store, the URL's search, the permalink, the log slider or number box
that follows, and clears the notices, exactly as :func:`.views.sync_state` would (the
table it validates with is :func:`.views.client_spec`, a store of the page).  Every other
value goes to the server's state callback (:mod:`.callbacks`) through
:data:`ids.SYNC_HANDOFF`, which cleans it with :func:`qcar_web.params.clean_params` and says
why in the notices; the figures' callback validates the store again
(:func:`.views.design_from_store`), so nothing the browser writes escapes the server's checks.

The URL's search the browser writes is marked (:data:`ids.SYNC_WRITTEN`); the clientside
``page`` passes every other search on to :data:`ids.PAGE_SEARCH`, the input of the server's
state callback, the pins, the room and the lesson: links, Back, undo, lessons and pushes
still reach them, a slider change does not.
"""
from __future__ import annotations

from dash import ALL, ClientsideFunction, Input, Output, State, dcc

from .. import ids
from ..viewmodels.views import SEARCH_VIEWS, client_spec


def stores() -> list:
    """The table, the hand-off, the search written, the page's search, and the copies the
    Compare tab, the QR code, the *why* box and the fuzzy designer follow (stores)."""
    return [dcc.Store(id=ids.SYNC_SPEC, data=client_spec()), dcc.Store(id=ids.SYNC_HANDOFF),
            dcc.Store(id=ids.SYNC_WRITTEN), dcc.Store(id=ids.PAGE_SEARCH),
            dcc.Store(id=ids.COMPARE_DESIGN), dcc.Store(id=ids.QR_LINK),
            dcc.Store(id=ids.WHY_DESIGN), dcc.Store(id=ids.PINS_SEARCH),
            dcc.Store(id=ids.LESSON_SEARCH), dcc.Store(id=ids.ROOM_SEARCH),
            dcc.Store(id=ids.ROOM_SHOWN), dcc.Store(id=ids.PINS_SHOWN),
            dcc.Store(id=ids.FUZZY_SETS_MOVE),
            dcc.Store(id=ids.FUZZY_DESIGN)]


def handed_trigger(data):
    """The control id a hand-off names (``{"type": "param" | "param-log", "name": str}``), or
    :data:`ids.SYNC_HANDOFF` for anything else (then the state callback cleans every control
    as for a change of one of them: never a link's reload)."""
    trig = data.get("trigger") if isinstance(data, dict) else None
    if (isinstance(trig, dict) and set(trig) == {"type", "name"}
            and trig["type"] in (ids.PARAM, ids.PARAM_LOG) and isinstance(trig["name"], str)):
        return {"type": trig["type"], "name": trig["name"]}
    return ids.SYNC_HANDOFF


def register(app) -> None:
    """Attach the two clientside callbacks to ``app``."""
    app.clientside_callback(
        ClientsideFunction("state_sync", "change"),
        Output(ids.param_id(ALL), "value", allow_duplicate=True),
        Output(ids.log_slider_id(ALL), "value", allow_duplicate=True),
        Output(ids.URL, "search", allow_duplicate=True),
        Output(ids.DESIGN_STORE, "data", allow_duplicate=True),
        Output(ids.NOTICE, "children", allow_duplicate=True),
        Output(ids.PERMALINK, "href", allow_duplicate=True),
        Output(ids.SYNC_HANDOFF, "data"),
        Output(ids.SYNC_WRITTEN, "data", allow_duplicate=True),
        Input(ids.param_id(ALL), "value"), Input(ids.log_slider_id(ALL), "value"),
        State(ids.DESIGN_STORE, "data"), State(ids.URL, "search"),
        State(ids.CONTROLLER, "value"), State(ids.TABS, "value"), State(ids.SYNC_SPEC, "data"),
        prevent_initial_call=True)
    app.clientside_callback(
        ClientsideFunction("state_sync", "page"),
        Output(ids.PAGE_SEARCH, "data"), Output(ids.SYNC_WRITTEN, "data"),
        Input(ids.URL, "search"), State(ids.SYNC_WRITTEN, "data"))
    # the page's search as the pins, the lesson and the room follow it (their keys only)
    for view in SEARCH_VIEWS:
        app.clientside_callback(
            ClientsideFunction("state_sync", "searchFor"), Output(view, "data"),
            Input(ids.PAGE_SEARCH, "data"), State(view, "data"), State(ids.SYNC_SPEC, "data"),
            prevent_initial_call=True)
    app.clientside_callback(ClientsideFunction("state_sync", "follow"),
                            Output(ids.ROOM_SHOWN, "data"), Input(ids.ROOM_STORE, "data"),
                            State(ids.ROOM_SHOWN, "data"))
    app.clientside_callback(ClientsideFunction("state_sync", "pinsShown"),
                            Output(ids.PINS_SHOWN, "data"), Input(ids.PINS_STORE, "data"),
                            Input(ids.DESIGN_STORE, "data"), State(ids.PINS_SHOWN, "data"))
    app.clientside_callback(ClientsideFunction("state_sync", "shapeMoves"),
                            Output(ids.FUZZY_SETS_MOVE, "data"),
                            Input(ids.FUZZY_SETS_GRAPH, "relayoutData"),
                            prevent_initial_call=True)
