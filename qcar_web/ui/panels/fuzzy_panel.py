"""The fuzzy designer in Dash: its layout fragment (Tune tab, shown for the fuzzy controller)
and its callbacks.  Everything it computes comes from :mod:`.fuzzy_designer` (pure).

Edits (a dragged breakpoint, a table cell, a rule or a set added or removed, an uploaded
``.fis``) become ``{param: value}`` in the :data:`ids.FUZZY_EDIT` store, which the state callback
applies like any control change (:func:`views.sync_state`): the design, the URL and every view
follow from the design store as for the sliders.
"""
from __future__ import annotations

import dash_ag_grid as dag
from dash import ClientsideFunction, Input, Output, State, ctx, dcc, html, no_update

from ...controllers.fuzzy import MAX_SETS, SHAPES
from .. import ids
from ..plots.figures import GRAPH_CONFIG
from ..viewmodels import fuzzy_designer as fd
from ..viewmodels import state, views

#: The sets graph lets its breakpoint handles be dragged (Plotly shape editing).
SETS_GRAPH_CONFIG = dict(GRAPH_CONFIG, edits={"shapePosition": True})
#: Where the time cursor starts, s (inside the controller-on phase of the default run).
DEFAULT_CURSOR_S = 2.0


def _grid(gid, columns, height, **options):
    return dag.AgGrid(id=gid, columnDefs=columns, rowData=[], columnSize="sizeToFit",
                      defaultColDef={"editable": True, "resizable": True},
                      dashGridOptions={"singleClickEdit": True, "stopEditingWhenCellsLoseFocus":
                                       True, "domLayout": "normal", **options},
                      style={"height": height})


def layout() -> html.Div:
    """The designer: sets with handles, F(e), the tables, the rule viewer, .fis in and out."""
    num = {"type": "numericColumn", "cellEditor": "agNumberCellEditor", "minWidth": 70,
           "valueFormatter": {"function": "params.value == null ? '' : "
                                          "d3.format('.5~g')(params.value)"}}
    set_cols = [{"field": "variable", "editable": False, "minWidth": 80},
                {"field": "name", "minWidth": 70},
                {"field": "shape", "cellEditor": "agSelectCellEditor",
                 "cellEditorParams": {"values": list(SHAPES)}, "minWidth": 70},
                *({"field": c, **num} for c in "abcd")]
    rule_cols = [{"field": "input"}, {"field": "output"}, {"field": "weight", **num}]
    return html.Div([
        html.H2("Fuzzy designer"),
        html.P("Drag a breakpoint (a square at membership 0, a diamond at 1) or edit the "
               "tables; every edit is checked, reruns the loop and goes into the link. The "
               "input (m/s) and output (N) sets move independently on each side; the dashed "
               "curve mirrors the negative side of F(e), so what the positive side adds shows "
               "against it."),
        html.Div([dcc.Graph(id=ids.FUZZY_SETS_GRAPH, config=SETS_GRAPH_CONFIG,
                            style={"height": "460px"}),
                  dcc.Graph(id=ids.FUZZY_MAP_GRAPH, config=GRAPH_CONFIG,
                            style={"height": "460px"})], className="grid"),
        html.P(id=ids.FUZZY_MESSAGE, className="fuzzy-message", **{"aria-live": "polite"}),
        html.Div([
            html.Div([html.H3("Sets"),
                      _grid(ids.FUZZY_SETS_GRID, set_cols, "420px",
                            rowSelection={"mode": "singleRow", "enableClickSelection": True}),
                      html.Div([html.Button("Add set beside the selected one",
                                            id=ids.FUZZY_ADD_SET, n_clicks=0),
                                html.Button("Remove the selected set", id=ids.FUZZY_REMOVE_SET,
                                            n_clicks=0)], className="toolbar"),
                      html.P(f"Select a set's row, then add a triangle beside it (an input "
                             f"set gets a copy of its rule) or remove it with the rules that "
                             f"name it; up to {MAX_SETS} sets each, and the input range must "
                             f"stay covered.", className="fuzzy-hint")]),
            html.Div([html.H3("Rules (input set → output set)"),
                      _grid(ids.FUZZY_RULES_GRID, rule_cols, "330px"),
                      html.Div([html.Button("Add rule", id=ids.FUZZY_ADD_RULE, n_clicks=0),
                                html.Button("Remove last rule", id=ids.FUZZY_REMOVE_RULE,
                                            n_clicks=0),
                                html.Button("Download .fis", id=ids.FUZZY_EXPORT_FIS,
                                            n_clicks=0),
                                dcc.Upload(html.Button("Load .fis", tabIndex="-1"),
                                           id=ids.FUZZY_UPLOAD_FIS, accept=".fis,text/plain",
                                           max_size=20_000, multiple=False)],
                               className="toolbar")]),
        ], className="grid fuzzy-tables"),
        html.H3("Rule viewer"),
        html.Label("Time cursor (s): the instant of the run the viewer shows (or click the "
                   "velocity graph)",
                   htmlFor=ids.TIME_CURSOR, className="param-label"),
        # no direct-input box: it had no label of its own (axe: critical); the handle is
        # named by the label above (assets/a11y.js) and moved by the arrow keys
        html.Div(dcc.Slider(id=ids.TIME_CURSOR, min=0.0, max=10.0, step=0.001,
                            value=DEFAULT_CURSOR_S, marks=None, updatemode="mouseup",
                            allow_direct_input=False),
                 id=ids.TIME_CURSOR_BOX),
        html.Div([dcc.Graph(id=ids.FUZZY_RULE_VIEW, config=GRAPH_CONFIG,
                            style={"height": "380px"}),
                  html.Ul(id=ids.FUZZY_FIRED, className="fuzzy-fired",
                          **{"aria-live": "polite"})], className="grid"),
        dcc.Download(id=ids.FUZZY_DOWNLOAD_FIS), dcc.Store(id=ids.TIME_CURSOR_SINK),
    ], id=ids.FUZZY_BOX, className="fuzzy-designer", hidden=True)


