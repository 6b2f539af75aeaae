"""Registry of every tunable parameter of the dashboard: ranges, defaults, units, tooltips.

This is the single source the UI controls, the URL query state and the JSON design
import/export take their ranges and defaults from.  No Dash in here.

A design is a *flat* dict ``{param_id: value}``.  A parameter's id (e.g. ``smc-epsilon``) is
its one name everywhere: the key of the flat dict, the URL query name, the ``name`` of its
dashboard control's pattern-matching id (:mod:`qcar_web.ui.ids`); its :class:`ParamSpec`
also names the controller field it sets.  :func:`clean_params` validates any such dict
(what a browser, a URL or a JSON file sent): numbers are clamped into range with a notice,
non-numbers and unknown choices fall back to the default with a notice, unknown keys are
ignored.
:func:`controller_from_params` and :func:`scenario_from_params` build the backend objects;
:func:`params_key` gives a hashable tuple of scalars for memoization.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

from . import assumptions
from .actuator import Actuator
from .kinds import CONTROLLERS, KINDS
from .paramspec import (  # noqa: F401  (re-exported: the registry's public names)
    MAX_STRING_LEN,
    MAX_TEXT_LEN,
    TEXT_RE,
    ParamSpec,
    parse_number,
)
from .paramspec import choice_spec as _c
from .paramspec import float_spec as _f
from .paramspec import shown as _shown
from .road import BumpRoad, CamRoad, IsoRoad, StepRoad
from .validation import check_choice

#: Longest run the dashboard accepts, s (bounded work per request).
MAX_DASHBOARD_DURATION_S = 30.0
#: Per controller, in panel order: each kind's own parameters (:mod:`qcar_web.kinds`).
CONTROLLER_PARAMS: dict[str, tuple[ParamSpec, ...]] = {k: kind.params for k, kind in KINDS.items()}

#: The road, run and hardware settings shared by all controllers.
SCENARIO_PARAMS: tuple[ParamSpec, ...] = (
    _c("road", "Road", ("cam", "bump", "step", "iso"), "cam",
       ("cam (sine)", "bump", "step", "ISO 8608 random"),
       tooltip="The test bed's cam, a single bump, a smoothed step or an ISO 8608 road."),
    _f("road-freq", "Cam frequency", "Hz", 0.5, 10.0, 3.5, 0.05,
       tooltip="Cam (road) frequency; Table 3: 3.5, 4 and 5 Hz."),
    _f("road-amplitude", "Cam amplitude", "mm", 0.0, 50.0, 30.0, 0.5,
       tooltip="Cam amplitude; the bed's is 30 mm."),
    _f("bump-height", "Bump/step height", "mm", -50.0, 50.0, 20.0, 0.5,
       tooltip="Height of the bump or step (negative = pothole)."),
    _f("bump-length", "Bump length", "ms", 5.0, 1000.0, 100.0, 5.0,
       tooltip="Time the tire takes to cross the bump."),
    _c("iso-class", "ISO 8608 class", tuple("ABCDEFGH"), "C",
       tooltip="Road roughness class, A (very good) to H (very poor)."),
    _f("iso-speed", "Speed", "m/s", 0.5, 60.0, 10.0, 0.5, tooltip="Vehicle speed on the ISO road."),
    _f("duration", "Duration", "s", 1.0, MAX_DASHBOARD_DURATION_S, 10.0, 0.5,
       tooltip="Length of the simulated run."),
    _f("switch-off", "Controller off at", "s", 0.5, MAX_DASHBOARD_DURATION_S, 5.0, 0.5,
       tooltip="When the controller is switched off (must lie inside the run)."),
    _c("mode", "Mode", ("testbed", "ideal", "ideal-limited"), "testbed",
       ("test bed (sensors, D/A, limits)", "ideal (no noise, no limits)",
        "ideal + current limit"),
       tooltip="Test bed: sensor noise, D/A, current limits. Ideal: perfect measurement."),
    _f("current-limit", "Current limit", "A", 0.5, 6.0, 4.0, 0.1,
       tooltip="Per-phase current limit (thesis: 4 A). The limit's role decides whether it is "
               "a hard clamp or a flagged thermal guideline."),
    _c("force-constant", "Force constant C", assumptions.FORCE_CONSTANT_KEYS, "measured",
       tuple(o.label for o in assumptions.FORCE_CONSTANTS.values()),
       tooltip="Eq. (1)'s inverse force constant. measured: 0.1383 A/N, as printed. The 29.6 N "
               "rating at 6 A gives 0.1170 A/N read at the best commutation angle, 0.10135 A/N "
               "at the worst. The Why box lists the thesis's sentences for and against each."),
    _c("limit-role", "The current limit is", assumptions.LIMIT_ROLE_KEYS, "clamp",
       tuple(o.label for o in assumptions.LIMIT_ROLES.values()),
       tooltip="clamp: the current-limit value holds every phase ('constrained at ± 4 A'). "
               "guideline: it is only flagged when exceeded ('the gain was limited by "
               "examining the simulation result'), and the amplifiers' 6 A after the +-10 V "
               "D/A is the hard limit."),
)

#: The design requirements the scorecard checks and the views shade (qcar_web.requirements):
#: each a bound on one measure of the design; they change no run.
REQUIREMENT_PARAMS: tuple[ParamSpec, ...] = (
    _f("req-pm-min", "Phase margin at least", "deg", 0.0, 90.0, 30.0, 1.0,
       tooltip="Smallest phase margin of the continuous loop (shaded on the Bode phase and "
               "the Nichols chart)."),
    _f("req-gm-min", "Gain margin at least", "dB", 0.0, 40.0, 6.0, 0.5,
       tooltip="Smallest gain margin of the continuous loop (infinite passes)."),
    _f("req-att-min", "Attenuation at least", "%", 0.0, 100.0, 0.0, 0.5,
       tooltip="Smallest model attenuation on the cam (the forbidden band is shaded on the "
               "response)."),
    _f("req-current-max", "Peak current at most", "A", 0.1, 10.0, 6.0, 0.1,
       tooltip="Largest phase current over the run (shaded on the current graph)."),
    _f("req-travel-max", "Travel at most", "mm", 1.0, 200.0, 60.0, 1.0,
       tooltip="Largest peak-to-peak suspension travel in the controller-on steady window."),
    _f("req-s-peak-max", "Peak |S| at most", "dB", 0.0, 40.0, 6.0, 0.5,
       tooltip="Largest sensitivity magnitude |1/(1+L)| (shaded on the sensitivity plot)."),
)

CONTROLLER_KEYS = tuple(CONTROLLERS)
DEFAULT_CONTROLLER = "leadlag"
#: Every parameter by id.
ALL_PARAMS: dict[str, ParamSpec] = {p.id: p for group in (*CONTROLLER_PARAMS.values(),
                                                           SCENARIO_PARAMS, REQUIREMENT_PARAMS)
                                     for p in group}
#: The thesis's design, as a flat dict.
DEFAULTS: dict[str, object] = {pid: p.default for pid, p in ALL_PARAMS.items()}


def clean_controller(value) -> tuple[str, str | None]:
    """A valid controller key, with a notice when ``value`` was not one."""
    if isinstance(value, str) and value in CONTROLLERS:
        return value, None
    return DEFAULT_CONTROLLER, (f"Controller {_shown(value)} is not one of "
                                f"{', '.join(CONTROLLER_KEYS)}; using {DEFAULT_CONTROLLER}.")


#: Where the controller's switch-off time may lie, as fractions of the run's duration
#: (:func:`clean_params`; the browser's copy of the rule:
#: :func:`qcar_web.ui.viewmodels.state.client_spec`).
SWITCH_OFF_SPAN = (0.1, 0.9)


#: The key of a named reading (``assumptions=printed``, ``assumptions=as-run``): it sets the
#: two choices :data:`READING_PARAMS` at once (over any value given apart: it names both).
READING_KEY = "assumptions"
#: The parameters of the two independent choices of a reading (:mod:`qcar_web.assumptions`).
READING_PARAMS = ("force-constant", "limit-role")


def _expand_reading(flat: dict) -> tuple[dict, list[str]]:
    """``flat`` with a named reading's key (:data:`READING_KEY`) replaced by its two choices,
    and a notice for a name that is not one."""
    if READING_KEY not in flat:
        return flat, []
    flat = dict(flat)
    name = flat.pop(READING_KEY)
    if isinstance(name, str) and name in assumptions.NAMED:
        pair = dict(zip(READING_PARAMS, assumptions.NAMED[name], strict=True))
        return {**flat, **pair}, []
    shown = str(name)[:30]
    return flat, [f"Assumptions {shown!r} is not a named reading ("
                  f"{', '.join(assumptions.NAMES)}); using the choices given apart or "
                  f"'{assumptions.DEFAULT}'."]


def reading_name(flat: dict) -> str:
    """The reading of a *cleaned* flat dict: a named one's name, else ``"<C>+<role>"``."""
    return assumptions.name_of(*(flat[p] for p in READING_PARAMS))


