"""The Tune tab's design tools in Dash: loop-view selector, requirements and scorecard,
undo/redo, pinned designs, and the callbacks that turn drags and clicks into designs.

Layout pieces and callback registration only; the logic is in :mod:`.designtools`,
:mod:`.loopviews` and :mod:`qcar_web.requirements` (pure).  Every design change made here
sets the page's URL (``allow_duplicate``): the state callback then cleans the values
(clamping with a notice) and moves the controls, the store and every view.  Two clientside
callbacks (``assets/design_tools.js``) keep round trips off the wire: the first forwards a
relayout to the server only when it moved a handle shape, the second draws the linked
frequency cursor from one frequency view's hover on the others.
"""
from __future__ import annotations

from urllib.parse import urlencode

from dash import ALL, ClientsideFunction, Input, Output, State, ctx, dcc, html, no_update

from ... import requirements
from ...params import REQUIREMENT_PARAMS
from .. import ids
from ..kinds import UI_KINDS
from ..plots import figures as fg
from ..plots import loopviews as lv
from ..viewmodels import designtools as dt
from ..viewmodels import state
from ..viewmodels.htmljson import el

#: The loop graph's plotly config: shapes can be dragged (only the handles sit above the
#: plot's drag surface, :mod:`.loopviews`).
LOOP_GRAPH_CONFIG = dict(fg.GRAPH_CONFIG, edits={"shapePosition": True})


# --- layout -------------------------------------------------------------------------------------
def _req_control(spec) -> html.Div:
    cid = ids.param_id(spec.id)
    return html.Div([
        html.Label(f"{spec.label} ({spec.unit})", htmlFor=ids.dom_id(cid),
                   className="param-label", title=spec.tooltip),
        dcc.Input(id=cid, type="number", value=spec.default,
                  step="any", debounce=True, className="num", inputMode="decimal"),
    ], id=ids.param_box_id(spec.id), className="param req", title=spec.tooltip)


def requirements_panel() -> html.Fieldset:
    """The requirement number boxes (parameters ``req-*``: they change no run)."""
    return html.Fieldset([html.Legend("Requirements"),
                          *[_req_control(s) for s in REQUIREMENT_PARAMS]],
                         id=ids.REQUIREMENTS_PANEL, className="panel")


def loop_view_selector() -> dcc.RadioItems:
    return dcc.RadioItems(id=ids.LOOP_VIEW, value=lv.DEFAULT_VIEW, inline=True,
                          className="loop-view",
                          options=[{"label": lab, "value": v}
                                   for v, lab in zip(lv.LOOP_VIEWS, lv.VIEW_LABELS, strict=True)])


def tools_bar() -> html.Div:
    """Undo, redo, pin, the share link of the pins, and the pins' list."""
    return html.Div([
        html.Div([
            html.Button("Undo", id=ids.UNDO, n_clicks=0, disabled=True),
            html.Button("Redo", id=ids.REDO, n_clicks=0, disabled=True),
            html.Button("Pin this design", id=ids.PIN_DESIGN, n_clicks=0),
            html.A("Link with pins", id=ids.PINS_LINK, href="/", className="permalink"),
            html.Span(id=ids.PIN_NOTICE, className="pin-notice", **{"aria-live": "polite"}),
        ], className="toolbar design-tools"),
        pin_rows(),
        html.Div(id=ids.PIN_DELTAS, className="pin-deltas"),
    ])


def handle_keys_layer() -> list:
    """The loop graph's keyboard handles: a layer the page fills with one focusable slider
    per handle shape, over the shape (``assets/handle_keys.js``: Tab to one, arrows move it,
    Shift for fine steps, Home / End for the range's ends), and the live line announcing
    the moved handle's value.  Both are the page's alone (no Dash children)."""
    return [html.Div(id=ids.HANDLE_KEYS, className="handle-keys", role="group",
                     **{"aria-label": "Handles of the loop view"}),
            html.P(id=ids.HANDLE_ANNOUNCE, className="handle-announce",
                   **{"aria-live": "polite"})]


def stores() -> list:
    return [dcc.Store(id=ids.PINS_STORE, storage_type="local"),
            dcc.Store(id=ids.HISTORY_STORE), dcc.Store(id=ids.LOOP_TOOLS),
            dcc.Store(id=ids.HANDLE_MOVE), dcc.Store(id=ids.CURSOR_SINK),
            dcc.Store(id=ids.HANDLE_KEYS_SINK),
            dcc.Download(id=ids.DOWNLOAD_PIN)]


#: A scorecard row's verdict by its ``passed``: ``(word shown, class, data-pass)``.
VERDICTS = {True: ("pass", "pass", "true"), False: ("FAIL", "fail", "false"),
            None: ("n/a", "na", "na")}


