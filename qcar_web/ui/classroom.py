"""The classroom's views: presentation mode and the controls' drawer.

Presentation mode (the ``present-toggle`` switch, ``view=present`` in the link) is a class on
the page's root: the stylesheet (``assets/style.css``) sets the large type and puts the
controls in a drawer; the figures already use projector-sized type
(:data:`.figures.TICK_PX`, :data:`.figures.TITLE_PX`).  Switching it runs in the browser
(``assets/classroom.js``); the link keeps ``view=present`` through every design change
(:data:`.state.CLASSROOM_KEYS`).
"""
from __future__ import annotations

from dash import ClientsideFunction, Input, Output, dcc, html

from . import ids

#: The URL value of ``view`` that turns presentation mode on.
PRESENT = "present"


def header_controls() -> list:
    """The header's presentation switch and the drawer's button (shown in presentation mode)."""
    return [
        dcc.Checklist(id=ids.PRESENT_TOGGLE, value=[], className="present-toggle",
                      options=[{"label": "Presentation mode", "value": PRESENT}]),
        html.Button("Controls", id=ids.DRAWER_TOGGLE, type="button", className="drawer-toggle",
                    n_clicks=0, **{"aria-controls": ids.SIDEBAR, "aria-expanded": "false"}),
    ]


def tune_blocks() -> list:
    """The classroom's blocks of the Tune tab, below the run's graphs."""
    return []


def stores() -> list:
    """The classroom's client-side stores."""
    return []


def register(app) -> None:
    """Attach the classroom's callbacks (presentation mode: in the browser only)."""
    app.clientside_callback(
        ClientsideFunction("classroom", "present"),
        Output(ids.PRESENT_TOGGLE, "value"), Output(ids.URL, "search", allow_duplicate=True),
        Output(ids.APP, "className"),
        Input(ids.PRESENT_TOGGLE, "value"), Input(ids.URL, "search"),
        prevent_initial_call="initial_duplicate")
