"""The dashboard's side of a controller kind (:class:`UIKind`) and the loop analysis the
linear kinds share.

A :class:`UIKind` is what the Tune tab, the loop views and the pins need of one kind beyond
the library's :class:`~qcar_web.kinds.base.Kind`: its colour, its loop figure and margins, its
detail figure, the s-plane views and their handles, its extra readout lines.  Pure (no Dash):
figure dicts as in :mod:`qcar_web.ui.plots.figures`.
"""
from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from ... import analysis, requirements
from ...kinds import Kind
from ...plant import QuarterCar
from ..plots import figures as fg

#: Points of the Bode plots' frequency grid (:func:`qcar_web.analysis.default_omega`).
BODE_POINTS = 500


@dataclass(frozen=True)
class UIKind:
    """One controller kind as the dashboard shows it.

    Parameters
    ----------
    kind : Kind
        The library's kind (parameters, loops, exports).
    color : str
        Its colour wherever kinds are drawn together (Compare, studies).
    analyse : callable ``(ctrl, plant, road_rad_s) -> (loop figure, detail or None,
        margin lines, warnings, measures)``
        The Tune tab's loop graph; ``measures`` as
        :func:`qcar_web.requirements.loop_measures` (empty for a nonlinear kind), plus
        ``"gain_handle"`` where the Bode view has a gain handle.
    noun : str
        How the readout names the controller in a sentence ("the sliding-mode controller").
    run_detail : callable ``(ctrl, params, res) -> figure`` or None
        The detail box drawn from the run (None: the detail, if any, comes with ``analyse``).
    readout_lines : callable ``(ctrl, res) -> list of str`` or None
        Lines the readout adds for this kind (the sliding mode's surface figures).
    design_warnings : callable ``(ctrl) -> list of str`` or None
        Warnings of the design itself (an LQ closed loop that is not asymptotically stable).
    s_plane_view : callable ``(view, ctrl, plant) -> view dict`` or None
        The ``pz`` and ``rlocus`` loop views (:mod:`qcar_web.ui.plots.loopviews`); None: a linear
        kind's closed-loop poles without handles.
    discrete_loop : callable ``(ctrl, plant) -> loop`` or None
        The sampled loop drawn beside the continuous one on the Nyquist and Nichols views.
    pin_poles : callable ``(ctrl, plant) -> poles`` or None
        A pinned design's poles on the s-plane views (None: the continuous closed loop's).
    bode_handles : callable ``(ctrl, point) -> list of shapes`` or None
        The handles drawn on the Bode view (the lead-lag's gain).
    note_cause : callable ``(spec, params, ctrl) -> str or None`` or None
        Why a parameter of this kind has no visible effect, when the kind knows better than
        the run (:mod:`qcar_web.ui.viewmodels.notes`).
    detail_is_sensitivity : bool
        The detail box is the sensitivity |S| (shaded by the peak-|S| requirement).
    """

    kind: Kind
    color: str
    analyse: Callable
    noun: str = ""
    run_detail: Callable | None = None
    readout_lines: Callable | None = None
    design_warnings: Callable | None = None
    s_plane_view: Callable | None = None
    discrete_loop: Callable | None = None
    pin_poles: Callable | None = None
    bode_handles: Callable | None = None
    note_cause: Callable | None = None
    detail_is_sensitivity: bool = False

    @property
    def key(self) -> str:
        return self.kind.key

    @property
    def detail_from_run(self) -> bool:
        """Whether the detail box is drawn from the run (else with the loop analysis)."""
        return self.run_detail is not None


# --- the loop analysis the kinds share ----------------------------------------------------------
def fmt_margins(name: str, mg) -> str:
    """A loop's margins as the readout's line."""
    pm = "none" if mg.phase_margin_deg is None else (
        f"{mg.phase_margin_deg:.1f} deg at {mg.phase_margin_rad_s:.3g} rad/s")
    gm = "infinite" if mg.gain_margin_db is None else (
        f"{mg.gain_margin_db:.1f} dB at {mg.gain_margin_rad_s:.3g} rad/s")
    return f"{name}: phase margin {pm}, gain margin {gm}" + ("" if mg.stable else " (UNSTABLE)")


@functools.lru_cache(maxsize=1)
def plant_bode(plant: QuarterCar, n: int) -> tuple:
    """``(omega, |G| dB, arg G deg)`` of the plant on the Bode grid (read-only arrays)."""
    omega = analysis.default_omega(n=n)
    gm, gp = analysis.bode(plant.g(), omega)
    for a in (omega, gm, gp):
        a.setflags(write=False)
    return omega, gm, gp


def loop_curves(loop, omega) -> tuple:
    """``(Response, |L| dB, arg L deg, margins)`` of one loop, its response built once."""
    r = analysis.response(loop)
    m, p = analysis.bode(r, omega)
    return r, m, p, analysis.margins(r)


def linear_analysis(kind: Kind, ctrl, plant: QuarterCar, road: float | None, title: str,
                    with_plant: bool = False, warn_unstable: bool = False,
                    sensitivity_detail: bool = False) -> tuple:
    """The loop figure of a kind's :meth:`~qcar_web.kinds.base.Kind.loops` (each loop's Bode
    and margins; ``with_plant``: G drawn first), the sensitivity |S| of the loop the design
    runs as the detail (``sensitivity_detail``, else None), the margin lines, a warning when
    that loop is unstable (``warn_unstable``) and the requirements' loop measures of it."""
    omega, gm, gp = plant_bode(plant, BODE_POINTS)
    running, _ = kind.loop_of_design(ctrl, plant)
    curves = [("G", omega, gm, gp)] if with_plant else []
    mgs, lines, warnings, loop_m, detail = [], [], [], {}, None
    for name, loop in kind.loops(ctrl, plant):
        r, m, p, mg = loop_curves(loop, omega)
        curves.append((name, omega, m, p))
        mgs.append((name, mg))
        lines.append(fmt_margins(name, mg))
        if name == running:
            s_db = analysis.sensitivity(r, omega)
            loop_m = requirements.loop_measures(mg, s_db)
            if sensitivity_detail:
                detail = fg.sensitivity_figure(omega, s_db, road_rad_s=road)
            if warn_unstable and not mg.stable:
                warnings.append(f"The continuous loop {name} is unstable (closed-loop poles "
                                "in the right half-plane).")
    fig = fg.bode_figure(curves, mgs, road_rad_s=road, title=title)
    return fig, detail, tuple(lines), tuple(warnings), loop_m


@functools.lru_cache(maxsize=64)
def plant_only_figure(plant: QuarterCar, label: str, road: float | None) -> dict:
    """The loop figure of a nonlinear controller: the plant's Bode plot alone, a function of
    the (frozen) plant, the controller's name and the road only, so a slider change of the
    fuzzy or sliding-mode controller reuses it (shared, like the loop analysis's)."""
    omega, gm, gp = plant_bode(plant, BODE_POINTS)
    return fg.bode_figure([("G", omega, gm, gp)], road_rad_s=road,
                          title=f"Plant G(s); the {label} controller is nonlinear: no loop "
                                f"transfer function")


def nonlinear_analysis(noun: str) -> Callable:
    """The ``analyse`` hook of a nonlinear kind: the plant's Bode plot, no margins."""
    def analyse(ctrl, plant: QuarterCar, road: float | None) -> tuple:
        return plant_only_figure(plant, noun, road), None, (), (), {}
    return analyse
