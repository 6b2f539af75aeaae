"""The dashboard's view models: pure functions of (controller, params) -> plain data.

No Dash here.  The callbacks (:mod:`.callbacks`) validate what arrived, call these and hand
the result to Dash; everything here can be tested and memoized on tuples of scalars
(:func:`qcar_web.params.params_key`, :func:`design_key`, :func:`full_key`):

- :func:`sync_state`: one change of the URL, reset, import or a control -> the controls to
  update, the URL and the design store;
- :func:`evaluate` (:func:`evaluate_view` cached): design, run, loop analysis and figures;
- :func:`detail` (:func:`detail_view` cached): the detail box's figure alone (drawn only
  while the box is on screen);
- :func:`compare` (:func:`compare_view` cached): every controller on one scenario;
- :func:`traces_csv`: the run as CSV.

Every input is validated through :mod:`qcar_web.params` (a browser can post anything);
backend errors become plain sentences and empty figures, never a traceback.  No
module-level mutable state.
"""
from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass

import numpy as np

from ... import analysis, assumptions, record, requirements
from ...actuator import Actuator
from ...assumptions import exceedance_fraction
from ...controllers.lq import ESTIMATE_STATES  # noqa: F401  (the detail's states, for tests)
from ...kinds import CONTROLLERS, KINDS, THESIS_ATTENUATION_PCT
from ...loopform import MEAS_SPRUNG_POS, MEAS_SPRUNG_VEL  # noqa: F401  (as above)
from ...metrics import AT_LIMIT_SPAN
from ...params import (
    ALL_PARAMS,
    DEFAULT_CONTROLLER,
    DEFAULTS,
    READING_KEY,
    READING_PARAMS,
    clean_controller,
    clean_params,
    controller_from_params,
    params_key,
    scenario_from_params,
)
from ...plant import QuarterCar
from ...road import CamRoad
from ...simulation import simulate
from .. import ids
from ..kinds import UI_KINDS
from ..kinds.base import BODE_POINTS  # noqa: F401  (the Bode grid, for tests)
from ..kinds.base import plant_bode as _plant_bode  # noqa: F401  (as above)
from ..plots import figures as fg
from . import animation, designtools, state

#: What building or running a design raises when the design cannot be built or measured;
#: the views turn these into sentences, never a traceback.
DESIGN_ERRORS = (ValueError, ArithmeticError, np.linalg.LinAlgError)
#: The parameters the fuzzy designer writes (its sets and rules, the domains of a .fis).
FUZZY_EDITED = ("fz-sets", "fz-in-domain", "fz-out-domain")
#: Log-scale parameters (number box + log10 slider).
LOG_PARAMS = tuple(pid for pid, p in ALL_PARAMS.items() if p.log)
PARAM_IDS = tuple(ALL_PARAMS)
EXTRA_CHOICES = ("force", "dac")
#: Fraction of the steady window at the current limit above which the readout says it binds.
LIMIT_BINDS_FRACTION = 0.01


# --- state: URL, reset, import, controls ------------------------------------------------------
def _dragged_slider(trigger) -> str | None:
    """The log-scale parameter whose log10 slider is ``trigger``, else None."""
    if isinstance(trigger, dict) and trigger.get("type") == ids.PARAM_LOG:
        pid = trigger.get("name")
        return pid if isinstance(pid, str) and pid in LOG_PARAMS else None
    return None


#: The fuzzy knobs that rebuild the sets from scratch: moving one replaces an edited design.
FUZZY_SHAPE_KNOBS = ("fz-in-width", "fz-out-width", "fz-psf-widening")


