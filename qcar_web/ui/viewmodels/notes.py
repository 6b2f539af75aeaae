"""Why a control does nothing here: the notes beside the parameters that have no visible effect.

Rule of the dashboard: in the scenario on screen every control visibly changes what is shown,
or the page says why not right beside it.  :func:`control_notes` measures it for the current
design: each controller parameter is moved over a probe span (a factor of 3 either way for a
log-scale one, a quarter of its range either way for a linear one, every option of a choice,
or the span the thesis itself studies, :data:`PROBE_SPANS`)
and the runs compared with the design's own.  A parameter whose probes move the attenuation by
less than :data:`EFFECT_MIN_PCT` points and the controller-on velocity by less than
:data:`RESPONSE_MIN_FRACTION` of its RMS gets a note naming the cause and the lever that would
make it matter.  A parameter's probes stop at the first with a visible effect
(:func:`probe_spread`: the verdict of running them all, at a run for a live control).  Pure
(no Dash); memoized by the callbacks on :func:`views.design_key`, asked for in a request of
its own once the design has settled (:mod:`.throttle`), never in the figures' request; a
failure there says :data:`UNAVAILABLE` beside each control.
"""
from __future__ import annotations

import numpy as np

from ...params import (
    CONTROLLER_PARAMS,
    clean_controller,
    clean_params,
    controller_from_params,
    scenario_from_params,
)
from ..kinds import UI_KINDS
from .views import DESIGN_ERRORS, limit_story, measured_run

#: Attenuation change (points) below which a control reads as doing nothing (a point: what a
#: reader of the readout's one decimal can tell from noise in the comparison of two runs).
EFFECT_MIN_PCT = 1.0
#: RMS change of the controller-on velocity, as a fraction of its RMS, below which likewise
#: (about what the velocity graph shows at a glance).
RESPONSE_MIN_FRACTION = 0.05
#: Fraction of the controller-on window at the current limit from which the limit is the cause.
AT_LIMIT_FRACTION = 0.75


#: Probe spans the thesis itself fixes: the guard widths Figs. 20-22 sweep.
PROBE_SPANS = {"smc-epsilon": (0.002, 0.009)}
#: The current limits the current-limit control is probed at, A (its whole range).
CURRENT_LIMIT_PROBES = (1.0, 2.0, 4.0, 6.0)


def probe_values(spec, value) -> list:
    """The values a parameter is moved to (see module docstring), inside its range."""
    if spec.kind == "choice":
        return [c for c in spec.choices if c != value]
    if spec.id in PROBE_SPANS:
        return [v for v in PROBE_SPANS[spec.id] if v != value]
    if spec.log:
        lo, hi = value / 3.0, value * 3.0
    else:
        quarter = 0.25 * (spec.max - spec.min)
        lo, hi = value - quarter, value + quarter
    lo, hi = max(lo, spec.min), min(hi, spec.max)
    return [v for v in (lo, hi) if v != value]


def _run(key, params):
    """``(attenuation, controller-on velocity, run)`` of a design, or None if it fails."""
    try:
        ctrl = controller_from_params(key, params)
    except DESIGN_ERRORS:
        return None
    att, res = measured_run(ctrl, **scenario_from_params(params).kwargs())
    return None if res is None else (att, res.sprung_velocity[res.controller_on], res)


def _cause(key, spec, params, met, scen) -> str:
    hook = UI_KINDS[key].note_cause
    cause = None if hook is None else hook(spec, params, controller_from_params(key, params))
    if cause is not None:
        return cause
    if not scen.ideal and met.fraction_at_limit >= AT_LIMIT_FRACTION:
        caps = scen.actuator.phase_limits_a()
        lever = ("Raise the current limit or choose the ideal mode to see it act."
                 if scen.guideline_a is None else
                 "The limit here is the hardware's (the current-limit control only sets the "
                 "flagged guideline under these assumptions): choose the ideal mode to see it "
                 "act.")
        return (f"the force sits at the current limit ({caps.min():.3g}-{caps.max():.3g} A "
                f"per phase) {100 * met.fraction_at_limit:.0f} % of the time, so the control "
                f"law hardly shapes it. {lever}")
    return "this scenario's response hardly depends on it."


