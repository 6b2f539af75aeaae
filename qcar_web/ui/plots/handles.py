"""Draggable handles on Plotly figures: layout shapes whose ``name`` is the parameter they edit.

Pure (no Dash).  A handle is a small fixed-size marker drawn as a Plotly layout shape;
moving it with Plotly's own shape editing (graph config ``edits.shapePosition``, or any
``Plotly.relayout`` on the shape) makes the graph's ``relayoutData`` report the shape's new
position.  :func:`handle_shape` builds one; :func:`moved_handles` reads ``relayoutData`` back
into ``{shape name: new centre}``.

Coordinates.  Plotly places shapes in the data units of the axes they refer to, *log axes
included* (the ``xref`` docstring's "take the log" sentence is wrong for shapes; plotly.js
PR #6194: ``shapePositionToRange`` converts data to range with ``ax.d2r`` on log axes).  So
an ``xanchor``/``x0`` read back on a log axis is a plain frequency, not its log10.  What the
log axis does change is the *centre* of a data-sized shape: its pixel midpoint is the
geometric mean of ``x0`` and ``x1`` there, not their arithmetic mean.

The handles built here are pixel-sized ``path`` shapes (``xsizemode = ysizemode =
"pixel"``): the marker keeps its size at any zoom, its centre is exactly its
``(xanchor, yanchor)``, and plotly.js always *moves* (never resizes) a path shape, writing
``shapes[i].xanchor`` and ``shapes[i].yanchor``.  Data-sized shapes (``x0``..``y1``) and
whole ``shapes`` lists are read too, so other figures' shapes work with the same reader.
"""
from __future__ import annotations

import math
import re

#: Marker outlines in pixels around (0, 0): SVG path with M/L/Z only (Plotly's path grammar).
_SYMBOLS = {
    # a 12-gon (a circle at handle size): the conventional zero
    "circle": lambda r: "M" + " L".join(
        f"{r * math.cos(2 * math.pi * k / 12):.2f},{r * math.sin(2 * math.pi * k / 12):.2f}"
        for k in range(12)) + " Z",
    # a filled diagonal cross (closed, so it can be grabbed anywhere): the conventional pole
    "x": lambda r: _cross(r),
    "diamond": lambda r: f"M0,{-r} L{r},0 L0,{r} L{-r},0 Z",
    "square": lambda r: f"M{-r},{-r} L{r},{-r} L{r},{r} L{-r},{r} Z",
}
SYMBOLS = tuple(_SYMBOLS)



def _cross(r: float) -> str:
    """A closed X outline of half-size ``r`` px (a plus sign of arm width ``r/2`` at 45 deg)."""
    t = 0.25 * r
    plus = ((t, r), (t, t), (r, t), (r, -t), (t, -t), (t, -r),
            (-t, -r), (-t, -t), (-r, -t), (-r, t), (-t, t), (-t, r))
    c = math.sqrt(0.5)
    pts = [((x - y) * c, (x + y) * c) for x, y in plus]
    return "M" + " L".join(f"{x:.2f},{y:.2f}" for x, y in pts) + " Z"


