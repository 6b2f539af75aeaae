"""The detail box is drawn only while it is on screen (``assets/onscreen.js``).

The Tune tab's detail graph (:data:`ids.DETAIL_GRAPH` in :data:`ids.DETAIL_BOX`: the LQ's
estimates, the sliding-mode phase plane, the fuzzy surface, the lead-lag's |S|) sits below
the loop graph, off the first screen of a normal layout; it is the heaviest figure of a
slider change (the LQ's 8 traces, the phase plane's ~4600 markers: ~50 KB each).  The page
watches the box with an ``IntersectionObserver`` and writes whether any of it is in the
viewport into :data:`ids.DETAIL_ON_SCREEN`, only when that changes.  The figures callback
(:mod:`.callbacks`) reads it: while false it computes no detail and sends none (the graph
keeps its figure, and the page keeps that figure's signature, :mod:`.figpatch`); when the
box comes on screen the clientside ``shown`` below copies the moment into
:data:`ids.DETAIL_SHOWN`, an input of the figures callback: one request draws the detail
of the current design (the evaluation is a cache hit, :func:`.views.detail_view` runs
alone), whole or as a Patch of the figure the graph shows.  Going off screen costs no
request.

The flag starts true: before the first observation, or in a browser without
``IntersectionObserver``, every answer carries the detail as before.  The box's
``hidden`` follows the controller and the design, never the flag (a hidden box is simply
not on screen: no loop between the two).
"""
from __future__ import annotations

from dash import ClientsideFunction, Input, Output, dcc

from . import ids


def stores() -> list:
    """The flag (true until the page observes otherwise) and the moment of the last
    coming on screen."""
    return [dcc.Store(id=ids.DETAIL_ON_SCREEN, data=True), dcc.Store(id=ids.DETAIL_SHOWN)]


def on_screen(flag) -> bool:
    """The figures callback's reading of the flag: anything but an explicit ``False`` (a
    missing store, junk) draws the detail, the safe side."""
    return flag is not False


def register(app) -> None:
    """Attach the clientside callback that turns the flag's coming true into the figures
    callback's input (its going false sends nothing)."""
    app.clientside_callback(ClientsideFunction("onscreen", "shown"),
                            Output(ids.DETAIL_SHOWN, "data"), Input(ids.DETAIL_ON_SCREEN, "data"),
                            prevent_initial_call=True)