def probe_spread(key, params, pid, probes, base) -> float | None:
    """How far the probes of parameter ``pid`` move the design's run ``base`` (a
    :func:`_run`): the attenuation's spread (points) when no probe has a visible effect,
    else None (a visible effect: a probe moves the attenuation by :data:`EFFECT_MIN_PCT`, the
    velocity by :data:`RESPONSE_MIN_FRACTION` of its RMS, or breaks the design).

    The probes run in turn and stop at the first one with a visible effect: both measures
    only grow with each probe, so the verdict is that of every probe run (a live control,
    the common case, costs one run, not all of them)."""
    if not probes:
        return None
    att0, v0, _ = base
    rms0 = float(np.sqrt(np.mean(v0 * v0))) or 1.0
    lo = hi = att0
    for value in probes:
        out = _run(key, {**params, pid: value})
        if out is None:              # the design breaks or diverges: a visible effect
            return None
        lo, hi = min(lo, out[0]), max(hi, out[0])
        n = min(out[1].size, v0.size)
        moved = float(np.sqrt(np.mean((out[1][:n] - v0[:n]) ** 2))) / rms0
        if hi - lo >= EFFECT_MIN_PCT or moved >= RESPONSE_MIN_FRACTION:
            return None
    return hi - lo


def control_notes(controller, params) -> dict:
    """``{param id: note}`` for every parameter of the design's controller ("" when the
    control has a visible effect, or when the design itself cannot be run)."""
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    specs = [s for s in CONTROLLER_PARAMS[key] if s.field is not None]
    notes = {s.id: "" for s in CONTROLLER_PARAMS[key]}
    base = _run(key, params)
    if base is None:
        return notes
    notes["current-limit"] = current_limit_note(key, params, base)
    met0 = scen = None               # found only for a control that gets a note
    for spec in specs:
        probes = probe_values(spec, params[spec.id])
        spread = probe_spread(key, params, spec.id, probes, base)
        if spread is None:
            continue
        shown = (", ".join(str(v) for v in probes) if spec.kind == "choice"
                 else f"{min([*probes, params[spec.id]]):.3g} to "
                      f"{max([*probes, params[spec.id]]):.3g}")
        if met0 is None:
            met0, scen = base[2].metrics(), scenario_from_params(params)
        notes[spec.id] = (f"No visible effect here: {shown} moves the attenuation by "
                          f"{spread:.2f} points; {_cause(key, spec, params, met0, scen)}")
    return notes


def current_limit_note(key, params, base=None) -> str:
    """The note beside the current-limit control: "" when moving it over
    :data:`CURRENT_LIMIT_PROBES` changes the run, else why not, in one sentence.

    Under a guideline reading or in ideal mode without the limit the actuator does not depend
    on the control (the run is the same by construction: no run needed); under a clamp the
    runs are compared (:data:`EFFECT_MIN_PCT`, :data:`RESPONSE_MIN_FRACTION`)."""
    scen = scenario_from_params(params)
    story = limit_story(scen)
    value = params["current-limit"]
    probes = [v for v in CURRENT_LIMIT_PROBES if v != value]
    acts = {scenario_from_params({**params, "current-limit": v}).actuator for v in probes}
    if scen.ideal and not scen.limit_in_ideal:
        return ("No effect on the run here: ideal mode applies no current limit. Choose "
                "'ideal + current limit' or the test bed to apply it.")
    if acts == {scen.actuator}:
        return (f"No effect on the run here: under this reading the current limit is a "
                f"guideline, only flagged (the readout counts the time above it); the run is "
                f"held by {story.words}. Choose 'a clamp' for the current limit to make it "
                f"hold.")
    base = _run(key, params) if base is None else base
    if base is None:
        return ""
    spread = probe_spread(key, params, "current-limit", probes, base)
    if spread is None:
        return ""
    return (f"No visible effect here: {min(CURRENT_LIMIT_PROBES):g} to "
            f"{max(CURRENT_LIMIT_PROBES):g} A moves the attenuation by "
            f"{spread:.2f} points; this design's currents stay within the "
            f"limit, or {story.words} hold them first.")


#: What the notes of a design say when they could not be measured (the deferred notes
#: request failed): never the notes of the design before.
UNAVAILABLE = "notes unavailable"


def unavailable_notes(controller) -> dict:
    """``{param id: UNAVAILABLE}`` for every control :func:`control_notes` speaks of."""
    key, _ = clean_controller(controller)
    return {**{s.id: UNAVAILABLE for s in CONTROLLER_PARAMS[key]},
            "current-limit": UNAVAILABLE}


def notes_view(dkey: tuple) -> dict:
    """:func:`control_notes` of a :func:`views.design_key` (what is cached)."""
    return control_notes(dkey[0], dict(dkey[1:]))
