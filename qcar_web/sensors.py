"""The bed's sensors and real-time I/O: accelerometers, LVDT, 16-bit A/D (MODEL.md §3).

Accelerometers (PCB 336B18, 10.28 mV/g, usable from 0.5 Hz) cannot see DC: a first-order
0.5 Hz high-pass models that; the controller board integrates the acceleration with a leaky
integrator to get velocity (a pure integrator would drift), and once more for the sprung
position the sliding-mode controller needs.  The LVDT measures xs - xus over +-100 mm, its
conditioning circuit maps that to the A/D's +-10 V through an anti-aliasing low-pass.
Noise levels are not given in the thesis; the defaults are modest guesses, all parameters.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .validation import check_range

G_M_S2 = 9.80665

# Layout of the parameter vector the kernel reads (one place, used by engine and tests):
# the per-sample factor of the accelerometer high-pass, the accelerometer chain's volts per
# m/s^2, the A/D step and swing, the per-sample factors of the velocity and position leaky
# integrators, the LVDT's volts per metre, half range and anti-alias low-pass factor, and the
# RMS noise of the accelerometers and the LVDT.
(SP_ACCEL_HIGHPASS_ALPHA, SP_ACCEL_V_PER_M_S2, SP_ADC_LSB_V, SP_ADC_LIMIT_V,
 SP_VELOCITY_LEAK_FACTOR, SP_POSITION_LEAK_FACTOR, SP_LVDT_V_PER_M, SP_LVDT_RANGE_M,
 SP_LVDT_LOWPASS_ALPHA, SP_ACCEL_NOISE_M_S2, SP_LVDT_NOISE_M) = range(11)
N_SENSOR_PARAMS = 11


@dataclass(frozen=True)
class Sensors:
    """Sensor chain parameters.

    Parameters
    ----------
    accel_highpass_hz : float
        Accelerometer low-frequency corner, Hz (0.5 Hz).
    accel_sensitivity_v_per_g : float
        Accelerometer sensitivity, V/g (10.28 mV/g).
    accel_amp_gain : float
        Signal-conditioner gain in front of the A/D (x100 puts about +-9.7 g in +-10 V).
    accel_noise_m_s2 : float
        RMS white noise on each acceleration sample, m/s^2.
    velocity_leak_hz : float
        Corner of the leaky integrator that turns acceleration into velocity, Hz.
    position_leak_hz : float
        Corner of the second leaky integrator (sprung position for sliding mode), Hz.
    lvdt_range_m : float
        LVDT half range, m (+-100 mm).
    lvdt_antialias_hz : float
        Conditioning circuit's anti-aliasing low-pass corner, Hz.
    lvdt_noise_m : float
        RMS white noise on each LVDT sample, m.
    adc_bits, adc_limit_v : int, float
        A/D resolution and swing (16 bit, +-10 V on the DS1104).
    """

    accel_highpass_hz: float = 0.5
    accel_sensitivity_v_per_g: float = 10.28e-3
    accel_amp_gain: float = 100.0
    accel_noise_m_s2: float = 0.02
    velocity_leak_hz: float = 0.3
    position_leak_hz: float = 0.3
    lvdt_range_m: float = 0.1
    lvdt_antialias_hz: float = 200.0
    lvdt_noise_m: float = 2e-5
    adc_bits: int = 16
    adc_limit_v: float = 10.0

    def __post_init__(self):
        check_range("accel_highpass_hz (Hz)", self.accel_highpass_hz, 0.0, 50.0)
        check_range("accel_sensitivity_v_per_g (V/g)", self.accel_sensitivity_v_per_g, 1e-5, 10.0)
        check_range("accel_amp_gain", self.accel_amp_gain, 0.01, 1e5)
        check_range("accel_noise_m_s2 (m/s^2)", self.accel_noise_m_s2, 0.0, 100.0)
        check_range("velocity_leak_hz (Hz)", self.velocity_leak_hz, 0.0, 50.0)
        check_range("position_leak_hz (Hz)", self.position_leak_hz, 0.0, 50.0)
        check_range("lvdt_range_m (m)", self.lvdt_range_m, 1e-3, 1.0)
        check_range("lvdt_antialias_hz (Hz)", self.lvdt_antialias_hz, 1.0, 1e5)
        check_range("lvdt_noise_m (m)", self.lvdt_noise_m, 0.0, 0.1)
        check_range("adc_bits", self.adc_bits, 4, 32)
        check_range("adc_limit_v (V)", self.adc_limit_v, 0.1, 100.0)

    def kernel_params(self, dt_s: float) -> np.ndarray:
        """The sensor chain as the kernel's parameter vector (layout ``SP_*``; read-only,
        memoized: the chain is frozen, and the vector is made on every run)."""
        return _sensor_vector(self, float(dt_s))


@lru_cache(maxsize=64)
def _sensor_vector(s: Sensors, dt_s: float) -> np.ndarray:
    sp = np.zeros(N_SENSOR_PARAMS)
    rc = 1.0 / (2 * np.pi * s.accel_highpass_hz) if s.accel_highpass_hz > 0 else np.inf
    sp[SP_ACCEL_HIGHPASS_ALPHA] = 1.0 if np.isinf(rc) else rc / (rc + dt_s)
    sp[SP_ACCEL_V_PER_M_S2] = s.accel_sensitivity_v_per_g * s.accel_amp_gain / G_M_S2
    sp[SP_ADC_LSB_V] = 2.0 * s.adc_limit_v / 2.0 ** s.adc_bits
    sp[SP_ADC_LIMIT_V] = s.adc_limit_v
    sp[SP_VELOCITY_LEAK_FACTOR] = np.exp(-2 * np.pi * s.velocity_leak_hz * dt_s)
    sp[SP_POSITION_LEAK_FACTOR] = np.exp(-2 * np.pi * s.position_leak_hz * dt_s)
    sp[SP_LVDT_V_PER_M] = s.adc_limit_v / s.lvdt_range_m
    sp[SP_LVDT_RANGE_M] = s.lvdt_range_m
    rc_aa = 1.0 / (2 * np.pi * s.lvdt_antialias_hz)
    sp[SP_LVDT_LOWPASS_ALPHA] = dt_s / (rc_aa + dt_s)
    sp[SP_ACCEL_NOISE_M_S2] = s.accel_noise_m_s2
    sp[SP_LVDT_NOISE_M] = s.lvdt_noise_m
    sp.setflags(write=False)
    return sp
