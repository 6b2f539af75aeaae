"""The dashboard's layout: controller selector, parameter panels, scenario, graphs, compare.

Controls are generated from :mod:`qcar_web.params` (ranges, defaults, units, tooltips).  A
linear parameter is a ``dcc.Slider`` with its built-in entry box; a log-scale one is a number
box (the value) driven by a log10 slider; a choice is radio items.  Every control has the
pattern-matching id :func:`ids.param_id` (a log slider :func:`ids.log_slider_id`), inside an
element whose id is the parameter's own (:func:`ids.param_box_id`).
"""
from __future__ import annotations

import math
import os

from dash import dcc, html

from ...kinds import CONTROLLERS
from ...params import (
    CONTROLLER_PARAMS,
    DEFAULT_CONTROLLER,
    MAX_TEXT_LEN,
    SCENARIO_PARAMS,
    ParamSpec,
)
from .. import ids
from ..plots import figures as fg
from ..viewmodels import dataview, downloads, shortcuts
from ..viewmodels.views import ROAD_ROWS  # scenario rows shown only for some roads (re-exported)
from . import classroom, design_panel, fuzzy_panel, inloop_tab, onscreen, state_sync, studies_tab

#: The repository's assets folder (qcar_web/ui/panels/ -> the repository).
ASSETS_FOLDER = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))))), "assets")


def _label(spec: ParamSpec, html_for: str, play: bool = False) -> html.Div:
    """The parameter's label (with its unit) and its "?" toggletip: a real button that
    shows the explanation on focus, hover or tap (``assets/a11y.js``) and names it to
    assistive technology through ``aria-describedby``."""
    unit = f" ({spec.unit})" if spec.unit else ""
    tip = ids.tip_id(spec.id)
    return html.Div([
        html.Label(spec.label + unit, htmlFor=html_for, className="param-label"),
        html.Button("?", type="button", className="tip", **{
            "aria-describedby": tip, "aria-label": f"About {spec.label}",
            "aria-expanded": "false"}),
        html.Span(spec.tooltip, id=tip, role="tooltip", className="tip-text"),
        *([classroom.param_play(spec)] if play else [])],
        className="param-head")


def _log_marks(spec: ParamSpec) -> dict:
    lo, hi = math.ceil(math.log10(spec.min)), math.floor(math.log10(spec.max))
    decades = list(range(lo, hi + 1))
    # at most four labelled decades, so the marks never run together ("0.00010.0010.01")
    every = max(1, math.ceil(len(decades) / 4))
    return {k: _decade(k) for k in decades[::every] + ([] if (hi - lo) % every == 0 else [hi])}


def _decade(k: int) -> str:
    """A decade as a short mark: 0.01, 0.1, 1, 10, 100, 1000, then 1e4, 1e-4..."""
    return f"{10.0 ** k:g}" if -2 <= k <= 3 else f"1e{k}"


def control(spec: ParamSpec) -> html.Div:
    """One parameter's control, labelled with its unit and tooltip."""
    cid = ids.param_id(spec.id)
    if spec.kind == "choice":
        widget = dcc.RadioItems(id=cid, value=spec.default, inline=True, className="choice",
                                options=[{"label": lab, "value": v}
                                         for v, lab in zip(spec.choices, spec.choice_labels,
                                                           strict=True)])
        kids = [_label(spec, ids.dom_id(cid)), widget]
    elif spec.kind == "text":
        widget = dcc.Input(id=cid, type="text", value=spec.default, debounce=True,
                           className="text-param", maxLength=MAX_TEXT_LEN, spellCheck=False,
                           placeholder="(the knobs' sets)")
        kids = [_label(spec, ids.dom_id(cid)), widget]
    elif spec.log:
        slider = dcc.Slider(id=ids.log_slider_id(spec.id), min=math.log10(spec.min),
                            max=math.log10(spec.max), step=0.01,
                            value=math.log10(spec.default), marks=_log_marks(spec),
                            allow_direct_input=False, className="slider")
        # no min/max on the box: the browser would turn a value out of range into NaN,
        # which reads as "unset" (the default, silently); the server clamps it with a notice
        box = dcc.Input(id=cid, type="number", value=spec.default, step="any", debounce=True,
                        className="num", inputMode="decimal")
        kids = [_label(spec, ids.dom_id(cid), play=True),
                html.Div([slider, box], className="log-row")]
    else:
        marks = {spec.min: f"{spec.min:g}", spec.max: f"{spec.max:g}"}
        if spec.id == "road-freq":
            marks.update({3.5: "3.5", 5.0: "5"})
        slider = dcc.Slider(id=cid, min=spec.min, max=spec.max, step=spec.step,
                            value=spec.default, marks=marks, className="slider")
        kids = [_label(spec, ids.dom_id(cid), play=True), slider]
    note = html.Div(html.Span(id=ids.note_id(spec.id)), id=ids.note_box_id(spec.id),
                    className="param-note", **{"aria-live": "polite"})
    return html.Div([*kids, note], id=ids.param_box_id(spec.id), className="param")


