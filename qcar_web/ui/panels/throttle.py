"""Slider drags throttled to the server, in the browser (``assets/throttle.js``).

Every slider of the sidebar reports its position while dragged as ``drag_value`` and its
``value`` on release (``updatemode="mouseup"``, :func:`.layout.control`).  Dash itself sends a
request for every change of an input, whether or not the previous one was answered: a drag
queued one figures request per pointer move on the server.  Here a clientside callback turns
a drag position into the slider's ``value`` (what the browser's state bookkeeping,
:mod:`.state_sync`, turns into the design store) only while no answer is outstanding, and
the figures' answer (the readout redrawn) sends the newest position of the slider that
moved meanwhile: one change on its way at a time, each position in between dropped.  The
gate (:data:`ids.DRAG_GATE`) is a store of the page, no server state.  The parameter notes
(:mod:`.notes`, up to a dozen runs per design) follow the design only once it has settled:
an answer that arrives with no drag position waiting copies the store to
:data:`ids.NOTES_TRIGGER`, their input.
"""
from __future__ import annotations

from dash import ALL, ClientsideFunction, Input, Output, State

from ...params import ALL_PARAMS
from .. import ids

#: The linear parameters: their control is the slider itself (the log-scale ones have a
#: log10 slider of their own, :func:`ids.log_slider_id`).
LINEAR_SLIDERS = tuple(pid for pid, s in ALL_PARAMS.items()
                       if s.kind in ("float", "int") and not s.log)


def _sliders(prop: str, kind=Input) -> list:
    return [*(kind(ids.param_id(pid), prop) for pid in LINEAR_SLIDERS),
            kind(ids.log_slider_id(ALL), prop)]


def register(app) -> None:
    """Attach the two clientside callbacks of the gate to ``app``."""
    app.clientside_callback(
        ClientsideFunction("throttle", "forward"),
        Output(ids.DRAG_GATE, "data"),
        *_sliders("drag_value"), State(ids.DRAG_GATE, "data"), *_sliders("value", State),
        prevent_initial_call=True)
    app.clientside_callback(
        ClientsideFunction("throttle", "release"),
        Output(ids.DRAG_GATE, "data", allow_duplicate=True), Output(ids.NOTES_TRIGGER, "data"),
        Input(ids.ATTENUATION, "children"), State(ids.DRAG_GATE, "data"),
        State(ids.DESIGN_STORE, "data"),
        *_sliders("drag_value", State), *_sliders("value", State),
        prevent_initial_call=True)
