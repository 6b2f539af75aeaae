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

from ... import sweeps
from ...kinds import CONTROLLERS, KINDS
from ...params import (
    ALL_PARAMS,
    CONTROLLER_KEYS,
    clean_params,
    controller_from_params,
    parse_number,
    scenario_from_params,
)
from ..kinds import UI_KINDS
from ..plots import figures as fg
from . import state, views

log = logging.getLogger("qcar_web.studies")


@dataclass(frozen=True)
class StudySpec:
    """One study of the tab.

    ``kind``: ``"sweep"`` (one parameter ``param_id`` of ``controller``; the controller
    attribute swept is the parameter's :attr:`~qcar_web.params.ParamSpec.field`),
    ``"frequency"`` (cam frequency, every controller) or ``"autotune"`` (the store's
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
    StudySpec("smc-eps-view", "Sliding mode: the eps study of Figs. 20-22 as one view "
              "(responses overlaid, sliding figures against eps)", "eps", "smc", "smc-epsilon",
              0.002, 0.009, 8, 20),
    StudySpec("lq-r", "LQ servo: control weight R", "sweep", "lq", "lq-r", 1e-4, 1e-1,
              13, 100),
    *_q_studies(),
    StudySpec("ll-gain", "Lead-lag: gain K", "sweep", "leadlag", "ll-gain", 1.0, 100.0,
              13, 200),
    StudySpec("road-freq", "Road frequency 2-8 Hz, every controller", "frequency",
              param_id="road-freq", low=2.0, high=8.0, points=13,
              max_points=sweeps.MAX_RUNS // len(CONTROLLERS)),
    StudySpec("autotune", "Auto-tune the selected controller's gain (current and time at "
              "the limit, stable loop)", "autotune", points=30, max_points=60),
    StudySpec("autotune-full", "Auto-tune the gain with the lead-lag zeros and poles (or every "
              "weight of the other controllers)", "autotune", points=80, max_points=200),
    StudySpec("robustness", "Robustness: the selected design on 1000 beds (load 30 %, spring "
              "10 %, force constant 10 %)", "robustness", points=1000, max_points=20000),
)}
#: The robustness study's spread (relative standard deviations, :func:`qcar_web.monte_carlo`).
ROBUSTNESS_SPREAD = {"ms": 0.3, "k": 0.1, "c_inv": 0.1}
#: Its Bode envelope and margins use at most this many samples.
ROBUSTNESS_ENVELOPE_SAMPLES = 200
#: Default requirement of the robustness study: attenuation at least this, %.
DEFAULT_MIN_ATTENUATION_PCT = 30.0
DEFAULT_STUDY = "smc-eps"
#: Auto-tuned parameters per controller (each sets its spec's ``field``).
AUTOTUNE_PARAMS = {key: kind.autotune_params for key, kind in KINDS.items()}
#: ... and for the ``autotune-full`` study: the lead-lag zeros and poles too, and so on.
AUTOTUNE_FULL_PARAMS = {key: kind.autotune_full_params for key, kind in KINDS.items()}
#: Default bound on the time at the current limit for the auto-tune, % of the steady
#: controller-on window.  A design at the limit most of the time is a bang-bang controller
#: whose linear design and margins no longer describe it; the form lets the user change it.
DEFAULT_MAX_AT_LIMIT_PCT = 60.0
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
    if st.kind in ("autotune", "robustness"):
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


def clean_max_at_limit(value) -> tuple[float, list[str]]:
    """The auto-tune's bound on the time at the current limit, % (0..100), with notices."""
    x = parse_number(value)
    if x is None:
        return DEFAULT_MAX_AT_LIMIT_PCT, [f"Time at the limit: not a number; using "
                                          f"{DEFAULT_MAX_AT_LIMIT_PCT:g} %."]
    c = min(max(float(x), 0.0), 100.0)
    return c, ([] if c == x else [f"Time at the limit: {x:g} % is outside [0, 100]; "
                                  f"using {c:g} %."])


def current_limit(scen) -> float:
    """The current a design may draw, A: the assumption set's flagged guideline where it has
    one (``as-run``: the 4 A thermal guideline, the clamp being the amplifiers'), else the
    clamp itself (``printed``: the design limit)."""
    g = getattr(scen, "guideline_a", None)
    return float(g) if g else float(scen.actuator.design_limit_a)