def sync_state(trigger, search, upload, controller, values: dict, sliders: dict,
               tab=None, edit=None) -> dict:
    """Resolve one state change into the controls to update, the URL and the store.

    ``trigger``: the id that fired (None on page load; a dict for a parameter's control or
    log slider, :mod:`.ids`).  ``values``: ``{pid: control value}``; ``sliders``: ``{pid:
    log10 slider position}``; ``tab``: the selected tab (part of the link as ``tab=``).
    ``edit``: ``{pid: value}`` an editor (the fuzzy designer) changed, applied when
    ``trigger`` is :data:`ids.FUZZY_EDIT`.  Moving one of :data:`FUZZY_SHAPE_KNOBS` while an
    edited fuzzy design is in force replaces it by the knobs' sets (said in a notice).
    An imported design file is merged onto the current design.  Returns ``{"controller":
    ..., "values": {pid: v} (only controls to change), "sliders": {pid: pos}, "tab": the
    tab to select, "search": str or None (unchanged), "store": {...}, "notices": [...]}``.
    """
    notices: list[str] = []
    set_all = False
    tab = tab if isinstance(tab, str) and tab in state.TABS else state.DEFAULT_TAB
    if trigger in (None, ids.URL):
        controller, params, notices = state.from_query(search)
        tab, more = state.tab_from_query(search)
        notices = notices + more
        set_all = True
    elif trigger == ids.RESET:
        controller, _ = clean_controller(controller)
        params = dict(DEFAULTS)
        set_all = True
        notices = ["Reset to the thesis's defaults."]
    elif trigger == ids.UPLOAD:
        try:
            current, _ = clean_controller(controller)
            base, _ = clean_params(values)
            controller, params, notices = state.import_design(state.decode_upload(upload),
                                                              base=(current, base))
            notices = ["Design imported.", *notices]
            set_all = True
        except ValueError as exc:
            controller, _ = clean_controller(controller)
            params, _ = clean_params(values)
            notices = [f"Import failed: {exc}."]
    else:
        raw = dict(values) if isinstance(values, dict) else {}
        if trigger == ids.FUZZY_EDIT and isinstance(edit, dict):
            raw.update({k: v for k, v in edit.items() if k in FUZZY_EDITED})
        dragged = _dragged_slider(trigger)
        if dragged is not None:
            sliders = sliders if isinstance(sliders, dict) else {}
            raw[dragged] = state.from_slider(dragged, sliders.get(dragged))
        controller, note = clean_controller(controller)
        params, notices = clean_params(raw)
        notices = ([note] if note else []) + notices
        knob = trigger.get("name") if isinstance(trigger, dict) else None
        if knob in FUZZY_SHAPE_KNOBS and params["fz-sets"]:
            params["fz-sets"] = ""
            notices.append(f"{ALL_PARAMS[knob].label} rebuilds the fuzzy sets: the edited sets "
                           "and rules were replaced by the knobs' sets.")
    changed = {}
    slider_changes = {}
    # a log-scale parameter's number box typed in: its slider follows the value
    typed = trigger.get("name") if isinstance(trigger, dict) and trigger.get(
        "type") == ids.PARAM else None
    for pid in PARAM_IDS:
        if set_all or params[pid] != (values or {}).get(pid):  # exact, even for huge ints
            changed[pid] = params[pid]
        if pid in LOG_PARAMS and (set_all or pid in changed or pid == typed):
            slider_changes[pid] = state.to_slider(pid, params[pid])
    slider_changes.pop(_dragged_slider(trigger), None)  # do not fight the handle being dragged
    search_out = state.to_query(controller, params, tab=tab, keep=state.classroom_query(search))
    return {"controller": controller, "values": changed, "sliders": slider_changes, "tab": tab,
            "search": None if search_out == search else search_out,
            "store": {"controller": controller, "params": params}, "notices": notices}


def client_spec() -> dict:
    """What the browser's copy of :func:`sync_state` (``assets/state_sync.js``,
    :mod:`.state_sync`) needs to handle a parameter change without the server: every
    parameter's kind, range, default and choices in :data:`~qcar_web.params.ALL_PARAMS` order,
    the switch-off rule of :func:`~qcar_web.params.clean_params`, the fuzzy knobs that need
    the server (:data:`FUZZY_SHAPE_KNOBS`), and the link's vocabulary of :mod:`.state`.
    JSON; the same for every page (built once per layout)."""
    from ...params import MAX_STRING_LEN, SWITCH_OFF_SPAN
    table = {}
    for pid, p in ALL_PARAMS.items():
        row = {"kind": p.kind, "default": p.default, "log": bool(p.log)}
        if p.kind in ("float", "int"):
            row.update(min=float(p.min), max=float(p.max))
        if p.kind == "choice":
            row["choices"] = list(p.choices)
        table[pid] = row
    return {"order": list(ALL_PARAMS), "params": table, "controllers": list(CONTROLLERS),
            "switch_off": ["switch-off", "duration", *SWITCH_OFF_SPAN],
            "shape_knobs": list(FUZZY_SHAPE_KNOBS), "fuzzy_sets": "fz-sets",
            "max_string_len": MAX_STRING_LEN, "tabs": list(state.TABS),
            "default_tab": state.DEFAULT_TAB, "tab_param": state.TAB_PARAM,
            "classroom_keys": list(state.CLASSROOM_KEYS),
            "classroom_value": state.CLASSROOM_VALUE_PATTERN,
            "max_query_len": state.MAX_QUERY_LEN,
            "param_type": ids.PARAM, "log_type": ids.PARAM_LOG,
            "history_limit": designtools.HISTORY_LIMIT, "coalesce_s": designtools.COALESCE_S,
            "max_pins": designtools.MAX_PINS, "max_pin_name": designtools.MAX_PIN_NAME,
            "pins_param": designtools.PINS_PARAM, "why_roads": list(WHY_ROADS),
            "panels": {k: ids.panel_id(k) for k in CONTROLLERS},
            "default_controller": DEFAULT_CONTROLLER,
            "search_views": {v: list(keys) for v, keys in SEARCH_VIEWS.items()},
            "road_rows": {row: list(roads) for row, (roads, _) in ROAD_ROWS.items()},
            "view_tabs": {ids.COMPARE_DESIGN: ids.TAB_COMPARE, ids.DATA_DESIGN: ids.TAB_DATA},
            "reading": {"key": READING_KEY, "params": list(READING_PARAMS),
                        "default": assumptions.DEFAULT,
                        "named": [[n, list(v)] for n, v in assumptions.NAMED.items()]}}


