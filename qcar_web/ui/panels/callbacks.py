"""Dashboard callbacks: registration only; each callback validates, calls :mod:`.views`, and
hands figures and components to Dash.

The state callback reads every parameter through pattern-matching ids (:func:`ids.param_id`
and :func:`ids.log_slider_id` with ``ALL``): one state and one output per kind, whatever the
number of parameters.  A parameter's change reaches it only when the browser cannot check
the value (:mod:`.state_sync` handles the common change with no request and hands the rest
over through :data:`ids.SYNC_HANDOFF`); links reach it through :data:`ids.PAGE_SEARCH`.  Its
``ALL`` outputs are sized from what the request asked for (``ctx.outputs_list``), so a
malformed request cannot make the answer's shape wrong.
"""
from __future__ import annotations

import logging

from dash import ALL, ClientsideFunction, Input, Output, State, ctx, html, no_update

from ...kinds import CONTROLLERS
from ...record import RecordError
from .. import ids
from ..kinds import UI_KINDS
from ..plots import figpatch, qr
from ..plots import figures as fg
from ..server import address
from ..viewmodels import dataview, describe, designtools, downloads, notes, state, views
from ..viewmodels.htmljson import el
from ..viewmodels.views import ROAD_ROWS
from . import design_panel, onscreen, state_sync
from .tables import scroll_region

log = logging.getLogger("qcar_web.callbacks")


def readout_children(out: dict) -> list:
    """The ``attenuation`` readout of an :func:`views.evaluate` result, as the JSON of its
    Dash components (:func:`htmljson.el`: redrawn on every slider change)."""
    kids = [el("Span", out.get("headline_label", "model attenuation") + " ",
               className="readout-label"),
            el("Span", out["headline"], className="readout-value", id=ids.ATTENUATION_VALUE),
            el("Span", " best achievable at the current limit: between ",
               className="readout-label"),
            el("Span", out.get("lower", "—"), className="readout-ceiling", id=ids.LOWER_BOUND),
            el("Span", " (lower bound) and ", className="readout-label"),
            el("Span", out.get("ceiling", "—"), className="readout-ceiling", id=ids.CEILING),
            el("Span", " (upper bound)", className="readout-label"),
            el("Ul", [el("Li", x) for x in out["lines"]], className="readout-lines")]
    if out["warnings"]:
        kids.append(el("Ul", [el("Li", w) for w in out["warnings"]], className="readout-warn"))
    return kids


#: The Tune tab's graphs whose answers :func:`figure_answer` may patch, by their key in the
#: signatures store (:data:`ids.FIGURE_SIGNATURES`).
PATCHED_GRAPHS = ("loop", "response", "current", "detail")
#: The memo's names of a design's evaluation and of its detail figure.
EVALUATE, DETAIL = "evaluate", "detail"
#: The signatures store's key of the inputs the page's last figures answer was drawn for
#: (:func:`answer_inputs`).
ANSWERED = "answer"


def answer_inputs(dkey: tuple, extras: tuple, view, pins, tune: bool) -> str | None:
    """The signature of what the figures callback's outputs other than the figures depend
    on (the design, the extra traces, the loop view, the pins, whether the Tune tab shows
    the animation): when the detail box scrolls into view and the page holds this one,
    those outputs are as they were and only the detail travels."""
    return figpatch.digest([list(dkey), list(extras), designtools.clean_view(view),
                            designtools.clean_pins(pins), tune])


def patch_json(moves) -> dict:
    """The JSON of a Dash ``Patch`` assigning each ``(path, value)`` of ``moves``: what
    ``p = Patch(); p[k1][k2] = value; p.to_plotly_json()`` gives (a test holds it to Dash's),
    built directly: ~30 Patch proxies per slider change cost ~0.5 ms."""
    return {"__dash_patch_update": "__dash_patch_update",
            "operations": [{"operation": "Assign", "location": list(path),
                            "params": {"value": value}} for path, value in moves]}


