"""Plotly figures of the dashboard: pure functions of results and analysis -> figure dicts.

A figure is the plain ``{"data": [...], "layout": {...}}`` dict that Dash sends and plotly.js
draws; numeric arrays go as plotly.js typed arrays (``{"dtype": "f4", "bdata": base64}``),
float32.  What travels is what a graph can show: a time trace keeps the min and max of each
of :data:`COLUMNS` columns (:func:`minmax_columns`, peaks kept) and, being sampled at a fixed
rate, carries no x array (``x0`` and ``dx``); a frequency curve keeps only the vertices a
polyline needs to stay within :data:`BODE_TOL_DB` / :data:`BODE_TOL_DEG` of every computed
point (:func:`simplify_within`).
No figure ever carries NaN or inf: a builder given non-finite data returns
:func:`empty_figure` with the reason.  Building ``plotly.graph_objects.Figure`` objects
instead costs ~10 ms per figure (property objects, deep copies, re-encoding), more than the
design and the 10 s run together; ``go.Figure(decode(fig))`` gives one when wanted.
"""
from __future__ import annotations

import base64
import html
import math
from itertools import pairwise

import numba
import numpy as np

MAX_POINTS = 2000
#: Columns of a time trace's min/max decimation: one per pixel column of a plot area up to
#: 640 px wide (the run's two graphs share a row: about 480-620 px each on a 1280-1920 px
#: screen), two points each.
COLUMNS = 640
#: Columns of the LQ detail's time traces (:func:`estimates_figure`): its graph sits in the
#: Tune tab's half-width detail cell, whose plot area is about 340 px wide on a 1280 px
#: screen and 660 px on a 1920 px one; 320 min/max columns give each pixel column its own
#: pair up to 1280-1440 px screens and one pair per 2 px at 1920 px, where the four panels,
#: ~73 px tall each, show no finer slope.  Every trace's min and max survive either way.
DETAIL_COLUMNS = 320
#: The phase plane's plot area (px) in that cell on a 1920 px screen (the widest it gets:
#: ~760 px cell less 80 px of margins; the 520 px graph less 200 px of margins and legend);
#: :func:`phase_plane_figure` keeps one marker per occupied screen cell of its marker's size
#: at that scale (finer than the screen on every narrower one).
PHASE_PLANE_PX = (680, 320)
#: Largest vertical error of a drawn frequency curve against the computed one: a tenth of a
#: pixel or less on the Bode plots' axes (about 0.4 dB and 2 deg per pixel).
BODE_TOL_DB = 0.02
BODE_TOL_DEG = 0.1
#: The same for the fuzzy controller's F(e), as a fraction of its largest force.
FORCE_TOL_FRACTION = 2e-4
#: The one palette of the dashboard: Okabe & Ito's eight colours, distinguishable with every
#: common colour-vision deficiency (Okabe, Ito 2008, "Color Universal Design").
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky": "#56B4E9", "green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "purple": "#CC79A7"}
_C = OKABE_ITO
#: plotly.js config of every graph of the dashboard: a short toolbar (picture, zoom, pan,
#: reset), upright in the strip every figure keeps free at its right
#: (:data:`TOOLBAR_STRIP_PX`, ``layout.modebar``), so it never covers text.
GRAPH_CONFIG = {"displaylogo": False, "responsive": True,
                "modeBarButtonsToRemove": ["select2d", "lasso2d", "autoScale2d", "zoomIn2d",
                                           "zoomOut2d", "toggleSpikelines", "sendDataToCloud",
                                           "hoverClosestCartesian", "hoverCompareCartesian"]}
#: Width of the strip at a figure's right kept for the (vertical) toolbar, px.
TOOLBAR_STRIP_PX = 36
#: Type sizes (px): tick labels and legends, axis titles, figure titles (read on a projector).
TICK_PX, AXIS_TITLE_PX, TITLE_PX = 16, 17, 22
#: The thesis's design band for the velocity loop, rad/s (Fig. 8).
DESIGN_BAND_RAD_S = (10.0, 80.0)
PHASE_COLORS = (_C["blue"], _C["green"], _C["purple"])
COLORWAY = (_C["blue"], _C["orange"], _C["green"], _C["vermillion"], _C["purple"], _C["sky"],
            _C["black"])
ROAD_COLOR = _C["vermillion"]
#: The current limits' lines: the design (thermal) limit and the amplifiers' limit.
DESIGN_LIMIT_COLOR, AMP_LIMIT_COLOR = _C["orange"], _C["vermillion"]
#: Text in the figures (titles, labels) and the marker of "the current design".
TEXT_COLOR, MARK_COLOR = "#1d1d1f", _C["black"]
_AXIS = dict(showgrid=True, gridcolor="#e5e5e5", zeroline=False, linecolor="#888",
             ticks="outside", automargin=True, tickfont=dict(size=TICK_PX),
             title=dict(font=dict(size=AXIS_TITLE_PX)))
_BASE_LAYOUT = dict(
    font=dict(family="system-ui, -apple-system, Segoe UI, Roboto, sans-serif", size=TICK_PX,
              color=TEXT_COLOR),
    paper_bgcolor="white", plot_bgcolor="white", colorway=list(COLORWAY),
    margin=dict(l=60, r=TOOLBAR_STRIP_PX, t=88, b=50), hovermode="x unified",
    modebar=dict(orientation="v", bgcolor="rgba(255,255,255,0.9)"),
    legend=dict(orientation="h", yanchor="bottom", y=1.02, x=0, font=dict(size=TICK_PX)),
    # an empty template: the styling is all here, and Plotly's default template costs ~4 ms
    # per figure to build and ~10 KB per figure to send
    template={})