def design_from_store(data) -> tuple[str, dict, list[str]]:
    """Validate whatever arrived as the design store: ``(controller, params, notices)``."""
    data = data if isinstance(data, dict) else {}
    controller, note = clean_controller(data.get("controller", DEFAULT_CONTROLLER))
    params, notices = clean_params(data.get("params"))
    return controller, params, ([note] if note else []) + notices


# --- evaluation ---------------------------------------------------------------------------------
def loop_analysis(key: str, ctrl, scen, measures: dict | None = None
                  ) -> tuple[object, object, list[str], list[str]]:
    """``(loop figure, detail figure or None, margin lines, warnings)`` for the design.

    A pure function of the controller design and the road's frequency (:func:`_loop_analysis`,
    memoized per process on them: dragging a scenario slider reuses it).  ``measures``, when
    given, receives the loop's figures the requirements check
    (:func:`qcar_web.requirements.loop_measures`: phase and gain margin, peak |S|).
    """
    fig, detail, lines, warnings, loop_m = _loop_analysis(key, ctrl, scen.road_freq_rad_s)
    if measures is not None:
        measures.update(loop_m)
    return fig, detail, list(lines), list(warnings)


@functools.lru_cache(maxsize=256)
def _loop_analysis(key: str, ctrl, road: float | None) -> tuple:
    """:func:`loop_analysis` of a (frozen, hashable) controller design, by its kind's
    ``analyse`` (:mod:`.kinds`): the figure dicts are shared by every caller of this
    process, so nobody mutates them."""
    return UI_KINDS[key].analyse(ctrl, QuarterCar(), road)


def _windows(res) -> dict:
    """``{"on": (t0, t1, v min, v max), "off": ...}`` of the run's steady windows
    (``Results.steady_windows``), for the p2p bands of the response figure."""
    sw = res.steady_windows
    out = {}
    for name, sl in (("on", sw.on), ("off", sw.off)):
        if sl is None:
            continue
        v = res.sprung_velocity[sl]
        out[name] = (float(res.t[sl][0]), float(res.t[sl][-1]), float(v.min()), float(v.max()))
    return out


def _travel_on_m(res) -> float | None:
    """Peak-to-peak suspension travel in the controller-on steady window, m (None without)."""
    sl = res.steady_windows.on
    return None if sl is None else float(np.ptp(res.deflection[sl]))


def _failed(message: str, notices, title_lines=()) -> dict:
    empty = fg.empty_figure(message)
    return {"loop": empty, "response": empty, "current": empty, "detail": empty,
            "detail_shown": True, "detail_from_run": False, "attenuation_pct": None,
            "headline": "—",
            "lines": list(title_lines), "warnings": [message], "notices": list(notices),
            "ceiling": "—", "lower": "—", "why": [], "animation": None}


#: The thesis's cam (Section IV): its measured attenuations belong to this road only.
THESIS_ROAD = CamRoad(freq_hz=3.5, amplitude_m=0.03)
#: Limits far beyond any force a run asks for: "the current limit removed".
NO_LIMIT = dict(design_limit_a=100.0, dac_limit_v=100.0, amp_limit_a=100.0)


def thesis_applies(road) -> bool:
    """True on the thesis's own cam (3.5 Hz, 30 mm), where its measured figures were taken."""
    return (isinstance(road, CamRoad) and math.isclose(road.freq_hz, THESIS_ROAD.freq_hz)
            and math.isclose(road.amplitude_m, THESIS_ROAD.amplitude_m))


def _c_words(aset) -> str:
    """The force constant in words that never call a rated C eq. (1)'s."""
    if aset.force_constant == "measured":
        return f"eq. (1) with its measured C = {aset.c_inv_a_per_n:.4g} A/N"
    return (f"C = {aset.c_inv_a_per_n:.4g} A/N from the 29.6 N rating at the "
            f"{'best' if aset.force_constant == 'rated-best' else 'worst'} angle")


def reading_of(scen):
    """The :class:`~qcar_web.assumptions.AssumptionSet` a scenario runs."""
    return assumptions.get(scen.assumptions)


def reading_line(scen) -> str:
    """The readout's line naming the reading in force ("reading: as printed (...)")."""
    aset = reading_of(scen)
    role = ("the current limit a clamp" if aset.limit_is_clamp else
            "the current limit a flagged guideline, the amplifiers clamp")
    return f"reading: {aset.reading_label} ({_c_words(aset)}; {role})"


@dataclass(frozen=True)
class LimitStory:
    """The current limits of a run, told once for the graph's bands, the readout and the why
    box: ``caps`` the per-phase currents the run can reach (A, phases A, B, C; None in ideal
    mode without a limit), ``guideline`` the flagged current (A, or None), ``words`` the
    sentence's noun phrase, ``bands`` the current graph's ``(level, colour, label)``."""

    caps: tuple | None
    guideline: float | None
    words: str
    bands: tuple