def figure_answer(fig: dict, sent) -> tuple[object, str | None]:
    """``(what to send, its signature)`` for a graph that shows a figure of signature
    ``sent`` (:func:`figpatch.decide`): ``no_update`` when nothing moved, a Dash ``Patch``
    of the moves that differ (its JSON, :func:`patch_json`) when the shape is the same,
    else ``fig`` whole."""
    kind, sig, moves = figpatch.decide(fig, sent)
    if kind == "same":
        return no_update, sig
    if kind == "full":
        return fig, sig
    return patch_json(moves), sig


def compare_table(rows, measure: str = "model attenuation") -> html.Div:
    """The comparison table of :func:`views.compare` rows, in its scroll region
    (:func:`tables.scroll_region`); ``measure`` names the headline column (the attenuation on
    the cam, the reduction against the passive run elsewhere)."""
    def f(x, spec):
        return "—" if x is None else format(x, spec)

    def pct(x, spec):
        return "—" if x is None else format(x, spec) + " %"
    head = html.Tr([html.Th(h) for h in ("controller", measure, "thesis (bed)",
                                         "peak current (whole run)", "RMS accel.", "travel p2p",
                                         "status")])
    body = [html.Tr([html.Td(r["controller"]), html.Td(pct(r["attenuation_pct"], ".1f")),
                     html.Td(pct(r.get("thesis_pct"), ".0f")),
                     html.Td(f(r["peak_a"], ".2f") + " A"),
                     html.Td(f(r["acc_rms"], ".3f") + " m/s²"),
                     html.Td(f(r["travel_mm"], ".1f") + " mm"), html.Td(r["status"])])
            for r in rows]
    return scroll_region(html.Table([html.Thead(head), html.Tbody(body)],
                                    className="compare-table"), "Comparison of the controllers")


def data_table(rows) -> html.Div | None:
    """The Data tab's RMS error per channel (:func:`dataview.overlay_view` rows), in its
    scroll region."""
    if not rows:
        return None
    head = html.Tr([html.Th(h) for h in ("channel", "RMS error", "RMS of the record",
                                         "relative")])
    body = [html.Tr([html.Td(r["channel"]), html.Td(f"{r['rms_error']:.4g} {r['unit']}"),
                     html.Td(f"{r['rms_record']:.4g} {r['unit']}"),
                     html.Td(f"{100 * r['relative']:.1f} %")]) for r in rows]
    return scroll_region(html.Table([html.Thead(head), html.Tbody(body)],
                                    className="compare-table"), "RMS error per channel")


def _slot(items, i: int):
    """``items[i]`` of a request's inputs/outputs list, or ``[]`` when the request lacks it."""
    return items[i] if isinstance(items, list) and 0 <= i < len(items) else []


def _name(entry):
    """The ``name`` of a pattern-matching entry ``{"id": {"name": ...}, ...}``, else None."""
    cid = entry.get("id") if isinstance(entry, dict) else None
    name = cid.get("name") if isinstance(cid, dict) else None
    return name if isinstance(name, str) else None


def _by_name(entries) -> dict:
    """``{parameter id: value}`` of an ``ALL`` input's ``[{"id": {...}, "value": v}, ...]``."""
    return {_name(e): e.get("value") for e in (entries if isinstance(entries, list) else ())
            if _name(e) is not None}


def _pattern_outputs(specs, changes: dict) -> list:
    """One value per component of an ``ALL`` output: ``changes[name]`` or ``no_update``."""
    return [changes.get(_name(s), no_update) for s in (specs if isinstance(specs, list) else ())]


def register(app, memo=None) -> None:
    """Attach every callback of the Tune and Compare tabs to ``app``.

    ``memo``: a :class:`qcar_web.ui.server.cache.Memo` over the app's cache; the design + run +
    figures of a design and the compare view are memoized through it (None: no caching).
    """
    from ..server.cache import Memo

    memo = memo if memo is not None else Memo(None)
    loop_view_cached = memo.wrap("loopview", designtools.loop_view)
    design_panel.register(app, loop_view_cached)
    _register_state(app)
    _register_tune(app, memo)
    _register_why_and_notes(app, memo)
    _register_exports(app)
    _register_compare_and_data(app, memo)


