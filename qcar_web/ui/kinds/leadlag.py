"""The modified lead-lag on the dashboard: G, C and L = CG with the gain handle, |S| as its
detail, C's roots as handles on the pole-zero map and the root locus in K."""
from __future__ import annotations

import numpy as np

from ... import analysis, requirements
from ...kinds import leadlag
from ...plant import QuarterCar, g_coefficients
from ..plots import figures as fg
from ..plots import loopviews as lv
from .base import BODE_POINTS, UIKind, fmt_margins, loop_curves, plant_bode

#: Where the gain handle sits on |L| when the loop has no gain crossover, rad/s.
GAIN_HANDLE_RAD_S = 30.0


def analyse(ctrl, plant: QuarterCar, road: float | None) -> tuple:
    """The loop graph (Fig. 8), |S| as the detail, the margins and the gain handle's point."""
    omega, gm, gp = plant_bode(plant, BODE_POINTS)
    # C(s) = gain prod(s + z) / prod(s + p) and L = C G as polynomials: no python-control
    # objects on the slider's path (the coefficients ``continuous_loop`` multiplies)
    cn = ctrl.gain * np.poly(-np.asarray(ctrl.zeros_rad_s))
    cd = np.poly(-np.asarray(ctrl.poles_rad_s))
    gn, gd = g_coefficients(plant)
    r, lm, lp, mg = loop_curves(
        analysis.Response.from_polys(np.polymul(cn, gn), np.polymul(cd, gd)), omega)
    cm, cp = analysis.bode(analysis.Response.from_polys(cn, cd), omega)
    warnings = []
    if not mg.stable:
        warnings.append("The continuous loop C G is unstable (closed-loop poles in the "
                        "right half-plane).")
    fig = fg.bode_figure([("G", omega, gm, gp), ("C", omega, cm, cp),
                          ("L = CG", omega, lm, lp)], [("L = CG", mg)],
                         road_rad_s=road, title="Loop: G, C and L = CG (Fig. 8)")
    s_db = analysis.sensitivity(r, omega)
    detail = fg.sensitivity_figure(omega, s_db, road_rad_s=road)
    # where the Bode view's gain handle sits: on |L| at the first gain crossover
    w_h = mg.gain_crossovers_rad_s[0] if mg.gain_crossovers_rad_s else GAIN_HANDLE_RAD_S
    y_h = 0.0 if mg.gain_crossovers_rad_s else float(
        np.interp(np.log10(w_h), np.log10(omega), lm))
    return (fig, detail, (fmt_margins("L = CG", mg),), tuple(warnings),
            {**requirements.loop_measures(mg, s_db), "gain_handle": (float(w_h), y_h)})


def s_plane_view(view: str, ctrl, plant: QuarterCar) -> dict:
    """C's roots as handles on the pole-zero map; the root locus in K (a click sets it)."""
    return lv.pz_view(ctrl, plant) if view == "pz" else lv.rlocus_view(ctrl, plant)


def discrete_loop(ctrl, plant: QuarterCar):
    """The sampled loop L(z) at 1 kHz (Tustin C, ZOH plant)."""
    return analysis.discrete_loop(plant, ctrl)


def bode_handles(ctrl, point) -> list:
    """The ``ll-gain`` handle on |L|."""
    return [lv.gain_handle(ctrl, point=point)]


UI = UIKind(leadlag.KIND, fg.OKABE_ITO["blue"], analyse, noun="lead-lag",
            s_plane_view=s_plane_view, discrete_loop=discrete_loop, bode_handles=bode_handles,
            detail_is_sensitivity=True)
