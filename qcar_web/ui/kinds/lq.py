"""The LQ servo on the dashboard: both loops broken at the plant input (models a and b), the
Kalman estimates as its detail, the pole map of its weights on the s-plane views."""
from __future__ import annotations

import numpy as np

from ...controllers.lq import ESTIMATE_STATES
from ...kinds import lq
from ...plant import QuarterCar
from ..plots import figures as fg
from ..plots import loopviews as lv
from .base import UIKind, linear_analysis


def analyse(ctrl, plant: QuarterCar, road: float | None) -> tuple:
    """Both loops' Bode plots and margins (Fig. 12); the measures of the one the design runs."""
    return linear_analysis(lq.KIND, ctrl, plant, road,
                           "LQ loops broken at the plant input, models a and b (Fig. 12)")


def run_detail(ctrl, params: dict, res) -> dict:
    """The Kalman estimates against the truth, with the observer's poles."""
    return fg.estimates_figure(res.t, res.controller_states[:, list(ESTIMATE_STATES)],
                               res.state[:, :4], ctrl.design().observer_poles,
                               res.controller_on)


def design_warnings(ctrl) -> list[str]:
    """The design's own diagnosis when its closed loop is not asymptotically stable."""
    return [n for n in ctrl.design_notes() if "not asymptotically stable" in n]


def s_plane_view(view: str, ctrl, plant: QuarterCar) -> dict:
    """The pole map: state-feedback and estimator poles along the paths of R and Xi."""
    return lv.lq_pole_map(ctrl, plant)


def pin_poles(ctrl, plant: QuarterCar):
    """A pinned design's state-feedback and estimator poles (the closed loop's, by
    separation); none when it cannot be designed."""
    d = ctrl.design(plant)
    return np.concatenate([d.state_feedback_poles, d.observer_poles]) if d.feasible else \
        np.zeros(0, complex)


def note_cause(spec, params: dict, ctrl) -> str | None:
    """Why an LQ weight changes nothing: the integrator's uncontrollable mode, or a weight
    negligible beside the largest."""
    if spec.id == "lq-integrator":
        gi = ctrl.gains()[0] if params[spec.id] == "on" else 0.0
        return (f"the integrator's gain Gi is only {gi:.1e} N per m: its mode is uncontrollable "
                f"(G(s) has an exact zero at s = 0, PBH test), so the design leaves it nearly "
                f"unweighted. Raise its weight (Q weight z) to make it act.")
    if (spec.field or "").startswith("q["):
        return (f"its weight {params[spec.id]:.3g} is negligible beside the largest Q weight "
                f"({max(ctrl.q):.3g}). Raise it by decades (the slider is logarithmic) to see "
                f"it act.")
    return None


UI = UIKind(lq.KIND, fg.OKABE_ITO["orange"], analyse, noun="LQ servo", run_detail=run_detail,
            design_warnings=design_warnings, s_plane_view=s_plane_view, pin_poles=pin_poles,
            note_cause=note_cause)
