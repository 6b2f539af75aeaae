"""The frame every wide table of the dashboard sits in.

On a phone (390 px) the comparison, data and room tables are wider than the screen, so they
scroll sideways inside their own box.  A box that scrolls must be reachable by keyboard and
named for a screen reader (WCAG 2.1.1; axe-core's ``scrollable-region-focusable`` rule), so
:func:`scroll_region` makes it a focusable, labelled region; the scrolling itself is the
``.table-scroll`` rule of ``assets/style.css`` (narrow screens only).
"""
from __future__ import annotations

from dash import html


def scroll_region(table, label: str) -> html.Div:
    """``table`` inside a focusable region named ``label`` that scrolls sideways on a narrow
    screen (arrow keys scroll it once it has focus)."""
    return html.Div(table, className="table-scroll", tabIndex="0", role="region",
                    **{"aria-label": label})
