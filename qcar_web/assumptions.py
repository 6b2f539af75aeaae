"""The readings of the thesis's decisive assumptions: two independent choices, and their names.

The thesis contradicts itself where it matters most: eq. (1) with its measured inverse force
constant gives 21.7 N at 6 A while Section II says "up to 29.6 N with a +-6-A phase current",
and "the current limit of around +-4 A" reads as a thermal design guideline as easily as a hard
clamp.  The model therefore offers two choices, each option with the thesis's sentences for
*and* against it (:class:`Option`):

- the force constant C of eq. (1) (:data:`FORCE_CONSTANTS`): ``measured`` (0.1383 A/N, as
  printed), ``rated-best`` (the 29.6 N rating at eq. (1)'s best commutation angle, 0.1170 A/N)
  or ``rated-worst`` (the rating at its worst angle, 0.10135 A/N);
- the 4 A (:data:`LIMIT_ROLES`): ``clamp`` (every phase is held at it) or ``guideline`` (a
  thermal guideline flagged when exceeded; the clamp is then the amplifiers').

:func:`reading` combines them into an :class:`AssumptionSet`, which maps onto the library's
existing knobs (:class:`~qcar_web.actuator.Actuator` fields), so :func:`qcar_web.simulate`
needs no new concept::

    act = assumptions.reading("rated-best", "guideline").actuator(limit_a=4.0)
    res = simulate(LeadLag(), actuator=act)

Two combinations have names (the URL's ``assumptions=NAME``, :data:`SETS`): ``printed``
(measured C, 4 A clamp: the text read literally, and :data:`DEFAULT` everywhere, in
``qw.Actuator()``, ``python -m qcar_web report`` and the dashboard) and ``as-run`` (the
rating at the worst angle, the 4 A flagged).  The default was chosen by the text, not by how
close its results come to the thesis's measurements (that comparison would be circular).

The Kalman filter's disturbance model stays the LQ servo's own ``noise_input`` (the
``lq-noise`` control): every reading takes eq. (16) as printed.  Eq. (30), the sliding mode's
control input the thesis tracks to choose alpha, is not printed; no reading invents it.
No Dash in here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .actuator import Actuator
from .validation import check_choice, check_range

#: Section II, the motor's rating: the force "up to 29.6 N with a +-6-A phase current".
RATED_FORCE_N = 29.6
#: The phase current of that rating and the amplifiers' output limit, A.
RATED_CURRENT_A = 6.0
#: Eq. (1)'s measured inverse force constant, A/N.
C_INV_PRINTED_A_PER_N = 0.1383
#: The inverse force constant that makes 29.6 N the force eq. (1) guarantees at every
#: commutation angle with 6 A: the largest phase current for force f is 2 C |f| (phase A at
#: cos = 1), so f = I / (2 C) and C = 6 / (2 x 29.6) = 0.10135 A/N.
C_INV_AS_RUN_A_PER_N = RATED_CURRENT_A / (2.0 * RATED_FORCE_N)
C_INV_RATED_WORST_A_PER_N = C_INV_AS_RUN_A_PER_N
#: The inverse force constant that makes 29.6 N the force eq. (1) reaches at its best
#: commutation angle with 6 A: there the largest phase current is sqrt(3) C |f|, so
#: C = 6 / (sqrt(3) x 29.6) = 0.1170 A/N.
C_INV_RATED_BEST_A_PER_N = RATED_CURRENT_A / (math.sqrt(3.0) * RATED_FORCE_N)

# The thesis's sentences, verbatim (docs: /work/shared/seed, Sections II and III).
_Q_RATED = ("The LBPMM was designed to be able to generate the force up to 29.6 N with a "
            "±6-A phase current [12].")
_Q_C_INV = "The inverse force constant C was determined as 0.1383 A/N by experiments [12]."
_Q_THERMAL = ("Since NdFeB magnet would lose magnetization around 150°C, control performance "
              "is compromised with the maximum current swing that yields temperature rise. As a "
              "result, controllers are designed to have the current limit of around ±4 A.")
_Q_LEADLAG = ("Therefore, the gain was limited by examining the simulation result of the maximum "
              "current flow (±4 A) in the LBPMM.")
_Q_LQ = ("The maximum current flow is constrained at ± 4 A the same as the case of the modified "
         "lead-lag controller.")
_Q_AMPS = "Three amplifiers are capable of providing the current output ± 6 A."
_Q_DAC = ("This gain is determined by incrementing the input voltage by 1 V, from 10 V to –10 V "
          "and recording the current output.")
_Q_KALMAN = ("As expressed in (4), the output disturbance affects the last state of the "
             "quarter-car model. Therefore, the matrix L is defined as follows.")
_Q_EQ30 = ("The α is determined by keep tracking of the control input, u from equation (30), and "
           "tested from the experiment.")


@dataclass(frozen=True)
class Choice:
    """One assumption of a set: what it decides, the value taken, the thesis's words, why."""

    topic: str
    value: str
    thesis: str
    reading: str


