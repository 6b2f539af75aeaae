"""Dash html components as the JSON the renderer receives (pure: no Dash import).

A Dash component object costs tens of microseconds to build and as much again to serialize
(``to_plotly_json``, then plotly's encoder walking the whole answer when one is in it); the
readout, scorecard and pin lines redrawn on every slider change hold ~50 of them: ~1.5 ms of
a slider change's server time.  Built here as plain dicts, ``el("Td", "pass",
className="verdict")`` is exactly what ``html.Td("pass", className="verdict")`` sends.
"""
from __future__ import annotations

#: The namespace of Dash's html components.
NAMESPACE = "dash_html_components"


def el(tag: str, children=None, **props) -> dict:
    """The JSON of ``html.<tag>(children, **props)`` (``data-*``/``aria-*`` props through
    ``**{"data-pass": "true"}``, as with the components)."""
    return {"props": {"children": children, **{k: v for k, v in props.items() if v is not None}},
            "type": tag, "namespace": NAMESPACE}
