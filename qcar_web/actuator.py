"""The LBPMM tubular linear motor, its PWM amplifiers and the D/A (eq. 1, Table 2).

The inverse Blondel-Park transform (balanced form, MODEL.md §2) maps a desired force to
three phase currents; the forward transform gives the force the currents that really flow
produce.  Three limits act in the order a real loop meets them: the controller's design
limit (about 4 A per phase, applied by scaling the force), the +-10 V D/A into each PWM
amplifier (gains of Table 2, so phase C saturates at 4.57 A), and the amplifiers' +-6 A.
The last two clip each phase on its own.

The scalar functions here are plain numpy and are what the compiled kernel re-implements;
tests check the kernel against them.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .validation import check_range

# Layout of the parameter vector the kernel reads (:meth:`Actuator.kernel_params`): inverse
# force constant, electrical wavenumber, mounting offset, design current limit, the three
# amplifier gains (phases A, B, C from ``AP_AMP_GAIN_A_PER_V``), D/A swing and step, amplifier
# current limit.
(AP_C_INV_A_PER_N, AP_GAMMA_RAD_PER_M, AP_OFFSET_M, AP_DESIGN_LIMIT_A, AP_AMP_GAIN_A_PER_V,
 _AP_AMP_GAIN_B, _AP_AMP_GAIN_C, AP_DAC_LIMIT_V, AP_DAC_LSB_V, AP_AMP_LIMIT_A) = range(10)
N_ACTUATOR_PARAMS = 10

#: Phase-mixing matrix of the balanced eq. (1): columns multiply cos(g z0), sin(g z0).
MIX = np.array([[2.0, 0.0], [-1.0, np.sqrt(3.0)], [-1.0, -np.sqrt(3.0)]])


@dataclass(frozen=True)
class Actuator:
    """Motor, amplifiers and D/A parameters.

    Parameters
    ----------
    c_inv_a_per_n : float
        Inverse force constant C of eq. (1), A/N (measured 0.1383).
    pitch_m : float
        Magnet pitch l, m (63.3 mm); g = 2 pi / l.
    offset_m : float
        Mounting offset added to z0 = xs - xus, m.
    design_limit_a : float
        Controller's per-phase design limit, A (thesis: +-4 A, magnets demagnetize near 150 C).
    amp_gains_a_per_v : tuple of 3 floats
        PWM amplifier gains of phases A, B, C, A/V (Table 2).
    dac_limit_v : float
        D/A output swing, V (+-10 V).
    dac_bits : int
        D/A resolution, bits (16 on the DS1104).
    amp_limit_a : float
        Amplifier output limit, A (+-6 A).
    """

    c_inv_a_per_n: float = 0.1383
    pitch_m: float = 0.0633
    offset_m: float = 0.0
    design_limit_a: float = 4.0
    amp_gains_a_per_v: tuple = (0.512, 0.523, 0.457)
    dac_limit_v: float = 10.0
    dac_bits: int = 16
    amp_limit_a: float = 6.0

    def __post_init__(self):
        check_range("c_inv_a_per_n (A/N)", self.c_inv_a_per_n, 1e-4, 10.0)
        check_range("pitch_m (m)", self.pitch_m, 1e-3, 1.0)
        check_range("offset_m (m)", self.offset_m, -1.0, 1.0)
        check_range("design_limit_a (A)", self.design_limit_a, 0.0, 100.0, low_open=True)
        # a tuple whatever was given: the actuator is frozen and hashed (its memoized vector)
        object.__setattr__(self, "amp_gains_a_per_v", tuple(self.amp_gains_a_per_v))
        if len(self.amp_gains_a_per_v) != 3:
            raise ValueError(f"amp_gains_a_per_v needs 3 values, got {self.amp_gains_a_per_v!r}")
        for i, g in enumerate(self.amp_gains_a_per_v):
            check_range(f"amp_gains_a_per_v[{i}] (A/V)", g, 1e-3, 100.0)
        check_range("dac_limit_v (V)", self.dac_limit_v, 0.1, 100.0)
        check_range("dac_bits", self.dac_bits, 4, 32)
        check_range("amp_limit_a (A)", self.amp_limit_a, 0.0, 100.0, low_open=True)

    @property
    def gamma_rad_per_m(self) -> float:
        """Electrical wavenumber g = 2 pi / pitch, rad/m."""
        return 2.0 * np.pi / self.pitch_m

    @property
    def dac_lsb_v(self) -> float:
        """D/A step, V."""
        return 2.0 * self.dac_limit_v / 2.0 ** self.dac_bits

    def kernel_params(self) -> np.ndarray:
        """The actuator as the kernel's parameter vector (layout ``AP_*``; read-only,
        memoized: the actuator is frozen, and the vector is made on every run)."""
        return _actuator_vector(self)

    def phase_limits_a(self, hardware: bool = True) -> np.ndarray:
        """The current each phase can reach, A, shape (3,): the design limit, and on the test
        bed (``hardware``) also the D/A swing through each amplifier's gain and the amplifiers'
        own limit, whichever is lowest (phase C stops at 4.57 A with Table 2's gains)."""
        lim = np.full(3, self.design_limit_a)
        if hardware:
            lim = np.minimum(lim, np.minimum(self.dac_limit_v * np.asarray(self.amp_gains_a_per_v),
                                             self.amp_limit_a))
        return lim

    def max_force_n(self, current_a: float | None = None) -> float:
        """Force guaranteed at every position with per-phase limit ``current_a``
        (default design limit).

        The largest phase current for force f is at most 2 C |f| (phase A at cos = 1)."""
        i = self.design_limit_a if current_a is None else current_a
        return i / (2.0 * self.c_inv_a_per_n)


@lru_cache(maxsize=64)
def _actuator_vector(a: Actuator) -> np.ndarray:
    ap = np.zeros(N_ACTUATOR_PARAMS)
    ap[AP_C_INV_A_PER_N] = a.c_inv_a_per_n
    ap[AP_GAMMA_RAD_PER_M] = a.gamma_rad_per_m
    ap[AP_OFFSET_M] = a.offset_m
    ap[AP_DESIGN_LIMIT_A] = a.design_limit_a
    ap[AP_AMP_GAIN_A_PER_V:AP_AMP_GAIN_A_PER_V + 3] = a.amp_gains_a_per_v
    ap[AP_DAC_LIMIT_V] = a.dac_limit_v
    ap[AP_DAC_LSB_V] = a.dac_lsb_v
    ap[AP_AMP_LIMIT_A] = a.amp_limit_a
    ap.setflags(write=False)
    return ap


def commutation(z_m, act: Actuator) -> np.ndarray:
    """The vector ``MIX @ [cos(g z0), sin(g z0)]``, shape ``(..., 3)``, with z0 = z + offset."""
    ang = act.gamma_rad_per_m * (np.asarray(z_m, dtype=float) + act.offset_m)
    return np.stack([2.0 * np.cos(ang),
                     -np.cos(ang) + np.sqrt(3.0) * np.sin(ang),
                     -np.cos(ang) - np.sqrt(3.0) * np.sin(ang)], axis=-1)


def inverse_park(force_n, z_m, act: Actuator = Actuator()) -> np.ndarray:
    """Phase currents for a desired force, A, shape ``(..., 3)`` (balanced eq. 1)."""
    return act.c_inv_a_per_n * commutation(z_m, act) * np.asarray(force_n, dtype=float)[..., None]


def forward_park(currents_a, z_m, act: Actuator = Actuator()) -> np.ndarray:
    """Force produced by phase currents ``(..., 3)`` at position z, N:
    ``(MIX [cos, sin]) . i / (6 C)``."""
    w = commutation(z_m, act)
    return np.sum(w * np.asarray(currents_a, dtype=float), axis=-1) / (6.0 * act.c_inv_a_per_n)


def drive(force_n, z_m, act: Actuator = Actuator(), limits: bool = True):
    """Apply the three limits to a force command; vectorized reference for the kernel.

    Returns
    -------
    force_limited_n : ndarray
        Command after the design-limit scaling, N.
    dac_v : ndarray, shape (..., 3)
        D/A command voltages, V (clipped, quantized).
    currents_a : ndarray, shape (..., 3)
        Phase currents that flow, A.
    force_n : ndarray
        Force produced by those currents, N.
    """
    f = np.asarray(force_n, dtype=float)
    i_cmd = inverse_park(f, z_m, act)
    gains = np.asarray(act.amp_gains_a_per_v)
    if not limits:
        return f, i_cmd / gains, i_cmd, f.copy()
    peak = np.max(np.abs(i_cmd), axis=-1)
    scale = np.where(peak > act.design_limit_a, act.design_limit_a / np.maximum(peak, 1e-300), 1.0)
    f_lim = f * scale
    i_cmd = i_cmd * scale[..., None]
    v = np.clip(i_cmd / gains, -act.dac_limit_v, act.dac_limit_v)
    v = np.round(v / act.dac_lsb_v) * act.dac_lsb_v
    i = np.clip(v * gains, -act.amp_limit_a, act.amp_limit_a)
    return f_lim, v, i, forward_park(i, z_m, act)
