"""Designing on the plots: the loop views, handle drags and clicks as parameter changes,
undo/redo history and pinned candidate designs.  Pure (no Dash): plain dicts and strings.

Every change made here goes back through the dashboard's one state path: the callbacks
turn the new design into a link (:func:`query_for`) and set the page's URL, whose callback
(:func:`.views.sync_state`) cleans it (clamping with a notice), moves the controls and
updates the design store.  So a drag, a click, an undo or a pin load changes the control,
the URL and every view exactly as typing the value would.

History and pins hold designs as links without the tab (``?controller=...&ll-z2=...``):
short, validated on the way back in, and already the form a design travels in.
"""
from __future__ import annotations

import json
import math
import unicodedata
from urllib.parse import parse_qsl, urlencode

from ... import analysis, loci
from ...kinds import KINDS
from ...params import ALL_PARAMS, clean_controller, clean_params, controller_from_params, params_key
from ...plant import QuarterCar
from ...validation import loads_bounded
from ..kinds import UI_KINDS
from ..plots import figures as fg
from ..plots import loopviews as lv
from ..plots.handles import moved_handles
from . import state

#: Undo steps kept.
HISTORY_LIMIT = 50
#: Changes of one and the same parameter closer together than this (s) are one undo step:
#: a slider dragged through twenty values is undone in one click, as in any editor.
COALESCE_S = 1.0
#: Pinned designs kept.
MAX_PINS = 6
#: Longest pin name, characters.
MAX_PIN_NAME = 40
#: The link parameter carrying the pins of a shared link.
PINS_PARAM = state.PINS_PARAM
DESIGN_ERRORS = (ValueError, ArithmeticError, ZeroDivisionError)


def clean_view(view) -> str:
    """A valid ``loop-view`` value (the default for anything else)."""
    return view if isinstance(view, str) and view in lv.LOOP_VIEWS else lv.DEFAULT_VIEW


def query_for(controller, params) -> str:
    """The design as a link query (no tab): what history and pins store."""
    key, _ = clean_controller(controller)
    p, _ = clean_params(params)
    return state.to_query(key, p)


def with_tab(query: str, tab) -> str:
    """``query`` with the tab parameter of ``tab`` (left out for the default tab)."""
    key, params, _ = state.from_query(query)
    return state.to_query(key, params, tab=tab if tab in state.TABS else None)


# --- the loop views -----------------------------------------------------------------------------
def loop_view(view: str, dkey: tuple, reqs: tuple = (), part: str = "view") -> dict:
    """The figure of a non-Bode loop view for the design ``dkey`` (:func:`views.design_key`).

    ``reqs``: ``(pm_min_deg, gm_min_db)`` for the Nichols chart's forbidden region.  Returns
    ``{"figure", "handles", "clicks"}`` (:mod:`.loopviews`); never raises: a design that
    cannot be analysed gives an empty figure with the reason.  ``part="ghost"``: only what
    the design adds to that view as a pinned design, ``{"traces": [...]}``
    (:func:`pin_ghost`), memoized by the same wrapper as the views.
    """
    view = clean_view(view)
    key, params = dkey[0], dict(dkey[1:])
    if part == "ghost":
        return {"traces": pin_ghost(view, key, params)}
    pm, gm = [*(_num(v) for v in tuple(reqs)[:2]), None, None][:2]
    pm = ALL_PARAMS["req-pm-min"].default if pm is None else pm
    gm = ALL_PARAMS["req-gm-min"].default if gm is None else gm
    try:
        ctrl = controller_from_params(key, params)
        plant = QuarterCar()
        ui = UI_KINDS[key]
        if not ui.kind.is_linear():
            return lv.no_loop(ui.noun)
        loop = _continuous_loop(key, ctrl, plant)
        if view in ("pz", "rlocus"):
            if ui.s_plane_view is not None:
                return ui.s_plane_view(view, ctrl, plant)
            return lv.closed_loop_view(loop, plant, f"Closed-loop poles of the {ui.noun} loop")
        loop_d = None if ui.discrete_loop is None else ui.discrete_loop(ctrl, plant)
        if view == "nyquist":
            out = lv.nyquist_view(loop, loop_d)
            out.pop("nyquist", None)
            return out
        return lv.nichols_view(loop, loop_d, pm, gm)
    except (*DESIGN_ERRORS, TypeError) as exc:
        return {"figure": fg.empty_figure(f"No {view} view for this design: {exc}"),
                "handles": [], "clicks": {}}