def controller_panels() -> list:
    return [html.Fieldset([html.Legend(CONTROLLERS[key].label),
                           *[control(s) for s in specs]],
                          id=ids.panel_id(key), className="panel", hidden=key != DEFAULT_CONTROLLER)
            for key, specs in CONTROLLER_PARAMS.items()]


def scenario_panel() -> html.Fieldset:
    in_rows = {pid for _, pids in ROAD_ROWS.values() for pid in pids}
    by_id = {s.id: s for s in SCENARIO_PARAMS}
    road = by_id["road"].default
    kids = [html.Legend("Scenario"), control(by_id["road"])]
    for row, (roads, pids) in ROAD_ROWS.items():
        kids.append(html.Div([control(by_id[p]) for p in pids], id=row,
                             hidden=road not in roads))
    kids += [control(s) for s in SCENARIO_PARAMS if s.id not in in_rows and s.id != "road"]
    return html.Fieldset(kids, id=ids.panel_id("scenario"), className="panel")


def _graph(gid: str, height: str = "420px", config=None) -> dcc.Loading:
    return dcc.Loading(dcc.Graph(id=gid, config=config or fg.GRAPH_CONFIG,
                                 style={"height": height}),
                       delay_show=400, type="dot")


def export_menu() -> html.Details:
    """The Export menu: the design (JSON), the run (CSV), and the design as scripts and C
    (:data:`qcar_web.ui.viewmodels.downloads.EXPORTS`); each file is named for the design."""
    items = [html.Button("Design (JSON)", id=ids.EXPORT_JSON, n_clicks=0,
                         title="every parameter; Import design reads it back"),
             html.Button("Traces of the run (CSV)", id=ids.EXPORT_CSV, n_clicks=0,
                         title="every signal of the run at 1 kHz, SI units")]
    items += [html.Button(label, id=bid, n_clicks=0, title=what)
              for bid, (_, label, what) in downloads.EXPORTS.items()]
    return html.Details([html.Summary("Export"),
                         html.Div([*items, html.P(id=ids.EXPORT_STATUS, className="export-status",
                                                  **{"aria-live": "polite"})],
                                  className="export-items")],
                        id=ids.EXPORT_MENU, className="export-menu")


