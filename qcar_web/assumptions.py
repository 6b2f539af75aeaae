"""Named sets of the thesis's decisive assumptions (issue 11, section 2).

The thesis contradicts itself where it matters most: eq. (1) with its measured inverse force
constant gives 21.7 N at 6 A while Section II says 29.6 N at +-6 A, and "the current limit of
around +-4 A" reads as a thermal design guideline as easily as a hard clamp.  Each
:class:`AssumptionSet` makes one reading explicit, every choice with the thesis sentence behind
it (:class:`Choice`), and maps it onto the library's existing knobs
(:class:`~qcar_web.actuator.Actuator` fields), so :func:`qcar_web.simulate` needs no new
concept::

    act = assumptions.get("as-run").actuator(limit_a=4.0)
    res = simulate(LeadLag(), actuator=act)

The Kalman filter's disturbance model stays the LQ servo's own ``noise_input`` (the
``lq-noise`` control): both sets read eq. (16) as printed.  Eq. (30), the sliding mode's control
input the thesis tracks to choose alpha, is not printed; no set invents it.
No Dash in here.
"""
from __future__ import annotations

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
class AssumptionSet:
    """A named reading of the thesis, mapped onto :class:`~qcar_web.actuator.Actuator`.

    Parameters
    ----------
    name, label : str
        Id (the URL's ``assumptions=NAME``) and a short human label.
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
    """

    name: str
    label: str
    c_inv_a_per_n: float
    limit_is_clamp: bool
    amp_limit_a: float = RATED_CURRENT_A
    dac_limit_v: float = 10.0
    choices: tuple = ()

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

PRINTED = AssumptionSet(
    name="printed", label="as printed: eq. (1), hard 4 A clamp",
    c_inv_a_per_n=C_INV_PRINTED_A_PER_N, limit_is_clamp=True,
    choices=(
        Choice("force constant", "C = 0.1383 A/N (21.7 N at 6 A, 14.5 N at 4 A by eq. 1)",
               _Q_C_INV, "Eq. (1) with the measured C, taken literally; the 29.6 N rating is "
               "set aside."),
        Choice("current limit", "the current-limit control (4 A) clamps every phase", _Q_THERMAL,
               "'Designed to have the current limit' read as a hard limit in the loop; the "
               "lead-lag and LQ sections repeat it."),
        Choice("amplifiers", "+-6 A per phase", _Q_AMPS, "Never reached under the 4 A clamp."),
        _DAC, _KALMAN, _EQ30))

AS_RUN = AssumptionSet(
    name="as-run", label="as run: 29.6 N at 6 A, 4 A flagged, 6 A amplifiers",
    c_inv_a_per_n=C_INV_AS_RUN_A_PER_N, limit_is_clamp=False,
    choices=(
        Choice("force constant",
               f"C = 6 / (2 x 29.6) = {C_INV_AS_RUN_A_PER_N:.5f} A/N (29.6 N at 6 A at every "
               f"angle)", _Q_RATED,
               "The rating read through eq. (1)'s worst angle, f = I / (2 C); the best angle "
               "(I / (sqrt 3 C)) would give C = 0.1170 A/N, a smaller change."),
        Choice("current limit", "the current-limit control (4 A) is a thermal guideline, "
               "flagged when exceeded, not clamped", _Q_THERMAL + " " + _Q_LEADLAG,
               "The limit was a design target checked in simulation ('examining the simulation "
               "result'), against a slow thermal effect; nothing says the bed clamped it."),
        Choice("amplifiers", "+-6 A per phase, the hard limit", _Q_AMPS,
               "The only current limit in the hardware; the D/A swing binds first."),
        _DAC, _KALMAN, _EQ30))

#: Every set by name, in the order the control lists them.
SETS: dict[str, AssumptionSet] = {s.name: s for s in (PRINTED, AS_RUN)}
NAMES = tuple(SETS)
#: The set the dashboard and the report start from (docs/REPRODUCTION.md §8: the evidence).
DEFAULT = "as-run"


def get(name: str) -> AssumptionSet:
    """The set called ``name`` (``ValueError`` for an unknown name)."""
    check_choice("assumptions", name, NAMES)
    return SETS[name]