#: The designer's buttons: trigger -> the edit kind :func:`fd.apply_edit` takes.
_BUTTON_EDITS = {ids.FUZZY_ADD_RULE: "add-rule", ids.FUZZY_REMOVE_RULE: "remove-rule",
                 ids.FUZZY_ADD_SET: "add-set", ids.FUZZY_REMOVE_SET: "remove-set"}


def edit_request(trig, relayout, fig, set_rows, set_change, rule_rows, rule_change, selected,
                 upload):
    """The edit the designer's trigger ``trig`` asks for, as ``(kind, payload)`` for
    :func:`fd.apply_edit`, or None for none; ``ValueError`` when an uploaded file cannot be
    decoded."""
    if trig == ids.FUZZY_SETS_MOVE:
        layout = fig.get("layout", {}) if isinstance(fig, dict) else {}
        return "drag", (relayout, layout.get("shapes", []))
    if trig == ids.FUZZY_SETS_GRID:
        return "sets", fd.edited_rows(set_rows, set_change)
    if trig == ids.FUZZY_RULES_GRID:
        return "rules", fd.edited_rows(rule_rows, rule_change)
    if trig == ids.FUZZY_UPLOAD_FIS:
        return "fis", state.decode_upload(upload)
    if trig in _BUTTON_EDITS:
        kind = _BUTTON_EDITS[trig]
        return kind, (selected if kind.endswith("-set") else None)
    return None


