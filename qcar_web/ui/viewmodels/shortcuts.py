"""The keyboard shortcuts dialog (issue 27): ``?`` opens it, Escape or its button closes it
and gives the focus back (``assets/shortcuts.js``).

:data:`SHORTCUTS` is the one list of the page's keys, each with the script that handles it
(``tests/ui/viewmodels/test_shortcuts.py`` holds every listed key to its script), so the dialog
lists
only keys that work.
"""
from __future__ import annotations

from dataclasses import dataclass

from dash import html

from .. import ids


@dataclass(frozen=True)
class Shortcut:
    """Keys (as shown), where they act, what they do, the script that handles them
    (``assets/<script>``, None: the browser or Dash's own component) and the key names
    (``KeyboardEvent.key``) that script must handle."""

    keys: str
    where: str
    does: str
    script: str | None = None
    handled: tuple = ()


SHORTCUTS = (
    Shortcut("?", "anywhere but a text box", "open this list", "shortcuts.js", ("?",)),
    # the dialog's Escape is the browser's own (a modal dialog's cancel), the tips' a11y.js's
    Shortcut("Escape", "this list; an open \"?\" tip", "close it (the focus goes back)",
             "a11y.js", ("Escape",)),
    Shortcut("Tab, Shift+Tab", "the page",
             "next / previous control; the first two stops skip to the results and to the "
             "controls"),
    Shortcut("← →, Home, End", "the row of tabs",
             "previous / next / first / last tab, opened as it gets the focus", "a11y.js",
             ("ArrowLeft", "ArrowRight", "Home", "End")),
    Shortcut("Enter, Space", "a tab", "open it", "a11y.js", ("Enter", " ")),
    Shortcut("← → ↑ ↓", "a slider", "one step; Shift+arrow or Page Up / Page Down: ten steps"),
    Shortcut("Home, End", "a slider", "the ends of its range"),
    Shortcut("Tab", "the loop view's handles (Bode, pole-zero, LQ pole map)",
             "from one handle to the next, handles drawn on top of each other too "
             "(the lead-lag's p1 and p2)", "handle_keys.js"),
    Shortcut("→ ↑ / ← ↓", "a loop-view handle",
             "move it up / down 1/20 decade (the gain: 1 dB; an LQ weight along its pole "
             "path); the line under the graph says the value set", "handle_keys.js",
             ("ArrowRight", "ArrowUp", "ArrowLeft", "ArrowDown")),
    Shortcut("Shift+arrow", "a loop-view handle", "a fine step: 1/200 decade (0.1 dB)",
             "handle_keys.js", ("shiftKey",)),
    Shortcut("Home, End", "a loop-view handle", "its parameter's range ends", "handle_keys.js",
             ("Home", "End")),
)


def dialog() -> html.Dialog:
    """The dialog listing :data:`SHORTCUTS` (opened by the page, modal: the rest of the
    page is inert while it is open)."""
    head = html.Tr([html.Th("Keys", scope="col"), html.Th("Where", scope="col"),
                    html.Th("What they do", scope="col")])
    rows = [html.Tr([html.Td(html.Kbd(s.keys)), html.Td(s.where), html.Td(s.does)])
            for s in SHORTCUTS]
    return html.Dialog([
        html.H2("Keyboard shortcuts", id=ids.SHORTCUTS_TITLE),
        html.Table([html.Thead(head), html.Tbody(rows)], className="shortcuts-table"),
        html.Button("Close", id=ids.SHORTCUTS_CLOSE, className="shortcuts-close"),
    ], id=ids.SHORTCUTS_DIALOG, className="shortcuts",
        **{"aria-labelledby": ids.SHORTCUTS_TITLE})


def open_button() -> html.Button:
    """The header's button opening the dialog (the ``?`` key's visible twin)."""
    return html.Button("Shortcuts (?)", id=ids.SHORTCUTS_OPEN, title="Keyboard shortcuts",
                       **{"aria-haspopup": "dialog", "aria-keyshortcuts": "?"})