@dataclass(frozen=True)
class Option:
    """One option of one of the two choices: its id, label, value and the thesis's sentences
    for it and against it (each a tuple of ``(sentence, why)``, the sentence verbatim)."""

    key: str
    label: str
    value: object
    short: str
    for_: tuple
    against: tuple


#: The force constant C of eq. (1), A/N: the three readings of Section II's two sentences.
FORCE_CONSTANTS: dict[str, Option] = {o.key: o for o in (
    Option("measured", "measured: C = 0.1383 A/N (eq. 1 as printed)", C_INV_PRINTED_A_PER_N,
           "the measured C = 0.1383 A/N",
           ((_Q_C_INV, "The value is a measurement, printed with eq. (1) and in Table 2."),),
           ((_Q_RATED, "With 0.1383 A/N eq. (1) gives only 21.7 N at 6 A (at the worst angle; "
                       "25.0 N at the best), not 29.6 N."),)),
    Option("rated-best", f"rating, best angle: C = {C_INV_RATED_BEST_A_PER_N:.4f} A/N "
                         f"(29.6 N at 6 A, best angle)", C_INV_RATED_BEST_A_PER_N,
           f"C = {C_INV_RATED_BEST_A_PER_N:.4f} A/N from the 29.6 N rating at the best angle",
           ((_Q_RATED, "'Up to' 29.6 N reads as the most the motor gives, i.e. at eq. (1)'s "
                       "best commutation angle: f = I / (sqrt 3 C)."),),
           ((_Q_C_INV, "The measured C is printed and used in eq. (1); the rating may be the "
                       "manufacturer's, not this motor's."),)),
    Option("rated-worst", f"rating, worst angle: C = {C_INV_RATED_WORST_A_PER_N:.5f} A/N "
                          f"(29.6 N at 6 A, every angle)", C_INV_RATED_WORST_A_PER_N,
           f"C = {C_INV_RATED_WORST_A_PER_N:.5f} A/N from the 29.6 N rating at the worst angle",
           ((_Q_RATED, "Read as the force guaranteed at every angle: f = I / (2 C)."),),
           ((_Q_C_INV, "The measured C is printed and used in eq. (1)."),
            (_Q_RATED, "'Up to' names the largest force, not the one guaranteed at every angle: "
                       "this is the larger of the two changes to C."))),
)}
#: What the per-phase current limit (the ``current-limit`` control, thesis 4 A) is.
LIMIT_ROLES: dict[str, Option] = {o.key: o for o in (
    Option("clamp", "a clamp: every phase held at the current limit", True,
           "the current limit a clamp",
           ((_Q_LQ, "'Constrained at ± 4 A', in the LQ section, for both controllers."),
            (_Q_THERMAL, "The controllers are 'designed to have the current limit'.")),
           ((_Q_LEADLAG, "The lead-lag's gain was limited by examining simulation, which "
                         "suggests a design target rather than a clamp in the loop."),)),
    Option("guideline", "a guideline: flagged when exceeded, the amplifiers clamp", False,
           "the current limit a flagged guideline",
           ((_Q_LEADLAG, "A design target checked in simulation."),
            (_Q_THERMAL, "'Around ±4 A' against a slow thermal effect (magnets near 150 °C).")),
           ((_Q_LQ, "'Constrained at ± 4 A' reads as a hard limit."),)),
)}
FORCE_CONSTANT_KEYS = tuple(FORCE_CONSTANTS)
LIMIT_ROLE_KEYS = tuple(LIMIT_ROLES)