def _continuous_loop(key: str, ctrl, plant: QuarterCar):
    """The linear controller's continuous loop, the one the design runs (the LQ servo's as
    its model, a or b)."""
    return KINDS[key].loop_of_design(ctrl, plant)[1]


def pin_ghost(view: str, key: str, params: dict) -> list[dict]:
    """The traces a pinned design adds to the loop view ``view`` (unnamed: the caller names
    them for the pin): its closed-loop poles on the s-plane views (``pz``, ``rlocus``; for the
    LQ servo its state-feedback and estimator poles, the closed loop's by separation), its
    continuous loop's curve on ``nyquist`` and ``nichols``.  ``[]`` for ``bode`` (its ghosts
    come with the evaluation), a nonlinear controller or a design that cannot be analysed."""
    ui = UI_KINDS.get(key)
    if view == "bode" or ui is None or not ui.kind.is_linear():
        return []
    try:
        ctrl = controller_from_params(key, params)
        plant = QuarterCar()
        if ui.pin_poles is not None and view in ("pz", "rlocus"):
            return lv.pole_ghost(ui.pin_poles(ctrl, plant))
        loop = _continuous_loop(key, ctrl, plant)
        if view in ("pz", "rlocus"):
            return lv.pole_ghost(analysis.closed_loop_poles(loop))
        return lv.nyquist_ghost(loop) if view == "nyquist" else lv.nichols_ghost(loop)
    except (*DESIGN_ERRORS, TypeError):
        return []


# --- drags and clicks -> a new design -----------------------------------------------------------
def _raw_float(spec, value: float):
    """The value as the link will carry it: a float rounded to 5 significant digits."""
    return float(f"{value:.5g}") if spec.kind == "float" else value


def moves_to_params(relayout, handles, controller, params, view: str = "pz",
                    loop_view_fn=None) -> dict:
    """``{param id: new (unclamped) value}`` of a relayout that moved handles, else ``{}``.

    ``handles``: the handle shapes drawn (first in the figure's shapes).  A handle named for
    a float parameter takes the new x (a root's corner frequency on the log -Re axis); the
    lead-lag gain handle (``ll-gain``) takes the gain that makes |L| pass through the new
    point; an LQ pole-map handle (``lq-r``, ``lq-xi``) the weight whose path passes nearest
    the drop (:func:`lq_weight_at`, as a click there; ``view`` and ``loop_view_fn`` as
    there).  Out-of-range values are left for the state path to clamp (with its notice).
    """
    moved = moved_handles(relayout, handles if isinstance(handles, list) else [],
                          log_axes={"x"})
    key, _ = clean_controller(controller)
    p, _ = clean_params(params)
    out = {}
    for name, (x, y) in moved.items():
        spec = ALL_PARAMS.get(name)
        if spec is None or spec.kind != "float" or not (spec.field or "").strip():
            continue
        if name not in KINDS[key].param_ids:
            continue                     # a handle of another kind's view: a stale relayout
        if name == "ll-gain":
            try:
                value = lv.gain_from_bode_move(controller_from_params(key, p), x, y)
            except DESIGN_ERRORS:
                continue
        elif name in lv.LQ_WEIGHTS:
            value = lq_weight_at(key, p, name, x, y, view, loop_view_fn)
            if value is None:
                continue
        else:
            value = x
        if math.isfinite(value) and value > 0:
            out[name] = _raw_float(spec, value)
    return out


#: How a key press moves each kind of handle (:func:`handle_keys`), as :func:`moves_to_params`
#: reads the drop back: ``"x"`` (a root: the new x is the value), ``"gain"`` (the lead-lag
#: gain on |L|: the y in dB, 20 log10 of the gain's ratio), ``"path"`` (an LQ weight: a point
#: on the weight's drawn pole path).
HANDLE_MOVES = ("x", "gain", "path")