def scorecard_table(rows) -> dict:
    """The scorecard: one row per requirement, ``data-pass="true"``/``"false"``/``"na"``
    (a measure the controller cannot have, :func:`requirements.applicable`: neutral, never
    FAIL), as the JSON of its html components (:func:`htmljson.el`: redrawn on every slider
    change)."""
    head = el("Tr", [el("Th", h) for h in ("requirement", "bound", "this design", "verdict")])
    body = []
    for r in rows:
        word, cls, flag = VERDICTS[None if r["passed"] is None else bool(r["passed"])]
        body.append(el("Tr", [el("Td", r["name"]), el("Td", r["bound_text"]),
                              el("Td", r["text"]), el("Td", word, className="verdict")],
                       id=f"score-{r['pid']}", className=cls, **{"data-pass": flag}))
    return el("Table", [el("Thead", head), el("Tbody", body)], className="scorecard-table")


def pin_rows() -> html.Ul:
    """The candidate list: :data:`designtools.MAX_PINS` fixed rows (hidden while empty), each
    a name box (renamed on Enter or leaving it) and load / export / remove buttons."""
    rows = [html.Li([
        dcc.Input(id=ids.pin_id(ids.PIN_NAME, i), value="", maxLength=dt.MAX_PIN_NAME,
                  className="pin-name", type="text"),
        html.Button("Load", id=ids.pin_id(ids.PIN_LOAD, i), n_clicks=0),
        html.Button("Export", id=ids.pin_id(ids.PIN_EXPORT, i), n_clicks=0),
        html.Button("Remove", id=ids.pin_id(ids.PIN_REMOVE, i), n_clicks=0),
    ], id=ids.pin_id(ids.PIN_ROW, i), className="pin", hidden=True)
        for i in range(dt.MAX_PINS)]
    return html.Ul(rows, id=ids.PINS, className="pins")


def pin_deltas(pins, deltas) -> list:
    """Each pin's readout against the live design, one line per pin (as JSON,
    :func:`htmljson.el`)."""
    if not pins:
        return [el("P", "No pinned designs: 'Pin this design' keeps the current one for "
                        "comparison (ghost traces on the response, current and loop views).",
                   className="pins-empty")]
    return [el("Ul", [el("Li", f"{p['name']} ({dt.pin_design(p)[0]}): "
                               + ("; ".join(d) or "cannot be run"))
                      for p, d in zip(pins, deltas, strict=True)])]


# --- what the evaluate callback draws ----------------------------------------------------------
def tune_outputs(out: dict, controller: str, params: dict, view, pins, evaluate_cached,
                 loop_view_cached, design_key) -> dict:
    """The Tune tab's figures with the loop view, requirements and pins applied.

    ``out``: the live design's cached :func:`views.evaluate`; ``evaluate_cached`` /
    ``loop_view_cached``: the memoized units; ``design_key``: :func:`views.design_key`.
    Returns ``{"loop", "response", "current", "detail", "scorecard", "pins", "tools"}``.
    """
    view = dt.clean_view(view)
    measures = out.get("measures") or {}
    dkey = design_key(controller, params)
    if view == "bode":
        point = measures.get("gain_handle")          # computed once with the design's loop
        ui = UI_KINDS.get(controller)
        lv_out = lv.bode_tools(out["loop"], ui.bode_handles if ui and point else None, None,
                               params["req-pm-min"], point=point)
    else:
        lv_out = loop_view_cached(view, dkey, (params["req-pm-min"], params["req-gm-min"]))
    loop = lv_out["figure"]
    if isinstance(loop.get("layout"), dict):
        loop = {"data": loop["data"], "layout": dict(
            loop["layout"], meta={"freq": "x" if view == "bode" else
                                  "customdata" if view in ("nyquist", "nichols") else ""})}
    response = lv.attenuation_requirement(out["response"], params["req-att-min"],
                                          measures.get("windows"))
    current = lv.current_requirement(out["current"], params["req-current-max"],
                                     measures.get("current_peak_a"))
    detail = out["detail"]
    ui = UI_KINDS.get(controller)
    if detail is not None and ui is not None and ui.detail_is_sensitivity:
        detail = lv.sensitivity_requirement(detail, params["req-s-peak-max"],
                                            measures.get("s_peak_db"))
        detail = {"data": detail["data"], "layout": dict(detail["layout"], meta={"freq": "x"})}
    pins = dt.clean_pins(pins)
    pin_outs, deltas = [], []
    for pin in pins:
        key, p = dt.pin_design(pin)
        po = evaluate_cached(design_key(key, p), ())
        pin_outs.append((pin["name"], po))
        deltas.append(dt.pin_deltas(po.get("measures"), measures))
    figs = lv.with_ghosts({"response": response, "current": current,
                           "loop": loop if view == "bode" else None}, pin_outs)
    if view != "bode" and loop.get("data"):     # the pins' ghosts, memoized as the views
        loop = lv.add_ghosts(loop, [(pin["name"], loop_view_cached(
            view, design_key(*dt.pin_design(pin)), (), "ghost")["traces"]) for pin in pins])
    return {"loop": figs["loop"] if view == "bode" else loop, "response": figs["response"],
            "current": figs["current"], "detail": detail,
            "scorecard": scorecard_table(requirements.scorecard(measures, params)),
            "pins": pin_deltas(pins, deltas),
            "tools": {"view": view, "handles": lv_out["handles"],
                      "clicks": {str(k): v for k, v in lv_out["clicks"].items()},
                      "keys": dt.handle_keys(lv_out["handles"], params)}}


