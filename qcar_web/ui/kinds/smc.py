"""The sliding mode on the dashboard: nonlinear (the plant's Bode plot alone), its phase plane
as the detail and its surface figures (reaching, chattering, the cap) in the readout."""
from __future__ import annotations

from ... import sliding
from ...kinds import smc
from ...loopform import MEAS_SPRUNG_POS, MEAS_SPRUNG_VEL
from ..plots import figures as fg
from .base import UIKind, nonlinear_analysis


def run_detail(ctrl, params: dict, res) -> dict:
    """The phase plane as the guard sees it (measured), its phases and the at-limit samples."""
    meas = res.measurements
    y, yd, lx, ly = ctrl.phase_plane(meas[:, MEAS_SPRUNG_POS], meas[:, MEAS_SPRUNG_VEL])
    surf = sliding.surface_signal(ctrl, meas)
    caps = res.actuator.phase_limits_a(hardware=not res.ideal)
    return fg.phase_plane_figure(
        y, yd, lx, ly, ctrl.eps, ctrl.w1, ctrl.w2, res.controller_on,
        title="Sliding-mode phase plane (Fig. 23), as the guard sees it (measured)",
        phases=sliding.phase_labels(surf, ctrl.eps, res.dt_s, res.controller_on),
        at_limit=sliding.at_limit_mask(res.phase_currents, caps))


def sliding_line(fig: dict) -> str:
    """The readout's sentence of :func:`qcar_web.sliding.run_figures`."""
    reach = fig["reaching_time_s"]
    reached = ("never reached the surface |s| <= eps" if reach is None else
               "started on the surface |s| <= eps (the run begins at rest)" if reach == 0 else
               f"reached the surface |s| <= eps {1e3 * reach:.0f} ms after switch-on")
    return (f"sliding mode: {reached}; in the steady window on the surface "
            f"{100 * fig['fraction_on_surface']:.0f} % of the time, switching "
            f"{fig['switching_rate_hz']:.0f} times/s, {100 * fig['hf_force_fraction']:.0f} % of "
            f"the force power above 50 Hz, a phase at its current cap "
            f"{100 * fig['fraction_at_limit']:.0f} % of the time")


def readout_lines(ctrl, res) -> list[str]:
    """The sliding figures of the run, in one sentence."""
    return [sliding_line(sliding.run_figures(ctrl, res))]


UI = UIKind(smc.KIND, fg.OKABE_ITO["purple"], nonlinear_analysis("sliding-mode"),
            noun="sliding-mode", run_detail=run_detail, readout_lines=readout_lines)