def steady_on_mask(res) -> np.ndarray:
    """The samples of the run's steady controller-on window (:data:`AT_LIMIT_SPAN`), where
    ``Results.steady_figures`` counts the time at the limit; the controller-on samples when
    the run has no such window."""
    sl = res.steady_windows.on
    if sl is None:
        return np.asarray(res.controller_on, dtype=bool)
    mask = np.zeros(res.t.size, dtype=bool)
    mask[sl] = True
    return mask


def limit_story(scen) -> LimitStory:
    """:class:`LimitStory` of a scenario (what clamps, what is only flagged, in numbers)."""
    act, g = scen.actuator, scen.guideline_a
    bands = []
    if g is not None:
        bands.append((float(g), fg.DESIGN_LIMIT_COLOR, "guideline (flagged, not clamped)"))
    if scen.ideal and not scen.limit_in_ideal:
        return LimitStory(None, g, "no current limit (ideal mode)", tuple(bands))
    caps = tuple(float(x) for x in act.phase_limits_a(hardware=not scen.ideal))
    what = "clamp" if g is None else "amplifier limit"
    if max(caps) - min(caps) < 5e-4:
        words = f"the {caps[0]:.3g} A {what} on every phase"
        bands.append((caps[0], fg.AMP_LIMIT_COLOR if g is not None else fg.DESIGN_LIMIT_COLOR,
                      what))
    else:
        words = ("the D/A's caps through the amplifiers, " + ", ".join(
            f"{c:.3g} A on phase {p}" for p, c in zip("ABC", caps, strict=True)))
        for level in sorted(set(round(c, 3) for c in caps)):
            names = "".join(p for p, c in zip("ABC", caps, strict=True) if round(c, 3) == level)
            bands.append((level, fg.AMP_LIMIT_COLOR, f"D/A cap, phase {names}"))
    if g is not None:
        words += f" (the {g:g} A is a flagged guideline)"
    return LimitStory(caps, g, words, tuple(bands))


def limit_ceiling(scen) -> tuple[str, str, list[str]]:
    """The readout's upper and lower bounds ("NN.N %" or why there are none) and the first
    lines of *why*."""
    if not isinstance(scen.road, CamRoad):
        return "—", "—", ["The bounds and the attenuation are defined for the periodic cam "
                          "road."]
    if scen.ideal and not scen.limit_in_ideal:
        return "none", "none", ["Ideal mode has no current limit, so nothing bounds the "
                                "force."]
    try:
        c = analysis.limit_ceiling_cached(scen.road, QuarterCar(), scen.actuator,
                                          not scen.ideal)
        low = analysis.lower_bound_cached(scen.road, QuarterCar(), scen.actuator,
                                          not scen.ideal)
    except ValueError as exc:
        return "—", "—", [f"No bounds: {exc}."]
    story = limit_story(scen)
    return f"{c.attenuation_pct:.1f} %", f"{low.attenuation_pct:.1f} %", [
        f"Upper bound {c.attenuation_pct:.1f} % on this road: with {story.words}, the motor "
        f"gives at most {c.force_bound_n:.1f} N even at the best commutation angle "
        f"({_c_words(reading_of(scen))}), and the best force waveform within that (a linear "
        f"program over forces held on "
        f"{analysis.CEILING_POINTS} steps a period) still leaves "
        f"{np.ptp(c.velocity_on_m_s):.3f} m/s peak-to-peak of the open loop's "
        f"{np.ptp(c.velocity_off_m_s):.3f} m/s. A sinusoidal force of {c.force_bound_n:.1f} N "
        f"reaches {c.sinusoid_pct:.1f} %.",
        f"Lower bound {low.attenuation_pct:.1f} %: a force that respects the same limits at its "
        f"own commutation angle along its own path reaches it (the linear program iterated "
        f"on that path), so the best any controller can do lies between "
        f"{low.attenuation_pct:.1f} and {c.attenuation_pct:.1f} %."]


def measured_run(ctrl, **sim_kwargs) -> tuple:
    """``(attenuation %, run)`` of one simulation, or ``(None, None)`` when the design cannot
    be run, the run diverges or it has no on/off phases to compare."""
    try:
        res = simulate(ctrl, **sim_kwargs)
        return res.attenuation_pct, res             # raises if diverged or unmeasurable
    except DESIGN_ERRORS:
        return None, None


def _attenuation_if(ctrl, scen, **change) -> str:
    """This design's attenuation with some of the scenario's assumptions changed, as text."""
    att, _ = measured_run(ctrl, **{**scen.kwargs(), **change})
    return "diverges" if att is None else f"{att:.1f} %"