def handle_keys(handles, params) -> dict:
    """``{param id: {"label", "unit", "value", "min", "max", "log", "move"}}`` of the handle
    shapes ``handles``: what the page's keyboard handles (``assets/handle_keys.js``) need to
    move each one by arrow keys as a drag would (it writes the shape's new position, and the
    drop goes the drag's way, :func:`moves_to_params`) and to announce it.  ``params``: the
    cleaned design (the values the handles show)."""
    out = {}
    for shape in handles if isinstance(handles, list) else []:
        name = shape.get("name") if isinstance(shape, dict) else None
        spec = ALL_PARAMS.get(name) if isinstance(name, str) else None
        if spec is None or spec.kind != "float" or name not in params:
            continue
        move = "gain" if name == "ll-gain" else "path" if name in lv.LQ_WEIGHTS else "x"
        out[name] = {"label": spec.label, "unit": spec.unit, "value": float(params[name]),
                     "min": float(spec.min), "max": float(spec.max), "log": bool(spec.log),
                     "move": move}
    return out


def click_to_params(click, clicks: dict, controller, params, view: str = "pz",
                    loop_view_fn=None) -> dict:
    """``{param id: value}`` a click on a locus sets (``clickData`` of the loop graph).

    ``clicks``: trace index -> ``"gain"`` (the lead-lag root locus: the gain that puts a
    closed-loop pole at the clicked point, :func:`qcar_web.loci.gain_at_point`), an LQ weight
    (the pole map: the weight of its path at the clicked point, :func:`lq_weight_at`) or
    another parameter id whose value is the point's ``customdata``.  ``view`` and
    ``loop_view_fn``: as :func:`lq_weight_at`.
    """
    pts = click.get("points") if isinstance(click, dict) else None
    pt = pts[0] if isinstance(pts, list) and pts and isinstance(pts[0], dict) else None
    if pt is None or not isinstance(clicks, dict):
        return {}
    curve = pt.get("curveNumber")
    what = clicks.get(curve, clicks.get(str(curve))) if isinstance(curve, int) else None
    x, y = _num(pt.get("x")), _num(pt.get("y"))
    if what == "gain":
        key, _ = clean_controller(controller)
        if "ll-gain" not in KINDS[key].param_ids or x is None or y is None or x <= 0:
            return {}
        p, _ = clean_params(params)
        try:
            loop1 = loci.unit_gain_loop(QuarterCar(), controller_from_params(key, p))
            k = loci.gain_at_point(loop1, complex(-x, y))
        except DESIGN_ERRORS:
            return {}
        return {"ll-gain": _raw_float(ALL_PARAMS["ll-gain"], k)}
    if isinstance(what, str) and what in lv.LQ_WEIGHTS:
        v = None if x is None or y is None else lq_weight_at(controller, params, what, x, y,
                                                              view, loop_view_fn)
        return {} if v is None else {what: _raw_float(ALL_PARAMS[what], v)}
    if isinstance(what, str) and what in ALL_PARAMS:
        v = _num(pt.get("customdata"))
        return {} if v is None or v <= 0 else {what: _raw_float(ALL_PARAMS[what], v)}
    return {}


def lq_weight_at(controller, params, pid: str, x: float, y: float, view: str = "pz",
                 loop_view_fn=None) -> float | None:
    """The LQ weight ``pid`` (``"lq-r"``, ``"lq-xi"``) that a click at, or a handle dropped
    at, the pole-map point ``(x, y)`` sets (``x = -Re s``, ``y = Im s``): the weight whose
    path, as drawn, passes nearest (:func:`.loopviews.lq_weight_at`; it may lie past the
    range, for the state path to clamp with its notice).

    The paths are read back from the pole map ``view`` (``"pz"`` or ``"rlocus"``, both draw
    it) of ``loop_view_fn`` (the callbacks pass the memoized :func:`loop_view`, so a drop
    costs no design on any worker; default: :func:`loop_view` itself).  None when the design
    is not an LQ servo that can be designed, or the point is off the plane.
    """
    key, _ = clean_controller(controller)
    x, y = _num(x), _num(y)
    if pid not in lv.LQ_WEIGHTS or pid not in KINDS[key].param_ids or x is None or y is None:
        return None
    p, _ = clean_params(params)
    view = view if view in ("pz", "rlocus") else "pz"
    out = (loop_view_fn or loop_view)(view, params_key(key, p),
                                      (p["req-pm-min"], p["req-gm-min"]))
    return lv.lq_weight_at(lv.view_branches(out), pid, x, y)