def build_layout() -> html.Div:
    header = html.Header([
        html.H1("Quarter-car active suspension: tuning dashboard"),
        html.Div([
            html.Button("Reset to thesis defaults", id=ids.RESET, n_clicks=0),
            export_menu(),
            dcc.Upload(html.Button("Import design (JSON)", tabIndex="-1"), id=ids.UPLOAD,
                       accept="application/json,.json", max_size=64_000, multiple=False),
            html.A("Permalink", id=ids.PERMALINK, href="/", className="permalink"),
            html.Div([html.Button("QR code", id=ids.QR_TOGGLE, n_clicks=0,
                                  title="Show or hide the permalink as a QR code (projector)"),
                      html.Div(html.Img(id=ids.QR_IMAGE, className="qr-image",
                                        alt="QR code of the permalink to this design"),
                               id=ids.QR_BOX, className="qr-pop", hidden=True)],
                     className="qr-anchor"),
            *classroom.header_controls(),
            shortcuts.open_button(),
        ], className="toolbar"),
    ])
    selector = html.Div([
        html.Label("Controller", htmlFor=ids.CONTROLLER, className="param-label"),
        dcc.RadioItems(id=ids.CONTROLLER, value=DEFAULT_CONTROLLER, inline=True,
                       className="controller-select",
                       options=[{"label": cls.label, "value": key}
                                for key, cls in CONTROLLERS.items()]),
    ], className="selector")
    sidebar = html.Aside([*classroom.sidebar_blocks(), selector, *controller_panels(),
                          scenario_panel(), design_panel.requirements_panel()],
                         className="sidebar", tabIndex="-1",
                         id=ids.SIDEBAR, **{"aria-label": "Controls"})
    tune = html.Div([
        html.Div(id=ids.ATTENUATION, className="readout", **{"aria-live": "polite"}),
        html.P(id=ids.LOOP_DESCRIPTION, className="sr-only", **{"aria-live": "polite"}),
        html.Details([html.Summary("Why this figure? What each assumption costs",
                                   id=ids.WHY_SUMMARY, n_clicks=0),
                      html.Ul(id=ids.WHY_LIST, **{"aria-live": "polite"})],
                     id=ids.WHY, className="readout-why", hidden=True),
        html.Ul(id=ids.NOTICE, className="notice"),
        html.Button("Show the loop view here", id=ids.LOOP_HERE, n_clicks=0,
                    className="loop-here", **{"aria-pressed": "false",
                                              "aria-controls": ids.TUNE}),
        # the run's two graphs side by side (on screen with the readout at 1280x720),
        # then the loop and the controller's own view (beside them on a wide screen)
        html.Div([
            html.Div(_graph(ids.RESPONSE_GRAPH, "360px"), className="cell"),
            html.Div([_graph(ids.CURRENT_GRAPH, "360px"),
                      dcc.Checklist(id=ids.EXTRA_TRACES, value=[], inline=True,
                                    className="extras",
                                    options=[{"label": "force", "value": "force"},
                                             {"label": "D/A voltages", "value": "dac"}])],
                     className="cell"),
        ], className="grid grid-run"),
        # the requirements' scorecard, undo/redo and the pinned designs (issue 13)
        html.Div(id=ids.SCORECARD, className="scorecard"),
        design_panel.tools_bar(),
        *classroom.tune_blocks(),
        html.Div([
            html.Div([design_panel.loop_view_selector(),
                      _graph(ids.LOOP_GRAPH, "520px", design_panel.LOOP_GRAPH_CONFIG),
                      *design_panel.handle_keys_layer()],
                     className="cell loop-cell"),
            html.Div(_graph(ids.DETAIL_GRAPH, "520px"), id=ids.DETAIL_BOX,
                     className=onscreen.BOX_CLASS),
        ], className="grid grid-loop"),
        fuzzy_panel.layout(),
    ], id=ids.TUNE, className="tune")
    compare = html.Div([
        html.P("Every controller with their current settings on the same scenario; the "
               "comparison follows every change of the design or the scenario."),
        html.Button("Run comparison again", id=ids.COMPARE_RUN, n_clicks=0),
        html.P(id=ids.COMPARE_CAPTION, className="compare-caption", **{"aria-live": "polite"}),
        dcc.Loading(html.Div(id=ids.COMPARE_TABLE), type="dot"),
        _graph(ids.COMPARE_GRAPH),
    ])
    data = html.Div([
        html.P("Load a run the test bed recorded (CSV: a time column t in s and any of "
               "sprung_velocity, sprung_acceleration, deflection, force, ia, ib, ic, "
               "road_position; units by suffix such as _m_s, _mm, _g, or a '# units:' line; "
               "the dashboard's own traces CSV loads too). It is drawn over the current "
               "design's simulated run of the same scenario, with the RMS error per channel."),
        # no max_size: the browser would drop a larger file without a word; the page checks
        # the size itself (assets/datatab.js) and says why it keeps a file back
        dcc.Upload(html.Div(["Drop a CSV record here or ", html.A("choose a file")]),
                   id=ids.DATA_UPLOAD, accept=".csv,text/csv,text/plain",
                   multiple=False, className="data-upload"),
        html.P(f"At most {dataview.MAX_UPLOAD_BYTES / 1e6:.0f} MB (the dashboard's own traces CSV "
               f"of a 30 s run fits); qcar_web.Record.from_csv reads up to "
               f"{dataview.MAX_BYTES / 1e6:.0f} MB in Python.", className="data-hint"),
        dcc.Store(id=ids.DATA_RECORD),
        dcc.Store(id=ids.DATA_LIMITS, data={"max_bytes": dataview.MAX_UPLOAD_BYTES}),
        dcc.Checklist(id=ids.DATA_ALIGN, value=["align"], inline=True,
                      options=[{"label": "align time (lag estimate by cross-correlation)",
                                "value": "align"}]),
        html.P(id=ids.DATA_CAPTION, className="data-caption", **{"aria-live": "polite"}),
        html.Div(id=ids.DATA_TABLE),
        _graph(ids.DATA_GRAPH, "640px"),
        dcc.Store(id=ids.DATA_DESIGN),
    ])
    main = html.Main([*classroom.main_blocks(), dcc.Tabs(
        id=ids.TABS, value=ids.TAB_TUNE, mobile_breakpoint=0, children=[
        dcc.Tab(tune, label="Tune", value=ids.TAB_TUNE),
        dcc.Tab(compare, label="Compare", value=ids.TAB_COMPARE),
        dcc.Tab(studies_tab.layout(), label="Studies", value=ids.TAB_STUDIES),
        dcc.Tab(data, label="Data", value=ids.TAB_DATA),
        dcc.Tab(inloop_tab.layout(), label="In the loop", value=ids.TAB_INLOOP)])],
        className="main", id=ids.MAIN, tabIndex="-1", **{"aria-label": "Results"})
    # the first thing Tab reaches: past the header's toolbar straight to what matters
    # (to the tabs: where the results begin at every width; on a phone the main region
    # has no box of its own, see style.css)
    skip = html.Nav([html.A("Skip to the results", href=f"#{ids.TABS}"),
                     html.A("Skip to the controls", href=f"#{ids.SIDEBAR}")],
                    id=ids.SKIP_LINKS, className="skip-links", **{"aria-label": "Skip links"})
    return html.Div([
        dcc.Location(id=ids.URL, refresh=False),
        dcc.Store(id=ids.DESIGN_STORE), dcc.Store(id=ids.FUZZY_EDIT),
        dcc.Store(id=ids.FIGURE_SIGNATURES), *onscreen.stores(),
        dcc.Store(id=ids.DRAG_GATE), dcc.Store(id=ids.NOTES_TRIGGER), *state_sync.stores(),
        dcc.Download(id=ids.DOWNLOAD_JSON), dcc.Download(id=ids.DOWNLOAD_CSV),
        *classroom.stores(),
        dcc.Download(id=ids.DOWNLOAD_EXPORT),
        *design_panel.stores(),
        skip, header, html.Div([sidebar, main], className="body"), shortcuts.dialog(),
    ], className="app", id=ids.APP)