# --- callbacks ----------------------------------------------------------------------------------
def _design(data):
    from ..viewmodels.views import design_from_store
    controller, params, _ = design_from_store(data)
    return controller, params


def register(app, loop_view_cached=None) -> None:
    """Attach the design tools' callbacks (the drawing is in the evaluate callback);
    ``loop_view_cached``: the memoized :func:`designtools.loop_view`, where an LQ pole-map
    drop or click reads its paths back."""
    app.clientside_callback(ClientsideFunction("qcar", "loopHere"),
                            Output(ids.TUNE, "className"), Output(ids.LOOP_HERE, "aria-pressed"),
                            Output(ids.LOOP_HERE, "children"), Input(ids.LOOP_HERE, "n_clicks"),
                            prevent_initial_call=True)
    app.clientside_callback(ClientsideFunction("qcar", "handleMove"),
                            Output(ids.HANDLE_MOVE, "data"),
                            Input(ids.LOOP_GRAPH, "relayoutData"), State(ids.LOOP_TOOLS, "data"),
                            prevent_initial_call=True)
    app.clientside_callback(ClientsideFunction("qcar", "handleKeys"),
                            Output(ids.HANDLE_KEYS_SINK, "data"),
                            Input(ids.LOOP_TOOLS, "data"))
    app.clientside_callback(ClientsideFunction("qcar", "linkCursor"),
                            Output(ids.CURSOR_SINK, "data"),
                            Input(ids.LOOP_GRAPH, "hoverData"), Input(ids.DETAIL_GRAPH,
                                                                      "hoverData"),
                            prevent_initial_call=True)

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Input(ids.HANDLE_MOVE, "data"), State(ids.DESIGN_STORE, "data"),
                  State(ids.TABS, "value"), State(ids.URL, "search"), prevent_initial_call=True)
    def _handle_moved(move, data, tab, search):
        move = move if isinstance(move, dict) else {}
        controller, params = _design(data)
        changes = dt.moves_to_params(move.get("relayout"), move.get("handles"), controller,
                                     params, move.get("view"), loop_view_cached)
        q = dt.changed_query(controller, params, changes)
        return no_update if q is None else _tabbed(q, tab, search)

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Input(ids.LOOP_GRAPH, "clickData"), State(ids.LOOP_TOOLS, "data"),
                  State(ids.DESIGN_STORE, "data"), State(ids.TABS, "value"),
                  State(ids.URL, "search"), prevent_initial_call=True)
    def _locus_click(click, tools, data, tab, search):
        tools = tools if isinstance(tools, dict) else {}
        controller, params = _design(data)
        clicks = tools.get("clicks") if isinstance(tools.get("clicks"), dict) else {}
        changes = dt.click_to_params(click, clicks, controller, params, tools.get("view"),
                                     loop_view_cached)
        q = dt.changed_query(controller, params, changes)
        return no_update if q is None else _tabbed(q, tab, search)

    # the undo history and the pins' link are written in the page (assets/state_sync.js:
    # designtools.history_record / history_step and pins_link, tests/ui/panels/test_state_sync.py
    # holds them to the Python): a design change costs them no request
    app.clientside_callback(
        ClientsideFunction("state_sync", "history"),
        Output(ids.HISTORY_STORE, "data"), Output(ids.URL, "search", allow_duplicate=True),
        Output(ids.UNDO, "disabled"), Output(ids.REDO, "disabled"),
        Input(ids.DESIGN_STORE, "data"), Input(ids.UNDO, "n_clicks"),
        Input(ids.REDO, "n_clicks"), State(ids.HISTORY_STORE, "data"),
        State(ids.TABS, "value"), State(ids.URL, "search"), State(ids.SYNC_SPEC, "data"),
        prevent_initial_call=True)

    @app.callback(Output(ids.PINS_STORE, "data"), Output(ids.PIN_NOTICE, "children"),
                  Input(ids.PIN_DESIGN, "n_clicks"), Input(ids.PINS_SEARCH, "data"),
                  Input(ids.pin_id(ids.PIN_REMOVE, ALL), "n_clicks"),
                  Input(ids.pin_id(ids.PIN_NAME, ALL), "n_submit"),
                  Input(ids.pin_id(ids.PIN_NAME, ALL), "n_blur"),
                  State(ids.pin_id(ids.PIN_NAME, ALL), "value"),
                  State(ids.PINS_STORE, "data"), State(ids.DESIGN_STORE, "data"),
                  prevent_initial_call=True)
    def _pins(_pin, search, _removes, _submits, _blurs, names, pins, data):
        trig = ctx.triggered_id
        pins = dt.clean_pins(pins)
        if trig in (None, ids.PINS_SEARCH):  # a link carrying pins (on load too)
            shared = dt.pins_from_query(search)
            return (shared, f"{len(shared)} pinned design(s) loaded from the link.") \
                if shared else (no_update, no_update)
        if trig == ids.PIN_DESIGN:
            if not _clicked():
                return no_update, no_update
            controller, params = _design(data)
            pins, note = dt.add_pin(pins, controller, params)
            return pins, note or f"Pinned as '{pins[-1]['name']}'."
        index = trig.get("name") if isinstance(trig, dict) else None
        if not isinstance(index, int) or not 0 <= index < len(pins):
            return no_update, no_update
        if trig.get("type") == ids.PIN_REMOVE:
            if not _clicked():
                return no_update, no_update
            gone = pins.pop(index)
            return pins, f"Removed '{gone['name']}'."
        names = names if isinstance(names, list) else []
        value = names[index] if index < len(names) else None
        if isinstance(value, str) and value.strip() and value.strip() != pins[index]["name"]:
            pins[index] = {**pins[index], "name": value.strip()[:dt.MAX_PIN_NAME]}
            return pins, f"Renamed to '{pins[index]['name']}'."
        return no_update, no_update

    # the pins' rows follow the store in the page (designtools.clean_pins in JS, no request)
    app.clientside_callback(
        ClientsideFunction("state_sync", "pinRows"),
        Output(ids.pin_id(ids.PIN_ROW, ALL), "hidden"),
        Output(ids.pin_id(ids.PIN_NAME, ALL), "value"),
        Input(ids.PINS_STORE, "data"), State(ids.SYNC_SPEC, "data"))

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.DOWNLOAD_PIN, "data"),
                  Input(ids.pin_id(ids.PIN_LOAD, ALL), "n_clicks"),
                  Input(ids.pin_id(ids.PIN_EXPORT, ALL), "n_clicks"),
                  State(ids.PINS_STORE, "data"), State(ids.TABS, "value"),
                  State(ids.URL, "search"), prevent_initial_call=True)
    def _pin_io(_loads, _exports, pins, tab, search):
        pin = _clicked_pin(pins)
        if pin is None:
            return no_update, no_update
        if ctx.triggered_id.get("type") == ids.PIN_LOAD:
            return _tabbed(pin["query"], tab, search), no_update
        key, params = dt.pin_design(pin)
        return no_update, dict(content=state.export_design(key, params),
                               filename=state.download_name(key, params, "json"),
                               type="application/json")

    app.clientside_callback(
        ClientsideFunction("state_sync", "pinsLink"), Output(ids.PINS_LINK, "href"),
        Input(ids.PINS_STORE, "data"), Input(ids.DESIGN_STORE, "data"),
        State(ids.TABS, "value"), State(ids.SYNC_SPEC, "data"))


def _clicked() -> bool:
    """True when the trigger is a real click (a button re-rendered with n_clicks 0 is not)."""
    value = ctx.triggered[0].get("value") if ctx.triggered else None
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0


def _clicked_pin(pins):
    trig = ctx.triggered_id
    pins = dt.clean_pins(pins)
    index = trig.get("name") if isinstance(trig, dict) else None
    if not _clicked() or not isinstance(index, int) or not 0 <= index < len(pins):
        return None
    return pins[index]


def _tabbed(query: str, tab, search=None) -> str:
    """``query`` with the current tab and the classroom's keys of the page's ``search``
    (presentation view, lesson, room) kept, for the URL."""
    extra = [(state.TAB_PARAM, tab)] if tab in state.TABS and tab != state.DEFAULT_TAB else []
    extra += state.classroom_query(search)
    return query + ("&" + urlencode(extra) if extra else "")