def _register_state(app) -> None:
    """The state callback: links, reset, import, the controller, the tab, the fuzzy
    designer's edits and the parameter changes the browser hands over."""
    # the state callback: links, reset, import, the controller, the tab, the fuzzy designer's
    # edits, and the parameter changes the browser hands over (:mod:`.state_sync` does the
    # others with no request); the controls are read as they are
    @app.callback(
        Output(ids.CONTROLLER, "value"), Output(ids.param_id(ALL), "value"),
        Output(ids.log_slider_id(ALL), "value"),
        Output(ids.URL, "search"), Output(ids.DESIGN_STORE, "data"),
        Output(ids.NOTICE, "children"), Output(ids.PERMALINK, "href"), Output(ids.TABS, "value"),
        Input(ids.PAGE_SEARCH, "data"), Input(ids.RESET, "n_clicks"),
        Input(ids.UPLOAD, "contents"), Input(ids.CONTROLLER, "value"),
        Input(ids.TABS, "value"), Input(ids.FUZZY_EDIT, "data"), Input(ids.SYNC_HANDOFF, "data"),
        State(ids.URL, "search"), State(ids.param_id(ALL), "value"),
        State(ids.log_slider_id(ALL), "value"))
    def _sync(page, _reset, upload, controller, tab, edit, handoff, search, _values, _sliders):
        values = _by_name(_slot(ctx.states_list, 1))
        sliders = _by_name(_slot(ctx.states_list, 2))
        trig = ctx.triggered_id if isinstance(ctx.triggered_id, (str, dict)) else None
        link = search
        if trig == ids.PAGE_SEARCH:            # a link (not a search the browser wrote)
            trig = ids.URL                     # a lesson's step names it before the URL does
            link = page if isinstance(page, str) else search
        elif trig == ids.SYNC_HANDOFF:         # a control's value only the server can judge
            trig = state_sync.handed_trigger(handoff)
        r = views.sync_state(trig, link, upload, controller, values, sliders, tab, edit)
        ctrl_out = r["controller"] if r["controller"] != controller else no_update
        new_search = link if r["search"] is None else r["search"]
        search_out = no_update if new_search == search else new_search
        notice = [html.Li(n) for n in r["notices"]] or None
        # a tab change alone leaves the design (and what depends on it) as it is
        store_out = no_update if trig == ids.TABS else r["store"]
        return (ctrl_out, _pattern_outputs(_slot(ctx.outputs_list, 1), r["values"]),
                _pattern_outputs(_slot(ctx.outputs_list, 2), r["sliders"]), search_out, store_out,
                notice if trig != ids.TABS else no_update,
                "/" + state.to_query(r["controller"], r["store"]["params"], tab=r["tab"]),
                r["tab"] if r["tab"] != tab else no_update)