def versus_passive(res, scen) -> dict | None:
    """Reductions (%) of RMS and peak sprung acceleration and velocity against the passive run
    of the same road over the controller-on span: the headline where the cam's attenuation
    means nothing (bump, step, ISO roads).  None without a controller-on span."""
    on = res.controller_on
    if not on.any():
        return None
    passive = simulate(None, **scen.kwargs())
    out = {}
    for name, sig, ref in (("acceleration", res.sprung_acceleration, passive.sprung_acceleration),
                           ("velocity", res.sprung_velocity, passive.sprung_velocity)):
        a, b = sig[on], ref[: on.size][on]
        for stat, fn in (("rms", lambda x: float(np.sqrt(np.mean(x * x)))),
                         ("peak", lambda x: float(np.max(np.abs(x))))):
            den = fn(b)
            out[f"{stat}_{name}_pct"] = 100.0 * (1.0 - fn(a) / den) if den > 0 else None
    return out


def _pct(x) -> str:
    return "—" if x is None else f"{x:.1f} %"


def why_lines(ctrl, scen, att) -> list[str]:
    """What each assumption costs this design, computed live (the readout's *why*)."""
    if not isinstance(scen.road, CamRoad) or att is None:
        return []
    free = Actuator(**NO_LIMIT)
    aset = reading_of(scen)
    lines = [f"This design here: {att:.1f} % ({reading_line(scen)})."]
    limit = scen.guideline_a or scen.actuator.design_limit_a
    for other in assumptions.ALL_READINGS.values():
        if other.name != aset.name:
            lines.append(f"Under the reading {other.reading_label} (current limit {limit:g} A): "
                         f"{_attenuation_if(ctrl, scen, actuator=other.actuator(limit))}.")
    for title, opt in (("The force constant", assumptions.FORCE_CONSTANTS[aset.force_constant]),
                       ("The current limit", assumptions.LIMIT_ROLES[aset.limit_role])):
        pro = " ".join(f"'{q}' ({why})" for q, why in opt.for_)
        con = " ".join(f"'{q}' ({why})" for q, why in opt.against)
        lines.append(f"{title}, {opt.label}. For: {pro} Against: {con}")
    if not scen.ideal:
        lines += [f"With the current limit removed: {_attenuation_if(ctrl, scen, actuator=free)}.",
                  f"With ideal sensors, the limit kept: "
                  f"{_attenuation_if(ctrl, scen, ideal=True, limit_in_ideal=True)}.",
                  f"With ideal sensors and no limit: "
                  f"{_attenuation_if(ctrl, scen, ideal=True, limit_in_ideal=False)}."]
    elif scen.limit_in_ideal:
        lines += [f"With the current limit removed: "
                  f"{_attenuation_if(ctrl, scen, limit_in_ideal=False)}.",
                  f"On the test bed (sensors, D/A, amplifiers): "
                  f"{_attenuation_if(ctrl, scen, ideal=False)}."]
    else:
        lines += [f"With the {scen.actuator.design_limit_a:g} A limit: "
                  f"{_attenuation_if(ctrl, scen, limit_in_ideal=True)}.",
                  f"On the test bed: {_attenuation_if(ctrl, scen, ideal=False)}."]
    return lines


def _build_and_run(key: str, params: dict) -> tuple:
    """``(controller, scenario, None, Results)`` of a cleaned design; raises one of
    :data:`DESIGN_ERRORS` when it cannot be built (its kind's preflight: an infeasible LQ
    design) or run.  (The third item, once the LQ design, is kept for the callers' unpacking.)"""
    ctrl = controller_from_params(key, params)
    scen = scenario_from_params(params)
    KINDS[key].check(ctrl)
    return ctrl, scen, None, simulate(ctrl, **scen.kwargs())


def _cannot_run(exc) -> str:
    return f"This design cannot be built or run: {exc}"


def _diverged(res) -> str:
    t_end = float(res.t[-1]) if res.t.size else 0.0
    return f"The loop is unstable: the run diverged at t = {t_end:.2f} s, so nothing is plotted."


def _run_detail(key: str, ctrl, params: dict, res) -> dict | None:
    """The detail figure of a run that did not diverge, for the kinds whose detail comes
    from the run or the rule base (the LQ's estimates, the fuzzy surface, the sliding-mode
    phase plane); None for a kind whose detail comes with the loop (the lead-lag's |S|)."""
    ui = UI_KINDS[key]
    return ui.run_detail(ctrl, params, res) if ui.detail_from_run else None


def detail(controller, params) -> dict | None:
    """The detail box's figure of a design, alone: what :func:`evaluate` with ``detail=True``
    puts under ``"detail"`` (the failure's sentence when the design cannot be built or run
    or diverges; None when the box is hidden: a lead-lag loop that could not be analysed).

    The Tune tab draws it only while the box is on screen (:mod:`.onscreen`); this is the
    request that draws it when the box scrolls into view: the design and the run again, not
    the loop analysis or the other figures.
    """
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    try:
        ctrl, scen, _, res = _build_and_run(key, params)
    except DESIGN_ERRORS as exc:
        return fg.empty_figure(_cannot_run(exc))
    if res.diverged:
        return fg.empty_figure(_diverged(res))
    if not UI_KINDS[key].detail_from_run:
        try:
            return loop_analysis(key, ctrl, scen)[1]
        except DESIGN_ERRORS:
            return None
    return _run_detail(key, ctrl, params, res)


