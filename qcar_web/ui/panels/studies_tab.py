"""The "Studies" tab in Dash: its layout fragment and its callbacks.

Each study runs as a Dash background callback (progress bar, cancel button) through the
background manager handed to :func:`register` (:mod:`.background`), on the design and
scenario of the app's store; without a manager it runs inline.  Everything it computes
comes from :mod:`.studies` (pure); here the views become components.
"""
from __future__ import annotations

import logging

from dash import Input, Output, State, ctx, dcc, html, no_update

from .. import ids
from ..plots import figures as fg
from ..viewmodels import studies

log = logging.getLogger("qcar_web.studies")

#: The note after a cancel: the graph (dimmed, ``study-stale``) is not this study's.
CANCELLED = ("Study cancelled. The graph below (dimmed) is not this study's: it is the "
             "previous result, or none.")
#: The study graph's box while it shows the study asked for, and while it does not (from
#: Run until the answer, and after a cancel: dimmed).
CURRENT, STALE = "study-graph", "study-graph study-stale"
#: How often the page asks for a running study's progress, ms.
POLL_INTERVAL_MS = 500


def outputs(view: dict) -> tuple:
    """``(figure, summary children, invalid-point children, click targets)`` of a
    :func:`studies.execute` or :func:`studies.study_view` view."""
    if view["error"] is not None:
        return view["figure"], [html.P(view["error"], className="study-error")], [], None
    kids = [html.P(x, className="study-notice") for x in view["notices"]]
    kids += [html.P(x) for x in view["summary"]]
    if view["changes"]:
        kids.append(html.Ul([html.Li(x) for x in view["changes"]]))
    if view["link"]:
        kids.append(dcc.Link("Open the tuned design in the Tune tab", href=view["link"],
                             id=ids.STUDY_APPLY))
    invalid = ([html.P("Left out of the plot:"), html.Ul([html.Li(x) for x in view["invalid"]])]
               if view["invalid"] else [])
    return view["figure"], kids, invalid, view.get("targets")


def job_failed(exc) -> list:
    """Outputs for a background job that raised outside :func:`studies.execute` (Dash's
    ``on_error``): one log line, and a plain sentence in the page."""
    first = (str(exc).splitlines() or [""])[0][:300]
    log.error("background study failed: %s", first)
    return [*outputs(studies.error_view("The study failed in the background worker (see "
                                        "the server log); nothing was computed.")), CURRENT]


def _robust(kind) -> bool:
    st = studies.STUDIES.get(kind) if isinstance(kind, str) else None
    return st is not None and st.kind == "robustness"


def layout() -> html.Div:
    """The Studies tab's content."""
    low, high, n, hidden, hint, tune_hidden = studies.form_values(studies.DEFAULT_STUDY)
    return html.Div([
        html.P("Parameter studies on the current design and scenario; they run in the "
               "background."),
        html.Div([
            html.Label("Study", htmlFor=ids.STUDY_KIND, className="param-label"),
            dcc.Dropdown(id=ids.STUDY_KIND, value=studies.DEFAULT_STUDY, clearable=False,
                         options=[{"label": s.label, "value": k}
                                  for k, s in studies.STUDIES.items()]),
        ], className="param"),
        html.Div([
            html.Label(["From ", dcc.Input(id=ids.STUDY_LOW, type="number", value=low,
                                           step="any", className="num")]),
            html.Label(["To ", dcc.Input(id=ids.STUDY_HIGH, type="number", value=high,
                                         step="any", className="num")]),
        ], id=ids.STUDY_RANGE_ROW, hidden=hidden, className="study-row"),
        html.Div(html.Label(["At the current limit at most ",
                             dcc.Input(id=ids.STUDY_MAX_AT_LIMIT, type="number", min=0, max=100,
                                       step="any", value=studies.DEFAULT_MAX_AT_LIMIT_PCT,
                                       className="num"),
                             " % of the steady controller-on window"]),
                 id=ids.STUDY_TUNE_ROW, hidden=tune_hidden, className="study-row"),
        html.Div([html.Label(["Requirements: peak phase current at most ",
                              dcc.Input(id=ids.STUDY_REQ_CURRENT, type="number", min=0.1,
                                        max=100, step="any", value=4.0, className="num"),
                              " A, attenuation at least "]),
                  html.Label([dcc.Input(id=ids.STUDY_REQ_ATTENUATION, type="number", min=-100,
                                        max=100, step="any",
                                        value=studies.DEFAULT_MIN_ATTENUATION_PCT,
                                        className="num"), " %"])],
                 id=ids.STUDY_REQ_ROW, hidden=not _robust(studies.DEFAULT_STUDY),
                 className="study-row"),
        html.Label(["Points ", dcc.Input(id=ids.STUDY_POINTS, type="number", value=n, min=1,
                                         step=1, className="num")]),
        html.P(hint, id=ids.STUDY_HINT, className="study-hint"),
        html.Div([html.Button("Run study", id=ids.STUDY_RUN, n_clicks=0),
                  html.Button("Cancel", id=ids.STUDY_CANCEL, n_clicks=0, disabled=True)],
                 className="toolbar"),
        html.Div([html.Progress(id=ids.STUDY_PROGRESS, value=0, max=1),
                  html.Span(id=ids.STUDY_PROGRESS_TEXT, className="study-progress-text")],
                 id=ids.STUDY_PROGRESS_BOX, hidden=True),
        html.Div(id=ids.STUDY_NOTE, className="study-note", **{"aria-live": "polite"}),
        html.Div(id=ids.STUDY_SUMMARY, className="study-summary"),
        html.Div(dcc.Graph(id=ids.STUDY_GRAPH, config=fg.GRAPH_CONFIG,
                           style={"height": "560px"},
                           figure=fg.empty_figure("Choose a study and press Run.")),
                 id=ids.STUDY_GRAPH_BOX, className="study-graph"),
        html.Div(id=ids.STUDY_INVALID, className="study-invalid"),
        dcc.Store(id=ids.STUDY_TARGETS),
    ])


