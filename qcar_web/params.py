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
from .controllers import CONTROLLERS, Fuzzy, LeadLag, LQServo, SlidingMode, fuzzytext
from .controllers.fuzzy import KNOB_DEFAULTS
from .road import BumpRoad, CamRoad, IsoRoad, StepRoad
from .validation import check_choice

#: Longest run the dashboard accepts, s (bounded work per request).
MAX_DASHBOARD_DURATION_S = 30.0
#: Longest string accepted for a choice value or a URL value (characters).
MAX_STRING_LEN = 64
MAX_TEXT_LEN = fuzzytext.MAX_TEXT_LEN
TEXT_RE = fuzzytext.ALLOWED


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter.

    ``id`` is the parameter's one name in the dashboard: its component id, its URL query
    name and its key in a flat design dict.  ``field`` is the controller attribute it sets
    (``"eps"``; ``"q[1]"`` for an item of a tuple attribute, the syntax of
    :func:`qcar_web.sweeps.with_param`), None for scenario and display-only parameters and
    for the fuzzy knobs that shape several sets at once (the set widths, the PSF widening:
    arguments of :meth:`~qcar_web.controllers.Fuzzy.from_knobs`).

    ``kind``: ``"float"`` (clamped to ``[min, max]``), ``"int"`` (rounded too), ``"choice"``
    (one of ``choices``; ``default`` is then a string; ``field_values``, when given, is the
    attribute's value for each choice) or ``"text"`` (a short URL-safe string, at most
    :data:`MAX_TEXT_LEN` characters of letters, digits and ``_.-~``: the fuzzy design's sets and
    rules, :mod:`qcar_web.controllers.fuzzytext`; its syntax and sense are checked when the
    controller is built).  ``log``: the slider moves in log10 (for ranges
    spanning decades).  ``step``: slider/entry resolution (linear scale only).
    """

    id: str
    label: str
    unit: str
    min: float
    max: float
    default: object
    step: float | None = None
    log: bool = False
    tooltip: str = ""
    kind: str = "float"
    choices: tuple = ()
    choice_labels: tuple = ()
    field: str | None = None
    field_values: tuple = ()
    #: For a ``"text"`` parameter: raises ``ValueError`` when a value makes no valid design.
    check: object = None

    def clean(self, value) -> tuple[object, str | None]:
        """``(valid value, notice or None)`` for anything a client may send."""
        if self.kind == "text":
            if not (isinstance(value, str) and len(value) <= MAX_TEXT_LEN
                    and TEXT_RE.match(value)):
                return self.default, (f"{self.label}: {_shown(value)} is not a design text "
                                      f"(letters, digits and _ . - ~, at most {MAX_TEXT_LEN}); "
                                      f"using {self.default!r}.")
            if value and self.check is not None:
                try:
                    self.check(value)
                except ValueError as exc:
                    return self.default, f"{self.label}: {str(exc)[:200]}; not used."
            return value, None
        if self.kind == "choice":
            if isinstance(value, str) and len(value) <= MAX_STRING_LEN and value in self.choices:
                return value, None
            shown = _shown(value)
            return self.default, (f"{self.label}: {shown} is not one of "
                                  f"{', '.join(self.choices)}; using {self.default}.")
        x = parse_number(value)
        if x is None:
            shown = _shown(value)
            return self.default, f"{self.label}: {shown} is not a number; using {self.default:g}."
        clamped = min(max(x, self.min), self.max)
        if self.kind == "int":
            clamped = round(clamped)
        if clamped != x:
            return clamped, (f"{self.label}: {x:g} {self.unit} is outside [{self.min:g}, "
                             f"{self.max:g}]; clamped to {clamped:g}.").replace("  ", " ")
        return clamped, None

    def field_value(self, value):
        """The controller attribute's value for the cleaned parameter ``value``."""
        if self.field_values:
            return self.field_values[self.choices.index(value)]
        return value


def parse_number(value) -> float | None:
    """A finite float from a number or numeric string, else None (bool is not a number).

    The one parser of client numbers (parameters, study forms): strings longer than
    :data:`MAX_STRING_LEN`, containers and ints beyond the float range are not numbers.
    """
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, str):
        if len(value) > MAX_STRING_LEN:
            return None
        try:
            value = float(value)
        except ValueError:
            return None
    if not isinstance(value, (int, float)):
        return None
    try:
        x = float(value)  # an int beyond the float range (JSON allows 400-digit ints) overflows
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def _shown(value) -> str:
    """A short, safe rendering of any client value for a notice (no full repr of big or deep
    structures: a 1 MB string or a 900-deep list must not cost a copy or a RecursionError)."""
    if isinstance(value, str):
        return repr(value[:30]) + ("..." if len(value) > 30 else "")
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(value) if abs(value) < 10 ** 30 else "a huge integer"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return f"an object of {len(value)} key(s)"
    return f"a {type(value).__name__}"