@dataclass(frozen=True)
class AssumptionSet:
    """One reading of the thesis (a force constant and a role of the 4 A), mapped onto
    :class:`~qcar_web.actuator.Actuator`.

    Parameters
    ----------
    name, label : str
        Id (the URL's ``assumptions=NAME`` for a named combination, else
        ``"<force constant>+<limit role>"``) and a short human label.
    c_inv_a_per_n : float
        Inverse force constant C of eq. (1), A/N.
    limit_is_clamp : bool
        True: the per-phase current limit (the ``current-limit`` control, thesis 4 A) is the
        controller's hard design clamp.  False: it is a thermal guideline, flagged when a phase
        exceeds it, and the clamp is the amplifiers' ``amp_limit_a``.
    amp_limit_a : float
        PWM amplifier output limit, A.
    dac_limit_v : float
        D/A swing into the amplifiers, V (Table 2's gains then cap phases A, B, C at 5.12,
        5.23 and 4.57 A).
    choices : tuple of Choice
        Every choice with the thesis sentence behind it.
    force_constant, limit_role : str
        The options of :data:`FORCE_CONSTANTS` and :data:`LIMIT_ROLES` this set takes.
    """

    name: str
    label: str
    c_inv_a_per_n: float
    limit_is_clamp: bool
    amp_limit_a: float = RATED_CURRENT_A
    dac_limit_v: float = 10.0
    choices: tuple = ()
    force_constant: str = "measured"
    limit_role: str = "clamp"

    def actuator(self, limit_a: float = 4.0, **overrides) -> Actuator:
        """The :class:`Actuator` of this reading with the per-phase current limit ``limit_a``, A.

        Under a clamp the design limit is ``limit_a``; under a flagged guideline it is the
        amplifier limit (``limit_a`` is then only :meth:`guideline_a`).  ``overrides`` set any
        other Actuator field.
        """
        limit_a = check_range("limit_a (A)", limit_a, 0.0, 100.0, low_open=True)
        design = limit_a if self.limit_is_clamp else self.amp_limit_a
        kw = dict(c_inv_a_per_n=self.c_inv_a_per_n, design_limit_a=design,
                  amp_limit_a=self.amp_limit_a, dac_limit_v=self.dac_limit_v)
        return Actuator(**{**kw, **overrides})

    def guideline_a(self, limit_a: float = 4.0) -> float | None:
        """The flagged (not clamped) current guideline, A; None when the limit is a clamp."""
        return None if self.limit_is_clamp else float(limit_a)

    def force_at_n(self, current_a: float) -> float:
        """Force eq. (1) guarantees at every commutation angle with per-phase ``current_a``, N:
        ``I / (2 C)``."""
        return current_a / (2.0 * self.c_inv_a_per_n)

    @property
    def reading_label(self) -> str:
        """What the readout names: "as printed", "as run", or the two options in words."""
        if self.name in READING_WORDS:
            return READING_WORDS[self.name]
        return (f"{FORCE_CONSTANTS[self.force_constant].short}, "
                f"{LIMIT_ROLES[self.limit_role].short}")


def exceedance_fraction(phase_currents_a, mask, guideline_a: float) -> float:
    """Fraction of the samples selected by ``mask`` where any phase's ``|i|`` exceeds
    ``guideline_a`` (A); 0 when ``mask`` selects nothing."""
    i = np.asarray(phase_currents_a, dtype=float)
    m = np.asarray(mask, dtype=bool)
    if i.ndim != 2 or i.shape[0] != m.size:
        raise ValueError(f"phase_currents_a {i.shape} does not match mask ({m.size},)")
    n = int(np.count_nonzero(m))
    if n == 0:
        return 0.0
    # "the largest |i| of a sample exceeds the guideline" as "some phase's |i| does", one
    # column at a time (a row reduction over the (n, 3) array costs several times more)
    over = np.zeros(m.size, dtype=bool)
    for k in range(i.shape[1]):
        over |= np.abs(i[:, k]) > guideline_a
    return int(np.count_nonzero(over & m)) / n


_DAC = Choice("D/A", "+-10 V into Table 2's gains (phases capped at 5.12, 5.23, 4.57 A)", _Q_DAC,
              "The amplifier gains were measured over +-10 V, the DS1104's D/A swing.")
_KALMAN = Choice("Kalman disturbance model", "eq. (16) as printed; the lq-noise control decides",
                 _Q_KALMAN, "L = [0 0 0 -1]' is printed; the alternative stays a controller "
                 "option, not part of a set.")
_EQ30 = Choice("sliding-mode limiter (eq. 30)", "none (eq. 30 is not printed)", _Q_EQ30,
               "The text only says u of eq. (30) was tracked while tuning alpha; the model "
               "applies eq. (29) through the actuator's limits.")

