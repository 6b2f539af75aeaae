"""Design requirements and the scorecard: each requirement bounds one measure of a design.

The bounds are parameters (``req-*`` in :data:`qcar_web.params.REQUIREMENT_PARAMS`: ranges,
defaults, units); the measures come from the design's evaluation (:func:`loop_measures`
from its loop analysis, :func:`run_measures` from its run); :func:`scorecard` compares them.
Pure: no Dash, plain dicts of floats.

A measure the controller cannot have is not applicable (``passed`` None, "n/a" with the
reason: a nonlinear controller has no phase margin, gain margin or sensitivity, the
design's ``measures`` say so with ``linear: False``); a measure that could be had but was
not (the attenuation off the cam, a loop analysis that failed) fails its requirement with
the reason: a scorecard never passes what it did not check.  An infinite margin (no
crossover) passes; an unstable loop fails both margins whatever their numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .params import ALL_PARAMS, REQUIREMENT_PARAMS


@dataclass(frozen=True)
class Requirement:
    """One row of the scorecard: parameter ``pid`` bounds measure ``measure`` (``"min"``:
    the measure must be at least the bound, ``"max"``: at most)."""

    pid: str
    measure: str
    sense: str
    name: str
    fmt: str


REQUIREMENTS: tuple[Requirement, ...] = (
    Requirement("req-pm-min", "pm_deg", "min", "phase margin", ".1f"),
    Requirement("req-gm-min", "gm_db", "min", "gain margin", ".1f"),
    Requirement("req-att-min", "att_pct", "min", "attenuation", ".1f"),
    Requirement("req-current-max", "current_peak_a", "max", "peak phase current", ".2f"),
    Requirement("req-travel-max", "travel_mm", "max", "suspension travel p2p", ".1f"),
    Requirement("req-s-peak-max", "s_peak_db", "max", "peak |S|", ".1f"),
)
assert {r.pid for r in REQUIREMENTS} == {p.id for p in REQUIREMENT_PARAMS}
#: Why a loop measure is missing for a controller without a loop transfer function.
NO_LOOP = "no linear loop (nonlinear controller)"
#: The measures of the linear loop (not applicable to a nonlinear controller).
LOOP_MEASURES = ("pm_deg", "gm_db", "s_peak_db")


#: Closed-loop poles the loop's measures keep (the slowest, a conjugate pair counted once).
DOMINANT_POLES = 3


def dominant_poles(poles, n: int = DOMINANT_POLES) -> tuple:
    """The ``n`` slowest s-plane poles of ``poles`` (largest real part first; of a
    conjugate pair the one with ``Im >= 0``) as ``(re, im)`` pairs of floats."""
    ps = [complex(p) for p in poles if math.isfinite(abs(complex(p))) and complex(p).imag >= 0]
    ps.sort(key=lambda p: (-p.real, p.imag))
    return tuple((float(p.real), float(p.imag)) for p in ps[:n])


def loop_measures(margins, s_db) -> dict:
    """The loop's measures: ``pm_deg`` / ``gm_db`` (``math.inf`` without a crossover),
    ``s_peak_db`` (the peak of ``s_db``, the sensitivity in dB on the view's grid) and
    ``loop_stable``; for the loop's description (:mod:`qcar_web.ui.viewmodels.describe`) also where
    the margins are measured (``pm_rad_s``, ``gm_rad_s``: None without), every gain
    crossover (``crossovers_rad_s``) and the slowest closed-loop poles (``cl_poles``,
    :func:`dominant_poles`), all from the one margins computation."""
    pm = margins.phase_margin_deg
    gm = margins.gain_margin_db
    return {"pm_deg": math.inf if pm is None else float(pm),
            "gm_db": math.inf if gm is None else float(gm),
            "s_peak_db": float(max(s_db)) if len(s_db) else None,
            "loop_stable": bool(margins.stable),
            "pm_rad_s": margins.phase_margin_rad_s,
            "gm_rad_s": margins.gain_margin_rad_s,
            "crossovers_rad_s": tuple(float(w) for w in margins.gain_crossovers_rad_s),
            "cl_poles": dominant_poles(margins.closed_loop_poles)}


def run_measures(att_pct, peak_current_a, travel_p2p_m, windows=None) -> dict:
    """The run's measures: attenuation (%, None off the cam), the peak phase current over
    the run (A), the suspension travel p2p in the controller-on steady window (given in m,
    kept in mm; None without that window), and the steady windows ``{"on"/"off": (t0, t1,
    vmin, vmax)}`` the response's bands are drawn from."""
    travel = travel_p2p_m
    return {"att_pct": None if att_pct is None else float(att_pct),
            "current_peak_a": float(peak_current_a),
            "travel_mm": None if travel is None or not math.isfinite(travel) else 1e3 * travel,
            "windows": dict(windows or {})}


def _finite_or_inf(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and not math.isnan(x)


def applicable(req: Requirement, measures: dict) -> bool:
    """Whether the design can have ``req``'s measure at all (a nonlinear controller has no
    loop measures: ``measures["linear"] is False``)."""
    return not (req.measure in LOOP_MEASURES and measures.get("linear") is False)


def _why_missing(req: Requirement, measures: dict) -> str:
    if req.measure in LOOP_MEASURES:
        return NO_LOOP if "loop_stable" not in measures else "not computed"
    if req.measure == "att_pct":
        return "not measured (defined on the cam, with a controller-on and an off phase)"
    return "not measured (the run failed)"


def scorecard(measures, params) -> list[dict]:
    """One row per requirement: ``{"pid", "name", "bound", "value", "passed", "text"}``.

    ``measures``: the design's ``measures`` (:func:`loop_measures` and
    :func:`run_measures` merged, and ``linear``: whether the controller has a linear loop;
    anything else is treated as empty); ``params``: a cleaned flat dict holding the
    ``req-*`` bounds.  ``value`` is the measure (float, ``inf``) or None; ``passed`` is a
    bool, or None when the measure does not apply (:func:`applicable`: ``text`` then says
    "n/a" and why); ``text`` says the value in words.
    """
    measures = measures if isinstance(measures, dict) else {}
    rows = []
    for req in REQUIREMENTS:
        spec = ALL_PARAMS[req.pid]
        bound = float(params[req.pid])
        value = measures.get(req.measure)
        value = float(value) if _finite_or_inf(value) else None
        unit = f" {spec.unit}" if spec.unit != "%" else " %"
        if not applicable(req, measures):
            passed, value, text = None, None, f"n/a: {NO_LOOP}"
        elif value is None:
            passed, text = False, _why_missing(req, measures)
        else:
            passed = value >= bound if req.sense == "min" else value <= bound
            text = "infinite" if math.isinf(value) else f"{value:{req.fmt}}{unit}"
            if req.measure in ("pm_deg", "gm_db") and measures.get("loop_stable") is False:
                passed, text = False, f"{text} (the closed loop is unstable)"
        rows.append({"pid": req.pid, "name": req.name, "bound": bound, "value": value,
                     "passed": None if passed is None else bool(passed), "text": text,
                     "bound_text": f"{'≥' if req.sense == 'min' else '≤'} {bound:g}{unit}"})
    return rows
