"""The modified lead-lag controller of thesis Section III.A (MODEL.md §4).

Eq. (6), the finalized design and the default::

    C(s) = 12 (s + 2147)(s + 51.31)(s + 5.107) / ((s + 100.54)(s + 100.02)(s + 1.005))

acts on the error ``e = -xs'`` (regulation to r = 0) and outputs the commanded force, N.
The text builds it from three printed stages, two lags and a lead, each ``(b1 s + b0)/(s + a0)``;
their product has the corners of eq. (6) to the printed digits but not its gain
(:meth:`LeadLag.from_stages` rebuilds it, ``gain_factor`` scales it).

At 1 kHz the controller runs as its Tustin (bilinear) equivalent, optionally prewarped so
that the discrete response is exact at one frequency (typically the road frequency).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np

from ..loopform import MEAS_SPRUNG_VEL, LoopForm, from_ss
from ..plant import QuarterCar
from ..validation import check_range

#: Allowed corner frequencies, rad/s.
CORNER_RANGE_RAD_S = (1e-3, 1e5)
#: Allowed gain range (leading coefficient of C(s), N s/m).
GAIN_RANGE = (0.0, 1e6)

#: The three stages printed in Section III.A, ``(b1, b0, a0)`` for ``(b1 s + b0)/(s + a0)``.
THESIS_HIGH_LAG = (0.04681, 100.5, 100.54)
THESIS_LEAD = (1.949, 100.0, 100.02)
THESIS_LOW_LAG = (0.2252, 1.15, 1.005)


def _corners(name: str, values) -> tuple:
    """Validate three positive finite corner frequencies (rad/s) and return them as floats."""
    try:
        vals = tuple(values)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of 3 corner frequencies, "
                         f"got {values!r}") from None
    if len(vals) != 3:
        raise ValueError(f"{name} must hold exactly 3 corner frequencies, got {len(vals)}")
    lo, hi = CORNER_RANGE_RAD_S
    return tuple(check_range(f"{name}[{i}] (rad/s)", v, lo, hi) for i, v in enumerate(vals))


@dataclass(frozen=True)
class LeadLag:
    """Modified lead-lag controller ``C(s) = gain * prod(s + z_i) / prod(s + p_i)``.

    Parameters
    ----------
    gain : float
        Leading coefficient of C(s) (its high-frequency gain), N s/m; > 0.
    zeros_rad_s, poles_rad_s : tuple of 3 float
        Corner frequencies of the zeros and poles, rad/s (the roots are at ``-z_i``, ``-p_i``).
    prewarp_hz : float or None
        None for plain Tustin; otherwise the frequency, Hz, at which the Tustin equivalent
        is made exact (must lie below the Nyquist frequency of the sample rate used).
    """

    key: ClassVar[str] = "leadlag"
    label: ClassVar[str] = "Modified lead-lag"

    gain: float = 12.0
    zeros_rad_s: tuple = (2147.0, 51.31, 5.107)
    poles_rad_s: tuple = (100.54, 100.02, 1.005)
    prewarp_hz: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "gain", check_range("gain (N s/m)", self.gain, *GAIN_RANGE,
                                                     low_open=True))
        object.__setattr__(self, "zeros_rad_s", _corners("zeros_rad_s", self.zeros_rad_s))
        object.__setattr__(self, "poles_rad_s", _corners("poles_rad_s", self.poles_rad_s))
        if self.prewarp_hz is not None:
            object.__setattr__(self, "prewarp_hz",
                               check_range("prewarp_hz (Hz)", self.prewarp_hz, 0.0, 1e5,
                                           low_open=True))

    @classmethod
    def from_stages(cls, high_lag=THESIS_HIGH_LAG, lead=THESIS_LEAD, low_lag=THESIS_LOW_LAG,
                    gain_factor: float = 1.0, prewarp_hz: float | None = None) -> "LeadLag":
        """Build the controller as the product of three stages ``(b1 s + b0)/(s + a0)``.

        Defaults are the stages printed in Section III.A (high-frequency lag, lead,
        low-frequency lag).  Their product is *not* eq. (6): the corners match, the gain
        ``b1 b1' b1''`` is far lower; ``gain_factor`` multiplies it (1 = the plain product).
        """
        stages = {"high_lag": high_lag, "lead": lead, "low_lag": low_lag}
        gain = check_range("gain_factor", gain_factor, 0.0, 1e9, low_open=True)
        zeros, poles = [], []
        for name, stage in stages.items():
            try:
                b1, b0, a0 = stage
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be (b1, b0, a0), got {stage!r}") from None
            b1 = check_range(f"{name} b1", b1, 0.0, math.inf, low_open=True)
            b0 = check_range(f"{name} b0", b0, 0.0, math.inf, low_open=True)
            a0 = check_range(f"{name} a0", a0, 0.0, math.inf, low_open=True)
            gain *= b1
            zeros.append(b0 / b1)
            poles.append(a0)
        return cls(gain=gain, zeros_rad_s=tuple(zeros), poles_rad_s=tuple(poles),
                   prewarp_hz=prewarp_hz)

    # --- continuous and discrete forms ---------------------------------------------------
    def tf(self) -> control.TransferFunction:
        """Continuous C(s), force (N) per velocity error (m/s)."""
        return control.zpk([-z for z in self.zeros_rad_s], [-p for p in self.poles_rad_s],
                           self.gain)

    def _tustin_zpk(self, dt_s: float):
        """Discrete zeros, poles and gain of the (prewarped) Tustin map, root by root."""
        dt_s = check_range("dt_s (s)", dt_s, 1e-6, 1.0)
        t_eff = dt_s
        if self.prewarp_hz is not None:
            check_range("prewarp_hz (Hz)", self.prewarp_hz, 0.0, 0.5 / dt_s,
                        low_open=True, high_open=True)
            w0 = 2.0 * math.pi * self.prewarp_hz
            t_eff = 2.0 * math.tan(w0 * dt_s / 2.0) / w0  # s = (2/t_eff)(z-1)/(z+1)
        c = 2.0 / t_eff
        zd = np.array([(c - z) / (c + z) for z in self.zeros_rad_s])
        pd = np.array([(c - p) / (c + p) for p in self.poles_rad_s])
        kd = self.gain * np.prod([c + z for z in self.zeros_rad_s]) / np.prod(
            [c + p for p in self.poles_rad_s])
        return zd, pd, float(kd), dt_s

    def discrete(self, dt_s: float = 1e-3) -> control.TransferFunction:
        """Tustin equivalent C(z) at sample period ``dt_s`` (prewarped if ``prewarp_hz``)."""
        zd, pd, kd, dt_s = self._tustin_zpk(dt_s)
        return control.zpk(zd, pd, kd, dt=dt_s)

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """The 1 kHz kernel form: C(z) on ``e = -xs'``, output the commanded force.

        The design does not depend on the plant (``plant`` is accepted for the protocol).
        The state space is a cascade of the three first-order Tustin sections, which is
        better conditioned than a companion form of the cubic.
        """
        zd, pd, kd, dt_s = self._tustin_zpk(dt_s)
        r = pd - zd                       # section i: (z - zd_i)/(z - pd_i) = 1 + r_i/(z - pd_i)
        n = len(pd)
        a = np.diag(pd)
        for j in range(n):
            a[j, :j] = r[:j]              # section j is driven by the output of section j-1
        b = np.full((n, 1), kd)
        c = r.reshape(1, n)
        d = np.array([[kd]])
        return from_ss(a, b, c, d, inputs=[MEAS_SPRUNG_VEL], dt_s=dt_s, input_gains=[-1.0],
                       state_names=tuple(f"lead-lag section {i + 1}" for i in range(n)))