def _register_tune(app, memo) -> None:
    """The Tune tab's answer: the panels shown in the page, then the figures, the
    readout, the scorecard and the pins of a design (whole figures or Patches)."""
    evaluate_cached = memo.wrap(EVALUATE, views.evaluate_view)
    loop_view_cached = memo.wrap("loopview", designtools.loop_view)
    detail_cached = memo.wrap(DETAIL, views.detail_view)
    # the controller's panel and the road's rows shown, in the page (no request)
    app.clientside_callback(
        ClientsideFunction("state_sync", "panels"),
        *[Output(ids.panel_id(k), "hidden") for k in CONTROLLERS],
        *[Output(row, "hidden") for row in ROAD_ROWS],
        Input(ids.CONTROLLER, "value"), Input(ids.param_id("road"), "value"),
        State(ids.SYNC_SPEC, "data"))

    @app.callback(
        Output(ids.LOOP_GRAPH, "figure"), Output(ids.RESPONSE_GRAPH, "figure"),
        Output(ids.CURRENT_GRAPH, "figure"), Output(ids.DETAIL_GRAPH, "figure"),
        Output(ids.DETAIL_BOX, "hidden"), Output(ids.DETAIL_BOX, "className"),
        Output(ids.ATTENUATION, "children"), Output(ids.LOOP_DESCRIPTION, "children"),
        Output(ids.SCORECARD, "children"), Output(ids.PIN_DELTAS, "children"),
        Output(ids.LOOP_TOOLS, "data"), Output(ids.FIGURE_SIGNATURES, "data"),
        Output(ids.ANIM_STORE, "data"),
        Input(ids.DESIGN_STORE, "data"), Input(ids.EXTRA_TRACES, "value"),
        Input(ids.LOOP_VIEW, "value"), Input(ids.PINS_SHOWN, "data"),
        Input(ids.DETAIL_SHOWN, "data"),
        State(ids.FIGURE_SIGNATURES, "data"), State(ids.TABS, "value"),
        State(ids.DETAIL_ON_SCREEN, "data"), prevent_initial_call=True)
    def _evaluate(data, extras, view, pins, _shown, sent, tab, detail_on):
        controller, params, _ = views.design_from_store(data)
        extras = extras if isinstance(extras, list) else []
        dkey = views.design_key(controller, params)
        ekey = (dkey, views.extras_key(extras))
        # the detail only while its box is on screen (:mod:`.onscreen`; a new loop view leaves
        # it as it is); the box's hidden follows the design alone
        wanted = onscreen.on_screen(detail_on) and ctx.triggered_id != ids.LOOP_VIEW
        ran = {}

        def evaluate_with_detail():
            # a new design on screen: one run gives both, each cached apart; this answer
            # uses the detail it made (a cache that is down or full stores nothing)
            lean, ran["detail"] = views.evaluate_parts(*ekey)
            if ran["detail"] is not None:
                memo.put(DETAIL, (dkey,), ran["detail"])
            return lean
        out = memo.cached(EVALUATE, ekey, evaluate_with_detail) if wanted else evaluate_cached(
            *ekey)
        drawn = wanted and out["detail_shown"]
        if drawn and out["detail_from_run"]:
            out = {**out, "detail": ran["detail"] if "detail" in ran else detail_cached(dkey)}
        t = design_panel.tune_outputs(out, controller, params, view, pins, evaluate_cached,
                                      loop_view_cached, views.design_key)
        # each graph gets the moves of its figure (a Patch) when the page shows one of the
        # same shape, per the signatures the page holds (the server keeps none)
        sent = sent if isinstance(sent, dict) else {}
        sigs = {k: sent.get(k) for k in (*PATCHED_GRAPHS, ANSWERED)
                if isinstance(sent.get(k), str)}
        if ctx.triggered_id == ids.LOOP_VIEW:      # a new view: only the loop graph changes
            loop, sigs["loop"] = figure_answer(t["loop"], sent.get("loop"))
            sigs.pop(ANSWERED, None)               # the tools follow the view: sent here
            return (loop, *[no_update] * 9, t["tools"], sigs, no_update)
        tune = tab in (None, ids.TAB_TUNE)
        answered = answer_inputs(dkey, views.extras_key(extras), view, pins, tune)
        # scrolled into view with the page showing this very answer: only the detail moves
        # (the request a change's answer was overtaken by finds another signature here)
        as_shown = (ctx.triggered_id == ids.DETAIL_SHOWN and answered is not None
                    and sent.get(ANSWERED) == answered)
        detail = t["detail"] if t["detail"] is not None else fg.empty_figure("")
        # off screen the detail graph keeps its figure, and the page its signature
        graphs = tuple(g for g in PATCHED_GRAPHS
                       if g != "detail" or drawn or not out["detail_shown"])
        figs = {"detail": no_update}
        for key in graphs:
            figs[key], sigs[key] = figure_answer(detail if key == "detail" else t[key],
                                                 sent.get(key))
        if answered is not None:
            sigs[ANSWERED] = answered
        else:
            sigs.pop(ANSWERED, None)
        box = onscreen.box_class("detail" in graphs)
        if as_shown:
            return (*[figs[k] for k in PATCHED_GRAPHS], no_update, box, *[no_update] * 5,
                    sigs, no_update)
        # the car's animation of the run rides along (one request a change, not two) while
        # the Tune tab shows it
        anim = out.get("animation") if tune else no_update
        return (figs["loop"], figs["response"], figs["current"], figs["detail"],
                not out["detail_shown"], box, readout_children(out),
                describe.loop_description(out, UI_KINDS[controller].noun), t["scorecard"],
                t["pins"], t["tools"], sigs, anim)


