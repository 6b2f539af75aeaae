"""The "Studies" tab's pure part: study specs, validation, runs and their plain-data views.

No Dash here (the tab's layout and callbacks are :mod:`.studies_tab`).  :func:`clean_study`
validates the form, :func:`run_study` runs a study through :mod:`qcar_web.sweeps`
(memoizable on its scalar arguments), :func:`study_view` turns its result into a figure
and sentences, and :func:`execute` does all three for one request, never raising.
Sizes are bounded (:data:`StudySpec.max_points`, :data:`qcar_web.sweeps.MAX_RUNS`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from .. import sweeps
from ..controllers import CONTROLLERS
from ..params import (
    ALL_PARAMS,
    CONTROLLER_KEYS,
    controller_from_params,
    parse_number,
    scenario_from_params,
)
from . import figures as fg
from . import state, views

log = logging.getLogger("qcar_web.studies")


@dataclass(frozen=True)
class StudySpec:
    """One study of the tab.

    ``kind``: ``"sweep"`` (one parameter ``param_id`` of ``controller``; the controller
    attribute swept is the parameter's :attr:`~qcar_web.params.ParamSpec.field`),
    ``"frequency"`` (cam frequency, all four controllers) or ``"autotune"`` (the store's
    controller; ``points`` = evaluations).  ``low``/``high``/``points`` are the form's
    defaults; ``max_points`` bounds the work.
    """

    key: str
    label: str
    kind: str
    controller: str | None = None
    param_id: str | None = None
    low: float = 0.0
    high: float = 0.0
    points: int = 10
    max_points: int = 100

    @property
    def spec(self):
        return ALL_PARAMS[self.param_id] if self.param_id else None

    @property
    def field(self) -> str | None:
        """The controller attribute swept (the parameter's own ``field``)."""
        return self.spec.field if self.spec is not None else None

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
                             f"lq-q{i}", float(f"{q / 100:.3g}"), float(f"{q * 100:.3g}"),
                             13, 100))
    return out