def _axis_title(text: str, **kw) -> dict:
    """An axis title in the dashboard's axis-title size."""
    return dict(text=text, font=dict(size=AXIS_TITLE_PX), **kw)


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def _f32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def downsample_minmax(x, y, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Keep the min and max of ``y`` in each of ``max_points // 2`` buckets (in x order).

    Peaks survive, so a p2p read off the plot matches the data; short traces pass through.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= max_points:
        return x, y
    n_b = max(1, max_points // 2)
    edges = np.linspace(0, n, n_b + 1).astype(int)
    starts = edges[:-1]
    i_min = np.minimum.reduceat(y, starts)
    i_max = np.maximum.reduceat(y, starts)
    # positions of the extrema inside each bucket
    bucket = np.repeat(np.arange(n_b), np.diff(edges))
    is_min = y == i_min[bucket]
    is_max = y == i_max[bucket]
    first_min = np.full(n_b, -1)
    first_max = np.full(n_b, -1)
    idx_all = np.arange(n)
    np.maximum.at(first_min, bucket[is_min], idx_all[is_min])
    np.maximum.at(first_max, bucket[is_max], idx_all[is_max])
    idx = np.unique(np.concatenate([first_min, first_max]))
    return x[idx], y[idx]


def minmax_columns(y, columns: int = COLUMNS) -> tuple[np.ndarray, int]:
    """Min/max decimation of a fixed-rate trace: ``(values, samples per value)``.

    The trace is cut into ``columns`` equal runs of ``w`` samples (the last one padded with
    its own last value); each run gives its min and its max, in the order they occur, drawn
    at the run's start and middle: value ``k`` stands at sample ``k * w / 2``, so the x
    positions are ``t0 + k * dt * w / 2`` and need not be sent.  Every peak survives and no
    point moves by more than one run (one pixel column).  A trace of at most
    ``2 * columns`` samples passes through (``w / 2 = 1``).  Returns ``(y, 1)`` then, else
    ``(values, w // 2)`` with ``w`` even, or ``(values, w / 2)`` as a float.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= 2 * columns:
        return y, 1
    w = -(-n // columns)
    b = -(-n // w)
    if b * w > n:
        y = np.concatenate([y, np.full(b * w - n, y[-1])])
    return _runs_minmax(np.ascontiguousarray(y).reshape(b, w)), (w // 2 if w % 2 == 0
                                                                  else w / 2)


@numba.njit(cache=True)
def _runs_minmax(runs):
    """Each row's min and max in the order they occur (min first when they tie), as
    ``argmin``/``argmax`` along the rows pick them: the first occurrence, a NaN as both
    (compiled: numpy's per-row reductions over rows of ~16 samples cost ~30 us a trace)."""
    b, w = runs.shape
    out = np.empty(2 * b)
    for r in range(b):
        i_min = i_max = 0
        lo = hi = runs[r, 0]
        if not np.isnan(lo):
            for j in range(1, w):
                v = runs[r, j]
                if np.isnan(v):
                    i_min = i_max = j
                    lo = hi = v
                    break
                if v < lo:
                    lo, i_min = v, j
                if v > hi:
                    hi, i_max = v, j
        if i_min <= i_max:
            out[2 * r], out[2 * r + 1] = lo, hi
        else:
            out[2 * r], out[2 * r + 1] = hi, lo
    return out


def _fixed_rate(t: np.ndarray) -> float | None:
    """The sample period of ``t`` if it is a fixed-rate time vector, else None."""
    if t.size < 2:
        return None
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0 or np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        return None
    return float(dt)


#: :func:`_tline`'s "the caller has not looked at the time vector" (None means not fixed-rate).
_UNKNOWN_RATE = object()


def _tline(t, y, name, color=None, width=1.5, dash=None, columns: int = COLUMNS, *,
           step_s=_UNKNOWN_RATE, **kw) -> dict:
    """A time trace: min/max decimated (:func:`minmax_columns`) and placed by ``x0``/``dx``
    when ``t`` is fixed-rate, else min/max downsampled with its x array.  ``step_s``:
    :func:`_fixed_rate` of ``t`` when the caller has it (a figure of several traces on one
    time vector checks it once)."""
    t = np.asarray(t, dtype=float)
    dt = _fixed_rate(t) if step_s is _UNKNOWN_RATE else step_s
    if dt is None:
        return _line(*downsample_minmax(t, y, 2 * columns), name, color, width, dash, **kw)
    vals, per = minmax_columns(y, columns)
    tr = _line(t[:2], vals, name, color, width, dash, **kw)
    del tr["x"]
    tr.update(x0=float(t[0]), dx=float(dt * per))
    return tr


@numba.njit(cache=True)
def _keep_within(x, y, tol):
    """Ramer-Douglas-Peucker on vertical distance: the vertices to keep so that the polyline
    through them is within ``tol`` of every point (x increasing)."""
    n = x.size
    keep = np.zeros(n, np.bool_)
    keep[0] = True
    keep[n - 1] = True
    stack = np.empty((n, 2), np.int64)
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        if b - a < 2:
            continue
        slope = (y[b] - y[a]) / (x[b] - x[a])
        worst, at = -1.0, a
        for i in range(a + 1, b):
            err = abs(y[i] - (y[a] + slope * (x[i] - x[a])))
            if err > worst:
                worst, at = err, i
        if worst > tol:
            keep[at] = True
            stack[top, 0], stack[top, 1] = a, at
            stack[top + 1, 0], stack[top + 1, 1] = at, b
            top += 2
    return keep


def simplify_within(x, y, tol: float, log_x: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The vertices of the curve ``(x, y)`` a polyline needs to stay within ``tol`` of every
    point vertically (interpolating in ``log10 x`` when ``log_x``, as a log axis draws).

    Peaks and corners are kept; straight stretches shrink to their ends.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size <= 2:
        return x, y
    keep = _keep_within(np.log10(x) if log_x else x, y, float(tol))
    return x[keep], y[keep]


def simplify_polyline(x, y, rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Drop the samples of a piecewise-linear curve that lie on a straight segment.

    Exact for what is drawn (the kept vertices join into the same polyline); fuzzy sets
    sampled on 301 points shrink to a handful of vertices.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size <= 2:
        return x, y
    slope = np.diff(y) / np.where(np.diff(x) == 0, np.finfo(float).tiny, np.diff(x))
    scale = max(float(np.max(np.abs(slope))), 1.0)
    bend = np.abs(np.diff(slope)) > rtol * scale
    keep = np.concatenate([[True], bend, [True]])
    return x[keep], y[keep]


def _line(x, y, name, color=None, width=1.5, dash=None, **kw) -> dict:
    tr = dict(type="scatter", mode="lines", x=_f32(x), y=_f32(y), name=name,
              line=dict(width=width, **({"color": color} if color else {}),
                        **({"dash": dash} if dash else {})))
    tr.update(kw)
    return tr


def _hline(y, yref="y", color="#555", dash="dash", width=1.0, xref="x domain") -> dict:
    return dict(type="line", xref=xref, x0=0, x1=1, yref=yref, y0=y, y1=y,
                line=dict(color=color, dash=dash, width=width))


def _vline(x, xref="x", color=ROAD_COLOR, dash="dot", width=1.5, yref="paper") -> dict:
    return dict(type="line", xref=xref, x0=x, x1=x, yref=yref, y0=0, y1=1,
                line=dict(color=color, dash=dash, width=width))


def _vrect(x0, x1, color, opacity=0.2, xref="x", yref="paper") -> dict:
    return dict(type="rect", xref=xref, x0=x0, x1=x1, yref=yref, y0=0, y1=1, fillcolor=color,
                opacity=opacity, line=dict(width=0), layer="below")


_TYPED = {"float32": "f4", "float64": "f8", "int8": "i1", "int16": "i2", "int32": "i4",
          "uint8": "u1", "uint16": "u2", "uint32": "u4"}
_NUMPY = {v: k for k, v in _TYPED.items()}
#: :data:`_TYPED` keyed by the dtypes themselves (no ``str(dtype)`` per array); a dtype of
#: the other byte order compares unequal to these, as its name differs from theirs.
_TYPED_BY_DTYPE = {np.dtype(k): v for k, v in _TYPED.items()}


#: The exact types :func:`_encode` passes through as they are (JSON scalars): tested by
#: ``type(x) in``, one set lookup, before the isinstance chain (numpy's float64 subclasses
#: float but is not in here, so it still becomes a Python float).
_PLAIN = frozenset({str, float, int, bool, type(None)})


def _encode(obj):
    """Numpy arrays -> plotly.js typed-array specs, numpy scalars -> Python numbers; dicts,
    lists and tuples are copied (as dicts and lists) with their items encoded.

    A figure is mostly plain scalars in nested dicts (its layout: ~100 of them), so those
    are passed by a type lookup without a recursive call (the same output, at a third of the
    cost of walking every leaf through the isinstance chain).
    """
    t = type(obj)
    if t is dict:
        return {k: v if type(v) in _PLAIN else _encode(v) for k, v in obj.items()}
    if t is list or t is tuple:
        return [v if type(v) in _PLAIN else _encode(v) for v in obj]
    if t in _PLAIN:
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "b":
            obj = obj.astype(np.uint8)
        elif obj.dtype.kind in "iu" and obj.dtype not in _TYPED_BY_DTYPE:
            obj = obj.astype(np.int32)
        code = _TYPED_BY_DTYPE.get(obj.dtype)
        if code is None or obj.ndim != 1:
            return obj.tolist()
        return {"dtype": code, "bdata": base64.b64encode(np.ascontiguousarray(obj)).decode("ascii")}
    if isinstance(obj, dict):
        return {k: _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def decode(fig: dict) -> dict:
    """A copy of a figure dict with its typed arrays back as numpy arrays (for inspection,
    tests and ``plotly.graph_objects.Figure(decode(fig))``)."""
    if isinstance(fig, dict):
        if set(fig) == {"dtype", "bdata"} and fig["dtype"] in _NUMPY:
            return np.frombuffer(base64.b64decode(fig["bdata"]), dtype=_NUMPY[fig["dtype"]])
        return {k: decode(v) for k, v in fig.items()}
    if isinstance(fig, list):
        return [decode(v) for v in fig]
    return fig


#: Longest line of a figure title, characters: a half-width graph at 1280 px (~430 px) and a
#: phone's (~360 px, titles at 17 px there) hold it at the title's size; longer titles wrap.
TITLE_CHARS = 34
#: ... of a ``<sup>`` line (a subtitle, at about 70 % of the size).
SUBTITLE_CHARS = 40
#: Height one more line of title takes, px (the top margin grows by it; plotly.js centres a
#: title's lines on its anchor, so half of it also goes into the title's top pad).
TITLE_LINE_PX = 29


#: A legend at the figure's foot (container coordinates), for figures whose many entries
#: would wrap into rows over a long title; with :data:`FOOT_MARGIN_PX` of bottom margin.
FOOT_LEGEND = dict(orientation="h", yref="container", yanchor="bottom", y=0.0, x=0,
                   font=dict(size=TICK_PX))
FOOT_MARGIN_PX = 150


def foot_legend(**margin) -> dict:
    """The layout keywords of a :data:`FOOT_LEGEND` (``legend``, ``margin``)."""
    return {"legend": FOOT_LEGEND,
            "margin": dict(_BASE_LAYOUT["margin"], b=FOOT_MARGIN_PX, **margin)}


def wrap_title(text: str, width: int = TITLE_CHARS) -> str:
    """``text`` broken at spaces into lines of at most ``width`` characters, joined by
    ``<br>`` (a word longer than ``width`` keeps its own line); existing ``<br>`` kept, and a
    ``<sup>...</sup>`` line (a subtitle) wrapped at :data:`SUBTITLE_CHARS`, each of its
    lines in its own ``<sup>``."""
    lines = []
    for part in str(text).split("<br>"):
        sup = part.startswith("<sup>") and part.endswith("</sup>")
        inner = part[5:-6] if sup else part
        out, line = [], ""
        for word in inner.split(" "):
            if line and len(line) + 1 + len(word) > (SUBTITLE_CHARS if sup else width):
                out.append(line)
                line = word
            else:
                line = f"{line} {word}" if line else word
        out.append(line)
        lines += [f"<sup>{x}</sup>" for x in out] if sup else out
    return "<br>".join(lines)


def _figure(traces, title="", **layout) -> dict:
    title = wrap_title(title) if title else title
    lines = title.count("<br>") + 1 if title else 1
    lay = dict(_BASE_LAYOUT,
               title=dict(text=title, x=0.01, xref="container", y=1, yref="container",
                          yanchor="top", pad=dict(t=8 + (TITLE_LINE_PX * (lines - 1) + 1) // 2),
                          font=dict(size=TITLE_PX))
               if title else None)
    lay.setdefault("xaxis", dict(_AXIS))
    lay.setdefault("yaxis", dict(_AXIS))
    lay.update(layout)
    if lines > 1:
        margin = dict(lay.get("margin") or {})
        margin["t"] = margin.get("t", 88) + TITLE_LINE_PX * (lines - 1)
        lay["margin"] = margin
    return {"data": _encode(list(traces)), "layout": _encode(lay)}


def plain_text(text) -> str:
    """``text`` as Plotly shows it literally: Plotly reads a subset of HTML in every text it
    draws (``<a href>`` links, ``<b>``, ``<br>``), so user text (a pin's name, a message
    echoing a value) reaches a figure with ``&``, ``<`` and ``>`` as entities, which Plotly
    draws as the characters themselves."""
    return html.escape(str(text), quote=False)


def empty_figure(message: str, title: str = "") -> dict:
    """A blank figure with ``message`` in the middle (no axes, no data); both are drawn as
    plain text (:func:`plain_text`: they may echo what a user typed)."""
    return _figure([], plain_text(title), xaxis=dict(visible=False), yaxis=dict(visible=False),
                   annotations=[dict(text=plain_text(message), showarrow=False, x=0.5, y=0.5,
                                     xref="paper", yref="paper",
                                     font=dict(size=18, color=_C["vermillion"]))])


def _two_rows(top=(0.5, 1.0), bottom=(0.0, 0.42), log_x=False, xtitle="", ytitles=("", "")):
    kind = "log" if log_x else "linear"
    return dict(
        xaxis=dict(_AXIS, type=kind, anchor="y", matches="x2", showticklabels=False),
        yaxis=dict(_AXIS, domain=list(top), title=_axis_title(text=ytitles[0])),
        xaxis2=dict(_AXIS, type=kind, anchor="y2", title=_axis_title(text=xtitle)),
        yaxis2=dict(_AXIS, domain=list(bottom), title=_axis_title(text=ytitles[1])))


# --- loop (Bode) -------------------------------------------------------------------------------
def bode_figure(curves, margins=(), band_rad_s=DESIGN_BAND_RAD_S, road_rad_s=None,
                title: str = "Loop") -> dict:
    """Bode magnitude and phase (Fig. 8 / Fig. 12).

    ``curves``: ``(name, omega_rad_s, mag_db, phase_deg)`` tuples; ``margins``:
    ``(name, qcar_web.analysis.Margins)`` (same order as the curves they belong to) whose
    crossovers and margins are marked.  Also drawn: the 0 dB and -180 deg lines, the design
    band and the road frequency.
    """
    curves = list(curves)
    if not curves:
        return empty_figure("No loop to draw.", title)
    for _, w, m, p in curves:
        if not _finite(w, m, p) or np.any(np.asarray(w) <= 0):
            return empty_figure("The loop's frequency response is not finite.", title)
    traces, shapes, notes = [], [_hline(0.0), _hline(-180.0, "y2", xref="x2 domain")], []
    for k, (name, w, m, p) in enumerate(curves):
        c = COLORWAY[k % len(COLORWAY)]
        traces.append(_line(*simplify_within(w, m, BODE_TOL_DB, log_x=True), name, c, 2,
                            legendgroup=name))
        traces.append(_line(*simplify_within(w, p, BODE_TOL_DEG, log_x=True), name, c, 2,
                            legendgroup=name, showlegend=False, xaxis="x2", yaxis="y2"))
    if band_rad_s:
        shapes += [_vrect(*band_rad_s, _C["yellow"], 0.25, xref=x) for x in ("x", "x2")]
    if road_rad_s:
        shapes += [_vline(road_rad_s, xref=x) for x in ("x", "x2")]
        # inside the magnitude plot, right of its line: the legend lives above the plot
        notes.append(dict(x=float(np.log10(road_rad_s)), y=1.0, xref="x", yref="y domain",
                          text="road", showarrow=False, yanchor="top", xanchor="left",
                          font=dict(color=ROAD_COLOR, size=13)))
    names = [c[0] for c in curves]
    for name, mg in margins:
        k = names.index(name) if name in names else 0
        c = COLORWAY[k % len(COLORWAY)]
        _, ws, _, ph_curve = curves[k]
        for w, ph in zip(mg.gain_crossovers_rad_s, mg.phase_at_gain_crossovers_deg,
                         strict=True):
            drawn = float(np.interp(np.log10(w), np.log10(ws), ph_curve))
            base = drawn - (ph + 180.0) if abs(ph) < 180 else -180.0  # the -180 line nearest
            traces.append(dict(type="scatter", mode="markers", x=[w], y=[0.0], showlegend=False,
                               marker=dict(color=c, size=11, symbol="circle-open",
                                           line=dict(width=2)),
                               hovertemplate=f"{name}: gain crossover %{{x:.3g}} rad/s"
                                             "<extra></extra>"))
            traces.append(dict(type="scatter", mode="lines+markers", x=[w, w], y=[base, drawn],
                               showlegend=False, xaxis="x2", yaxis="y2",
                               line=dict(color=c, width=4), marker=dict(size=5),
                               hovertemplate=f"{name}: PM {180 - abs(ph):.1f} deg at "
                                             f"{w:.3g} rad/s<extra></extra>"))
        for w, gm in zip(mg.phase_crossovers_rad_s, mg.gain_margins_db, strict=True):
            traces.append(dict(type="scatter", mode="lines+markers", x=[w, w], y=[0.0, -gm],
                               showlegend=False, line=dict(color=c, width=4),
                               hovertemplate=f"{name}: GM {gm:.1f} dB<extra></extra>"))
    return _figure(traces, title, shapes=shapes, annotations=notes, hovermode="closest",
                   uirevision="bode",
                   **_two_rows(log_x=True, xtitle="frequency (rad/s)",
                               ytitles=("gain (dB)", "phase (deg)")))


def sensitivity_figure(omega_rad_s, s_db, band_rad_s=DESIGN_BAND_RAD_S, road_rad_s=None,
                       title: str = "Sensitivity |S| = |1/(1+L)|") -> dict:
    """Magnitude of the sensitivity: below 0 dB the loop attenuates road-induced motion."""
    if not _finite(omega_rad_s, s_db):
        return empty_figure("The sensitivity is not finite.", title)
    shapes, notes = [_hline(0.0)], []
    if band_rad_s:
        shapes.append(_vrect(*band_rad_s, _C["yellow"], 0.25))
    if road_rad_s:
        shapes.append(_vline(road_rad_s))
        s_road = float(np.interp(np.log10(road_rad_s), np.log10(omega_rad_s), s_db))
        notes.append(dict(x=float(np.log10(road_rad_s)), y=s_road, text=f"{s_road:.1f} dB at "
                          f"the road", showarrow=True, arrowhead=2))
    curve = simplify_within(omega_rad_s, s_db, BODE_TOL_DB, log_x=True)
    return _figure([_line(*curve, "|S|", width=2)], title, shapes=shapes,
                   annotations=notes, hovermode="closest",
                   xaxis=dict(_AXIS, type="log", title=_axis_title(text="frequency (rad/s)")),
                   yaxis=dict(_AXIS, title=_axis_title(text="|S| (dB)")))


# --- time responses ----------------------------------------------------------------------------
def response_figure(t_s, v_m_s, controller_on, attenuation_pct=None, windows=None,
                    title: str = "Body velocity") -> dict:
    """xs' with the controller-on and -off phases shaded (Figs. 25-28).

    ``windows``: optional ``{"on": (t0, t1, vmin, vmax), "off": (...)}`` steady windows whose
    peak-to-peak bands are drawn; ``attenuation_pct`` goes into the title.
    """
    t = np.asarray(t_s, float)
    v = np.asarray(v_m_s, float)
    on = np.asarray(controller_on, bool)
    if t.size < 2 or on.shape != t.shape or not _finite(t, v):
        return empty_figure("The run produced no finite response to draw.", title)
    traces = [_tline(t, v, "xs'", _C["blue"], 1.5)]
    shapes, notes = [], []
    edges = np.flatnonzero(np.diff(on.astype(int))) + 1
    bounds = np.concatenate([[0], edges, [t.size - 1]])
    for a, b in pairwise(bounds):
        state = bool(on[a])
        shapes.append(_vrect(float(t[a]), float(t[b]), "#b3e2d4" if state else "#e0e0e0", 0.35))
        # centred on its phase, small enough for a phone's half-width phase
        notes.append(dict(x=0.5 * float(t[a] + t[b]), y=1.0, xref="x", yref="paper",
                          xanchor="center", yanchor="top", showarrow=False,
                          font=dict(size=13),
                          text="controller on" if state else "controller off"))
    for name, color in (("on", _C["green"]), ("off", _C["black"])):
        if windows and windows.get(name):
            t0, t1, lo, hi = windows[name]
            traces.append(dict(type="scatter", mode="lines", name=f"p2p {name}",
                               x=[t0, t1, None, t0, t1], y=[lo, lo, None, hi, hi],
                               line=dict(color=color, width=2.5, dash="dash"),
                               hoverinfo="skip"))
    if attenuation_pct is not None and np.isfinite(attenuation_pct):
        title = f"{title}: {attenuation_pct:.1f} % attenuation"
    # the run's span, fixed: an annotation's text must not stretch the time axis (plotly's
    # autorange makes room for annotations in data coordinates)
    return _figure(traces, title, shapes=shapes, annotations=notes,
                   xaxis=dict(_AXIS, title=_axis_title(text="time (s)"),
                              range=[float(t[0]), float(t[-1])]),
                   yaxis=dict(_AXIS, title=_axis_title(text="xs' (m/s)")))


def limit_bands(design_limit_a, amp_limit_a) -> list[tuple[float, str, str]]:
    """``(level A, colour, label)`` of the current limits' lines: two, or one labelled for
    both when the limits are equal (one line, one label, not two on top of each other)."""
    if math.isclose(float(design_limit_a), float(amp_limit_a), rel_tol=1e-9):
        return [(float(amp_limit_a), AMP_LIMIT_COLOR, "design and amplifier limit")]
    return [(float(design_limit_a), DESIGN_LIMIT_COLOR, "design limit"),
            (float(amp_limit_a), AMP_LIMIT_COLOR, "amplifier limit")]


def current_figure(t_s, currents_a, design_limit_a=4.0, amp_limit_a=6.0, force_n=None,
                   dac_v=None, title: str = "Phase currents", bands=None) -> dict:
    """ia, ib, ic with the current limits' bands (Fig. 9).

    ``bands``: the ``(level A, colour, label)`` lines to draw (the dashboard passes its
    ``views.limit_story``'s, the limits the run really has); by default
    :func:`limit_bands` of the design and amplifier limits.  ``force_n`` (n,) and ``dac_v``
    (n, 3), when given, are drawn in a second row.
    """
    t = np.asarray(t_s, float)
    i = np.asarray(currents_a, float)
    extras = [(np.asarray(d, float).reshape(t.size, -1), lab)
              for d, lab in ((force_n, "force (N)"), (dac_v, "D/A (V)")) if d is not None]
    if t.size < 2 or i.shape != (t.size, 3) or not _finite(t, i, *(e[0] for e in extras)):
        return empty_figure("The run produced no finite currents to draw.", title)
    traces, step = [], _fixed_rate(t)
    for k, name in enumerate("abc"):
        traces.append(_tline(t, i[:, k], f"i{name}", PHASE_COLORS[k], 1.2, step_s=step))
    shapes, notes = [], []
    bands = limit_bands(design_limit_a, amp_limit_a) if bands is None else bands
    for level, color, text in bands:
        shapes += [_hline(s * level, color=color, width=1.5) for s in (1, -1)]
        notes.append(dict(x=1.0, xref="x domain", y=level, yref="y", xanchor="right",
                          yanchor="bottom", showarrow=False, font=dict(color=color),
                          text=f"{text} ±{level:g} A"))
    if not extras:
        return _figure(traces, title, shapes=shapes, annotations=notes,
                       xaxis=dict(_AXIS, title=_axis_title(text="time (s)")),
                       yaxis=dict(_AXIS, title=_axis_title(text="current (A)")))
    labels = " / ".join(lab for _, lab in extras)
    for data, lab in extras:
        for k in range(data.shape[1]):
            name = lab.split()[0] + (f" {'abc'[k]}" if data.shape[1] > 1 else "")
            traces.append(_tline(t, data[:, k], name,
                                 PHASE_COLORS[k] if data.shape[1] > 1 else "#333",
                                1.0, xaxis="x2", yaxis="y2", step_s=step,
                                **({"line": dict(width=1.0, dash="dot",
                                                 color=PHASE_COLORS[k])} if data.shape[1] > 1
                                   else {})))
    return _figure(traces, title, shapes=shapes, annotations=notes,
                   **_two_rows(top=(0.45, 1.0), bottom=(0.0, 0.38), xtitle="time (s)",
                               ytitles=("current (A)", labels)))


def estimate_figure(t_s, estimate_m, truth_m,
                    title: str = "Tire deflection: Kalman estimate vs truth (Fig. 13)"):
    """Fig. 13: the LQ controller's tire-deflection estimate against the plant's truth."""
    t = np.asarray(t_s, float)
    if t.size < 2 or not _finite(t, estimate_m, truth_m):
        return empty_figure("No finite estimate to draw.", title)
    traces, step = [], _fixed_rate(t)
    for data, name, color in ((truth_m, "truth xus - xr", "#333"),
                              (estimate_m, "estimate", _C["orange"])):
        traces.append(_tline(t, np.asarray(data, float) * 1e3, name, color, 1.3, step_s=step))
    return _figure(traces, title, xaxis=dict(_AXIS, title=_axis_title(text="time (s)")),
                   yaxis=dict(_AXIS, title=_axis_title(text="tire deflection (mm)")))


#: The four plant states the LQ servo's Kalman filter estimates: (name, unit, scale to unit).
ESTIMATED_STATES = (("xs'", "m/s", 1.0), ("xus'", "m/s", 1.0), ("xs - xus", "mm", 1e3),
                    ("xus - xr", "mm", 1e3))


def estimates_figure(t_s, estimates, truth, observer_poles, controller_on=None,
                     title: str = "Kalman estimates vs truth, all four plant states") -> dict:
    """The LQ servo's Kalman estimates of xs', xus', xs - xus and xus - xr (``estimates``,
    (n, 4)) against the plant's truth (``truth``, (n, 4)), one panel each, with the RMS error
    over the controller-on samples as a share of the truth's RMS; the title names the
    estimator's poles (``observer_poles``, continuous, rad/s)."""
    t = np.asarray(t_s, float)
    est = np.asarray(estimates, float)
    tru = np.asarray(truth, float)
    if t.size < 2 or est.shape != tru.shape or est.shape[1:] != (4,) or not _finite(t, est, tru):
        return empty_figure("No finite estimate to draw.", title)
    on = np.ones(t.size, bool) if controller_on is None else np.asarray(controller_on, bool)
    traces, ann, axes, step = [], [], {}, _fixed_rate(t)
    for k, (name, unit, scale) in enumerate(ESTIMATED_STATES):
        xa, ya = ("x", "y") if k == 0 else (f"x{k + 1}", f"y{k + 1}")
        for data, label, color in ((tru[:, k], "truth", "#333"),
                                   (est[:, k], "estimate", _C["orange"])):
            traces.append(dict(_tline(t, data * scale, label, color, 1.2,
                                      columns=DETAIL_COLUMNS, step_s=step),
                               xaxis=xa, yaxis=ya, showlegend=k == 0, legendgroup=label))
        err = est[on, k] - tru[on, k]
        ref = float(np.sqrt(np.mean(tru[on, k] ** 2))) if on.any() else 0.0
        share = (f"RMS error {100 * float(np.sqrt(np.mean(err ** 2))) / ref:.0f} % of the "
                 "truth's" if ref > 0 else "truth is zero")
        # inside its panel (the legend is above the first one)
        ann.append(dict(text=f"{name}: {share}", xref=f"{xa} domain", yref=f"{ya} domain",
                        x=0.0, y=1.0, xanchor="left", yanchor="top", showarrow=False,
                        font=dict(size=12), bgcolor="rgba(255,255,255,0.8)"))
        top = 1.0 - k * 0.25
        axes[f"xaxis{k + 1 if k else ''}"] = dict(
            _AXIS, anchor=ya, matches="x" if k else None,
            showticklabels=k == 3, title=_axis_title(text="time (s)") if k == 3 else None)
        axes[f"yaxis{k + 1 if k else ''}"] = dict(_AXIS, domain=[top - 0.19, top], anchor=xa,
                                                 title=_axis_title(text=unit))
    poles = np.asarray(observer_poles, complex)
    shown = ", ".join(f"{p.real:.3g}" + (f"±{abs(p.imag):.3g}j" if abs(p.imag) > 1e-9 else "")
                      for p in poles if p.imag >= -1e-9)
    return _figure(traces, f"{title}<br><sup>estimator poles (Ap - H C): {shown} rad/s</sup>",
                   annotations=ann, hovermode="x unified", **axes)


def symmetric_ghost(e, f):
    """The odd extension of the negative half of ``F``: ``F(e)`` for ``e <= 0``, ``-F(-e)``
    for ``e > 0`` (``e`` a grid symmetric about 0, ``f = F(e)``).  Drawn under F(e), it shows
    what the positive side adds: for the thesis's sets, the PSF widening's hump."""
    e, f = np.asarray(e, float), np.asarray(f, float)
    return np.where(e > 0, -f[::-1], f)


def fuzzy_figure(fuzzy, error_m_s: float,
                 title: str = "Fuzzy controller (Figs. 15, 16, 18, 19)") -> dict:
    """Input and output sets, F(e) with the mirrored negative side as a ghost
    (:func:`symmetric_ghost`), and the rule firing at ``error_m_s``."""
    inf = fuzzy.inference(error_m_s)
    ex, em, names = fuzzy.input_sets(301)
    fy, fm, onames = fuzzy.output_sets(301)
    e = np.linspace(-fuzzy.in_domain_m_s, fuzzy.in_domain_m_s, 401)
    f = fuzzy.force(e)
    f_ref = symmetric_ghost(e, f)
    if (not _finite(em, fm, f, inf.firing, inf.force_n)
            or (f_ref is not None and not _finite(f_ref))):
        return empty_figure("The fuzzy controller gives non-finite values here.", title)
    tr = []
    for x, mu, labels, axes in ((ex, em, names, {}), (fy, fm, onames, dict(xaxis="x2",
                                                                           yaxis="y2"))):
        for k, name in enumerate(labels):      # as many input as output sets, or not
            tr.append(_line(*simplify_polyline(x, mu[k]), name, COLORWAY[k % len(COLORWAY)],
                            1.5, showlegend=False, **axes,
                            hovertemplate=f"{name} %{{y:.2f}}<extra></extra>"))
    tol = FORCE_TOL_FRACTION * max(float(np.max(np.abs(f))), 1e-9)
    tr.append(_line(*simplify_within(e, f, tol), "F(e)", _C["green"], 2.5, xaxis="x3",
                    yaxis="y3"))
    if f_ref is not None:
        tr.append(_line(*simplify_within(e, f_ref, tol), "negative side mirrored", "#888", 1.5,
                        "dash", xaxis="x3", yaxis="y3"))
    tr.append(dict(type="scatter", mode="markers", x=[inf.error_m_s], y=[inf.force_n],
                   name="chosen e", marker=dict(color=_C["vermillion"], size=10), xaxis="x3",
                   yaxis="y3"))
    tr.append(dict(type="bar", x=list(inf.input_names), y=_f32(inf.firing), name="firing",
                   marker=dict(color=_C["blue"]), showlegend=False, xaxis="x4", yaxis="y4",
                   hovertemplate="%{x}: %{y:.3f}<extra></extra>"))
    shapes = [_vline(inf.error_m_s, "x", _C["vermillion"], yref="y domain"),
              _vline(inf.force_n, "x2", _C["vermillion"], yref="y2 domain")]

    def ax(dom, anchor, text=""):
        return dict(_AXIS, domain=dom, anchor=anchor, title=_axis_title(text=text))
    # each panel's name inside its top-left corner (clear of the axis titles between the
    # rows and of the legend, which sits at the bottom of the figure)
    sub = [("input sets", ""), ("output sets", "2"), ("F(e), eq. (20)", "3"),
           (f"firing at e = {inf.error_m_s:g} m/s", "4")]
    notes = [dict(text=s, x=0.01, y=1.0, xref=f"x{k} domain", yref=f"y{k} domain",
                  xanchor="left", yanchor="top", showarrow=False, font=dict(size=13),
                  bgcolor="rgba(255,255,255,0.8)") for s, k in sub]
    top, bottom = [0.64, 1.0], [0.0, 0.34]
    return _figure(tr, f"{title}: F({inf.error_m_s:g}) = {inf.force_n:.2f} N",
                   shapes=shapes, annotations=notes, hovermode="closest", showlegend=True,
                   legend=dict(orientation="h", yref="container", y=0.0, yanchor="bottom",
                               x=0, font=dict(size=TICK_PX)),
                   margin=dict(_BASE_LAYOUT["margin"], t=70, b=110),
                   xaxis=ax([0.0, 0.45], "y", "e (m/s)"), yaxis=ax(top, "x"),
                   xaxis2=ax([0.55, 1.0], "y2", "F (N)"), yaxis2=ax(top, "x2"),
                   xaxis3=ax([0.0, 0.45], "y3", "e (m/s)"), yaxis3=ax(bottom, "x3", "F (N)"),
                   xaxis4=ax([0.55, 1.0], "y4"), yaxis4=dict(ax(bottom, "x4"), range=[0, 1.05]))


def stride_points(idx, max_points: int, *values) -> np.ndarray:
    """Every k-th of the sample indices ``idx`` (at most about ``max_points``) plus, for each
    array of ``values``, the samples of ``idx`` where it is largest and smallest: a decimated
    scatter keeps the extent of its cloud."""
    idx = np.asarray(idx)
    if idx.size <= max_points:
        return idx
    ends = [idx[f(np.asarray(v)[idx])] for v in values for f in (np.argmin, np.argmax)]
    return np.union1d(idx[:: -(-idx.size // max_points)], np.asarray(ends, dtype=idx.dtype))


def cell_points(idx, x, y, x_range, y_range, cells) -> np.ndarray:
    """The samples of ``idx`` a scatter of markers needs on screen: the first (in time) of
    each occupied cell of a ``cells = (nx, ny)`` grid over ``x_range`` x ``y_range``, plus
    the first and last sample and those where ``x`` and ``y`` are largest and smallest, in
    time order.  With a cell the marker's size, every dropped marker lies in a cell a kept
    one covers: the cloud, its extent and its ends look the same, whatever the samples'
    density (10 s at 1 kHz go round the same orbit dozens of times)."""
    idx = np.asarray(idx)
    if idx.size <= 2:
        return idx
    xs, ys = np.asarray(x, float)[idx], np.asarray(y, float)[idx]
    (x0, x1), (y0, y1), (nx, ny) = x_range, y_range, cells
    cx = np.clip(((xs - x0) / (x1 - x0) * nx).astype(np.int64), 0, nx - 1)
    cy = np.clip(((ys - y0) / (y1 - y0) * ny).astype(np.int64), 0, ny - 1)
    _, first = np.unique(cx * ny + cy, return_index=True)
    ends = [0, idx.size - 1, np.argmin(xs), np.argmax(xs), np.argmin(ys), np.argmax(ys)]
    return idx[np.union1d(first, ends)]


def phase_plane_figure(position_m, velocity_m_s, line_x, line_y, eps: float, w1: float,
                       w2: float, controller_on=None, max_points: int = 1500,
                       title: str = "Sliding-mode phase plane (Fig. 23)", phases=None,
                       at_limit=None) -> dict:
    """The (xs, xs') trajectory, the sliding line s = 0 and the guard band s = ±eps.

    Pass the *measured* position and velocity to draw the band where the guard acts (it acts
    on the measurements).  With ``phases`` (:func:`qcar_web.sliding.phase_labels`) the
    controller-on samples are coloured by phase: reaching, sliding, leaving; ``at_limit``
    (bool per sample) marks the samples with a phase current at its cap.  Drawn as markers
    (coloured by phase), each group keeps one sample per occupied screen cell of its
    marker's size on a :data:`PHASE_PLANE_PX` plot (:func:`cell_points`); every group is
    then decimated to about ``max_points`` points, its extreme samples kept
    (:func:`stride_points`).
    """
    y = np.asarray(position_m, float)
    yd = np.asarray(velocity_m_s, float)
    if y.size < 2 or not _finite(y, yd, line_x, line_y):
        return empty_figure("No finite trajectory to draw.", title)
    on = np.ones(y.size, bool) if controller_on is None else np.asarray(controller_on, bool)
    span = max(float(np.max(np.abs(y))), 1e-6) * 1e3 * 1.1
    vspan = max(float(np.max(np.abs(yd))), 1e-6) * 1.1

    def shown(mask, marker_px):
        idx = np.flatnonzero(mask)
        if marker_px:
            idx = cell_points(idx, y * 1e3, yd, (-span, span), (-vspan, vspan),
                              (PHASE_PLANE_PX[0] // marker_px, PHASE_PLANE_PX[1] // marker_px))
        return stride_points(idx, max_points, y, yd) if idx.size else idx
    traces = []
    if phases is None:
        groups = ((on, "controller on", _C["purple"]), (~on, "controller off", "#999"))
    else:
        from ...sliding import LEAVING, OFF, PHASE_NAMES, REACHING, SLIDING
        ph = np.asarray(phases)
        groups = ((ph == OFF, "controller off", "#bbb"),
                  *((ph == k, PHASE_NAMES[k], c) for k, c in
                    ((REACHING, _C["blue"]), (SLIDING, _C["green"]), (LEAVING, _C["orange"]))))
    for mask, name, color in groups:
        idx = shown(mask, None if phases is None else 3)
        if idx.size:
            if phases is None:
                traces.append(_line(y[idx] * 1e3, yd[idx], name, color, 1.0))
            else:
                traces.append(dict(type="scatter", mode="markers", name=name,
                                   x=_f32(y[idx] * 1e3), y=_f32(yd[idx]),
                                   marker=dict(size=3, color=color)))
    if at_limit is not None:
        idx = shown(np.asarray(at_limit, bool) & on, 5)
        if idx.size:
            traces.append(dict(type="scatter", mode="markers", name="force at the limit",
                               x=_f32(y[idx] * 1e3), y=_f32(yd[idx]),
                               marker=dict(size=5, color="rgba(0,0,0,0)", opacity=0.5,
                                           line=dict(color=_C["vermillion"], width=0.7))))
    lx = np.asarray(line_x, float)
    traces.append(_line(lx * 1e3, line_y, "s = 0", _C["vermillion"], 2.5))
    for sgn in (1.0, -1.0):
        traces.append(_line(lx * 1e3, (sgn * eps - w1 * lx) / w2, "s = ±eps", _C["vermillion"], 1.0,
                            "dot", showlegend=sgn > 0, legendgroup="eps"))
    extra = {} if phases is None else dict(    # the legend at the figure's foot, below "xs"
        legend=dict(orientation="h", yref="container", yanchor="bottom", y=0.0, x=0),
        margin=dict(l=60, r=20, t=60, b=150))
    return _figure(traces, title, hovermode="closest",
                   xaxis=dict(_AXIS, title=_axis_title(text="xs (mm)"), range=[-span, span]),
                   yaxis=dict(_AXIS, title=_axis_title(text="xs' (m/s)"), range=[-vspan, vspan]),
                   **extra)


def compare_figure(runs, colors: dict | None = None,
                   title: str = "Every controller, same scenario") -> dict:
    """Overlaid xs' responses; ``runs``: ``(key, label, t_s, v_m_s)`` (skips non-finite ones);
    ``colors``: each kind's colour by key (:mod:`.kinds`)."""
    traces, colors = [], colors or {}
    for key, label, t, v in runs:
        if t is None or len(t) < 2 or not _finite(t, v):
            continue
        traces.append(_tline(t, v, label, colors.get(key), 1.3,
                             columns=COLUMNS // 2))
    if not traces:
        return empty_figure("No controller produced a finite run.", title)
    return _figure(traces, title, xaxis=dict(_AXIS, title=_axis_title(text="time (s)")),
                   yaxis=dict(_AXIS, title=_axis_title(text="xs' (m/s)")))


# --- studies -----------------------------------------------------------------------------------
def _valid_points(series):
    """``(x, attenuation, peak current, fraction at limit)`` of the valid, finite points."""
    x = np.asarray(series.get("x", ()), float)
    cols = [np.asarray(series.get(c, ()), float)
            for c in ("attenuation_pct", "peak_current_a", "fraction_at_limit")]
    valid = np.asarray(series.get("valid", ()), bool)
    if any(c.shape != x.shape for c in cols) or valid.shape != x.shape:
        return (np.zeros(0),) * 4
    ok = valid & np.isfinite(x) & np.isfinite(cols[0]) & np.isfinite(cols[1]) & \
        np.isfinite(cols[2])
    return x[ok], cols[0][ok], cols[1][ok], cols[2][ok]


def valid_x(series) -> list[float]:
    """The x values (float64, as run) of the points a study plot draws, in drawing order."""
    return [float(v) for v in _valid_points(series)[0]]


#: Smallest span of a study's attenuation axis, percentage points: a change of a fraction of
#: a point is drawn as the flat line it is, not stretched into a cliff.
MIN_SPAN_PCT = 10.0


def span_range(values, min_span: float = MIN_SPAN_PCT, pad: float = 0.08) -> list[float]:
    """Axis range ``[low, high]`` holding ``values`` with ``pad`` of margin, at least
    ``min_span`` wide (centred on the data when it is narrower)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return [0.0, min_span]
    lo, hi = float(v.min()), float(v.max())
    margin = pad * (hi - lo)
    lo, hi = lo - margin, hi + margin
    if hi - lo < min_span:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    return [lo, hi]


def _marker(x, y, name, symbol, color, size, text, xaxis="x", yaxis="y") -> dict:
    """A one-point marker trace (plain lists: a click on it can be moved by the page)."""
    return dict(type="scatter", mode="markers", x=[float(x)], y=[float(y)], name=name,
                marker=dict(symbol=symbol, color=color, size=size,
                            line=dict(color="#222", width=1)),
                xaxis=xaxis, yaxis=yaxis, hovertemplate=text + "<extra></extra>")


def invalid_points(series_list, x_label: str) -> list[str]:
    """One sentence per point left out of a study plot (design failed, diverged, unstable)."""
    out = []
    for s in series_list:
        x = s.get("x", ())
        for i, ok in enumerate(s.get("valid", ())):
            if ok and all(np.isfinite(float(s[c][i])) for c in
                          ("attenuation_pct", "peak_current_a", "fraction_at_limit")):
                continue
            reason = (s.get("reason") or [""] * len(x))[i] or "no valid result"
            who = f"{s['label']}, " if len(series_list) > 1 else ""
            out.append(f"{who}{x_label} = {float(x[i]):.4g}: {reason}")
    return out


def sweep_figure(series, x_label: str, title: str, log_x: bool = False,
                 limit_a: float | None = 4.0, current: dict | None = None) -> dict:
    """A one-parameter study: attenuation (top) and peak phase current (bottom) against it.

    ``series``: ``{"label", "x", "attenuation_pct", "peak_current_a", "fraction_at_limit",
    "valid", "reason"}`` (lists); invalid or non-finite points are omitted (see
    :func:`invalid_points`).  ``current``: the current design's ``{"x", "valid",
    "attenuation_pct", "peak_current_a"}`` (marked with a diamond, trace 2), the best point
    is marked with a star (trace 3).  The attenuation axis is at least :data:`MIN_SPAN_PCT`
    points tall (:func:`span_range`); the current axis starts at 0.
    """
    x, att, peak, frac = _valid_points(series)
    n_bad = len(series.get("x", ())) - x.size
    if n_bad:
        title = f"{title} ({n_bad} invalid point{'s' if n_bad > 1 else ''} omitted)"
    if x.size == 0:
        return empty_figure("No valid point in this study.", title)
    hover = "%{x:.4g}: %{y:.1f} %<extra></extra>"
    traces = [dict(type="scatter", mode="lines+markers", x=_f32(x), y=_f32(att),
                   name="attenuation", line=dict(color=_C["blue"], width=2),
                   hovertemplate=hover),
              dict(type="scatter", mode="lines+markers", x=_f32(x), y=_f32(peak),
                   name="peak phase current", line=dict(color=_C["vermillion"], width=2),
                   customdata=_f32(100.0 * frac), xaxis="x2", yaxis="y2",
                   hovertemplate="%{x:.4g}: %{y:.2f} A, at the limit %{customdata:.0f} % "
                                 "of the time<extra></extra>")]
    shown = list(att)
    cur = current if isinstance(current, dict) else None
    if cur is not None and cur.get("valid") and all(
            np.isfinite(float(cur.get(k, np.nan))) for k in ("x", "attenuation_pct")):
        traces.append(_marker(cur["x"], cur["attenuation_pct"], "current design", "diamond",
                              _C["yellow"], 13, f"current design: {float(cur['x']):.4g}: "
                              f"{float(cur['attenuation_pct']):.1f} %"))
        shown.append(float(cur["attenuation_pct"]))
    else:
        traces.append(dict(type="scatter", mode="markers", x=[], y=[], name="current design",
                           showlegend=False))
    ib = int(np.argmax(att))
    traces.append(_marker(x[ib], att[ib], "best point", "star", _C["green"], 16,
                          f"best: {x[ib]:.4g}: {att[ib]:.1f} %"))
    shapes, notes = [], []
    if cur is not None and np.isfinite(float(cur.get("x", np.nan))):
        shapes.append(_vline(float(cur["x"]), color=MARK_COLOR, dash="dash", width=1.0))
    if limit_a:
        shapes.append(_hline(limit_a, "y2", DESIGN_LIMIT_COLOR, xref="x2 domain", width=1.5))
        notes.append(dict(x=1.0, xref="x2 domain", y=limit_a, yref="y2", xanchor="right",
                          yanchor="bottom", showarrow=False, font=dict(color=DESIGN_LIMIT_COLOR),
                          text=f"design limit {limit_a:g} A"))
    layout = _two_rows(log_x=log_x, xtitle=x_label,
                       ytitles=("attenuation (%)", "peak current (A)"))
    layout["yaxis2"]["rangemode"] = "tozero"
    layout["yaxis"]["range"] = span_range(shown)
    return _figure(traces, title, shapes=shapes, annotations=notes, hovermode="closest",
                   **layout)


def frequency_figure(series_list, title: str = "Attenuation against road frequency",
                     current_x: float | None = None) -> dict:
    """Attenuation against cam frequency, one line per controller in its ``color`` (invalid
    points omitted);
    each line's best point starred, the current road frequency ``current_x`` (Hz) a dashed
    line; the attenuation axis at least :data:`MIN_SPAN_PCT` points tall."""
    traces, n_bad, stars, shown = [], 0, [], []
    for s in series_list:
        x, att, peak, _ = _valid_points(s)
        n_bad += len(s.get("x", ())) - x.size
        if x.size == 0:
            continue
        traces.append(dict(type="scatter", mode="lines+markers", x=_f32(x), y=_f32(att),
                           name=s["label"], customdata=_f32(peak),
                           line=dict(color=s.get("color"), width=2),
                           hovertemplate=f"{s['label']}: %{{y:.1f}} % at %{{x:.2f}} Hz, peak "
                                         f"%{{customdata:.2f}} A<extra></extra>"))
        ib = int(np.argmax(att))
        shown += list(att)
        stars.append(_marker(x[ib], att[ib], f"best, {s['label']}", "star",
                             s.get("color") or _C["green"], 15,
                             f"best for {s['label']}: {att[ib]:.1f} % at {x[ib]:.2f} Hz"))
    if n_bad:
        title = f"{title} ({n_bad} invalid point{'s' if n_bad > 1 else ''} omitted)"
    if not traces:
        return empty_figure("No valid point in this study.", title)
    shapes = []
    if current_x is not None and np.isfinite(float(current_x)):
        shapes.append(_vline(float(current_x), color=MARK_COLOR, dash="dash", width=1.0))
    return _figure(traces + stars, title, hovermode="closest", shapes=shapes,
                   xaxis=dict(_AXIS, title=_axis_title(text="road (cam) frequency (Hz)")),
                   yaxis=dict(_AXIS, title=_axis_title(text="attenuation (%)"),
                              range=span_range(shown)))


def autotune_figure(before: dict, after: dict, limit_a: float = 4.0,
                    title: str = "Auto-tune: current design against the tuned one",
                    sweep_best: dict | None = None) -> dict:
    """Attenuation and peak phase current before and after the auto-tune (bars).

    ``before`` / ``after`` / ``sweep_best`` (the best point of the sweep that seeded the
    search, optional): ``{"attenuation_pct", "peak_current_a", "valid"}``; a point that is
    invalid or not finite is drawn as missing, with a note.
    """
    names, att, peak, missing = [], [], [], []
    bars = [("current design", before)]
    if sweep_best is not None:
        bars.append(("best sweep point", sweep_best))
    bars.append(("auto-tuned", after))
    for name, p in bars:
        a, i = float(p.get("attenuation_pct", np.nan)), float(p.get("peak_current_a", np.nan))
        if p.get("valid") and np.isfinite(a) and np.isfinite(i):
            names.append(name)
            att.append(a)
            peak.append(i)
        else:
            missing.append(name)
    if missing:
        title = f"{title} (no valid result for: {', '.join(missing)})"
    if not names:
        return empty_figure("Neither design gives a valid, stable run.", title)
    traces = [dict(type="bar", x=names, y=_f32(att), name="attenuation (%)",
                   marker=dict(color=_C["blue"]), hovertemplate="%{y:.1f} %<extra></extra>"),
              dict(type="bar", x=names, y=_f32(peak), name="peak current (A)",
                   marker=dict(color=_C["vermillion"]), xaxis="x2", yaxis="y2",
                   hovertemplate="%{y:.2f} A<extra></extra>")]
    shapes = ([_hline(limit_a, "y2", DESIGN_LIMIT_COLOR, xref="x2 domain", width=1.5)]
              if limit_a else [])

    def ax(dom, anchor, text=""):
        return dict(_AXIS, domain=dom, anchor=anchor, title=_axis_title(text=text))
    return _figure(traces, title, shapes=shapes, hovermode="closest", barmode="group",
                   xaxis=ax([0.0, 0.45], "y"), yaxis=ax([0.0, 1.0], "x", "attenuation (%)"),
                   xaxis2=ax([0.55, 1.0], "y2"), yaxis2=ax([0.0, 1.0], "x2", "peak current (A)"))


#: The Data tab's figure: height of one channel's panel and of the rest (title, legend,
#: time axis), px; the figure's height grows with the channels so every panel stays readable.
RECORD_PANEL_PX, RECORD_FRAME_PX = 150, 190


def record_figure(panels, title: str = "Measured record beside the simulated run") -> dict:
    """One row per channel: the simulated run (``simulated``) and the record (``measured``).

    ``panels``: dicts ``{"label", "unit", "t_sim", "y_sim", "t_rec", "y_rec", "rms"}`` (the
    record's time already aligned).  Each row has its own y-axis; its name, unit and RMS
    error are one horizontal line above the row (a rotated axis title does not fit a short
    panel), and the figure is :data:`RECORD_PANEL_PX` per row tall (``layout.height``).
    """
    panels = [p for p in panels if _finite(p["t_sim"], p["y_sim"], p["t_rec"], p["y_rec"])]
    if not panels:
        return empty_figure("No channel of the record could be drawn.", title)
    n = len(panels)
    height = RECORD_FRAME_PX + RECORD_PANEL_PX * n
    top_px = 110                             # the title, the legend, then the first label
    plot_px = height - top_px - 50
    gap = min(0.3, 34.0 / plot_px)          # room for one line of label between rows
    h = (1.0 - gap * (n - 1)) / n
    traces, layout, notes = [], {}, []
    for i, p in enumerate(panels):
        ax = "" if i == 0 else str(i + 1)
        top = 1.0 - i * (h + gap)
        xs, ys = downsample_minmax(np.asarray(p["t_sim"], float), np.asarray(p["y_sim"], float))
        xr, yr = downsample_minmax(np.asarray(p["t_rec"], float), np.asarray(p["y_rec"], float))
        first = i == 0
        traces.append(_line(xs, ys, "simulated", _C["blue"], 1.5, xaxis=f"x{ax}",
                            yaxis=f"y{ax}", legendgroup="simulated", showlegend=first))
        traces.append(_line(xr, yr, "measured", _C["vermillion"], 1.2, xaxis=f"x{ax}",
                            yaxis=f"y{ax}", legendgroup="measured", showlegend=first,
                            opacity=0.8))
        layout[f"xaxis{ax}"] = dict(_AXIS, anchor=f"y{ax}", showticklabels=i == n - 1,
                                    title=dict(text="time (s)" if i == n - 1 else ""),
                                    **({} if first else {"matches": "x"}))
        layout[f"yaxis{ax}"] = dict(_AXIS, domain=[max(0.0, top - h), top], nticks=4)
        notes.append(dict(text=f"{p['label']} ({p['unit']}), RMS error {p['rms']:.3g}",
                          x=0, xref="paper", xanchor="left", y=top, yref="paper",
                          yanchor="bottom", showarrow=False, font=dict(size=AXIS_TITLE_PX)))
    legend = dict(_BASE_LAYOUT["legend"], y=1.0 + gap, yanchor="bottom")
    return _figure(traces, title, height=height, annotations=notes, legend=legend,
                   margin=dict(_BASE_LAYOUT["margin"], t=top_px), **layout)


def _histogram_bars(values, bins: int = 40) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin centres, counts and widths of the finite ``values`` (the bars travel, not the
    samples)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    lo, hi = float(v.min()), float(v.max())
    if hi - lo < 1e-9 * max(1.0, abs(hi)):
        lo, hi = lo - 0.5, hi + 0.5
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    return 0.5 * (edges[:-1] + edges[1:]), counts.astype(float), np.diff(edges)


def robustness_figure(attenuation_pct, peak_current_a, envelope, current_limit_a: float,
                      min_attenuation_pct: float,
                      title: str = "Robustness over the drawn beds") -> dict:
    """Histograms of the attenuation and the whole-run peak current with the requirement
    lines (top row), and the loop's Bode envelope over the samples (bottom row: min-max band,
    median, the nominal loop), or a note for a nonlinear design."""
    traces, shapes, notes = [], [], []
    for k, (vals, label, req, color) in enumerate((
            (attenuation_pct, "attenuation (%)", min_attenuation_pct, _C["blue"]),
            (peak_current_a, "whole-run peak current (A)", current_limit_a, _C["vermillion"]))):
        ax = "" if k == 0 else "2"
        x, c, w = _histogram_bars(vals)
        traces.append(dict(type="bar", x=_f32(x), y=_f32(c), width=_f32(w), name=label,
                           marker=dict(color=color), xaxis=f"x{ax}", yaxis=f"y{ax}",
                           showlegend=False))
        if np.isfinite(req):
            shapes.append(_vline(float(req), xref=f"x{ax}", color="#333", dash="dash",
                                 yref=f"y{ax} domain"))
    layout = dict(
        xaxis=dict(_AXIS, domain=[0.0, 0.45], anchor="y", title=dict(text="attenuation (%)")),
        yaxis=dict(_AXIS, domain=[0.6, 1.0], title=dict(text="samples")),
        xaxis2=dict(_AXIS, domain=[0.55, 1.0], anchor="y2",
                    title=dict(text="whole-run peak current (A)")),
        yaxis2=dict(_AXIS, domain=[0.6, 1.0], anchor="x2"),
        xaxis3=dict(_AXIS, type="log", domain=[0.0, 1.0], anchor="y3",
                    title=dict(text="frequency (rad/s)")),
        yaxis3=dict(_AXIS, domain=[0.0, 0.42], title=dict(text="|L| (dB)")),
        bargap=0.05)
    if envelope is not None:
        w = np.asarray(envelope["omega"], float)
        mag = np.asarray(envelope["mag_db"], float)
        nominal = np.asarray(envelope["nominal_mag_db"], float)
        if _finite(w, mag, nominal):
            traces.append(_line(w, mag[0], "min over samples", _C["sky"], 1.0, xaxis="x3",
                                yaxis="y3", hoverinfo="skip"))
            traces.append(_line(w, mag[2], "min-max over samples", _C["sky"], 1.0, xaxis="x3",
                                yaxis="y3", fill="tonexty", fillcolor="rgba(86,180,233,0.35)"))
            traces.append(_line(w, mag[1], "median", _C["blue"], 1.5, xaxis="x3", yaxis="y3"))
            traces.append(_line(w, nominal, "nominal bed", "#000", 1.5, dash="dash",
                                xaxis="x3", yaxis="y3"))
            shapes.append(_hline(0.0, yref="y3", xref="x3 domain"))
    else:
        notes.append(dict(text="Nonlinear design: no loop transfer function to draw.",
                          showarrow=False, x=0.5, y=0.2, xref="paper", yref="paper",
                          font=dict(color=_C["vermillion"])))
    return _figure(traces, title, shapes=shapes, annotations=notes, **layout)


def eps_study_figure(rows, title: str = "Sliding mode: the eps study (Figs. 20-22)",
                     current_eps=None) -> dict:
    """The eps study as one view: the velocity responses of every eps overlaid (top) and,
    against eps (bottom), the attenuation, the share on the surface, the time at the limit,
    the share of force power above 50 Hz (%, left) and the switching rate (1/s, right).  The
    responses go from blue (smallest eps) to red (largest); the legend names those two.
    ``rows``: dicts with ``eps``, ``valid``, ``t``, ``v`` and the figures of
    :func:`qcar_web.sliding.run_figures` (invalid rows are left out)."""
    good = [r for r in rows if r.get("valid") and _finite(r["t"], r["v"])]
    if not good:
        return empty_figure("No eps gave a finite run.", title)
    eps = np.array([r["eps"] for r in good])
    lo, hi = float(eps.min()), float(eps.max())
    traces = []
    for k, r in enumerate(good):
        frac = 0.0 if hi == lo else (r["eps"] - lo) / (hi - lo)
        color = f"rgb({int(40 + 200 * frac)},{int(90 + 60 * (1 - frac))},{int(200 - 150 * frac)})"
        traces.append(_line(np.asarray(r["t"]), np.asarray(r["v"]), f"eps {r['eps']:g}", color,
                            1.0, showlegend=k in (0, len(good) - 1)))

    def series(key, scale=100.0):
        return np.array([np.nan if r.get(key) is None else scale * r[key] for r in good])
    for key, name, color, scale, axis in (
            ("attenuation_pct", "attenuation (%)", _C["black"], 1.0, "y2"),
            ("fraction_on_surface", "on the surface (%)", _C["green"], 100.0, "y2"),
            ("fraction_at_limit", "at the current cap (%)", _C["vermillion"], 100.0, "y2"),
            ("hf_force_fraction", "force power > 50 Hz (%)", _C["orange"], 100.0, "y2"),
            ("switching_rate_hz", "switching rate (1/s, right)", _C["blue"], 1.0, "y3")):
        traces.append(dict(type="scatter", mode="lines+markers", name=name, x=_f32(eps),
                           y=_f32(series(key, scale)), line=dict(color=color, width=1.5,
                                                                  dash="dot" if axis == "y3"
                                                                  else None),
                           xaxis="x2", yaxis=axis))
    shapes = [] if current_eps is None else [_vline(current_eps, "x2", "#555", yref="y2 domain")]
    return _figure(traces, title, shapes=shapes, hovermode="closest",
                   legend=dict(orientation="h", yanchor="top", y=-0.2, x=0),
                   margin=dict(l=60, r=60, t=60, b=120),
                   xaxis=dict(_AXIS, domain=[0, 1], anchor="y", title=_axis_title(text="time (s)")),
                   yaxis=dict(_AXIS, domain=[0.64, 1.0], anchor="x",
                              title=_axis_title(text="xs' (m/s)")),
                   xaxis2=dict(_AXIS, domain=[0, 0.92], anchor="y2",
                               title=_axis_title(text="eps")),
                   yaxis2=dict(_AXIS, domain=[0.0, 0.4], anchor="x2",
                               title=_axis_title(text="%")),
                   yaxis3=dict(_AXIS, overlaying="y2", side="right", anchor="x2",
                               title=_axis_title(text="1/s"), showgrid=False))


# --- the class room ------------------------------------------------------------------------------
def class_scatter_figure(points, names: bool = False,
                         title: str = "The class's snapshot") -> dict:
    """The class's designs at a snapshot: attenuation against the whole run's peak phase
    current, one point per student (``points``: ``{"name", "attenuation_pct", "peak_a"}``);
    names shown only when ``names`` (:func:`plain_text`: a name is text, never markup)."""
    ok = [p for p in points or () if isinstance(p.get("attenuation_pct"), (int, float))
          and isinstance(p.get("peak_a"), (int, float))
          and math.isfinite(p["attenuation_pct"]) and math.isfinite(p["peak_a"])]
    if not ok:
        return empty_figure("No student's page has reported figures yet: take the snapshot "
                            "again in a moment.", title)
    x = np.array([p["peak_a"] for p in ok], float)
    y = np.array([p["attenuation_pct"] for p in ok], float)
    labels = [plain_text(str(p.get("name", ""))[:24]) for p in ok]
    trace = {"type": "scatter", "x": x, "y": y, "mode": "markers+text" if names else "markers",
             "marker": {"size": 12, "color": _C["blue"], "line": {"width": 1, "color": "#fff"}},
             "text": labels if names else None, "textposition": "top center",
             "hovertext": labels if names else None,
             "hoverinfo": "x+y+text" if names else "x+y", "name": "students"}
    return _figure([trace], f"{title}: {len(ok)} student{'s' if len(ok) != 1 else ''}",
                   xaxis=dict(_AXIS, title=_axis_title(text="peak phase current (A)")),
                   yaxis=dict(_AXIS, title=_axis_title(text="attenuation (%)")),
                   showlegend=False)


def inloop_figure(t_s, runs, controller_on=None, title="") -> dict:
    """The controller in the loop over the simulated run: the sprung-mass velocity of each
    run, ``runs`` = ``((name, xs' m/s, dash), ...)`` on one time vector; the controller-on
    span shaded."""
    t = np.asarray(t_s, dtype=float)
    step = _fixed_rate(t)
    colors = (_C["blue"], _C["orange"], _C["green"], _C["purple"])
    traces = [_tline(t, np.asarray(y, dtype=float), name, colors[i % len(colors)],
                     width=2.0 if i == 0 else 1.5, dash=dash, step_s=step)
              for i, (name, y, dash) in enumerate(runs)]
    shapes = []
    if controller_on is not None and len(t) and np.any(controller_on):
        on = np.flatnonzero(np.asarray(controller_on))
        shapes.append(_vrect(float(t[on[0]]), float(t[on[-1]]), _C["green"], opacity=0.08))
    return _figure(traces, title, shapes=shapes,
                   xaxis=dict(_AXIS, title=_axis_title("time (s)")),
                   yaxis=dict(_AXIS, title=_axis_title("sprung-mass velocity xs' (m/s)")),
                   legend=dict(orientation="h", y=-0.18))
