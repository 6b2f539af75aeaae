"""The skyhook damper on the dashboard: G and its velocity-feedback loop L = K G with margins,
|S| as the detail, the closed-loop poles and the root locus in c_sky (a click sets it)."""
from __future__ import annotations

import numpy as np

from ... import analysis
from ...kinds import skyhook
from ...plant import QuarterCar
from ..plots import figures as fg
from ..plots import loopviews as lv
from .base import UIKind, linear_analysis

#: The root locus's grid of c_sky, N s/m (the ``sky-c`` range, a decade wider each way).
LOCUS_C_SKY = np.logspace(-1.0, 4.5, 240)


def analyse(ctrl, plant: QuarterCar, road: float | None) -> tuple:
    """G and L = K G (velocity feedback), the margins, |S| as the detail."""
    return linear_analysis(skyhook.KIND, ctrl, plant, road,
                           "Skyhook loop: G and L = K G, F = -c_sky xs' + c_ground xus'",
                           with_plant=True, warn_unstable=True, sensitivity_detail=True)


def s_plane_view(view: str, ctrl, plant: QuarterCar) -> dict:
    """The closed-loop poles; the root locus in c_sky (c_ground / c_sky held)."""
    loop = ctrl.loop_tf(plant)
    if view == "pz":
        return lv.closed_loop_view(loop, plant, "Skyhook: G's poles and zeros and the "
                                                "closed-loop poles")
    c = ctrl.c_sky_n_s_per_m
    return lv.gain_locus_view(loop * (1.0 / c), c, analysis.closed_loop_poles(loop), "sky-c",
                              gains=LOCUS_C_SKY)


UI = UIKind(skyhook.KIND, fg.OKABE_ITO["sky"], analyse, noun="skyhook",
            s_plane_view=s_plane_view, detail_is_sensitivity=True)