def _register_why_and_notes(app, memo) -> None:
    """*Why this figure?* while open, and the notes of controls with no visible effect."""
    notes_cached = memo.wrap("notes", notes.notes_view)
    why_cached = memo.wrap("why", views.breakdown_view)
    # the box's lines (the ceiling's, then the breakdown's four more runs) only while it is
    # open: the page copies the store to why-design only then, shows the box on the roads it
    # speaks of and clears its lines while closed (assets/state_sync.js ``why``, no request)
    app.clientside_callback(ClientsideFunction("state_sync", "why"),
                            Output(ids.WHY_DESIGN, "data"),
                            Output(ids.WHY_LIST, "children", allow_duplicate=True),
                            Output(ids.WHY, "hidden"),
                            Input(ids.WHY_SUMMARY, "n_clicks"), Input(ids.DESIGN_STORE, "data"),
                            State(ids.SYNC_SPEC, "data"),
                            prevent_initial_call="initial_duplicate")

    @app.callback(Output(ids.WHY_LIST, "children"), Input(ids.WHY_DESIGN, "data"),
                  prevent_initial_call=True)
    def _why(data):
        controller, params, _ = views.design_from_store(data)
        if not views.why_applies(params):
            return []
        return [html.Li(x) for x in why_cached(views.design_key(controller, params))]

    # the notes (up to a dozen runs) follow the design once it has settled: the drag gate
    # (:mod:`.throttle`) copies the store here when an answer arrives with no drag waiting
    @app.callback(Output(ids.note_id(ALL), "children"), Input(ids.NOTES_TRIGGER, "data"),
                  prevent_initial_call=True)
    def _notes(data):
        controller, params, _ = views.design_from_store(data)
        try:
            found = notes_cached(views.design_key(controller, params))
        except Exception:                  # never the notes of the design before
            log.exception("parameter notes failed for %s", controller)
            found = notes.unavailable_notes(controller)
        specs = ctx.outputs_list          # the one ALL output: its list of components
        specs = specs if isinstance(specs, list) else []
        return [found.get(_name(s), "") for s in specs]