def evaluate(controller, params, extras=(), detail: bool = True) -> dict:
    """Design, simulate, analyse and draw one design; never raises.

    Returns ``{"loop", "response", "current", "detail"}`` figures, ``detail_shown``
    (whether the detail box shows: False only for a lead-lag loop that could not be
    analysed), ``detail_from_run`` (the detail is one drawn from the run, not with the loop
    analysis or a failure's sentence), ``attenuation_pct`` (float or None), ``headline``
    ("NN.N %"), ``lines`` (thesis figure, peak current, margins), ``warnings`` (plain
    sentences: limit, infeasible, unstable) and ``notices`` (clamped inputs).

    ``detail=False``: the details drawn from the run (the LQ's estimates, the fuzzy
    surface, the sliding-mode phase plane) are not built, ``"detail"`` is None for them
    (:func:`detail` draws one alone, while its box is on screen); the lead-lag's |S| (it
    comes with the loop analysis) and a failure's sentence are there either way.
    """
    key, note = clean_controller(controller)
    params, notices = clean_params(params)
    notices = ([note] if note else []) + notices
    extras = [e for e in (extras or []) if isinstance(e, str) and e in EXTRA_CHOICES]
    try:
        ctrl, scen, _, res = _build_and_run(key, params)
    except DESIGN_ERRORS as exc:
        return _failed(_cannot_run(exc), notices)
    ui = UI_KINDS[key]
    thesis = ("thesis: this controller was not run in the thesis"
              if key not in THESIS_ATTENUATION_PCT else
              f"thesis, measured on the bed: {THESIS_ATTENUATION_PCT[key]:.0f} %"
              if thesis_applies(scen.road) else
              "thesis: measured only on its 3.5 Hz, 30 mm cam, not on this road")
    try:
        measures: dict = {}
        loop_fig, drawn, margin_lines, warnings = loop_analysis(key, ctrl, scen, measures)
    except DESIGN_ERRORS as exc:
        loop_fig, drawn, margin_lines = fg.empty_figure(f"No loop analysis: {exc}"), None, []
        measures = {}
        warnings = [f"The loop could not be analysed: {exc}"]
    if res.diverged:
        out = _failed(_diverged(res), notices, [thesis, *margin_lines])
        out["loop"] = loop_fig
        return out
    if res.unstable:
        poles = ", ".join(f"{abs(p):.4f}" for p in res.unstable_poles[:3])
        warnings.append(f"The linear closed loop is unstable (|z| = {poles} > 1); only the "
                        f"limits keep this run bounded.")
    met = res.steady_figures()
    att = met.attenuation_pct
    story = limit_story(scen)
    span = f"of {AT_LIMIT_SPAN}"
    if met.fraction_at_limit > LIMIT_BINDS_FRACTION and story.caps is not None:
        warnings.append(f"The current limit ({story.words}) binds "
                        f"{100 * met.fraction_at_limit:.0f} % {span}.")
    if scen.guideline_a is not None:
        over = exceedance_fraction(res.phase_currents, steady_on_mask(res), scen.guideline_a)
        if over > 0:
            shown = f"{100 * over:.0f}" if over >= 0.005 else "under 1"
            warnings.append(f"Phase currents exceed the {scen.guideline_a:g} A thermal guideline "
                            f"{shown} % {span}; under this reading it is flagged, not "
                            f"clamped.")
    cam = isinstance(scen.road, CamRoad)
    label, headline, vs = "model attenuation", "—" if att is None else f"{att:.1f} %", None
    if not cam:
        att = None               # the on/off peak-to-peak ratio means nothing off the cam
        vs = versus_passive(res, scen)
        label = "RMS sprung-acceleration reduction vs passive"
        headline = "—" if vs is None else _pct(vs["rms_acceleration_pct"])
    elif att is None:
        warnings.append("No attenuation: the run needs a controller-on and an off phase with "
                        "motion to compare.")
    if ui.design_warnings is not None:
        warnings += ui.design_warnings(ctrl)
    ceiling, lower, why = limit_ceiling(scen)
    peak_a = float(np.max(np.abs(res.phase_currents))) if res.t.size else 0.0
    lines = [thesis, reading_line(scen), f"peak phase current {peak_a:.2f} A over the whole run "
                     f"({met.current_peak_a:.2f} A in the steady window)", *margin_lines]
    if vs is not None:
        lines.insert(0, f"against the passive run, controller-on span: peak acceleration "
                        f"{_pct(vs['peak_acceleration_pct'])} less, RMS velocity "
                        f"{_pct(vs['rms_velocity_pct'])} less, peak velocity "
                        f"{_pct(vs['peak_velocity_pct'])} less")
    windows = _windows(res)
    response = fg.response_figure(res.t, res.sprung_velocity, res.controller_on, att, windows)
    current = fg.current_figure(res.t, res.phase_currents, bands=story.bands,
                                force_n=res.force if "force" in extras else None,
                                dac_v=res.dac_voltages if "dac" in extras else None)
    from_run = ui.detail_from_run
    detail_shown = drawn is not None or from_run
    if detail and from_run:
        drawn = _run_detail(key, ctrl, params, res)
    if ui.readout_lines is not None:
        lines += ui.readout_lines(ctrl, res)
    measures.update(requirements.run_measures(att, peak_a, _travel_on_m(res), windows),
                    linear=ui.kind.is_linear())
    return {"loop": loop_fig, "response": response, "current": current, "detail": drawn,
            "detail_shown": detail_shown, "detail_from_run": from_run,
            "measures": measures, "attenuation_pct": att,
            "headline": headline, "headline_label": label,
            "lines": lines, "warnings": warnings, "notices": notices, "ceiling": ceiling,
            "lower": lower, "why": why,
            "animation": animation.animation_data(res, scen.road.freq_hz if cam else None)}


