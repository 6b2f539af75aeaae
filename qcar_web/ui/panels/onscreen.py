"""The detail box is drawn only while it is on screen (``assets/onscreen.js``).

The Tune tab's detail graph (:data:`ids.DETAIL_GRAPH` in :data:`ids.DETAIL_BOX`: the LQ's
estimates, the sliding-mode phase plane, the fuzzy surface, the lead-lag's |S|) sits below
the loop graph, off the first screen of a normal layout; the LQ's (8 traces of ~630 values)
and the phase plane (~1900 markers) are the heaviest figures of a slider change, ~24-32 KB
each.  The page watches the box with an ``IntersectionObserver`` and writes whether any of
it is in the viewport into :data:`ids.DETAIL_ON_SCREEN`, only when that changes.  The
figures callback (:mod:`.callbacks`) reads it: while false it sends no detail and builds
none from the run (the evaluation it caches, :func:`.views.evaluate_view`, leaves those
out); the graph keeps its figure and the page that figure's signature (:mod:`.figpatch`).
While true, a new design's one run gives both (:func:`.views.evaluate_parts`, the detail
cached apart, as :func:`.views.detail_view`).
When the box comes on screen the clientside ``shown`` below copies the moment into
:data:`ids.DETAIL_SHOWN`, an input of the figures callback: one request, the evaluation a
cache hit and :func:`.views.detail_view` drawing the detail alone, sends it whole or as a
Patch of the figure the graph shows (the other graphs' answers are no_update by their
signatures).  It is the figures callback itself, not a callback of its own, so the
signatures keep one writer: Dash drops the answer of a request its next one of the same
callback overtakes, and a change's request in flight when the box scrolls in is then
answered by this one in full.  Going off screen costs no request.

While the detail does not follow the design, the box carries the class
:data:`STALE_CLASS` (dimmed by ``assets/style.css``): scrolled into view, the figure it
still shows is marked as not the design's until the request that draws it has answered.

The flag starts true: before the first observation, or in a browser without
``IntersectionObserver``, every answer carries the detail as before.  The box's
``hidden`` follows the controller and the design, never the flag (a hidden box is simply
not on screen: no loop between the two).
"""
from __future__ import annotations

from dash import ClientsideFunction, Input, Output, dcc

from .. import ids

#: The detail box's class while its figure follows the design, and while it does not.
BOX_CLASS = "cell"
STALE_CLASS = "cell detail-stale"


def stores() -> list:
    """The flag (true until the page observes otherwise) and the moment of the last
    coming on screen."""
    return [dcc.Store(id=ids.DETAIL_ON_SCREEN, data=True), dcc.Store(id=ids.DETAIL_SHOWN)]


def on_screen(flag) -> bool:
    """The figures callback's reading of the flag: anything but an explicit ``False`` (a
    missing store, junk) draws the detail, the safe side."""
    return flag is not False


def box_class(drawn: bool) -> str:
    """The detail box's class: :data:`STALE_CLASS` when the answer leaves its figure as it
    was (the box off screen)."""
    return BOX_CLASS if drawn else STALE_CLASS


def register(app) -> None:
    """Attach the clientside callback that turns the flag's coming true into the figures
    callback's input (its going false sends nothing)."""
    app.clientside_callback(ClientsideFunction("onscreen", "shown"),
                            Output(ids.DETAIL_SHOWN, "data"), Input(ids.DETAIL_ON_SCREEN, "data"),
                            prevent_initial_call=True)
