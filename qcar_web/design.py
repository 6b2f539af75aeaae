"""One validated design, made once at the edge and passed on: :class:`Design`; and the one
pipeline from a design to a measured run: :func:`run_design`.

A browser, a link, a file, a room or a lesson hands over a controller key and a flat dict of
parameters (:mod:`qcar_web.params`).  :meth:`Design.of` validates them once (unknown keys
dropped, values clamped or replaced, each with a notice) into a frozen, hashable value that
the views, the rooms, the notes and the studies take as it is.  No Dash here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .kinds import KINDS
from .params import (
    ALL_PARAMS,
    DEFAULT_CONTROLLER,
    Scenario,
    build_controller,
    clean_controller,
    clean_params,
    controller_kwargs,
    params_key,
    scenario_from_params,
)
from .road import CamRoad
from .simulation import Results, simulate

#: What building, designing or running a design raises when it cannot be done: the callers
#: turn these into sentences, never a traceback (numpy's LinAlgError is a ValueError).
DESIGN_ERRORS = (ValueError, ArithmeticError)


@dataclass(frozen=True)
class Design:
    """A controller kind and every registered parameter, validated.

    ``values``: ``((param id, value), ...)`` for every parameter of
    :data:`~qcar_web.params.ALL_PARAMS`, in its order; ``notices``: what the validation
    changed, in sentences (not part of the value: two designs with the same parameters are
    equal however they arrived).
    """

    controller: str
    values: tuple
    notices: tuple = field(default=(), compare=False)

    @classmethod
    def of(cls, controller, params) -> Design:
        """Validate anything a client sent (never raises)."""
        key, note = clean_controller(controller)
        p, notes = clean_params(params)
        return cls(key, tuple((pid, p[pid]) for pid in ALL_PARAMS),
                   tuple(([note] if note else []) + notes))

    @classmethod
    def from_store(cls, data) -> Design:
        """The design a design store (``{"controller", "params"}``) holds, validated."""
        data = data if isinstance(data, dict) else {}
        return cls.of(data.get("controller", DEFAULT_CONTROLLER), data.get("params"))

    @property
    def params(self) -> dict:
        """The flat dict ``{param id: value}`` (a new dict each time: change it freely)."""
        return dict(self.values)

    @property
    def kind(self):
        """The design's :class:`~qcar_web.kinds.base.Kind`."""
        return KINDS[self.controller]

    def key(self) -> tuple:
        """The memo key of what a run depends on: the controller's parameters and the
        scenario's (:func:`~qcar_web.params.params_key`)."""
        return params_key(self.controller, self.params)

    def store(self) -> dict:
        """The design as the page's design store holds it."""
        return {"controller": self.controller, "params": self.params}

    def replace(self, **changes) -> Design:
        """This design with some parameters changed (validated again)."""
        return Design.of(self.controller, {**self.params, **changes})

    def build(self):
        """The controller object; ``ValueError`` when the values make no design together
        (e.g. fuzzy sets that overlap)."""
        p = self.params
        return build_controller(self.controller, controller_kwargs(self.controller, p), p)

    def scenario(self) -> Scenario:
        """The road, run and actuator settings (:class:`~qcar_web.params.Scenario`)."""
        return scenario_from_params(self.params)


@dataclass(frozen=True)
class DesignRun:
    """A design run on its scenario: the controller, the scenario and the :class:`Results`."""

    design: Design
    controller: object
    scenario: Scenario
    results: Results

    @property
    def on_cam(self) -> bool:
        """Whether the road is the periodic cam, where the attenuation is defined."""
        return isinstance(self.scenario.road, CamRoad)

    @property
    def attenuation_pct(self) -> float | None:
        """The cam's attenuation, %; None off the cam, after a divergence, or without the
        on and off phases with motion to compare."""
        res = self.results
        if not self.on_cam or res.diverged:
            return None
        try:
            att = float(res.attenuation_pct)
        except DESIGN_ERRORS:
            return None
        return att if math.isfinite(att) else None

    @property
    def peak_current_a(self) -> float:
        """The largest phase current over the whole run, A (0 for an empty run)."""
        pc = self.results.phase_currents
        return float(np.max(np.abs(pc))) if pc.size else 0.0


def run_design(design: Design, **sim_changes) -> DesignRun:
    """Build, check (the kind's preflight: an infeasible LQ setting) and run ``design`` on its
    scenario; ``sim_changes`` override :func:`qcar_web.simulate`'s arguments (another actuator,
    ideal sensors).  Raises one of :data:`DESIGN_ERRORS` with the reason when the design
    cannot be built or run; a run that diverges is returned (``results.diverged``)."""
    ctrl = design.build()
    design.kind.check(ctrl)
    scen = design.scenario()
    return DesignRun(design, ctrl, scen, simulate(ctrl, **{**scen.kwargs(), **sim_changes}))