def clean_params(flat) -> tuple[dict, list[str]]:
    """Validate a flat dict of parameters: every registered id present and valid.

    A named reading (``assumptions``: :data:`READING_KEY`) is read as its two choices.
    Missing ids take their default silently; bad or out-of-range values are replaced or
    clamped with a notice; unknown keys are ignored.  Never raises.
    """
    flat = flat if isinstance(flat, dict) else {}
    flat, notices = _expand_reading(flat)
    out = {}
    for pid, spec in ALL_PARAMS.items():
        if pid not in flat or (flat[pid] is None and spec.kind != "choice"):
            out[pid] = spec.default
            continue
        out[pid], note = spec.clean(flat[pid])
        if note:
            notices.append(note)
    # the switch-off time must lie inside the run, with a little of both phases
    dur = out["duration"]
    lo, hi = SWITCH_OFF_SPAN[0] * dur, SWITCH_OFF_SPAN[1] * dur
    if not lo <= out["switch-off"] <= hi:
        new = min(max(out["switch-off"], lo), hi)
        notices.append(f"Controller off at {out['switch-off']:g} s is outside the run "
                       f"({lo:g} to {hi:g} s for a {dur:g} s run); set to {new:g} s.")
        out["switch-off"] = new
    return out, notices


def params_key(key: str, flat: dict) -> tuple:
    """Hashable ``(key, (id, value), ...)`` of a *cleaned* design: controller + scenario only."""
    ids = [p.id for p in CONTROLLER_PARAMS[key]] + [p.id for p in SCENARIO_PARAMS]
    return (key, *((pid, flat[pid]) for pid in ids))


