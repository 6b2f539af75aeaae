"""What a controller kind is: everything the library knows of one kind of controller.

A :class:`Kind` gathers, for one controller class, what the rest of the package used to
switch on the controller's key for: its tunable parameters (:class:`~qcar_web.paramspec.ParamSpec`),
how a design is built from them, whether it can be designed at all, its linear loops (for
margins, Bode and the loop views), the thesis's measured figures, its auto-tune sets and its
export blocks (Python, MATLAB, C).  The dashboard's side of a kind (colour, figures, handles)
is :mod:`qcar_web.ui.kinds`.  No Dash here.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


def _no_loops(ctrl, plant) -> tuple:
    return ()


@dataclass(frozen=True)
class Kind:
    """One kind of controller.

    Parameters
    ----------
    cls : type
        The controller class (a frozen dataclass with ``key``, ``label`` and ``loop``,
        :class:`qcar_web.controllers.base.Controller`).
    params : tuple of ParamSpec
        Its dashboard parameters, in panel order; each ``field`` names the attribute it sets.
    base : object
        The thesis's design: the defaults an indexed field (``q[1]``) starts from.
    python_block, matlab_block : callable ``(ctrl, plant, dt_s) -> str``
        The controller's block of the standalone Python script and of the ``.m`` script
        (:mod:`qcar_web.export`): they define the sampled controller as arrays (``NC, AC, BC,
        BU, CC, DC``; ``LOOPS``, ``BODE``, ``REPORT`` and ``output_stage`` in Python;
        ``loops`` and ``linear_ctrl`` in MATLAB).
    build : callable ``(kwargs, params) -> controller`` or None
        How a design is made from the fields' values and the cleaned flat design (None:
        ``cls(**kwargs)``).
    extra_kwargs : callable ``(params) -> dict`` or None
        Keyword arguments that no single field gives (the fuzzy set-width knobs).
    preflight : callable ``(ctrl, plant) -> None`` or None
        Raises ``ValueError`` with the reason when the design cannot be made (an infeasible
        LQ setting) before anything is run.
    loops : callable ``(ctrl, plant) -> tuple of (name, continuous loop)``
        The loops whose margins a linear kind reports, broken at the plant input; empty for
        a nonlinear controller.
    running_loop : callable ``(ctrl) -> name`` or None
        Which of ``loops`` the design runs (None: the first).
    thesis_attenuation_pct, thesis_p2p_m_s
        The thesis's measured attenuation on the bed (Section IV) and its on/off
        peak-to-peak sprung velocities, m/s; None for a kind the thesis did not run.
    autotune_params, autotune_full_params : tuple of str
        The parameters the auto-tune studies move (``autotune``, ``autotune-full``).
    c_state_units : tuple of str
        The units of the C export's controller states (empty: shown as ``(state unit)``).
    limit_in_ideal : bool
        Whether a benchmark's ideal run keeps the current limit (a kind that needs it to
        stay bounded, the sliding mode).
    """

    cls: type
    params: tuple
    base: object
    python_block: Callable
    matlab_block: Callable
    build: Callable | None = None
    extra_kwargs: Callable | None = None
    preflight: Callable | None = None
    loops: Callable = _no_loops
    running_loop: Callable | None = None
    thesis_attenuation_pct: float | None = None
    thesis_p2p_m_s: dict | None = None
    autotune_params: tuple = ()
    autotune_full_params: tuple = ()
    c_state_units: tuple = ()
    limit_in_ideal: bool = False

    @property
    def key(self) -> str:
        """The short name used in the URL, the UI and the report."""
        return self.cls.key

    @property
    def label(self) -> str:
        """The name a reader sees."""
        return self.cls.label

    @property
    def param_ids(self) -> tuple:
        """The ids of :attr:`params`, in order."""
        return tuple(p.id for p in self.params)

    def make(self, kwargs: dict, params: dict):
        """A design from the fields' values (:func:`qcar_web.params.controller_kwargs`)."""
        return self.cls(**kwargs) if self.build is None else self.build(kwargs, params)

    def check(self, ctrl, plant=None) -> None:
        """Raise ``ValueError`` with the reason when ``ctrl`` cannot be designed."""
        if self.preflight is not None:
            self.preflight(ctrl, plant)

    def is_linear(self) -> bool:
        """Whether the kind has loop transfer functions (margins, Bode, loop views)."""
        return self.loops is not _no_loops

    def loop_of_design(self, ctrl, plant):
        """``(name, loop)`` of the continuous loop ``ctrl`` runs; ``ValueError`` for a
        nonlinear kind."""
        loops = self.loops(ctrl, plant)
        if not loops:
            raise ValueError(f"the {self.label} controller is nonlinear: it has no loop "
                             "transfer function")
        name = loops[0][0] if self.running_loop is None else self.running_loop(ctrl)
        return next((n, lp) for n, lp in loops if n == name)


def registry(*kinds: Kind) -> dict[str, Kind]:
    """``{key: kind}`` in the given order; ``ValueError`` on a repeated key or parameter id."""
    out: dict[str, Kind] = {}
    seen: dict[str, str] = {}
    for kind in kinds:
        if kind.key in out:
            raise ValueError(f"controller kind {kind.key!r} registered twice")
        for pid in kind.param_ids:
            if pid in seen:
                raise ValueError(f"parameter {pid!r} of {kind.key!r} is {seen[pid]!r}'s too")
            seen[pid] = kind.key
        out[kind.key] = kind
    return out