_C_CHOICES = {
    "measured": Choice("force constant", "C = 0.1383 A/N (21.7 N at 6 A, 14.5 N at 4 A by eq. 1)",
                       _Q_C_INV, "Eq. (1) with the measured C, taken literally; the 29.6 N "
                       "rating is set aside."),
    "rated-best": Choice("force constant",
                         f"C = 6 / (sqrt 3 x 29.6) = {C_INV_RATED_BEST_A_PER_N:.4f} A/N (29.6 N "
                         f"at 6 A at the best angle)", _Q_RATED,
                         "The rating read as the most eq. (1) gives ('up to'), at its best "
                         "commutation angle, f = I / (sqrt 3 C)."),
    "rated-worst": Choice("force constant",
                          f"C = 6 / (2 x 29.6) = {C_INV_RATED_WORST_A_PER_N:.5f} A/N (29.6 N at "
                          f"6 A at every angle)", _Q_RATED,
                          "The rating read through eq. (1)'s worst angle, f = I / (2 C); the "
                          "best angle (I / (sqrt 3 C)) gives C = 0.1170 A/N, a smaller change."),
}
_L_CHOICES = {
    "clamp": Choice("current limit", "the current-limit control (4 A) clamps every phase",
                    _Q_THERMAL + " " + _Q_LQ,
                    "'Designed to have the current limit' and 'constrained at ± 4 A' read as a "
                    "hard limit in the loop."),
    "guideline": Choice("current limit", "the current-limit control (4 A) is a thermal "
                        "guideline, flagged when exceeded, not clamped", _Q_THERMAL + " "
                        + _Q_LEADLAG,
                        "The limit was a design target checked in simulation ('examining the "
                        "simulation result'), against a slow thermal effect."),
}
_AMP_CHOICES = {
    "clamp": Choice("amplifiers", "+-6 A per phase", _Q_AMPS,
                    "Never reached under a clamp at or below the D/A's caps."),
    "guideline": Choice("amplifiers", "+-6 A per phase, the hard limit", _Q_AMPS,
                        "The only current limit in the hardware; the D/A swing binds first."),
}

#: The named combinations: (force constant, limit role) by name, in the order listed.
NAMED: dict[str, tuple[str, str]] = {"printed": ("measured", "clamp"),
                                     "as-run": ("rated-worst", "guideline")}
#: What the readout calls a named reading ("reading: as printed").
READING_WORDS = {"printed": "as printed", "as-run": "as run"}
_LABELS = {"printed": "as printed: eq. (1), hard 4 A clamp",
           "as-run": "as run: 29.6 N at 6 A (worst angle), 4 A flagged, 6 A amplifiers"}


def name_of(force_constant: str, limit_role: str) -> str:
    """The name of a combination: a :data:`NAMED` one's, else ``"<force constant>+<role>"``."""
    for name, pair in NAMED.items():
        if pair == (force_constant, limit_role):
            return name
    return f"{force_constant}+{limit_role}"


def reading(force_constant: str = "measured", limit_role: str = "clamp") -> AssumptionSet:
    """The :class:`AssumptionSet` of a force constant (:data:`FORCE_CONSTANTS`) and a role of
    the current limit (:data:`LIMIT_ROLES`); ``ValueError`` for an unknown option."""
    check_choice("force_constant", force_constant, FORCE_CONSTANT_KEYS)
    check_choice("limit_role", limit_role, LIMIT_ROLE_KEYS)
    name = name_of(force_constant, limit_role)
    label = _LABELS.get(name) or (f"{FORCE_CONSTANTS[force_constant].label}; the limit "
                                  f"{LIMIT_ROLES[limit_role].label}")
    return AssumptionSet(
        name=name, label=label, c_inv_a_per_n=FORCE_CONSTANTS[force_constant].value,
        limit_is_clamp=LIMIT_ROLES[limit_role].value,
        choices=(_C_CHOICES[force_constant], _L_CHOICES[limit_role], _AMP_CHOICES[limit_role],
                 _DAC, _KALMAN, _EQ30),
        force_constant=force_constant, limit_role=limit_role)


#: Every combination, named ones first, by name.
ALL_READINGS: dict[str, AssumptionSet] = {
    s.name: s for s in sorted((reading(c, r) for c in FORCE_CONSTANT_KEYS
                               for r in LIMIT_ROLE_KEYS),
                              key=lambda s: (s.name not in NAMED, 0))}
PRINTED = ALL_READINGS["printed"]
AS_RUN = ALL_READINGS["as-run"]
#: The named sets by name (the URL's ``assumptions=NAME``), in the order listed.
SETS: dict[str, AssumptionSet] = {n: ALL_READINGS[n] for n in NAMED}
NAMES = tuple(SETS)
#: The reading the library (``Actuator()``), the report and the dashboard start from: the text
#: taken literally (eq. (1) with the measured C; "constrained at ± 4 A").  Chosen by the text,
#: not by the fit of its results to the thesis's measurements.
DEFAULT = "printed"


def get(name: str) -> AssumptionSet:
    """The reading called ``name``: a named set (:data:`NAMES`) or ``"<force constant>+<limit
    role>"`` (``ValueError`` for an unknown name)."""
    if isinstance(name, str) and name in ALL_READINGS:
        return ALL_READINGS[name]
    check_choice("assumptions", name, NAMES)
    return SETS[name]