_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


def controller_kwargs(key: str, p: dict) -> dict:
    """The controller's keyword arguments from a *cleaned* flat dict, by each spec's ``field``
    (items of a tuple field start from the kind's base design), plus the kind's own
    ``extra_kwargs`` (the fuzzy knobs that have no single field)."""
    kind = KINDS[key]
    kwargs = {}
    for spec in kind.params:
        if spec.field is None:
            continue
        value = spec.field_value(p[spec.id])
        m = _INDEXED.match(spec.field)
        if m:
            name, idx = m.group(1), int(m.group(2))
            items = kwargs.setdefault(name, list(getattr(kind.base, name)))
            items[idx] = value
        else:
            kwargs[spec.field] = value
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in kwargs.items()}
    if kind.extra_kwargs is not None:
        kwargs.update(kind.extra_kwargs(p))
    return kwargs


def controller_from_params(key: str, flat: dict):
    """Build the controller ``key`` from a flat dict (cleaned here first).

    Raises ``ValueError`` (with the backend's message) when the values are in range one by
    one but do not make a valid design together (e.g. fuzzy sets that overlap).
    """
    check_choice("controller", key, CONTROLLER_KEYS)
    p, _ = clean_params(flat)
    return build_controller(key, controller_kwargs(key, p), p)


def build_controller(key: str, kwargs: dict, params: dict | None = None):
    """Controller ``key`` from :func:`controller_kwargs`; ``params`` (the cleaned flat dict)
    for a kind whose build reads more than its fields (the fuzzy designer's edited text)."""
    return KINDS[key].make(kwargs, params or DEFAULTS)


@dataclass(frozen=True)
class Scenario:
    """Road and run settings for :func:`qcar_web.simulate` (``kwargs()`` gives its arguments)."""

    road: object
    duration_s: float
    switch_off_s: float
    ideal: bool
    limit_in_ideal: bool
    actuator: Actuator = dataclasses.field(default_factory=Actuator)
    #: The reading's name (:mod:`qcar_web.assumptions`: a named set or ``"<C>+<role>"``).
    assumptions: str = assumptions.DEFAULT
    #: The per-phase current flagged (not clamped) when exceeded, A; None when the limit clamps.
    guideline_a: float | None = None

    @property
    def road_freq_rad_s(self) -> float | None:
        """The cam's frequency, rad/s (None for other roads)."""
        return 2.0 * math.pi * self.road.freq_hz if isinstance(self.road, CamRoad) else None

    def kwargs(self) -> dict:
        return dict(road=self.road, duration_s=self.duration_s, switch_off_s=self.switch_off_s,
                    ideal=self.ideal, limit_in_ideal=self.limit_in_ideal,
                    actuator=self.actuator)