def register(app, memo=None) -> None:
    """Attach the designer's callbacks; ``memo`` (:class:`.cache.Memo`) caches its view."""
    from ..server.cache import Memo

    memo = memo if memo is not None else Memo(None)
    view_cached = memo.wrap("fuzzy-designer", fd.designer_view)

    def _view(data):
        """``(controller, params, designer view)``; the view only for the fuzzy controller
        (None otherwise: nothing is computed for a designer that is not on screen)."""
        controller, params, _ = views.design_from_store(data)
        if controller != "fuzzy":
            return controller, params, None
        return controller, params, view_cached(views.design_key("fuzzy", params))

    # the designer follows the design through its copy, written in the page only while the
    # fuzzy controller is selected (and once when it is left)
    app.clientside_callback(ClientsideFunction("state_sync", "onFuzzy"),
                            Output(ids.FUZZY_DESIGN, "data"), Input(ids.DESIGN_STORE, "data"),
                            State(ids.FUZZY_DESIGN, "data"))

    @app.callback(Output(ids.FUZZY_BOX, "hidden"), Output(ids.FUZZY_SETS_GRAPH, "figure"),
                  Output(ids.FUZZY_MAP_GRAPH, "figure"), Output(ids.FUZZY_SETS_GRID, "rowData"),
                  Output(ids.FUZZY_RULES_GRID, "rowData"), Output(ids.TIME_CURSOR, "max"),
                  Input(ids.FUZZY_DESIGN, "data"))
    def _designer(data):
        controller, params, view = _view(data)
        if controller != "fuzzy":           # computed only while it is on screen
            return True, no_update, no_update, no_update, no_update, no_update
        return (False, view["sets"], view["map"], view["set_rows"], view["rule_rows"],
                float(params["duration"]))

    @app.callback(Output(ids.FUZZY_RULE_VIEW, "figure"), Output(ids.FUZZY_FIRED, "children"),
                  Input(ids.TIME_CURSOR, "value"), Input(ids.FUZZY_DESIGN, "data"),
                  prevent_initial_call=True)
    def _rule_viewer(time_s, data):
        controller, params, view = _view(data)
        if controller != "fuzzy":
            return no_update, no_update
        fig, lines = fd.viewer(view, params, time_s)
        return fig, [html.Li(x) for x in lines]

    # the cursor's line on the velocity and current graphs, drawn in the page
    app.clientside_callback(ClientsideFunction("fuzzy", "ruleCursor"),
                            Output(ids.TIME_CURSOR_SINK, "data"),
                            Input(ids.TIME_CURSOR, "value"), Input(ids.RESPONSE_GRAPH, "figure"),
                            Input(ids.FUZZY_BOX, "hidden"))

    @app.callback(Output(ids.TIME_CURSOR, "value"), Input(ids.RESPONSE_GRAPH, "clickData"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _click_to_cursor(click, data):
        controller, params, _ = views.design_from_store(data)
        t = fd.cursor_from_click(click, params["duration"]) if controller == "fuzzy" else None
        return no_update if t is None else t

    @app.callback(Output(ids.FUZZY_EDIT, "data"), Output(ids.FUZZY_MESSAGE, "children"),
                  Input(ids.FUZZY_SETS_MOVE, "data"),
                  Input(ids.FUZZY_SETS_GRID, "cellValueChanged"),
                  Input(ids.FUZZY_RULES_GRID, "cellValueChanged"),
                  Input(ids.FUZZY_ADD_RULE, "n_clicks"), Input(ids.FUZZY_REMOVE_RULE, "n_clicks"),
                  Input(ids.FUZZY_ADD_SET, "n_clicks"), Input(ids.FUZZY_REMOVE_SET, "n_clicks"),
                  Input(ids.FUZZY_UPLOAD_FIS, "contents"),
                  State(ids.FUZZY_SETS_GRAPH, "figure"), State(ids.FUZZY_SETS_GRID, "rowData"),
                  State(ids.FUZZY_RULES_GRID, "rowData"),
                  State(ids.FUZZY_SETS_GRID, "selectedRows"), State(ids.DESIGN_STORE, "data"),
                  prevent_initial_call=True)
    def _edit(relayout, set_change, rule_change, _add, _remove, _add_set, _remove_set, upload,
              fig, set_rows, rule_rows, selected, data):
        _, params, _ = views.design_from_store(data)
        try:
            request = edit_request(ctx.triggered_id, relayout, fig, set_rows, set_change,
                                   rule_rows, rule_change, selected, upload)
        except ValueError as exc:
            return no_update, f"The .fis file was not loaded: {exc}."
        if request is None:
            return no_update, no_update
        kind, payload = request
        edit, message = fd.apply_edit(params, kind, payload)
        return (edit if edit is not None else no_update), message

    @app.callback(Output(ids.FUZZY_DOWNLOAD_FIS, "data"), Input(ids.FUZZY_EXPORT_FIS, "n_clicks"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _export_fis(_n, data):
        _, params, _ = views.design_from_store(data)
        try:
            text = fd.fis_text(params)
        except views.DESIGN_ERRORS:
            return no_update
        return dict(content=text, filename=state.download_name("fuzzy", params, "fis"),
                    type="text/plain")