def sweep_of(pid: str) -> StudySpec | None:
    """The one-parameter sweep study of parameter ``pid``, if the tab offers one."""
    return next((s for s in STUDIES.values() if s.kind == "sweep" and s.param_id == pid), None)


def study_values(st: StudySpec, low: float, high: float, points: int) -> np.ndarray:
    """The swept values: geometric for a log-scale parameter, else linear."""
    if points == 1:
        return np.array([low])
    return np.geomspace(low, high, points) if st.log else np.linspace(low, high, points)


# --- running (pure: plain data in and out) ----------------------------------------------------
def _series(key, label, sw: sweeps.Sweep) -> dict:
    return {"key": key, "label": label, "color": UI_KINDS[key].color,
            "x": [float(v) for v in sw.values],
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
              fkey: tuple, max_at_limit_pct: float = DEFAULT_MAX_AT_LIMIT_PCT,
              progress=None) -> dict:
    """Run the study ``kind`` on the design ``(controller, dict(fkey))``; plain-data result.

    Arguments are the cleaned ones (:func:`clean_study`, :func:`.views.full_key`,
    :func:`clean_max_at_limit`: the auto-tune's bound on the time at the limit, %).
    ``progress(done, total)`` is called as runs complete.  ``ValueError`` when the design
    cannot be built at all.
    """
    st = STUDIES[kind]
    params = dict(fkey)
    scen = scenario_from_params(params)
    report = _throttled(progress, points)
    base = {"kind": st.kind, "study": kind, "title": st.label, "limit_a": current_limit(scen),
            "x_label": st.x_label, "log_x": st.log}
    if st.kind == "sweep":
        ctrl = controller_from_params(st.controller, params)
        sw = sweeps.sweep(ctrl, st.field, study_values(st, low, high, points), progress=report,
                          **scen.kwargs())
        current = dict(_point(sweeps.evaluate(ctrl, **scen.kwargs())),
                       x=float(params[st.param_id]))
        return dict(base, current=current, param_id=st.param_id,
                    series=[_series(st.controller, CONTROLLERS[st.controller].label, sw)])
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
        cam = params["road"] == "cam"
        return dict(base, x_label="road frequency (Hz)", notes=notes, param_id="road-freq",
                    current={"x": float(params["road-freq"])} if cam else None,
                    series=[_series(k, CONTROLLERS[k].label, sw) for k, sw in out.items()])
    if st.kind == "eps":
        ctrl = controller_from_params("smc", params)
        sw = sweeps.sweep(ctrl, "eps", study_values(st, low, high, points), progress=report,
                          reduce=_eps_row, **scen.kwargs())
        rows = [r if isinstance(r, dict) else
                {"eps": float(v), "valid": False, "reason": r.reason}
                for v, r in zip(sw.values, sw.points, strict=True)]
        return dict(base, rows=rows, current_eps=float(params["smc-epsilon"]))
    if st.kind == "robustness":
        return _run_robustness(st, points, controller, params, scen, progress, base)
    # auto-tune
    return _run_autotune(st, points, controller, params, scen, max_at_limit_pct, report, base)


#: Points of each response the eps view keeps (min/max decimated).
EPS_RESPONSE_POINTS = 1200


def _eps_row(ctrl, **sim_kwargs) -> dict:
    """One eps of the eps view: the run's attenuation, :func:`qcar_web.sliding.run_figures`
    and its velocity response (decimated), as plain data."""
    from ... import sliding
    from ...simulation import simulate
    res = simulate(ctrl, **sim_kwargs)
    if res.diverged:
        return {"eps": float(ctrl.eps), "valid": False, "reason": "the run diverged"}
    att = res.metrics().attenuation_pct
    t, v = fg.downsample_minmax(res.t, res.sprung_velocity, EPS_RESPONSE_POINTS)
    return {"eps": float(ctrl.eps), "valid": True, "reason": "",
            "attenuation_pct": None if att is None else float(att),
            **{k: (None if x is None else float(x))
               for k, x in sliding.run_figures(ctrl, res).items()},
            "t": t.tolist(), "v": v.tolist()}


