"""The loop and the readout in words, for a screen reader (issue 27, after PhET's practice of
a live description beside every interactive view).

Pure (no Dash): :func:`loop_description` reads the design's one evaluation
(:func:`.views.evaluate`: its ``measures``, from the loop analysis the margins' readout
line comes from, and its headline), so the sentence says the very numbers on screen, in the
readout's formats.
"""
from __future__ import annotations

import math


def _num(v) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v)


def _pole(p) -> str | None:
    try:
        re, im = float(p[0]), float(p[1])
    except (TypeError, ValueError, IndexError):
        return None
    return f"{re:.3g}" if abs(im) < 1e-9 * max(1.0, abs(re)) else f"{re:.3g} ± {im:.3g}j"


def _loop_sentence(m: dict) -> str:
    ws = [w for w in (_num(x) for x in m.get("crossovers_rad_s") or ()) if w is not None]
    parts = [("gain crossover at " if len(ws) == 1 else "gain crossovers at ")
             + ", ".join(f"{w:.3g}" for w in ws) + " rad/s" if ws else "no gain crossover"]
    pm, pm_w = _num(m.get("pm_deg")), _num(m.get("pm_rad_s"))
    parts.append(f"phase margin {pm:.1f} degrees at {pm_w:.3g} rad/s"
                 if pm is not None and math.isfinite(pm) and pm_w is not None
                 else "no phase margin to measure (no gain crossover)")
    gm, gm_w = _num(m.get("gm_db")), _num(m.get("gm_rad_s"))
    parts.append(f"gain margin {gm:.1f} dB at {gm_w:.3g} rad/s"
                 if gm is not None and math.isfinite(gm) and gm_w is not None
                 else "gain margin infinite (no phase crossover)")
    parts.append("closed loop stable" if m.get("loop_stable") else
                 "closed loop unstable (poles in the right half-plane)")
    poles = [t for t in (_pole(p) for p in m.get("cl_poles") or ()) if t]
    if poles:
        parts.append("slowest closed-loop poles " + ", ".join(poles) + " rad/s")
    return "; ".join(parts) + "."


def _readout_sentence(out: dict) -> str:
    label = out.get("headline_label") or "model attenuation"
    text = f"{label[:1].upper()}{label[1:]} {out.get('headline') or '—'}"
    peak = _num((out.get("measures") or {}).get("current_peak_a"))
    if peak is not None:
        text += f"; peak phase current {peak:.2f} A"
    return text + "."


def loop_description(out: dict, noun: str) -> str:
    """A sentence or three on the design's loop and readout, from its evaluation ``out``
    (:func:`.views.evaluate`): for a linear loop its gain crossovers, phase and gain margins
    (as the readout's margin line: 0.1 degree or dB, 3 digits of rad/s), stability and
    slowest closed-loop poles; for a nonlinear controller that those do not apply; then the
    headline figure and the peak phase current.  ``noun``: the controller's name in a
    sentence (``"lead-lag"``).  A design that could not be run gives its reason."""
    out = out if isinstance(out, dict) else {}
    m = out.get("measures") if isinstance(out.get("measures"), dict) else {}
    if m.get("linear") is False:
        loop = (f"The {noun} controller is nonlinear: loop margins, crossovers and "
                f"closed-loop poles do not apply.")
    elif "loop_stable" in m:
        loop = f"The {noun} loop: " + _loop_sentence(m)
    else:
        why = next((w for w in out.get("warnings") or () if isinstance(w, str)), None)
        loop = why or f"No loop analysis of this {noun} design."
    return f"{loop} {_readout_sentence(out)}"