# --- the memoized units: pure functions of tuples of scalars, compact results ---------------------
def design_key(controller, params) -> tuple:
    """``params_key`` of the cleaned design: the controller's parameters and the scenario."""
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    return params_key(key, params)


def full_key(params) -> tuple:
    """Every parameter of the cleaned ``params`` as ``((id, value), ...)``, in registry order."""
    params, _ = clean_params(params)
    return tuple((pid, params[pid]) for pid in PARAM_IDS)


def extras_key(extras) -> tuple:
    """The valid extra traces, sorted, as a tuple."""
    return tuple(sorted({e for e in (extras or ()) if isinstance(e, str) and e in EXTRA_CHOICES}))


#: Scenario rows shown only for some roads: row id -> (the roads it shows for, its parameters).
ROAD_ROWS = {ids.ROW_CAM: (("cam",), ("road-freq", "road-amplitude")),
             ids.ROW_BUMP: (("bump", "step"), ("bump-height", "bump-length")),
             ids.ROW_ISO: (("iso",), ("iso-class", "iso-speed"))}
#: The views that follow the page's search (:mod:`.state_sync`), with the keys of it they
#: read: the pins, the lesson, the room.
SEARCH_VIEWS = {ids.PINS_SEARCH: (state.PINS_PARAM,), ids.LESSON_SEARCH: ("lesson", "step"),
                ids.ROOM_SEARCH: ("room",)}
#: The roads the readout's *why* box speaks of (the cam's attenuation and its ceiling).
WHY_ROADS = ("cam",)


def why_applies(params) -> bool:
    """Whether the readout's *why* box has anything to say: on :data:`WHY_ROADS` only."""
    params, _ = clean_params(params)
    return params["road"] in WHY_ROADS


def breakdown(controller, params) -> list[str]:
    """The *why* box's breakdown: what each assumption costs this design (:func:`why_lines`,
    four more runs).  Computed only while the box is open; [] when the design cannot be run
    or the road is not the cam."""
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    try:
        ctrl = controller_from_params(key, params)
        scen = scenario_from_params(params)
    except DESIGN_ERRORS:
        return []
    if not isinstance(scen.road, CamRoad):
        return []
    att, _ = measured_run(ctrl, **scen.kwargs())
    return why_lines(ctrl, scen, att)


def breakdown_view(dkey: tuple) -> list[str]:
    """The *why* box of a :func:`design_key` (what is cached): the ceiling's lines
    (:func:`limit_ceiling`), then :func:`breakdown`."""
    params = dict(dkey[1:])
    try:
        *_, ceiling_why = limit_ceiling(scenario_from_params(params))
    except DESIGN_ERRORS:
        ceiling_why = []
    return [*ceiling_why, *breakdown(dkey[0], params)]


def evaluate_view(dkey: tuple, extras: tuple = ()) -> dict:
    """:func:`evaluate` of a :func:`design_key` without the details drawn from the run
    (what is cached; :func:`detail_view` is, apart: the Tune tab asks for it only while its
    box is on screen, and the pins never).

    The figure dicts carry float32 typed arrays: ~40-70 KB pickled (a default design, the
    extra traces off and on; 60-100 KB with the LQ's or the phase plane's detail, which
    :func:`detail_view` holds apart), against ~1.6 MB for the run's ``Results``.
    """
    return evaluate(dkey[0], dict(dkey[1:]), list(extras), detail=False)


def detail_view(dkey: tuple) -> dict | None:
    """:func:`detail` of a :func:`design_key` (what is cached)."""
    return detail(dkey[0], dict(dkey[1:]))


def evaluate_parts(dkey: tuple, extras: tuple = ()) -> tuple[dict, dict | None]:
    """``(evaluate_view(dkey, extras), detail_view(dkey))`` from one design and one run:
    what the Tune tab computes for a new design while the detail box is on screen (the two
    are cached apart).  The detail is None where it is not drawn from the run (the
    lead-lag's |S|, a design that fails): the evaluation already carries that one."""
    full = evaluate(dkey[0], dict(dkey[1:]), list(extras), detail=True)
    if not full["detail_from_run"]:
        return full, None
    return {**full, "detail": None}, full["detail"]