def _eps_view(result: dict) -> dict:
    """The eps view: the figure and sentences, with the thesis's trend
    (:func:`qcar_web.report.thesis_trend`) when the sweep holds its eps values."""
    from ...report import thesis_trend
    rows = result["rows"]
    good = [r for r in rows if r["valid"] and r.get("attenuation_pct") is not None]
    summary = [f"{len(rows)} runs, {len(good)} valid (the design's other parameters and the "
               "scenario as on the Tune tab)."]
    if good:
        a = [r["attenuation_pct"] for r in good]
        summary.append(f"Attenuation {min(a):.1f} to {max(a):.1f} % over eps "
                       f"{good[0]['eps']:g} to {good[-1]['eps']:g}; a phase at its current cap "
                       f"{100 * min(r['fraction_at_limit'] for r in good):.0f} to "
                       f"{100 * max(r['fraction_at_limit'] for r in good):.0f} % of the time.")
        tr = thesis_trend(good)
        if tr["flat_spread_pts"] is not None:
            summary.append(
                "Figs. 20-22's trend (flat from 0.002 to 0.006, degraded from 0.007): "
                + ("reproduced" if tr["reproduces"] else "not reproduced")
                + f" (spread {tr['flat_spread_pts']:.1f} points over 0.002-0.006, drop "
                  f"{tr['drop_at_0.009_pts']:+.1f} points from 0.006 to 0.009).")
    bad = [f"eps = {r['eps']:g}: {r['reason']}" for r in rows if not r["valid"]]
    fig = fg.eps_study_figure(rows, title=result["title"], current_eps=result.get("current_eps"))
    return _view(fig, summary=summary, invalid=bad[:MAX_INVALID_LISTED])