def register(app, memo=None, manager=None) -> None:
    """Attach the Studies callbacks to ``app``.

    ``memo``: the app's :class:`.cache.Memo` (None: no caching); ``manager``: the background
    callback manager the study runs through (the one the app was built with), None to run
    it inline in the request.
    """
    outs = (Output(ids.STUDY_GRAPH, "figure"), Output(ids.STUDY_SUMMARY, "children"),
            Output(ids.STUDY_INVALID, "children"), Output(ids.STUDY_TARGETS, "data"),
            Output(ids.STUDY_GRAPH_BOX, "className", allow_duplicate=True))
    ins = (Input(ids.STUDY_RUN, "n_clicks"), State(ids.STUDY_KIND, "value"),
           State(ids.STUDY_LOW, "value"), State(ids.STUDY_HIGH, "value"),
           State(ids.STUDY_POINTS, "value"), State(ids.DESIGN_STORE, "data"),
           State(ids.STUDY_MAX_AT_LIMIT, "value"), State(ids.STUDY_REQ_CURRENT, "value"),
           State(ids.STUDY_REQ_ATTENUATION, "value"))

    if manager is not None:
        @app.callback(
            *outs, *ins, background=True, manager=manager, prevent_initial_call=True,
            interval=POLL_INTERVAL_MS, on_error=job_failed,
            running=[(Output(ids.STUDY_RUN, "disabled"), True, False),
                     (Output(ids.STUDY_CANCEL, "disabled"), False, True),
                     (Output(ids.STUDY_PROGRESS_BOX, "hidden"), False, True)],
            progress=[Output(ids.STUDY_PROGRESS, "value"), Output(ids.STUDY_PROGRESS, "max"),
                      Output(ids.STUDY_PROGRESS_TEXT, "children")],
            progress_default=[0, 1, ""],
            cancel=[Input(ids.STUDY_CANCEL, "n_clicks")])
        def _study(set_progress, _n, kind, low, high, points, data, at_limit, req_i, req_att):
            def progress(done, total):
                set_progress((done, total, f"{done} / {total} runs"))
            return (*outputs(studies.execute(kind, low, high, points, data, memo, progress,
                                             max_at_limit=at_limit,
                                             requirements=(req_i, req_att))), CURRENT)
    else:
        @app.callback(*outs, *ins, prevent_initial_call=True)
        def _study(_n, kind, low, high, points, data, at_limit, req_i, req_att):
            return (*outputs(studies.execute(kind, low, high, points, data, memo,
                                             max_at_limit=at_limit,
                                             requirements=(req_i, req_att))), CURRENT)

    # the graph is stale from Run until its answer (the study's own output), and stays so
    # after a cancel
    @app.callback(Output(ids.STUDY_NOTE, "children"), Output(ids.STUDY_GRAPH_BOX, "className"),
                  Input(ids.STUDY_RUN, "n_clicks"), Input(ids.STUDY_CANCEL, "n_clicks"),
                  prevent_initial_call=True)
    def _note(_run, _cancel):
        return (CANCELLED if ctx.triggered_id == ids.STUDY_CANCEL else ""), STALE

    @app.callback(Output(ids.STUDY_LOW, "value"), Output(ids.STUDY_HIGH, "value"),
                  Output(ids.STUDY_POINTS, "value"), Output(ids.STUDY_RANGE_ROW, "hidden"),
                  Output(ids.STUDY_HINT, "children"), Output(ids.STUDY_TUNE_ROW, "hidden"),
                  Input(ids.STUDY_KIND, "value"), prevent_initial_call=True)
    def _form(kind):
        if not isinstance(kind, str) or kind not in studies.STUDIES:
            return (no_update,) * 6
        return studies.form_values(kind)

    @app.callback(Output(ids.STUDY_REQ_ROW, "hidden"), Input(ids.STUDY_KIND, "value"),
                  prevent_initial_call=True)
    def _req_row(kind):
        return not _robust(kind)

    @app.callback(Output(ids.URL, "search", allow_duplicate=True),
                  Output(ids.STUDY_NOTE, "children", allow_duplicate=True),
                  Input(ids.STUDY_GRAPH, "clickData"), State(ids.STUDY_TARGETS, "data"),
                  State(ids.DESIGN_STORE, "data"), prevent_initial_call=True)
    def _apply_point(click, targets, data):
        # the URL carries the design: the state callback sets the controls and the store
        search, note = studies.apply_click(click, targets, data)
        return (no_update if search is None else search), note
