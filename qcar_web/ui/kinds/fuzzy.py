"""The Mamdani fuzzy controller on the dashboard: nonlinear (the plant's Bode plot alone), its
rule firing and input-output map as the detail."""
from __future__ import annotations

from ...kinds import fuzzy
from ..plots import figures as fg
from .base import UIKind, nonlinear_analysis


def run_detail(ctrl, params: dict, res) -> dict:
    """The rule firing at the chosen error and the input-output map (Figs. 18-19)."""
    return fg.fuzzy_figure(ctrl, params["fz-error"])


UI = UIKind(fuzzy.KIND, fg.OKABE_ITO["green"], nonlinear_analysis("fuzzy"), noun="fuzzy",
            run_detail=run_detail)
