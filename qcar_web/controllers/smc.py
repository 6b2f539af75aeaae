"""Sliding-mode control of the sprung position (thesis Section III.D, eq. 29).

With ``s = w1 y + w2 y'`` on ``y = xs``, ``CB = 1/Ms`` and ``CF = -(k/Ms)(xs - xus)``, eq. (29)
``u = (w2 CB)^-1 (-w2 CF - w1 y' - alpha sgn(s))`` expands to

    u = k (xs - xus) - (Ms w1 / w2) xs' - (Ms alpha / w2) sgn(s).

The thesis's chattering guard makes ``sgn`` +1 above ``eps`` and -1 below ``-eps`` and applies
*no control at all* inside the band.  With the default gains the equivalent-control term
``Ms w1/w2 = 6897 N s/m`` is far beyond the actuator, so the loop lives at the current limit.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..loopform import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    GUARD_SIGN,
    MEAS_DEFLECTION,
    MEAS_SPRUNG_POS,
    MEAS_SPRUNG_VEL,
    N_MEAS,
    N_OUT,
    STAGE_SWITCH,
    LoopForm,
)
from ..plant import QuarterCar
from ..validation import check_choice, check_range

GUARDS = {"deadband": GUARD_DEADBAND, "boundary": GUARD_BOUNDARY, "sign": GUARD_SIGN}


@dataclass(frozen=True)
class SlidingMode:
    """Sliding-mode controller parameters (thesis defaults).

    Parameters
    ----------
    w1 : float
        Position weight of the switching function, 1/s (300).
    w2 : float
        Velocity weight, dimensionless (0.1).  The sliding line has slope ``-w1/w2``.
    alpha : float
        Switching gain of eq. (29), m/s^2 (0.001).
    eps : float
        Chattering guard width on ``s`` (0.004).
    guard : {"deadband", "boundary", "sign"}
        ``deadband``: the thesis's guard, no control while ``|s| <= eps``; ``boundary``: the
        standard boundary layer ``sat(s/eps)``; ``sign``: the pure sign (chatters).
    """

    key: ClassVar[str] = "smc"
    label: ClassVar[str] = "Sliding mode"

    w1: float = 300.0
    w2: float = 0.1
    alpha: float = 0.001
    eps: float = 0.004
    guard: str = "deadband"

    def __post_init__(self):
        check_range("w1 (1/s)", self.w1, 0.0, 1e6, low_open=True)
        check_range("w2", self.w2, 0.0, 1e3, low_open=True)
        check_range("alpha", self.alpha, 0.0, 1e6)
        check_range("eps", self.eps, 0.0, 10.0)
        check_choice("guard", self.guard, tuple(GUARDS))

    @property
    def slope(self) -> float:
        """Slope of the sliding line ``s = 0`` in the (xs, xs') plane, 1/s: ``-w1/w2``."""
        return -self.w1 / self.w2

    def switching_gain_n(self, plant: QuarterCar | None = None) -> float:
        """Force amplitude of the switching term, ``Ms alpha / w2``, N."""
        return (plant or QuarterCar()).ms * self.alpha / self.w2

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """Static switching law: ``v0`` the equivalent control, ``v1 = s``."""
        dt_s = check_range("dt_s (s)", dt_s, 0.0, 1.0, low_open=True)
        plant = plant or QuarterCar()
        dc = np.zeros((N_OUT, N_MEAS))
        dc[0, MEAS_DEFLECTION] = plant.k
        dc[0, MEAS_SPRUNG_VEL] = -plant.ms * self.w1 / self.w2
        dc[1, MEAS_SPRUNG_POS] = self.w1
        dc[1, MEAS_SPRUNG_VEL] = self.w2
        return LoopForm(ac=np.zeros((0, 0)), bc=np.zeros((0, N_MEAS)), bu=np.zeros(0),
                        cc=np.zeros((N_OUT, 0)), dc=dc, dt_s=dt_s, stage=STAGE_SWITCH,
                        switch_gain_n=self.switching_gain_n(plant), eps=self.eps,
                        guard=GUARDS[self.guard])

    def switching_function(self, position_m, velocity_m_s) -> np.ndarray:
        """``s = w1 y + w2 y'`` for arrays of sprung position and velocity."""
        return self.w1 * np.asarray(position_m) + self.w2 * np.asarray(velocity_m_s)

    def phase_plane(self, position_m, velocity_m_s, n_line: int = 50):
        """Trajectory and sliding line for Fig. 23.

        Returns ``(xs, xs', line_xs, line_xs')`` with the line ``xs' = -(w1/w2) xs`` drawn over
        the trajectory's position range.
        """
        y = np.asarray(position_m, float)
        yd = np.asarray(velocity_m_s, float)
        span = max(float(np.max(np.abs(yd))) / abs(self.slope), float(np.max(np.abs(y))), 1e-6)
        line_y = np.linspace(-span, span, n_line)
        return y, yd, line_y, self.slope * line_y


def switching_rate_hz(s, eps: float, t_s) -> float:
    """How often the applied switch term changes among {-1, 0, +1} (the guard's bands), 1/s."""
    s = np.asarray(s, float)
    band = np.where(s > eps, 1, np.where(s < -eps, -1, 0))
    duration = float(t_s[-1] - t_s[0]) if len(t_s) > 1 else 0.0
    return float(np.count_nonzero(np.diff(band))) / duration if duration > 0 else 0.0


def high_frequency_fraction(force_n, dt_s: float, cutoff_hz: float = 50.0) -> float:
    """Fraction of the force's AC power above ``cutoff_hz`` (a chattering measure), 0..1."""
    f = np.asarray(force_n, float)
    f = f - f.mean()
    spec = np.abs(np.fft.rfft(f)) ** 2
    freqs = np.fft.rfftfreq(f.size, dt_s)
    total = spec.sum()
    return float(spec[freqs > cutoff_hz].sum() / total) if total > 0 else 0.0