def compare_view(fkey: tuple) -> dict:
    """:func:`compare` of a :func:`full_key`: ``{"rows": [...], "figure": dict, "measure":
    the headline's name, "caption": the scenario compared, in words}``."""
    params = dict(fkey)
    rows, runs = compare(params)
    cam = isinstance(scenario_from_params(params).road, CamRoad)
    return {"rows": rows, "figure": fg.compare_figure(
        runs, {k: ui.color for k, ui in UI_KINDS.items()}), "caption": scenario_caption(params),
            "measure": "model attenuation" if cam else "RMS sprung-acceleration reduction "
                                                       "vs passive"}


def scenario_caption(params) -> str:
    """The scenario of a design in words (what the Compare tab says it compared)."""
    p, _ = clean_params(params)
    road = {"cam": f"cam {p['road-freq']:g} Hz, {p['road-amplitude']:g} mm",
            "bump": f"bump {p['bump-height']:g} mm, {p['bump-length']:g} ms",
            "step": f"step {p['bump-height']:g} mm",
            "iso": f"ISO 8608 class {p['iso-class']} at {p['iso-speed']:g} m/s"}[p["road"]]
    mode = ALL_PARAMS["mode"]
    mode_label = dict(zip(mode.choices, mode.choice_labels, strict=True))[p["mode"]]
    return (f"Each controller with its settings in the sidebar; road: {road}; {p['duration']:g} s "
            f"run, controller off at {p['switch-off']:g} s; {mode_label}; current limit "
            f"{p['current-limit']:g} A.")


def compare(params) -> tuple[list[dict], list]:
    """Run every controller on one scenario: ``(table rows, runs for the figure)``.

    Each row: ``attenuation_pct`` (the cam's attenuation; on other roads the RMS
    sprung-acceleration reduction against the passive run of the same road, as the Tune
    readout's headline), ``thesis_pct`` (None unless the road is the thesis's own cam),
    ``peak_a`` (the largest phase current over the whole run), ``acc_rms``, ``travel_mm``,
    ``status``.
    """
    params, _ = clean_params(params)
    scen = scenario_from_params(params)
    cam = isinstance(scen.road, CamRoad)
    rows, runs = [], []
    for key, cls in CONTROLLERS.items():
        row = {"key": key, "controller": cls.label,
               "thesis_pct": THESIS_ATTENUATION_PCT.get(key) if thesis_applies(scen.road)
               else None}
        try:
            ctrl = controller_from_params(key, params)
            res = simulate(ctrl, **scen.kwargs())
            if res.diverged:
                raise ValueError(f"diverged at t = {float(res.t[-1]):.2f} s")
            met = res.metrics()
            if cam:
                head = met.attenuation_pct
            else:
                vs = versus_passive(res, scen)
                head = None if vs is None else vs["rms_acceleration_pct"]
            row.update(attenuation_pct=head,
                       peak_a=float(np.max(np.abs(res.phase_currents))) if res.t.size else None,
                       acc_rms=met.acc_rms_m_s2, travel_mm=1e3 * met.travel_p2p_m,
                       status="unstable loop" if res.unstable else "ok")
            runs.append((key, cls.label, res.t, res.sprung_velocity))
        except DESIGN_ERRORS as exc:
            row.update(attenuation_pct=None, peak_a=None, acc_rms=None, travel_mm=None,
                       status=f"failed: {exc}")
        rows.append(row)
    return rows, runs


#: Columns of :func:`traces_csv`, SI units in the names (:data:`qcar_web.record.TRACE_COLUMNS`).
CSV_COLUMNS = record.TRACE_COLUMNS


def traces_csv(controller, params) -> str:
    """The run of the design as CSV, loadable with ``comments="#"``.

    Line 1 names the columns (:data:`CSV_COLUMNS`); lines 2-3 are comments: the units and
    meaning, then ``# design: {...}``, the design as :func:`state.export_design` JSON on one
    line (so the file says what produced it); then one row per 1 kHz sample.  Columns: the
    road input (position, velocity), the plant truth (xs', xus', xs - xus, xus - xr), the
    signals as the controller measured them (``Results.measurements``: xs', xus', xs - xus,
    xs through the bed's sensors and A/D; the truth in ideal mode), the force commanded
    (after the design limit) and produced, the phase currents, the D/A voltages, and the
    on/off mask.  ``pandas.read_csv(f, comment="#")``,
    ``numpy.genfromtxt(f, delimiter=",", names=True, comments="#")`` and
    ``numpy.loadtxt(f, delimiter=",", skiprows=1, comments="#")`` read it.
    """
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    res = simulate(controller_from_params(key, params), **scenario_from_params(params).kwargs())
    design = json.dumps(json.loads(state.export_design(key, params)), separators=(",", ":"))
    return record.traces_text(res, [f"design: {design}"])