def _num(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v) if math.isfinite(v) else None


def changed_query(controller, params, changes: dict) -> str | None:
    """The link of the design with ``changes`` applied (values as given: the state path
    clamps them), or None when there are none."""
    if not changes:
        return None
    key, _ = clean_controller(controller)
    p, _ = clean_params(params)
    items = [("controller", key)] + [(pid, repr(float(v)) if isinstance(v, float) else str(v))
                                     for pid, v in {**_non_default(p), **changes}.items()]
    return "?" + urlencode(items)


def _non_default(p: dict) -> dict:
    key_vals = dict(parse_qsl(state.to_query("leadlag", p).lstrip("?")))
    key_vals.pop("controller", None)
    return key_vals


# --- undo / redo --------------------------------------------------------------------------------
def _clean_history(h) -> dict:
    h = h if isinstance(h, dict) else {}

    def qs(v):
        return [q for q in v if isinstance(q, str) and len(q) <= state.MAX_QUERY_LEN][
            -HISTORY_LIMIT:] if isinstance(v, list) else []
    now = h.get("now")
    out = {"past": qs(h.get("past")), "future": qs(h.get("future"))[:HISTORY_LIMIT],
           "now": now if isinstance(now, str) and len(now) <= state.MAX_QUERY_LEN else None}
    key, t = h.get("key"), h.get("t")
    if isinstance(key, str) and len(key) <= 64 and isinstance(t, (int, float)) \
            and not isinstance(t, bool) and math.isfinite(t):
        out.update(key=key, t=float(t))
    return out


def _changed_key(before: str | None, after: str) -> str | None:
    """The one link parameter ``after`` changes against ``before``, or None (none or several)."""
    if before is None:
        return None
    a, b = dict(parse_qsl(before.lstrip("?"))), dict(parse_qsl(after.lstrip("?")))
    diff = [k for k in a.keys() | b.keys() if a.get(k) != b.get(k)]
    return diff[0] if len(diff) == 1 else None


def history_record(history, query: str, at_s: float | None = None) -> dict:
    """The history after the design became ``query`` (a new step unless it is the current
    one, e.g. the design an undo just restored); a new step clears the redo list.

    With ``at_s`` (the time of the change, s), a change of the same single parameter as the
    step before it, within :data:`COALESCE_S`, replaces that step instead of adding one.
    """
    h = _clean_history(history)
    if h["now"] == query:
        return h
    key = _changed_key(h["now"], query)
    stamp = {"key": key, "t": float(at_s)} if key is not None and at_s is not None else {}
    if stamp and h.get("key") == key and 0.0 <= at_s - h.get("t", -math.inf) <= COALESCE_S:
        return {"past": h["past"], "future": [], "now": query, **stamp}
    past = h["past"] + ([h["now"]] if h["now"] is not None else [])
    return {"past": past[-HISTORY_LIMIT:], "future": [], "now": query, **stamp}


def history_step(history, direction: str) -> tuple[dict, str | None]:
    """``(history, query to load or None)`` for ``"undo"`` or ``"redo"``."""
    h = _clean_history(history)
    if direction == "undo" and h["past"] and h["now"] is not None:
        return {"past": h["past"][:-1], "future": [h["now"], *h["future"]][:HISTORY_LIMIT],
                "now": h["past"][-1]}, h["past"][-1]
    if direction == "redo" and h["future"] and h["now"] is not None:
        return {"past": [*h["past"], h["now"]][-HISTORY_LIMIT:], "future": h["future"][1:],
                "now": h["future"][0]}, h["future"][0]
    return h, None