STUDIES: dict[str, StudySpec] = {s.key: s for s in (
    StudySpec("smc-eps", "Sliding mode: guard width eps (Figs. 20-22)", "sweep", "smc",
              "smc-epsilon", 0.002, 0.009, 8, 200),
    StudySpec("lq-r", "LQ servo: control weight R", "sweep", "lq", "lq-r", 1e-4, 1e-1,
              13, 100),
    *_q_studies(),
    StudySpec("ll-gain", "Lead-lag: gain K", "sweep", "leadlag", "ll-gain", 1.0, 100.0,
              13, 200),
    StudySpec("road-freq", "Road frequency 2-8 Hz, all four controllers", "frequency",
              param_id="road-freq", low=2.0, high=8.0, points=13,
              max_points=sweeps.MAX_RUNS // len(CONTROLLERS)),
    StudySpec("autotune", "Auto-tune the selected controller (4 A limit, stable loop)",
              "autotune", points=30, max_points=60),
)}
DEFAULT_STUDY = "smc-eps"
#: Auto-tuned parameters per controller (each sets its spec's ``field``).
AUTOTUNE_PARAMS = {"leadlag": ("ll-gain",), "lq": ("lq-r",), "fuzzy": ("fz-out-domain",),
                   "smc": ("smc-alpha", "smc-w1")}
#: Auto-tune bounds: the current value divided and multiplied by this (within its range).
AUTOTUNE_SPAN = 10.0
#: At most this many invalid points are listed under the plot.
MAX_INVALID_LISTED = 50


# --- validation ---------------------------------------------------------------------------------
def clean_study(kind, low, high, points) -> tuple[StudySpec, float, float, int, list[str]]:
    """Validate the study form: ``(spec, low, high, points, notices)``; ``ValueError`` if
    ``kind`` is not a study."""
    if not isinstance(kind, str) or kind not in STUDIES:
        raise ValueError("that is not one of the studies offered")
    st = STUDIES[kind]
    notices = []
    n = parse_number(points)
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
        x = parse_number(value)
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

    Arguments are the cleaned ones (:func:`clean_study`, :func:`.views.full_key`).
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
    for pid in tuned:
        spec, v = ALL_PARAMS[pid], float(params[pid])
        bounds[spec.field] = (max(spec.min, v / AUTOTUNE_SPAN), min(spec.max, v * AUTOTUNE_SPAN))
    kw = scen.kwargs()
    before = sweeps.evaluate(ctrl, **kw)
    res = sweeps.autotune(ctrl, bounds, current_limit_a=scen.actuator.design_limit_a,
                          max_evals=points, progress=report, **kw)
    after_params = dict(params)
    for pid in tuned:
        spec = ALL_PARAMS[pid]
        after_params[pid] = float(f"{min(max(res.parameters[spec.field], spec.min), spec.max):.4g}")
    return dict(base, controller=controller, label=CONTROLLERS[controller].label,
                before=_point(before), after=_point(res.point), evaluations=res.evaluations,
                changed={pid: (float(params[pid]), after_params[pid]) for pid in tuned},
                query=state.to_query(controller, after_params))


def study_view(result: dict) -> dict:
    """The plain-data view of a :func:`run_study` result.

    ``{"figure", "error": None, "notices": [], "summary": [sentences], "changes":
    [sentences] (auto-tune), "link": href of the tuned design or None, "invalid": [one
    sentence per point left out of the plot]}``.
    """
    limit = result.get("limit_a")
    if result["kind"] == "autotune":
        b, a = result["before"], result["after"]

        def att(p):
            return f"{p['attenuation_pct']:.1f} %" if p["valid"] else f"invalid ({p['reason']})"
        summary = [f"{result['label']}: {result['evaluations']} evaluations; attenuation "
                   f"{att(b)} -> {att(a)}, peak current {a['peak_current_a']:.2f} A "
                   f"(limit {limit:g} A)."]
        return _view(fg.autotune_figure(b, a, limit_a=limit), summary=summary,
                     changes=[f"{ALL_PARAMS[pid].label}: {old:.4g} -> {new:.4g}"
                              for pid, (old, new) in result["changed"].items()],
                     link="/" + result["query"])
    series = result["series"]
    if result["kind"] == "frequency":
        fig = fg.frequency_figure(series, title=result["title"])
    else:
        fig = fg.sweep_figure(series[0], result["x_label"], result["title"],
                              log_x=result["log_x"], limit_a=limit)
    bad = fg.invalid_points(series, result["x_label"])
    n = sum(len(s["x"]) for s in series)
    return _view(fig, summary=[f"{n} runs, {n - len(bad)} valid.", *result.get("notes", [])],
                 invalid=bad[:MAX_INVALID_LISTED])


def _view(figure, error=None, notices=(), summary=(), changes=(), link=None,
          invalid=()) -> dict:
    return {"figure": figure, "error": error, "notices": list(notices), "summary": list(summary),
            "changes": list(changes), "link": link, "invalid": list(invalid)}


def error_view(message: str) -> dict:
    """The view of a study that could not run: the sentence in the plot and the summary."""
    return _view(fg.empty_figure(message), error=message)


def execute(kind, low, high, points, data, memo=None, progress=None) -> dict:
    """Validate, run (memoized through ``memo``) and view one study; never raises.

    ``data``: the design store; ``memo``: a :class:`.cache.Memo` or None; ``progress(done,
    total)``: as for :func:`run_study`.  Returns a :func:`study_view` dict, with the
    validation notices of the form and the store in ``notices``.
    """
    try:
        st, lo, hi, n, notices = clean_study(kind, low, high, points)
        controller, params, more = views.design_from_store(data)
        args = (st.key, lo, hi, n, controller, views.full_key(params))
        compute = lambda: run_study(*args, progress=progress)  # noqa: E731
        result = compute() if memo is None else memo.cached("study", args, compute)
        view = study_view(result)
    except ValueError as exc:
        return error_view(f"The study could not run: {exc}.")
    except Exception as exc:
        log.exception("study %r failed", kind)
        return error_view(f"The study failed: {type(exc).__name__}: {exc}.")
    view["notices"] = notices + more
    return view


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