def _f(id, label, unit, lo, hi, default, step=None, log=False, tooltip="", field=None):
    return ParamSpec(id, label, unit, lo, hi, default, step, log, tooltip, field=field)


def _c(id, label, choices, default, labels=(), tooltip="", field=None, field_values=()):
    return ParamSpec(id, label, "", 0, 0, default, None, False, tooltip, "choice",
                     tuple(choices), tuple(labels) or tuple(choices), field,
                     tuple(field_values))


_LL = LeadLag()
_LQ = LQServo()
_FZ = KNOB_DEFAULTS
_SM = SlidingMode()

#: Per controller, in panel order.
CONTROLLER_PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    "leadlag": (
        _f("ll-gain", "Gain K", "N s/m", 0.1, 1000.0, _LL.gain, log=True,
           tooltip="Leading coefficient of C(s) = K (s+z1)(s+z2)(s+z3)/((s+p1)(s+p2)(s+p3)), "
                   "eq. (6).",
           field="gain"),
        *(_f(f"ll-z{i + 1}", f"Zero z{i + 1}", "rad/s", 0.1, 1e4, z, log=True,
             tooltip=f"Corner frequency of zero {i + 1} (root at -z{i + 1}).",
             field=f"zeros_rad_s[{i}]")
          for i, z in enumerate(_LL.zeros_rad_s)),
        *(_f(f"ll-p{i + 1}", f"Pole p{i + 1}", "rad/s", 0.1, 1e4, p, log=True,
             tooltip=f"Corner frequency of pole {i + 1} (root at -p{i + 1}).",
             field=f"poles_rad_s[{i}]")
          for i, p in enumerate(_LL.poles_rad_s)),
    ),
    "lq": (
        *(_f(f"lq-q{i}", f"Q weight {name}", "", 1e-4, 1e4, q, log=True,
             tooltip=f"Diagonal state weight on {name} in the LQ cost, eq. (12).", field=f"q[{i}]")
          for i, (name, q) in enumerate(zip(("z", "xs'", "xus'", "xs-xus", "xus-xr"), _LQ.q,
                                            strict=True))),
        _f("lq-r", "Control weight R", "1/N^2", 1e-5, 1.0, _LQ.r, log=True,
           tooltip="Weight on the force in the LQ cost, eq. (12); smaller R = stronger control.",
           field="r"),
        _c("lq-integrator", "Integrator", ("on", "off"), "on" if _LQ.integrator else "off",
           ("with integrator (model b)", "without (model a)"),
           tooltip="Model b adds the integrator of eq. (9); model a is the plain LQ servo.",
           field="integrator", field_values=(True, False)),
        _f("lq-theta", "Theta (meas. noise)", "", 1e-8, 1e-2, _LQ.theta, log=True,
           tooltip="Measurement-noise intensity of xs' in the Kalman filter, eq. (17).",
           field="theta"),
        _f("lq-xi", "Xi (process noise)", "", 1e-5, 10.0, _LQ.xi, log=True,
           tooltip="Process-noise intensity through L = [0 0 0 -1]', eq. (17).", field="xi"),
        _c("lq-noise", "Kalman disturbance model", ("eq16", "plant"), _LQ.noise_input,
           ("L of eq. (16), as printed", "the plant's own road input (cw path kept)"),
           tooltip="Eq. (16)'s L ignores the road's path through the tire damper, which makes "
                   "the tire-deflection estimate swing several times the truth under the cam; "
                   "'plant' uses the road column of eq. (3) instead (docs/REPRODUCTION.md).",
           field="noise_input"),
    ),
    "fuzzy": (
        _f("fz-in-domain", "Error domain", "m/s", 0.1, 3.0, _FZ["in_domain_m_s"], 0.01,
           tooltip="Half-width of the input (error e = -xs') universe.", field="in_domain_m_s"),
        _f("fz-out-domain", "Force domain", "N", 5.0, 100.0, _FZ["out_domain_n"], 0.5,
           tooltip="Half-width of the output (force) universe.", field="out_domain_n"),
        _f("fz-in-width", "Input set width", "x", 0.7, 2.0, 1.0, 0.05,
           tooltip="Scales every input set's half-width (1 = the thesis's sets; below 2/3 the "
                   "sets leave gaps where no rule fires)."),
        _f("fz-out-width", "Output set width", "of domain", 0.02, 0.3, _FZ["out_half_widths"][3],
           0.01,
           tooltip="Half-width of the five interior output sets, fraction of the force domain."),
        _f("fz-psf-widening", "PSF widening", "of domain", 0.0, 0.6, _FZ["psf_widening"], 0.01,
           tooltip="Extra right half-width of PSF (the thesis's asymmetry, Fig. 16); "
                   "0 = symmetric."),
        _f("fz-error", "Error shown", "m/s", -1.0, 1.0, 0.1, 0.01,
           tooltip="The error at which the rule firing (Figs. 18-19) is drawn; display only."),
        ParamSpec("fz-sets", "Edited sets and rules", "", 0, 0, "", kind="text",
                  check=fuzzytext.check,
                  tooltip="The fuzzy designer's sets (fractions of the domains) and rules as "
                          "one text; empty = the knobs' sets. Moving a width or the PSF "
                          "widening replaces it with the knobs' sets; the domains scale it."),
    ),
    "smc": (
        _f("smc-w1", "w1", "1/s", 1.0, 1e4, _SM.w1, log=True,
           tooltip="Position weight of the switching function s = w1 xs + w2 xs'.", field="w1"),
        _f("smc-w2", "w2", "", 1e-3, 10.0, _SM.w2, log=True,
           tooltip="Velocity weight of s; the sliding line has slope -w1/w2.", field="w2"),
        _f("smc-alpha", "alpha", "m/s^2", 1e-5, 1.0, _SM.alpha, log=True,
           tooltip="Switching gain of eq. (29).", field="alpha"),
        _f("smc-epsilon", "eps (guard)", "", 0.0, 0.02, _SM.eps, 0.0005,
           tooltip="Chattering guard width on s (Figs. 20-22 sweep 0.002 to 0.009).", field="eps"),
        _c("smc-guard", "Guard", ("deadband", "boundary", "sign"), _SM.guard,
           ("thesis dead band", "boundary layer", "pure sign"),
           tooltip="Dead band: no control while |s| <= eps (thesis); boundary: sat(s/eps).",
           field="guard"),
    ),
}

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
#: (:func:`clean_params`; the browser's copy of the rule: :func:`qcar_web.ui.state.client_spec`).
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