_KEY = re.compile(r"^shapes\[(\d+)\](?:\.(xanchor|yanchor|x0|x1|y0|y1|path))?$")
_NUM = re.compile(r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def handle_shape(name: str, x: float, y: float, *, xref: str = "x", yref: str = "y",
                 symbol: str = "circle", size_px: float = 7.0, color: str = "#D55E00",
                 width_px: float = 2.5, label: str | None = None) -> dict:
    """A draggable handle at data point ``(x, y)`` as a Plotly layout shape dict.

    Parameters
    ----------
    name : str
        The shape's ``name``: the id of the parameter the handle edits (``"ll-z2"``).
    x, y : float
        The centre in the data units of ``xref``/``yref`` (on a log axis: the value itself,
        not its log10).
    xref, yref : str
        The axes the handle lives on (``"x"``, ``"y2"``...).
    symbol : str
        One of :data:`SYMBOLS` (``"circle"`` for a zero, ``"x"`` for a pole).
    size_px : float
        Half-size of the marker, pixels.
    label : str or None
        Text drawn beside the marker (default: none).
    """
    if symbol not in _SYMBOLS:
        raise ValueError(f"symbol must be one of {', '.join(SYMBOLS)}, got {symbol!r}")
    shape = {
        "type": "path", "name": str(name), "editable": True,
        "xref": xref, "yref": yref, "xsizemode": "pixel", "ysizemode": "pixel",
        "xanchor": float(x), "yanchor": float(y),
        "path": _SYMBOLS[symbol](float(size_px)),
        "line": {"color": color, "width": width_px},
        "fillcolor": color if symbol == "x" else "rgba(255,255,255,0.6)",
        "layer": "above",
    }
    if label:
        shape["label"] = {"text": label, "textposition": "top right",
                          "font": {"size": 10, "color": color}}
    return shape


def _num(value) -> float | None:
    """A finite float, else None (bool is not a number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        return None
    try:
        x = float(value)
    except (ValueError, OverflowError):
        return None
    return x if math.isfinite(x) else None


def _axis_id(ref) -> str:
    """``"x2"`` from ``"x2"`` or ``"x2 domain"``; ``"paper"`` stays."""
    return str(ref or "").split(" ")[0]


def _mid(a: float | None, b: float | None, log: bool) -> float | None:
    """Pixel midpoint of two coordinates of one axis: geometric on a log axis."""
    if a is None or b is None:
        return None
    if log:
        return math.sqrt(a * b) if a > 0 and b > 0 else None
    return 0.5 * (a + b)


def _path_mid(path, axis: int, log: bool) -> float | None:
    """Midrange of a data-sized path's x (``axis`` 0) or y (1) coordinates (M/L/Z paths)."""
    if not isinstance(path, str) or len(path) > 10_000:
        return None
    vals = [float(v) for v in _NUM.findall(path)][axis::2]
    vals = [v for v in vals if math.isfinite(v)]
    if not vals:
        return None
    return _mid(min(vals), max(vals), log)


def shape_centre(shape: dict, log_axes=frozenset()) -> tuple[float, float] | None:
    """The centre of a shape dict in data units (None when it has none).

    Pixel-sized shapes are centred on their anchors; data-sized ones on the midpoint of
    ``x0, x1`` (``y0, y1``), geometric on the axes named in ``log_axes`` (``{"x", "x2"}``).
    """
    if not isinstance(shape, dict):
        return None
    out = []
    for letter in ("x", "y"):
        log = _axis_id(shape.get(f"{letter}ref", letter)) in log_axes
        if shape.get(f"{letter}sizemode") == "pixel":
            c = _num(shape.get(f"{letter}anchor"))
        elif shape.get("type") == "path":
            c = _path_mid(shape.get("path"), 0 if letter == "x" else 1, log)
        else:
            c = _mid(_num(shape.get(f"{letter}0")), _num(shape.get(f"{letter}1")), log)
        if c is None:
            return None
        out.append(c)
    return out[0], out[1]


def moved_handles(relayout, shapes, log_axes=frozenset()) -> dict[str, tuple[float, float]]:
    """``{shape name: new centre}`` for the named shapes a ``relayoutData`` moved.

    Parameters
    ----------
    relayout : dict
        A graph's ``relayoutData`` after a shape edit: keys ``shapes[i].xanchor`` /
        ``shapes[i].yanchor`` (pixel-sized shapes), ``shapes[i].x0`` ... ``shapes[i].y1``
        (data-sized), ``shapes[i].path``, ``shapes[i]`` (a whole shape), or ``shapes`` (the
        whole list).  Anything else (zoom, autorange, junk) is ignored.
    shapes : list of dict
        The figure's shapes *before* the edit (its ``layout.shapes``): they name the shapes
        and supply the coordinates the edit did not change.
    log_axes : set of str
        Axis ids on a log scale (``{"x"}``): data-sized shapes there are centred
        geometrically.

    Returns
    -------
    dict
        Only named shapes whose centre is finite; for a whole ``shapes`` list, only the ones
        whose centre changed.  Never raises on client input.
    """
    if not isinstance(relayout, dict) or not isinstance(shapes, (list, tuple)):
        return {}
    log_axes = frozenset(log_axes)
    old = [s if isinstance(s, dict) else {} for s in shapes]
    if isinstance(relayout.get("shapes"), (list, tuple)):
        moved = {}
        for i, new in enumerate(relayout["shapes"][:len(old)]):
            name = old[i].get("name")
            if not name or not isinstance(new, dict):
                continue
            c_new = shape_centre({**old[i], **new}, log_axes)
            if c_new is not None and c_new != shape_centre(old[i], log_axes):
                moved[str(name)] = c_new
        return moved
    edits: dict[int, dict] = {}
    for key, value in relayout.items():
        m = _KEY.match(key) if isinstance(key, str) else None
        if not m:
            continue
        i = int(m.group(1))
        if i >= len(old):
            continue
        if m.group(2) is None:
            if isinstance(value, dict):
                edits.setdefault(i, {}).update(value)
        else:
            edits.setdefault(i, {})[m.group(2)] = value
    moved = {}
    for i, edit in sorted(edits.items()):
        name = old[i].get("name")
        if not name:
            continue
        c = shape_centre({**old[i], **edit}, log_axes)
        if c is not None:
            moved[str(name)] = c
    return moved