def _run_robustness(st, points, controller, params, scen, progress, base):
    """The Monte Carlo branch of :func:`run_study`: per-sample figures as lists, their
    percentiles, and for a linear design the loop's Bode envelope and grid margins."""
    from ... import batch

    ctrl = controller_from_params(controller, params)
    kw = scen.kwargs()
    chunk = max(50, points // 20)
    res = batch.monte_carlo(ctrl, n=points, spread=ROBUSTNESS_SPREAD, seed=0, chunk_size=chunk,
                            progress=progress, **kw)
    env = None
    try:
        study = batch.make_study(ctrl, points, ROBUSTNESS_SPREAD, 0, **kw)
        e = batch.bode_envelope(study, max_samples=ROBUSTNESS_ENVELOPE_SAMPLES)
        env = {"omega": e.omega.tolist(), "mag_db": e.mag_db.tolist(),
               "phase_deg": e.phase_deg.tolist(), "nominal_mag_db": e.nominal_mag_db.tolist(),
               "nominal_phase_deg": e.nominal_phase_deg.tolist(),
               "gain_margin_db": e.gain_margin_db.tolist(),
               "phase_margin_deg": e.phase_margin_deg.tolist()}
    except ValueError:
        pass    # a nonlinear design has no loop transfer function
    return dict(base, controller=controller, label=CONTROLLERS[controller].label, n=res.n,
                spread=ROBUSTNESS_SPREAD, attenuation_pct=res.attenuation_pct.tolist(),
                peak_current_a=res.peak_current_a.tolist(),
                fraction_at_limit=res.fraction_at_limit.tolist(), stable=res.stable.tolist(),
                percentiles=res.percentiles(), envelope=env,
                cam=params["road"] == "cam")


def robustness_view(result: dict, current_limit_a=None, min_attenuation_pct=None) -> dict:
    """The view of a robustness result for the requirements (a current limit, A, and an
    attenuation threshold, %; defaults: the scenario's limit and
    :data:`DEFAULT_MIN_ATTENUATION_PCT`)."""
    from ...batch import MonteCarloResult

    lim = result["limit_a"] if current_limit_a is None else current_limit_a
    att_min = DEFAULT_MIN_ATTENUATION_PCT if min_attenuation_pct is None else min_attenuation_pct
    arr = {k: np.asarray(result[k], dtype=bool if k == "stable" else float)
           for k in ("attenuation_pct", "peak_current_a", "fraction_at_limit", "stable")}
    mc = MonteCarloResult(**arr, max_pole_abs=np.zeros(result["n"]), samples={}, seed=0,
                          spread=result["spread"])
    share = mc.share_meeting(lim, att_min)
    p = result["percentiles"]
    spread = ", ".join(f"{k} {100 * v:g} %" for k, v in result["spread"].items())

    def pct3(d, fmt):
        return " / ".join(format(d[q], fmt) for q in ("5.0", "50.0", "95.0") if q in d) \
            or " / ".join(format(v, fmt) for v in d.values())
    measure = "attenuation" if result.get("cam") else "attenuation (thesis metric, off the cam)"
    summary = [f"{result['label']}: {result['n']} beds drawn around the nominal one (relative "
               f"std dev: {spread}; c_inv: the motor's force constant against the drive's), "
               f"{int(arr['stable'].sum())} stable; the controller is the one designed for "
               f"the nominal bed.",
               f"{measure} 5 / 50 / 95th percentile: "
               f"{pct3({str(k): v for k, v in p['attenuation_pct'].items()}, '.1f')} %; "
               f"whole-run peak current: "
               f"{pct3({str(k): v for k, v in p['peak_current_a'].items()}, '.2f')} A; "
               f"time at the limit (controller on): "
               f"{pct3({str(k): 100 * v for k, v in p['fraction_at_limit'].items()}, '.0f')} %.",
               f"Meeting the requirements (stable, peak current <= {lim:g} A, attenuation >= "
               f"{att_min:g} %): {100 * share:.1f} % of the samples."]
    env = result.get("envelope")
    if env is not None:
        gm = np.asarray(env["gain_margin_db"], float)
        pm = np.asarray(env["phase_margin_deg"], float)
        gm_f, pm_f = gm[np.isfinite(gm)], pm[np.isfinite(pm)]
        summary.append(
            f"Worst case over the first {gm.size} samples (sampled ideal loop, margins on a "
            f"{len(env['omega'])}-point grid): gain margin "
            + (f"{gm_f[np.argmin(np.abs(gm_f))]:.1f} dB" if gm_f.size else "none (no phase "
               "crossover)")
            + ", phase margin " + (f"{pm_f.min():.1f} deg" if pm_f.size else "none") + ".")
    else:
        summary.append("The design is nonlinear: no loop transfer function, so no Bode "
                       "envelope or margins.")
    fig = fg.robustness_figure(arr["attenuation_pct"], arr["peak_current_a"], env, lim, att_min,
                               title=result["title"])
    return _view(fig, summary=summary)


def _run_autotune(st, points, controller, params, scen, max_at_limit_pct, report, base):
    """The auto-tune branch of :func:`run_study`: seeded with the grid of the sweep of each
    tuned parameter that the tab offers, so the result is never worse than a point of it."""
    ctrl = controller_from_params(controller, params)
    tuned = (AUTOTUNE_FULL_PARAMS if st.key == "autotune-full" else AUTOTUNE_PARAMS)[controller]
    bounds, seeds, seeded_by = {}, [], []
    for pid in tuned:
        spec, v = ALL_PARAMS[pid], float(params[pid])
        lo, hi = max(spec.min, v / AUTOTUNE_SPAN), min(spec.max, v * AUTOTUNE_SPAN)
        sw_st = sweep_of(pid)
        if sw_st is not None:
            grid = study_values(sw_st, sw_st.low, sw_st.high, sw_st.points)
            lo, hi = min(lo, float(grid.min())), max(hi, float(grid.max()))
            seeds += [{spec.field: float(g)} for g in grid]
            seeded_by.append(sw_st)
        bounds[spec.field] = (lo, hi)
    constraint = sweeps.Constraint(current_limit(scen), max_at_limit_pct / 100.0)
    kw = scen.kwargs()
    res = sweeps.autotune(ctrl, bounds, constraint, max_evals=points, seeds=seeds,
                          progress=report, **kw)
    before = res.start_point
    field_to_pid = {ALL_PARAMS[pid].field: pid for pid in tuned}
    after_params = dict(params)
    for pid in tuned:
        spec = ALL_PARAMS[pid]
        after_params[pid] = float(min(max(res.parameters[spec.field], spec.min), spec.max))
    seed_best = None
    if res.seed_best is not None:
        seed_best = {"params": {field_to_pid[f]: v for f, v in res.seed_best[0].items()},
                     "point": _point(res.seed_best[1])}
    return dict(base, controller=controller, label=CONTROLLERS[controller].label,
                before=_point(before), after=_point(res.point), evaluations=res.evaluations,
                constraint=constraint.describe() + (
                    f" (the {constraint.current_limit_a:g} A is this assumption set's thermal "
                    f"guideline; the clamp is {scen.actuator.design_limit_a:g} A)"
                    if getattr(scen, "guideline_a", None) else ""), feasible=res.feasible,
                seeded_by=[s.label for s in seeded_by], n_seeds=len(seeds), seed_best=seed_best,
                start_breaks=constraint.breaks(before),
                changed={pid: (float(params[pid]), after_params[pid]) for pid in tuned
                         if after_params[pid] != float(params[pid])},
                query=state.to_query(controller, after_params, tab="tune"))


def study_view(result: dict) -> dict:
    """The plain-data view of a :func:`run_study` result.

    ``{"figure", "error": None, "notices": [], "summary": [sentences], "changes":
    [sentences] (auto-tune), "link": href of the tuned design or None, "invalid": [one
    sentence per point left out of the plot], "targets": what a click on a point applies}``;
    ``targets`` is ``{"traces": {trace index: {"controller", "param", "x": [values],
    "set": {pid: value}}}}`` or None (see :func:`apply_click`).
    """
    limit = result.get("limit_a")
    if result["kind"] == "autotune":
        return _autotune_view(result, limit)
    if result["kind"] == "robustness":
        return robustness_view(result)
    if result["kind"] == "eps":
        return _eps_view(result)
    series = result["series"]
    current = result.get("current")
    if result["kind"] == "frequency":
        fig = fg.frequency_figure(series, title=result["title"],
                                  current_x=None if current is None else current["x"])
        traces, k = {}, 0
        for s in series:
            x = fg.valid_x(s)
            if x:
                traces[k] = {"controller": s["key"], "param": "road-freq", "x": x,
                             "set": {"road": "cam"}}
                k += 1
    else:
        fig = fg.sweep_figure(series[0], result["x_label"], result["title"],
                              log_x=result["log_x"], limit_a=limit, current=current)
        x = fg.valid_x(series[0])
        target = {"controller": series[0]["key"], "param": result.get("param_id"), "x": x,
                  "set": {}}
        traces = {0: target, 1: target} if x and target["param"] else {}
    bad = fg.invalid_points(series, result["x_label"])
    n = sum(len(s["x"]) for s in series)
    summary = [f"{n} runs, {n - len(bad)} valid.", *result.get("notes", [])]
    if traces:
        summary.append("Click a point of a curve to apply it to the design (the Tune tab and "
                       "the link follow).")
    return _view(fig, summary=summary, invalid=bad[:MAX_INVALID_LISTED],
                 targets={"traces": {str(i): t for i, t in traces.items()}} if traces else None)


def _autotune_view(result: dict, limit) -> dict:
    b, a = result["before"], result["after"]

    def att(p):
        return f"{p['attenuation_pct']:.1f} %" if p["valid"] else f"invalid ({p['reason']})"

    def current(p):
        return (f"peak phase current {p['peak_current_a']:.2f} A, at the limit "
                f"{100 * p['fraction_at_limit']:.0f} % of the time")
    n_seeds = result.get("n_seeds", 0)
    summary = [f"Constraint: {result.get('constraint', '')}.",
               f"{result['label']}: {result['evaluations']} runs"
               + (f" ({n_seeds} on the grid of: {'; '.join(result['seeded_by'])})"
                  if n_seeds else "")
               + f"; attenuation {att(b)} -> {att(a)}; tuned: {current(a)}."]
    sb = result.get("seed_best")
    if sb is not None:
        where = ", ".join(f"{ALL_PARAMS[pid].label} = {v:.4g}" for pid, v in sb["params"].items())
        summary.append(f"Best point of that sweep within the constraint: {where}: "
                       f"{att(sb['point'])}; the tuned design is at least as good.")
    feasible = result.get("feasible", True)
    breaks = result.get("start_breaks", "")
    if breaks:
        summary.append(f"The starting design breaks this constraint ({breaks})"
                       + (": the tuned design meets it, so its attenuation may be below the "
                          "start's." if feasible else "."))
    elif feasible:
        summary.append("The starting design meets the constraint: the tuned design is at "
                       "least as good.")
    if not feasible:
        summary.append("No evaluated design met the constraint: the current design is kept. "
                       "Loosen the time at the limit or start from another design.")
    changes = [f"{ALL_PARAMS[pid].label}: {_two_values(old, new)}"
               for pid, (old, new) in result["changed"].items()] if feasible else []
    if feasible and not changes:
        changes = ["No parameter changed: the starting design is the best found."]
    return _view(fg.autotune_figure(b, a, limit_a=limit,
                                    sweep_best=None if sb is None else sb["point"]),
                 summary=summary, changes=changes,
                 link="/" + result["query"] if feasible else None)


def _two_values(old: float, new: float) -> str:
    """``"old -> new"`` with the fewest significant digits (4 or more) that tell them apart."""
    for digits in range(4, 17):
        a, b = f"{old:.{digits}g}", f"{new:.{digits}g}"
        if a != b:
            return f"{a} -> {b}"
    return f"{old!r} -> {new!r}"


def _view(figure, error=None, notices=(), summary=(), changes=(), link=None,
          invalid=(), targets=None) -> dict:
    return {"figure": figure, "error": error, "notices": list(notices), "summary": list(summary),
            "changes": list(changes), "link": link, "invalid": list(invalid),
            "targets": targets}


def apply_click(click, targets, data) -> tuple[str | None, str]:
    """What a click on a study's point applies: ``(URL search or None, sentence)``.

    ``click``: the graph's ``clickData``; ``targets``: the view's ``targets`` (from the
    page: validated here); ``data``: the design store.  The value comes from ``targets``
    (float64), not from the plotted (float32) coordinate; the parameter and the controller
    are cleaned like every input.  The search keeps the Studies tab.  Never raises.
    """
    try:
        pt = click["points"][0]
        curve, index = pt["curveNumber"], pt.get("pointIndex", pt.get("pointNumber"))
        if (isinstance(curve, bool) or isinstance(index, bool) or not isinstance(curve, int)
                or not isinstance(index, int)):
            raise TypeError
        target = targets["traces"][str(curve)]
        pid, xs = target["param"], target["x"]
        if not isinstance(pid, str) or pid not in ALL_PARAMS or not 0 <= index < len(xs):
            raise TypeError
        value = xs[index]
        extra = {k: v for k, v in dict(target.get("set") or {}).items() if k in ALL_PARAMS}
    except (TypeError, KeyError, IndexError, AttributeError, ValueError):
        return None, "That is not a point of a study curve; nothing was applied."
    controller, params, _ = views.design_from_store(data)
    key = target.get("controller")
    if isinstance(key, str) and key in CONTROLLERS:
        controller = key
    params, notices = clean_params({**params, **extra, pid: value})
    spec = ALL_PARAMS[pid]
    unit = f" {spec.unit}" if spec.unit else ""
    note = (f"Applied {spec.label} = {params[pid]:.4g}{unit} ({CONTROLLERS[controller].label}) "
            f"to the design: the Tune tab and the link now hold it.")
    return state.to_query(controller, params, tab="studies"), " ".join([note, *notices])


def error_view(message: str) -> dict:
    """The view of a study that could not run: the sentence in the plot and the summary."""
    return _view(fg.empty_figure(message), error=message)


def execute(kind, low, high, points, data, memo=None, progress=None,
            max_at_limit=DEFAULT_MAX_AT_LIMIT_PCT, requirements=(None, None)) -> dict:
    """Validate, run (memoized through ``memo``) and view one study; never raises.

    ``data``: the design store; ``memo``: a :class:`.cache.Memo` or None; ``progress(done,
    total)``: as for :func:`run_study`; ``max_at_limit``: the form's bound on the time at the
    limit (auto-tune only), %; ``requirements``: the robustness study's ``(current limit A,
    attenuation %)`` from the form (cleaned here).  Returns a :func:`study_view` dict, with the
    validation notices of the form and the store in ``notices``.
    """
    try:
        st, lo, hi, n, notices = clean_study(kind, low, high, points)
        controller, params, more = views.design_from_store(data)
        frac = DEFAULT_MAX_AT_LIMIT_PCT
        if st.kind == "autotune":
            frac, extra = clean_max_at_limit(max_at_limit)
            notices += extra
        args = (st.key, lo, hi, n, controller, views.full_key(params), frac)
        compute = lambda: run_study(*args, progress=progress)  # noqa: E731
        result = compute() if memo is None else memo.cached("study", args, compute)
        if st.kind == "robustness":
            lim, att, extra = clean_requirements(requirements, result["limit_a"])
            notices += extra
            view = robustness_view(result, lim, att)
        else:
            view = study_view(result)
    except ValueError as exc:
        return error_view(f"The study could not run: {exc}.")
    except Exception as exc:
        log.exception("study %r failed", kind)
        return error_view(f"The study failed: {type(exc).__name__}: {exc}.")
    view["notices"] = notices + more
    return view


def clean_requirements(requirements, default_limit_a: float) -> tuple[float, float, list]:
    """The robustness study's ``(current limit A, attenuation %, notices)`` from the form
    (a current limit in (0, 100] A, an attenuation in [-100, 100] %)."""
    try:
        lim_v, att_v = requirements
    except (TypeError, ValueError):
        lim_v = att_v = None
    notices = []
    lim = parse_number(lim_v)
    if lim is None or not 0.0 < lim <= 100.0:
        if lim_v not in (None, ""):
            notices.append(f"Required current limit: not a current in (0, 100] A; using "
                           f"{default_limit_a:g} A.")
        lim = float(default_limit_a)
    att = parse_number(att_v)
    if att is None or not -100.0 <= att <= 100.0:
        if att_v not in (None, ""):
            notices.append(f"Required attenuation: not a percentage in [-100, 100]; using "
                           f"{DEFAULT_MIN_ATTENUATION_PCT:g} %.")
        att = DEFAULT_MIN_ATTENUATION_PCT
    return lim, att, notices


def form_values(kind) -> tuple:
    """``(low, high, points, range hidden, hint, time-at-limit row hidden)`` the form shows
    for study ``kind``."""
    st = STUDIES.get(kind) if isinstance(kind, str) else None
    st = st or STUDIES[DEFAULT_STUDY]
    if st.kind == "autotune":
        tuned = AUTOTUNE_FULL_PARAMS if st.key == "autotune-full" else AUTOTUNE_PARAMS
        hint = (f"Points = search evaluations (at most {st.max_points}) after the grid of the "
                f"sweep of each tuned parameter the tab offers; tunes "
                + "; ".join(f"{CONTROLLERS[k].label}: "
                            + ", ".join(ALL_PARAMS[p].label for p in v)
                            for k, v in tuned.items())
                + f" within /{AUTOTUNE_SPAN:g} .. x{AUTOTUNE_SPAN:g} of the current values "
                  f"(and that sweep's range). Constraint: the phase currents drawn stay within "
                  f"the design limit, the time at the limit within the bound below, the loop "
                  f"stable.")
        return st.low, st.high, st.points, True, hint, False
    if st.kind == "robustness":
        hint = (f"Points = samples (at most {st.max_points}): the design, as designed for the "
                f"nominal bed, runs on beds whose sprung mass, spring and motor force constant "
                f"are drawn (relative std dev "
                + ", ".join(f"{k} {100 * v:g} %" for k, v in ROBUSTNESS_SPREAD.items())
                + ") in the scenario of the sidebar; set the requirements below.")
        return st.low, st.high, st.points, True, hint, True
    spec = st.spec
    hint = (f"{st.x_label}: from {spec.min:g} to {spec.max:g}"
            + (" (log spacing)" if st.log else "") + f"; at most {st.max_points} points"
            + (" per controller." if st.kind == "frequency" else "."))
    return st.low, st.high, st.points, False, hint, True
