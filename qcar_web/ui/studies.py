"""The "Studies" tab: parameter sweeps, the road-frequency sweep and the auto-tune.

Each study runs as a Dash background callback (progress bar, cancel button) through the
app's manager (:mod:`qcar_web.ui.background`), on the design and scenario of the app's
store, validated again here.  The pure parts take and return plain data:
:func:`clean_study` validates the form, :func:`run_study` runs a study (memoizable on its
scalar arguments) and :func:`study_outputs` turns its result into a figure and sentences.
Sizes are bounded (:data:`StudySpec.max_points`, :data:`qcar_web.sweeps.MAX_RUNS`).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from dash import Input, Output, State, dcc, html, no_update

from .. import sweeps
from ..controllers import CONTROLLERS
from ..params import (ALL_PARAMS, CONTROLLER_KEYS, controller_from_params, scenario_from_params)
from . import figures as fg
from . import ids, state

log = logging.getLogger("qcar_web.studies")

#: How often the page asks for a running study's progress, ms.
POLL_INTERVAL_MS = 500


@dataclass(frozen=True)
class StudySpec:
    """One study of the tab.

    ``kind``: ``"sweep"`` (one parameter ``param_id`` of ``controller``, field ``field`` of the
    controller object), ``"frequency"`` (cam frequency, all four controllers) or
    ``"autotune"`` (the store's controller; ``points`` = evaluations).  ``low``/``high``/
    ``points`` are the form's defaults; ``max_points`` bounds the work.
    """

    key: str
    label: str
    kind: str
    controller: str | None = None
    param_id: str | None = None
    field: str | None = None
    low: float = 0.0
    high: float = 0.0
    points: int = 10
    max_points: int = 100

    @property
    def spec(self):
        return ALL_PARAMS[self.param_id] if self.param_id else None

    @property
    def log(self) -> bool:
        return bool(self.spec is not None and self.spec.log)

    @property
    def x_label(self) -> str:
        s = self.spec
        return f"{s.label} ({s.unit})" if s is not None and s.unit else (s.label if s else "")


def _q_studies():
    names = ("z", "xs'", "xus'", "xs-xus", "xus-xr")
    out = []
    for i, name in enumerate(names):
        q = ALL_PARAMS[f"lq-q{i}"].default
        out.append(StudySpec(f"lq-q{i}", f"LQ servo: Q weight on {name}", "sweep", "lq",
                             f"lq-q{i}", f"q[{i}]", float(f"{q / 100:.3g}"),
                             float(f"{q * 100:.3g}"), 13, 100))
    return out


STUDIES: dict[str, StudySpec] = {s.key: s for s in (
    StudySpec("smc-eps", "Sliding mode: guard width eps (Figs. 20-22)", "sweep", "smc",
              "smc-epsilon", "eps", 0.002, 0.009, 8, 200),
    StudySpec("lq-r", "LQ servo: control weight R", "sweep", "lq", "lq-r", "r", 1e-4, 1e-1,
              13, 100),
    *_q_studies(),
    StudySpec("ll-gain", "Lead-lag: gain K", "sweep", "leadlag", "ll-gain", "gain", 1.0,
              100.0, 13, 200),
    StudySpec("road-freq", "Road frequency 2-8 Hz, all four controllers", "frequency",
              param_id="road-freq", low=2.0, high=8.0, points=13,
              max_points=sweeps.MAX_RUNS // len(CONTROLLERS)),
    StudySpec("autotune", "Auto-tune the selected controller (4 A limit, stable loop)",
              "autotune", points=30, max_points=60),
)}
DEFAULT_STUDY = "smc-eps"
#: Auto-tuned parameters per controller: parameter id -> field of the controller object.
AUTOTUNE_PARAMS = {"leadlag": {"ll-gain": "gain"}, "lq": {"lq-r": "r"},
                   "fuzzy": {"fz-out-domain": "out_domain_n"},
                   "smc": {"smc-alpha": "alpha", "smc-w1": "w1"}}
#: Auto-tune bounds: the current value divided and multiplied by this (within its range).
AUTOTUNE_SPAN = 10.0


# --- validation ---------------------------------------------------------------------------------
def _number(value):
    if isinstance(value, bool) or value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return x if math.isfinite(x) else None


def clean_study(kind, low, high, points) -> tuple[StudySpec, float, float, int, list[str]]:
    """Validate the study form: ``(spec, low, high, points, notices)``; ``ValueError`` if
    ``kind`` is not a study."""
    if not isinstance(kind, str) or kind not in STUDIES:
        raise ValueError("that is not one of the studies offered")
    st = STUDIES[kind]
    notices = []
    n = _number(points)
    if n is None:
        n = st.points
        notices.append(f"Points: not a number; using {n}.")
    n_clean = int(min(max(round(n), 1), st.max_points))
    if n_clean != n:
        notices.append(f"Points: {n:g} is outside [1, {st.max_points}]; using {n_clean}.")
    if st.kind == "autotune":
        return st, 0.0, 0.0, n_clean, notices
    spec = st.spec
    lo_hi = []
    for name, value, default in (("From", low, st.low), ("To", high, st.high)):
        x = _number(value)
        if x is None:
            notices.append(f"{name}: not a number; using {default:g}.")
            x = default
        c = min(max(x, spec.min), spec.max)
        if st.log and c <= 0:
            c = spec.min
        if c != x:
            notices.append(f"{name}: {x:g} is outside [{spec.min:g}, {spec.max:g}]; using {c:g}.")
        lo_hi.append(c)
    lo, hi = sorted(lo_hi)
    if lo == hi and n_clean > 1:
        n_clean = 1
        notices.append("From and To are equal: one point.")
    return st, lo, hi, n_clean, notices


def study_values(st: StudySpec, low: float, high: float, points: int) -> np.ndarray:
    """The swept values: geometric for a log-scale parameter, else linear."""
    if points == 1:
        return np.array([low])
    return np.geomspace(low, high, points) if st.log else np.linspace(low, high, points)


# --- running (pure: plain data in and out) ----------------------------------------------------
def _series(key, label, sw: sweeps.Sweep) -> dict:
    return {"key": key, "label": label, "x": [float(v) for v in sw.values],
            "attenuation_pct": [float(p.attenuation_pct) for p in sw.points],
            "peak_current_a": [float(p.peak_current_a) for p in sw.points],
            "fraction_at_limit": [float(p.fraction_at_limit) for p in sw.points],
            "valid": [bool(p.valid) for p in sw.points],
            "reason": [str(p.reason) for p in sw.points]}


def _point(p: sweeps.Point) -> dict:
    return {"valid": bool(p.valid), "attenuation_pct": float(p.attenuation_pct),
            "peak_current_a": float(p.peak_current_a),
            "fraction_at_limit": float(p.fraction_at_limit), "reason": str(p.reason)}


def _throttled(progress, total_hint: int):
    """Call ``progress(done, total)`` about 50 times per study, and always at the end."""
    if progress is None:
        return None
    last = [0]

    def report(done, total):
        if done >= total or done - last[0] >= max(1, total // 50):
            last[0] = done
            progress(done, total)
    return report


def run_study(kind: str, low: float, high: float, points: int, controller: str,
              fkey: tuple, progress=None) -> dict:
    """Run the study ``kind`` on the design ``(controller, dict(fkey))``; plain-data result.

    Arguments are the cleaned ones (:func:`clean_study`, :func:`~.callbacks.full_key`).
    ``progress(done, total)`` is called as runs complete.  ``ValueError`` when the design
    cannot be built at all.
    """
    st = STUDIES[kind]
    params = dict(fkey)
    scen = scenario_from_params(params)
    report = _throttled(progress, points)
    base = {"kind": st.kind, "study": kind, "title": st.label, "limit_a":
            scen.actuator.design_limit_a, "x_label": st.x_label, "log_x": st.log}
    if st.kind == "sweep":
        ctrl = controller_from_params(st.controller, params)
        sw = sweeps.sweep(ctrl, st.field, study_values(st, low, high, points), progress=report,
                          **scen.kwargs())
        return dict(base, series=[_series(st.controller, CONTROLLERS[st.controller].label, sw)])
    if st.kind == "frequency":
        ctrls, notes = {}, []
        for key in CONTROLLER_KEYS:
            try:
                ctrls[key] = controller_from_params(key, params)
            except ValueError as exc:
                notes.append(f"{CONTROLLERS[key].label} left out: {exc}")
        if not ctrls:
            raise ValueError("no controller can be built from this design")
        kw = {k: v for k, v in scen.kwargs().items() if k != "road"}
        out = sweeps.frequency_sweep(ctrls, study_values(st, low, high, points),
                                     amplitude_m=params["road-amplitude"] * 1e-3,
                                     progress=report, **kw)
        return dict(base, x_label="road frequency (Hz)", notes=notes,
                    series=[_series(k, CONTROLLERS[k].label, sw) for k, sw in out.items()])
    # auto-tune
    ctrl = controller_from_params(controller, params)
    tuned = AUTOTUNE_PARAMS[controller]
    bounds = {}
    for pid, fld in tuned.items():
        spec, v = ALL_PARAMS[pid], float(params[pid])
        bounds[fld] = (max(spec.min, v / AUTOTUNE_SPAN), min(spec.max, v * AUTOTUNE_SPAN))
    kw = scen.kwargs()
    before = sweeps.evaluate(ctrl, **kw)
    res = sweeps.autotune(ctrl, bounds, current_limit_a=scen.actuator.design_limit_a,
                          max_evals=points, progress=report, **kw)
    after_params = dict(params)
    for pid, fld in tuned.items():
        spec = ALL_PARAMS[pid]
        after_params[pid] = float(f"{min(max(res.parameters[fld], spec.min), spec.max):.4g}")
    return dict(base, controller=controller, label=CONTROLLERS[controller].label,
                before=_point(before), after=_point(res.point), evaluations=res.evaluations,
                changed={pid: (float(params[pid]), after_params[pid]) for pid in tuned},
                query=state.to_query(controller, after_params))


def study_outputs(result: dict) -> tuple:
    """``(figure, summary children, invalid-point children)`` of a :func:`run_study` result."""
    limit = result.get("limit_a")
    if result["kind"] == "autotune":
        fig = fg.autotune_figure(result["before"], result["after"], limit_a=limit)
        b, a = result["before"], result["after"]

        def att(p):
            return f"{p['attenuation_pct']:.1f} %" if p["valid"] else f"invalid ({p['reason']})"
        changes = [html.Li(f"{ALL_PARAMS[pid].label}: {old:.4g} -> {new:.4g}")
                   for pid, (old, new) in result["changed"].items()]
        summary = [html.P(f"{result['label']}: {result['evaluations']} evaluations; attenuation "
                          f"{att(b)} -> {att(a)}, peak current {a['peak_current_a']:.2f} A "
                          f"(limit {limit:g} A)."),
                   html.Ul(changes),
                   dcc.Link("Open the tuned design in the Tune tab", href="/" + result["query"],
                            id="study-apply")]
        return fig, summary, []
    series = result["series"]
    if result["kind"] == "frequency":
        fig = fg.frequency_figure(series, title=result["title"])
    else:
        fig = fg.sweep_figure(series[0], result["x_label"], result["title"],
                              log_x=result["log_x"], limit_a=limit)
    bad = fg.invalid_points(series, result["x_label"])
    n = sum(len(s["x"]) for s in series)
    summary = [html.P(f"{n} runs, {n - len(bad)} valid.")]
    summary += [html.P(note) for note in result.get("notes", [])]
    invalid = ([html.P("Left out of the plot:"), html.Ul([html.Li(x) for x in bad[:50]])]
               if bad else [])
    return fig, summary, invalid


def error_outputs(message: str) -> tuple:
    """The outputs of a study that could not run: the sentence in the plot and the summary."""
    return fg.empty_figure(message), [html.P(message, className="study-error")], []


def job_failed(exc) -> list:
    """Outputs for a background job that raised outside :func:`execute` (Dash's ``on_error``):
    one log line, and a plain sentence in the page."""
    first = (str(exc).splitlines() or [""])[0][:300]
    log.error("background study failed: %s", first)
    return list(error_outputs("The study failed in the background worker (see the server "
                              "log); nothing was computed."))


def execute(kind, low, high, points, data, memo=None, progress=None) -> tuple:
    """Validate, run (memoized through ``memo``) and draw one study; never raises."""
    from .callbacks import design_from_store, full_key

    try:
        st, lo, hi, n, notices = clean_study(kind, low, high, points)
        controller, params, more = design_from_store(data)
        args = (st.key, lo, hi, n, controller, full_key(params))
        compute = lambda: run_study(*args, progress=progress)  # noqa: E731
        result = compute() if memo is None else memo.cached("study", args, compute)
        fig, summary, invalid = study_outputs(result)
    except ValueError as exc:
        return error_outputs(f"The study could not run: {exc}.")
    except Exception as exc:  # noqa: BLE001 - a bug must still end the job with a sentence
        log.exception("study %r failed", kind)
        return error_outputs(f"The study failed: {type(exc).__name__}: {exc}.")
    notes = [html.P(x, className="study-notice") for x in notices + more]
    return fig, notes + summary, invalid


# --- layout and callbacks ---------------------------------------------------------------------
def _graph_config():
    from .layout import GRAPH_CONFIG
    return GRAPH_CONFIG


def form_values(kind) -> tuple:
    """``(low, high, points, range hidden, hint)`` the form shows for study ``kind``."""
    st = STUDIES.get(kind) if isinstance(kind, str) else None
    st = st or STUDIES[DEFAULT_STUDY]
    if st.kind == "autotune":
        hint = (f"Points = evaluations (at most {st.max_points}); tunes "
                + "; ".join(f"{CONTROLLERS[k].label}: "
                            + ", ".join(ALL_PARAMS[p].label for p in v)
                            for k, v in AUTOTUNE_PARAMS.items())
                + f" within /{AUTOTUNE_SPAN:g} .. x{AUTOTUNE_SPAN:g} of the current values.")
        return st.low, st.high, st.points, True, hint
    spec = st.spec
    hint = (f"{st.x_label}: from {spec.min:g} to {spec.max:g}"
            + (" (log spacing)" if st.log else "") + f"; at most {st.max_points} points"
            + (" per controller." if st.kind == "frequency" else "."))
    return st.low, st.high, st.points, False, hint


def layout() -> html.Div:
    """The Studies tab's content."""
    low, high, n, hidden, hint = form_values(DEFAULT_STUDY)
    return html.Div([
        html.P("Parameter studies on the current design and scenario; they run in the "
               "background."),
        html.Div([
            html.Label("Study", htmlFor=ids.STUDY_KIND, className="param-label"),
            dcc.Dropdown(id=ids.STUDY_KIND, value=DEFAULT_STUDY, clearable=False,
                         options=[{"label": s.label, "value": k} for k, s in STUDIES.items()]),
        ], className="param"),
        html.Div([
            html.Label(["From ", dcc.Input(id=ids.STUDY_LOW, type="number", value=low,
                                           step="any", className="num")]),
            html.Label(["To ", dcc.Input(id=ids.STUDY_HIGH, type="number", value=high,
                                         step="any", className="num")]),
        ], id=ids.STUDY_RANGE_ROW, hidden=hidden, className="study-row"),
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
        dcc.Graph(id=ids.STUDY_GRAPH, config=_graph_config(), style={"height": "560px"},
                  figure=fg.empty_figure("Choose a study and press Run.")),
        html.Div(id=ids.STUDY_INVALID, className="study-invalid"),
    ])


def register(app, memo=None) -> None:
    """Attach the Studies callbacks to ``app``: background ones when it has a manager."""
    manager = getattr(app, "_background_manager", None)
    outputs = (Output(ids.STUDY_GRAPH, "figure"), Output(ids.STUDY_SUMMARY, "children"),
               Output(ids.STUDY_INVALID, "children"))
    inputs = (Input(ids.STUDY_RUN, "n_clicks"), State(ids.STUDY_KIND, "value"),
              State(ids.STUDY_LOW, "value"), State(ids.STUDY_HIGH, "value"),
              State(ids.STUDY_POINTS, "value"), State(ids.DESIGN_STORE, "data"))

    if manager is not None:
        @app.callback(
            *outputs, *inputs, background=True, prevent_initial_call=True,
            interval=POLL_INTERVAL_MS, on_error=job_failed,
            running=[(Output(ids.STUDY_RUN, "disabled"), True, False),
                     (Output(ids.STUDY_CANCEL, "disabled"), False, True),
                     (Output(ids.STUDY_PROGRESS_BOX, "hidden"), False, True)],
            progress=[Output(ids.STUDY_PROGRESS, "value"), Output(ids.STUDY_PROGRESS, "max"),
                      Output(ids.STUDY_PROGRESS_TEXT, "children")],
            progress_default=[0, 1, ""],
            cancel=[Input(ids.STUDY_CANCEL, "n_clicks")])
        def _study(set_progress, _n, kind, low, high, points, data):
            def progress(done, total):
                set_progress((done, total, f"{done} / {total} runs"))
            return execute(kind, low, high, points, data, memo, progress)
    else:
        @app.callback(*outputs, *inputs, prevent_initial_call=True)
        def _study(_n, kind, low, high, points, data):
            return execute(kind, low, high, points, data, memo)

    @app.callback(Output(ids.STUDY_NOTE, "children"), Input(ids.STUDY_RUN, "n_clicks"),
                  Input(ids.STUDY_CANCEL, "n_clicks"), prevent_initial_call=True)
    def _note(_run, _cancel):
        from dash import ctx
        return "Study cancelled." if ctx.triggered_id == ids.STUDY_CANCEL else ""

    @app.callback(Output(ids.STUDY_LOW, "value"), Output(ids.STUDY_HIGH, "value"),
                  Output(ids.STUDY_POINTS, "value"), Output(ids.STUDY_RANGE_ROW, "hidden"),
                  Output(ids.STUDY_HINT, "children"), Input(ids.STUDY_KIND, "value"),
                  prevent_initial_call=True)
    def _form(kind):
        if not isinstance(kind, str) or kind not in STUDIES:
            return (no_update,) * 5
        return form_values(kind)
