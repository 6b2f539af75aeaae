"""The "Controller in the loop" tab in Dash: its layout fragment and its callbacks.

Software in the loop for the current design runs as a background callback (progress bar,
cancel) through the app's background manager, like the studies (:mod:`.studies_tab`);
without a manager it runs inline.  Where the server has a serial port, the same for a board
(hardware in the loop).  Everything it computes comes from :mod:`.inloop` (pure).
"""
from __future__ import annotations

import logging

from dash import Input, Output, State, dcc, html

from .. import ids
from ..plots import figures as fg
from ..viewmodels import inloop

log = logging.getLogger("qcar_web.inloop")

POLL_INTERVAL_MS = 500


def outputs(view: dict) -> tuple:
    """``(figure, summary children)`` of an :func:`inloop.execute` view."""
    if view["error"] is not None:
        return view["figure"], [html.P(view["error"], className="study-error")]
    return view["figure"], [html.P(x) for x in view["summary"]]


def job_failed(exc) -> list:
    first = (str(exc).splitlines() or [""])[0][:300]
    log.error("background loop run failed: %s", first)
    return list(outputs(inloop.error_view("The run failed in the background worker (see the "
                                          "server log).")))


def layout() -> html.Div:
    """The tab's content."""
    ports = inloop.serial_ports()
    why = inloop.available()
    return html.Div([
        html.P("The current design's controller exported as C, compiled on the server and "
               "run against the simulated bed over the frame protocol, sample by sample "
               "(software in the loop), in double and in 32-bit fixed point; laid over the "
               "simulated run. It runs in the background."),
        html.P(why, className="study-error") if why else None,
        html.Div([html.Button("Run in the loop", id=ids.INLOOP_RUN, n_clicks=0,
                              disabled=why is not None),
                  html.Button("Cancel", id=ids.INLOOP_CANCEL, n_clicks=0, disabled=True)],
                 className="toolbar"),
        html.Div([html.Progress(id=ids.INLOOP_PROGRESS, value=0, max=1),
                  html.Span(id=ids.INLOOP_PROGRESS_TEXT, className="study-progress-text")],
                 id=ids.INLOOP_PROGRESS_BOX, hidden=True),
        html.Div(id=ids.INLOOP_SUMMARY, className="study-summary", **{"aria-live": "polite"}),
        dcc.Graph(id=ids.INLOOP_GRAPH, config=fg.GRAPH_CONFIG, style={"height": "480px"},
                  figure=fg.empty_figure("Press Run in the loop.")),
        html.Div([
            html.H3("Hardware in the loop"),
            html.P("The bed in real time at its sample rate against a board on this server's "
                   "serial port (flashed with the export's qcar_board sketch); late and lost "
                   "answers are held and counted."),
            html.Label(["Port ", dcc.Dropdown(id=ids.INLOOP_PORT, clearable=False,
                                              options=ports, value=ports[0] if ports else None)],
                       className="param"),
            html.Button("Run on the board", id=ids.INLOOP_HIL_RUN, n_clicks=0),
            html.Div(id=ids.INLOOP_HIL_SUMMARY, className="study-summary",
                     **{"aria-live": "polite"}),
            dcc.Graph(id=ids.INLOOP_HIL_GRAPH, config=fg.GRAPH_CONFIG,
                      style={"height": "420px"},
                      figure=fg.empty_figure("Press Run on the board.")),
        ], id=ids.INLOOP_HIL_BOX, hidden=not ports),
        html.P("No serial port on this server: hardware in the loop runs from the command "
               "line (python -m qcar_web hil --port PORT).", className="study-hint")
        if not ports else None,
    ])


def register(app, manager=None) -> None:
    """Attach the tab's callbacks (``manager``: the background manager, None: inline)."""
    outs = (Output(ids.INLOOP_GRAPH, "figure"), Output(ids.INLOOP_SUMMARY, "children"))
    ins = (Input(ids.INLOOP_RUN, "n_clicks"), State(ids.DESIGN_STORE, "data"))
    hil_outs = (Output(ids.INLOOP_HIL_GRAPH, "figure"),
                Output(ids.INLOOP_HIL_SUMMARY, "children"))
    hil_ins = (Input(ids.INLOOP_HIL_RUN, "n_clicks"), State(ids.INLOOP_PORT, "value"),
               State(ids.DESIGN_STORE, "data"))
    if manager is not None:
        @app.callback(
            *outs, *ins, background=True, manager=manager, prevent_initial_call=True,
            interval=POLL_INTERVAL_MS, on_error=job_failed,
            running=[(Output(ids.INLOOP_RUN, "disabled"), True, False),
                     (Output(ids.INLOOP_CANCEL, "disabled"), False, True),
                     (Output(ids.INLOOP_PROGRESS_BOX, "hidden"), False, True)],
            progress=[Output(ids.INLOOP_PROGRESS, "value"), Output(ids.INLOOP_PROGRESS, "max"),
                      Output(ids.INLOOP_PROGRESS_TEXT, "children")],
            progress_default=[0, 1, ""],
            cancel=[Input(ids.INLOOP_CANCEL, "n_clicks")])
        def _run(set_progress, _n, data):
            def progress(done, total):
                set_progress((done, total, f"{done} / {total} samples"))
            return outputs(inloop.execute(data, progress))

        @app.callback(*hil_outs, *hil_ins, background=True, manager=manager,
                      prevent_initial_call=True, interval=POLL_INTERVAL_MS, on_error=job_failed,
                      running=[(Output(ids.INLOOP_HIL_RUN, "disabled"), True, False)])
        def _hil(_n, port, data):
            return outputs(inloop.execute_hil(data, port))
    else:
        @app.callback(*outs, *ins, prevent_initial_call=True)
        def _run(_n, data):
            return outputs(inloop.execute(data))

        # without a job manager a board run would hold the request (and its worker) for
        # the whole real-time run and its handshake: refused with a sentence instead
        @app.callback(*hil_outs, *hil_ins, prevent_initial_call=True)
        def _hil(_n, _port, _data):
            return outputs(inloop.error_view(
                "Hardware in the loop runs only as a background job: this server was started "
                "without a job manager."))