#: Each controller with the thesis's defaults: the base every design starts from.
_BASE = {"leadlag": _LL, "lq": _LQ, "fuzzy": Fuzzy(), "smc": _SM}
_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


def _fuzzy_knobs(p: dict) -> dict:
    """The fuzzy knobs that have no single field: the two widths that scale several sets at
    once and the PSF widening (arguments of :meth:`Fuzzy.from_knobs`)."""
    ow = p["fz-out-width"]
    return {"in_half_widths": tuple(w * p["fz-in-width"] for w in _FZ["in_half_widths"]),
            "out_half_widths": (_FZ["out_half_widths"][0], ow, ow, ow, ow, ow,
                                _FZ["out_half_widths"][-1]),
            "psf_widening": p["fz-psf-widening"]}


def controller_kwargs(key: str, p: dict) -> dict:
    """The controller's keyword arguments from a *cleaned* flat dict, by each spec's ``field``."""
    base, kwargs = _BASE[key], {}
    for spec in CONTROLLER_PARAMS[key]:
        if spec.field is None:
            continue
        value = spec.field_value(p[spec.id])
        m = _INDEXED.match(spec.field)
        if m:
            name, idx = m.group(1), int(m.group(2))
            items = kwargs.setdefault(name, list(getattr(base, name)))
            items[idx] = value
        else:
            kwargs[spec.field] = value
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in kwargs.items()}
    if key == "fuzzy":
        kwargs.update(_fuzzy_knobs(p))
    return kwargs


def controller_from_params(key: str, flat: dict):
    """Build the controller ``key`` from a flat dict (cleaned here first).

    Raises ``ValueError`` (with the backend's message) when the values are in range one by
    one but do not make a valid design together (e.g. fuzzy sets that overlap).
    """
    check_choice("controller", key, CONTROLLER_KEYS)
    p, _ = clean_params(flat)
    return build_controller(key, controller_kwargs(key, p), p["fz-sets"])


def build_controller(key: str, kwargs: dict, fuzzy_sets: str = ""):
    """Controller ``key`` from :func:`controller_kwargs` (for the fuzzy controller these are
    the knobs of :meth:`Fuzzy.from_knobs`, or, when ``fuzzy_sets`` is a design text, only the
    domains that text's fractions are of)."""
    if key == "fuzzy":
        if fuzzy_sets:
            return fuzzytext.decode(fuzzy_sets, kwargs["in_domain_m_s"], kwargs["out_domain_n"])
        return Fuzzy.from_knobs(**kwargs)
    return CONTROLLERS[key](**kwargs)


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