# --- pins ----------------------------------------------------------------------------------------
def clean_pins(pins) -> list[dict]:
    """Valid pins ``[{"name": str, "query": str}]``, at most :data:`MAX_PINS`."""
    out = []
    for p in pins if isinstance(pins, list) else []:
        if not isinstance(p, dict):
            continue
        q, name = p.get("query"), p.get("name")
        if not isinstance(q, str) or len(q) > state.MAX_QUERY_LEN or not q.startswith("?"):
            continue
        if isinstance(name, str):       # no control characters (line breaks, bidi marks)
            name = "".join(c for c in name[:4 * MAX_PIN_NAME]
                           if unicodedata.category(c)[0] != "C")
        name = " ".join(name.split())[:MAX_PIN_NAME] if isinstance(name, str) and \
            name.strip() else f"pin {len(out) + 1}"
        out.append({"name": name, "query": q})
        if len(out) == MAX_PINS:
            break
    return out


def add_pin(pins, controller, params) -> tuple[list[dict], str | None]:
    """``(pins, notice)`` with the design pinned (refused with a notice when full)."""
    pins = clean_pins(pins)
    if len(pins) >= MAX_PINS:
        return pins, f"Up to {MAX_PINS} designs can be pinned; remove one first."
    used = {p["name"] for p in pins}
    n = next(k for k in range(1, MAX_PINS + 2) if f"pin {k}" not in used)
    return [*pins, {"name": f"pin {n}", "query": query_for(controller, params)}], None


def pin_design(pin: dict) -> tuple[str, dict]:
    """``(controller, cleaned params)`` of a pin."""
    key, params, _ = state.from_query(pin.get("query", ""))
    return key, params


def pins_link(controller, params, pins, tab=None) -> str:
    """One link holding the design and every pin (``&pins=`` JSON), or the design alone
    when the pins do not fit :data:`state.MAX_QUERY_LEN`."""
    base = state.to_query(*_cd(controller, params), tab=tab if tab in state.TABS else None)
    pins = clean_pins(pins)
    if not pins:
        return base
    blob = json.dumps([[p["name"], p["query"]] for p in pins], separators=(",", ":"))
    link = base + "&" + urlencode({PINS_PARAM: blob})
    return link if len(link) <= state.MAX_QUERY_LEN else base


def _cd(controller, params):
    key, _ = clean_controller(controller)
    p, _ = clean_params(params)
    return key, p


def pins_from_query(search) -> list[dict] | None:
    """The pins a link carries (None when it carries none or they cannot be read)."""
    if not isinstance(search, str) or len(search) > state.MAX_QUERY_LEN:
        return None
    blob = dict(parse_qsl(search.lstrip("?"))).get(PINS_PARAM)
    if blob is None:
        return None
    try:            # bounded: nesting and number sizes checked before anything is built
        items = loads_bounded("the pins", blob, max_depth=3)
    except ValueError:
        return None
    if not isinstance(items, list):
        return None
    return clean_pins([{"name": it[0], "query": it[1]} for it in items
                       if isinstance(it, list) and len(it) == 2])


def pin_deltas(pin_measures, live_measures) -> list[str]:
    """The pin's readout against the live design: ``"attenuation 61.2 % (-3.4)"`` ..."""
    a = pin_measures if isinstance(pin_measures, dict) else {}
    b = live_measures if isinstance(live_measures, dict) else {}
    out = []
    for key, name, fmt, unit in (("att_pct", "attenuation", ".1f", " %"),
                                 ("current_peak_a", "peak current", ".2f", " A"),
                                 ("pm_deg", "PM", ".1f", "°"),
                                 ("travel_mm", "travel", ".1f", " mm")):
        x, y = _num(a.get(key)), _num(b.get(key))
        if x is None:
            continue
        d = "" if y is None else f" ({x - y:+{fmt}})"
        out.append(f"{name} {x:{fmt}}{unit}{d}")
    return out