def scenario_from_params(flat: dict) -> Scenario:
    """Build the :class:`Scenario` from a flat dict (cleaned here first).

    The reading (``force-constant`` and ``limit-role``) builds the actuator from the
    ``current-limit`` value: a clamp at that value (``clamp``) or a clamp at the amplifiers'
    limit with the value kept as the flagged guideline ``Scenario.guideline_a``
    (``guideline``).
    """
    p, _ = clean_params(flat)
    kind = p["road"]
    if kind == "cam":
        road = CamRoad(freq_hz=p["road-freq"], amplitude_m=p["road-amplitude"] * 1e-3)
    elif kind == "bump":
        road = BumpRoad(height_m=p["bump-height"] * 1e-3, length_s=p["bump-length"] * 1e-3,
                        start_s=0.5)
    elif kind == "step":
        road = StepRoad(height_m=p["bump-height"] * 1e-3, start_s=0.5)
    else:
        road = IsoRoad(road_class=p["iso-class"], speed_m_s=p["iso-speed"])
    aset = assumptions.reading(p["force-constant"], p["limit-role"])
    return Scenario(road=road, duration_s=p["duration"], switch_off_s=p["switch-off"],
                    ideal=p["mode"] != "testbed", limit_in_ideal=p["mode"] == "ideal-limited",
                    actuator=aset.actuator(p["current-limit"]), assumptions=aset.name,
                    guideline_a=aset.guideline_a(p["current-limit"]))


@dataclass(frozen=True)
class PhysicalSpec:
    """A physical parameter of the bed that calibration may fit and robustness may spread.

    ``owner`` is the object holding it (``"plant"``: :class:`~qcar_web.plant.QuarterCar`,
    ``"actuator"``, ``"sensors"``, ``"run"``: a keyword of :func:`qcar_web.simulate`);
    ``field`` its attribute; ``[min, max]`` the physically credible range (the fit's bounds,
    the clip of a Monte Carlo draw), wider than any bed of this size needs.
    """

    name: str
    owner: str
    field: str
    unit: str
    min: float
    max: float
    label: str


#: The bed's physical parameters by name (fit bounds and Monte Carlo clips; SI units).
PHYSICAL_PARAMS: dict[str, PhysicalSpec] = {s.name: s for s in (
    PhysicalSpec("ms", "plant", "ms", "kg", 0.5, 20.0, "sprung mass"),
    PhysicalSpec("mus", "plant", "mus", "kg", 0.5, 20.0, "unsprung mass"),
    PhysicalSpec("k", "plant", "k", "N/m", 100.0, 1e5, "suspension spring"),
    PhysicalSpec("cw", "plant", "cw", "N s/m", 0.0, 2000.0, "tire damping"),
    PhysicalSpec("kw", "plant", "kw", "N/m", 1.0, 1e5, "tire stiffness"),
    PhysicalSpec("c_inv_a_per_n", "actuator", "c_inv_a_per_n", "A/N", 0.03, 0.5,
                 "inverse force constant C of eq. (1)"),
    PhysicalSpec("design_limit_a", "actuator", "design_limit_a", "A", 0.5, 6.0,
                 "per-phase current clamp"),
    PhysicalSpec("amp_limit_a", "actuator", "amp_limit_a", "A", 0.5, 20.0,
                 "amplifier current limit"),
    PhysicalSpec("offset_m", "actuator", "offset_m", "m", -0.03, 0.03,
                 "commutation mounting offset"),
    PhysicalSpec("accel_highpass_hz", "sensors", "accel_highpass_hz", "Hz", 0.01, 5.0,
                 "accelerometer low-frequency corner"),
    PhysicalSpec("velocity_leak_hz", "sensors", "velocity_leak_hz", "Hz", 0.01, 5.0,
                 "velocity integrator's leak corner"),
    PhysicalSpec("position_leak_hz", "sensors", "position_leak_hz", "Hz", 0.01, 5.0,
                 "position integrator's leak corner"),
    PhysicalSpec("lvdt_antialias_hz", "sensors", "lvdt_antialias_hz", "Hz", 10.0, 2000.0,
                 "LVDT anti-alias corner"),
    PhysicalSpec("asymmetry_n_s_per_m", "run", "asymmetry_n_s_per_m", "N s/m", 0.0, 500.0,
                 "guide asymmetry (extra damping downward)"),
)}
#: Short names accepted for physical parameters.
PHYSICAL_ALIASES = {"c_inv": "c_inv_a_per_n", "current_limit_a": "design_limit_a",
                    "asymmetry": "asymmetry_n_s_per_m"}


def physical_spec(name: str) -> PhysicalSpec:
    """The :class:`PhysicalSpec` called ``name`` (or an alias); ``ValueError`` listing the
    names otherwise."""
    spec = PHYSICAL_PARAMS.get(PHYSICAL_ALIASES.get(name, name))
    if spec is None:
        raise ValueError(f"{name!r} is not a physical parameter; known: "
                         f"{', '.join((*PHYSICAL_PARAMS, *PHYSICAL_ALIASES))}")
    return spec