def _register_exports(app) -> None:
    """The Export menu's files and the QR code of the permalink."""
    @app.callback(Output(ids.DOWNLOAD_JSON, "data"), Input(ids.EXPORT_JSON, "n_clicks"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _export_json(_n, data):
        controller, params, _ = views.design_from_store(data)
        return dict(content=state.export_design(controller, params),
                    filename=state.download_name(controller, params, "json"),
                    type="application/json")

    @app.callback(Output(ids.DOWNLOAD_CSV, "data"), Input(ids.EXPORT_CSV, "n_clicks"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _export_csv(_n, data):
        controller, params, _ = views.design_from_store(data)
        try:
            text = views.traces_csv(controller, params)
        except views.DESIGN_ERRORS:
            return no_update
        return dict(content=text, filename=state.download_name(controller, params, "csv"),
                    type="text/csv")

    @app.callback(Output(ids.DOWNLOAD_EXPORT, "data"), Output(ids.EXPORT_STATUS, "children"),
                  *[Input(bid, "n_clicks") for bid in downloads.EXPORTS],
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _export_file(*args):
        entry = downloads.EXPORTS.get(ctx.triggered_id) if isinstance(ctx.triggered_id,
                                                                       str) else None
        if entry is None:
            return no_update, no_update
        controller, params, _ = views.design_from_store(args[-1])
        try:
            return downloads.export_download(entry[0], controller, params), ""
        except views.DESIGN_ERRORS as exc:
            return no_update, f"No {entry[1]} for this design: {exc}"

    # the QR code follows the permalink only while shown: the page passes a new permalink on
    # (qr-link) only then (assets/state_sync.js), so a slider change costs it no request
    @app.callback(Output(ids.QR_IMAGE, "src"), Output(ids.QR_BOX, "hidden"),
                  Input(ids.QR_TOGGLE, "n_clicks"), Input(ids.QR_LINK, "data"),
                  State(ids.PERMALINK, "href"), State(ids.URL, "href"),
                  prevent_initial_call=True)
    def _qr(clicks, _shown, link, page):
        # drawn only while shown: a slider change costs nothing while the QR code is hidden
        if not (isinstance(clicks, int) and not isinstance(clicks, bool) and clicks % 2 == 1):
            # hidden: a permalink change sends nothing back (an empty answer)
            return no_update, (True if ctx.triggered_id == ids.QR_TOGGLE else no_update)
        try:
            return qr.link_qr_src(address.base_of(page) or page, link), False
        except ValueError:
            return "", False


def _register_compare_and_data(app, memo) -> None:
    """The Compare and Data tabs, each computed only while shown."""
    compare_cached = memo.wrap("compare", views.compare_view)
    @app.callback(Output(ids.COMPARE_TABLE, "children"), Output(ids.COMPARE_GRAPH, "figure"),
                  Output(ids.COMPARE_CAPTION, "children"),
                  Input(ids.COMPARE_RUN, "n_clicks"), Input(ids.COMPARE_DESIGN, "data"),
                  State(ids.TABS, "value"), prevent_initial_call=True)
    def _compare(_n, data, tab):
        # follows the design: recomputed on every change while shown, and on showing it
        if tab != ids.TAB_COMPARE:
            return no_update, no_update, no_update
        _, params, _ = views.design_from_store(data)
        view = compare_cached(views.full_key(params))
        return (compare_table(view["rows"], view.get("measure", "model attenuation")),
                view["figure"], view.get("caption", ""))

    # the Compare and Data tabs follow the design only while on screen: the page copies the
    # store to theirs only then (assets/state_sync.js, no request; elsewhere a slider change
    # does not send the record back to the server)
    for view_store in (ids.COMPARE_DESIGN, ids.DATA_DESIGN):
        app.clientside_callback(ClientsideFunction("state_sync", "onTab"),
                                Output(view_store, "data"), Input(ids.TABS, "value"),
                                Input(ids.DESIGN_STORE, "data"), State(ids.SYNC_SPEC, "data"))
    app.clientside_callback(ClientsideFunction("state_sync", "qrLink"),
                            Output(ids.QR_LINK, "data"), Input(ids.PERMALINK, "href"),
                            State(ids.QR_TOGGLE, "n_clicks"), prevent_initial_call=True)

    # the upload, size-checked in the browser: a file over the cap is never sent
    app.clientside_callback(ClientsideFunction("datatab", "gate"),
                            Output(ids.DATA_RECORD, "data"), Input(ids.DATA_UPLOAD, "contents"),
                            State(ids.DATA_UPLOAD, "filename"), State(ids.DATA_LIMITS, "data"),
                            prevent_initial_call=True)

    @app.callback(Output(ids.DATA_GRAPH, "figure"), Output(ids.DATA_TABLE, "children"),
                  Output(ids.DATA_CAPTION, "children"),
                  Input(ids.DATA_DESIGN, "data"), Input(ids.DATA_RECORD, "data"),
                  Input(ids.DATA_ALIGN, "value"), prevent_initial_call=True)
    def _data(data, upload, align):
        if not upload:
            return (fg.empty_figure("No record loaded yet."), None,
                    "Load a CSV record to compare it with the simulated run.")
        try:
            record = dataview.read_upload(upload)
        except RecordError as exc:
            return fg.empty_figure("The record was not loaded."), None, str(exc)
        controller, params, _ = views.design_from_store(data)
        aligned = isinstance(align, list) and "align" in align
        try:
            view = dataview.overlay_view(record, controller, params, aligned)
        except views.DESIGN_ERRORS as exc:
            return fg.empty_figure(f"No simulated run: {exc}"), None, str(exc)
        return view["figure"], data_table(view["rows"]), view["caption"]
