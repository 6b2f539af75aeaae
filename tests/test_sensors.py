"""The bed's sensor chain: the kernel's parameter vector, and what the sensors report in a run."""
import math

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import sensors as S
from qcar_web.loopform import MEAS_DEFLECTION, MEAS_SPRUNG_VEL
from qcar_web.sensors import Sensors

DT = 1e-3
STEADY = slice(4000, None)    # the last 4 s of an 8 s open-loop run


def _rc(corner_hz):
    return 1.0 / (2 * math.pi * corner_hz)


# --- kernel_params: layout and values -----------------------------------------------------------
def test_kernel_params_layout_and_values():
    sp = Sensors().kernel_params(DT)
    assert sp.shape == (S.N_SENSOR_PARAMS,) and sp.dtype == np.float64
    # the layout constants are the positions 0..N-1, each used once
    layout = [S.SP_ACCEL_HIGHPASS_ALPHA, S.SP_ACCEL_V_PER_M_S2, S.SP_ADC_LSB_V, S.SP_ADC_LIMIT_V,
              S.SP_VELOCITY_LEAK_FACTOR, S.SP_POSITION_LEAK_FACTOR, S.SP_LVDT_V_PER_M,
              S.SP_LVDT_RANGE_M, S.SP_LVDT_LOWPASS_ALPHA, S.SP_ACCEL_NOISE_M_S2,
              S.SP_LVDT_NOISE_M]
    assert sorted(layout) == list(range(S.N_SENSOR_PARAMS))
    # first-order RC high-pass at 0.5 Hz, backward difference: alpha = RC / (RC + dt)
    assert sp[S.SP_ACCEL_HIGHPASS_ALPHA] == pytest.approx(_rc(0.5) / (_rc(0.5) + DT), rel=1e-14)
    # 10.28 mV/g through the x100 conditioner, per m/s^2
    assert sp[S.SP_ACCEL_V_PER_M_S2] == pytest.approx(10.28e-3 * 100 / 9.80665, rel=1e-14)
    # 16-bit A/D over +-10 V: 20 V / 2^16 (a power of two: exact)
    assert sp[S.SP_ADC_LSB_V] == 20.0 / 65536 and sp[S.SP_ADC_LIMIT_V] == 10.0
    # leaky integrators at 0.3 Hz: per-sample factor exp(-2 pi f dt)
    assert sp[S.SP_VELOCITY_LEAK_FACTOR] == pytest.approx(math.exp(-2 * math.pi * 0.3 * DT),
                                                          rel=1e-14)
    assert sp[S.SP_POSITION_LEAK_FACTOR] == pytest.approx(math.exp(-2 * math.pi * 0.3 * DT),
                                                          rel=1e-14)
    # LVDT: +-100 mm onto +-10 V; anti-alias low-pass at 200 Hz, alpha = dt / (RC + dt)
    assert sp[S.SP_LVDT_V_PER_M] == pytest.approx(100.0, rel=1e-15)
    assert sp[S.SP_LVDT_RANGE_M] == 0.1
    assert sp[S.SP_LVDT_LOWPASS_ALPHA] == pytest.approx(DT / (_rc(200.0) + DT), rel=1e-14)
    assert sp[S.SP_ACCEL_NOISE_M_S2] == 0.02 and sp[S.SP_LVDT_NOISE_M] == 2e-5


def test_kernel_params_follow_the_parameters_and_the_period():
    s = Sensors(accel_highpass_hz=2.0, velocity_leak_hz=1.0, position_leak_hz=0.1, adc_bits=12,
                adc_limit_v=5.0, lvdt_range_m=0.05, lvdt_antialias_hz=50.0,
                accel_noise_m_s2=0.0, lvdt_noise_m=0.0)
    for dt in (1e-3, 2e-4):
        sp = s.kernel_params(dt)
        assert sp[S.SP_ACCEL_HIGHPASS_ALPHA] == pytest.approx(_rc(2.0) / (_rc(2.0) + dt),
                                                              rel=1e-14)
        assert sp[S.SP_ADC_LSB_V] == 10.0 / 4096
        assert sp[S.SP_LVDT_V_PER_M] == pytest.approx(5.0 / 0.05, rel=1e-15)
        assert sp[S.SP_LVDT_LOWPASS_ALPHA] == pytest.approx(dt / (_rc(50.0) + dt), rel=1e-14)
        # the leak's time constant 1/(2 pi f) is kept whatever the period: e^-1 after tau
        for key, f_hz in ((S.SP_VELOCITY_LEAK_FACTOR, 1.0), (S.SP_POSITION_LEAK_FACTOR, 0.1)):
            n_tau = round(1.0 / (2 * math.pi * f_hz) / dt)
            assert sp[key] ** n_tau == pytest.approx(math.exp(-1.0), rel=2e-3)
        assert sp[S.SP_ACCEL_NOISE_M_S2] == 0.0 and sp[S.SP_LVDT_NOISE_M] == 0.0


def test_zero_corners_mean_no_high_pass_and_no_leak():
    s = Sensors(accel_highpass_hz=0.0, velocity_leak_hz=0.0, position_leak_hz=0.0)
    sp = s.kernel_params(DT)
    assert sp[S.SP_ACCEL_HIGHPASS_ALPHA] == 1.0        # y_k = y_k-1 + a_k - a_k-1: pass-through
    assert sp[S.SP_VELOCITY_LEAK_FACTOR] == 1.0 and sp[S.SP_POSITION_LEAK_FACTOR] == 1.0


@pytest.mark.parametrize("kwargs, word", [
    ({"accel_highpass_hz": -0.1}, "accel_highpass_hz"),
    ({"accel_highpass_hz": math.nan}, "accel_highpass_hz"),
    ({"accel_sensitivity_v_per_g": 0.0}, "accel_sensitivity_v_per_g"),
    ({"accel_amp_gain": math.inf}, "accel_amp_gain"),
    ({"accel_noise_m_s2": -1e-3}, "accel_noise_m_s2"),
    ({"velocity_leak_hz": 60.0}, "velocity_leak_hz"),
    ({"position_leak_hz": -1.0}, "position_leak_hz"),
    ({"lvdt_range_m": 0.0}, "lvdt_range_m"), ({"lvdt_antialias_hz": 0.5}, "lvdt_antialias_hz"),
    ({"lvdt_noise_m": 1.0}, "lvdt_noise_m"), ({"adc_bits": 3}, "adc_bits"),
    ({"adc_bits": True}, "adc_bits"), ({"adc_limit_v": 0.0}, "adc_limit_v"),
])
def test_invalid_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=rf"^{word}\b"):
        Sensors(**kwargs)


# --- in a bed-mode run ----------------------------------------------------------------------
def _chain_response(sensors, f_hz, dt=DT):
    """Measured / true sprung velocity at ``f_hz``: the discrete high-pass
    ``alpha (1 - z^-1) / (1 - alpha z^-1)`` then the leaky integrator ``dt / (1 - l z^-1)``,
    applied to the acceleration ``j w v``."""
    sp = sensors.kernel_params(dt)
    w = 2 * math.pi * f_hz
    zi = np.exp(-1j * w * dt)
    a, lk = sp[S.SP_ACCEL_HIGHPASS_ALPHA], sp[S.SP_VELOCITY_LEAK_FACTOR]
    return a * (1 - zi) / (1 - a * zi) * dt / (1 - lk * zi) * 1j * w


@pytest.mark.parametrize("corner_hz", [0.5, 5.0, 20.0])
def test_measured_velocity_is_the_true_velocity_through_the_chain(corner_hz):
    """Above the 0.5 Hz corner the accelerometer velocity tracks the truth (98.6 % of its
    swing at 3.5 Hz, a 14 degree lead); a corner above the road frequency loses most of it."""
    sensors = Sensors(accel_highpass_hz=corner_hz)
    res = qw.simulate(None, road=qw.CamRoad(3.5), duration_s=8.0, sensors=sensors)
    meas = res.measurements[STEADY, MEAS_SPRUNG_VEL]
    true = res.sprung_velocity[STEADY]
    h = _chain_response(sensors, 3.5)
    assert np.ptp(meas) / np.ptp(true) == pytest.approx(abs(h), rel=0.01)
    assert np.corrcoef(meas, true)[0, 1] == pytest.approx(math.cos(np.angle(h)), abs=0.01)
    if corner_hz == 0.5:
        assert abs(h) > 0.98


def test_accelerometer_cannot_see_dc():
    """A constant acceleration offset is invisible after the 0.5 Hz high-pass: a bump road leaves
    the integrated velocity estimate back at zero long after the truth has settled too."""
    res = qw.simulate(None, road=qw.BumpRoad(height_m=0.02, length_s=0.2, start_s=0.2),
                      duration_s=12.0)
    assert abs(res.measurements[-1, 0]) < 5e-3


def test_lvdt_reading_is_on_the_ad_grid():
    """The deflection the controller sees is a whole number of A/D steps."""
    sensors = Sensors()
    sp = sensors.kernel_params(DT)
    res = qw.simulate(None, road=qw.CamRoad(3.5), duration_s=2.0, sensors=sensors)
    counts = res.measurements[:, MEAS_DEFLECTION] * sp[S.SP_LVDT_V_PER_M] / sp[S.SP_ADC_LSB_V]
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6
    assert np.unique(np.round(counts)).size > 100       # and it moves over many steps
    # the grid is the A/D's: a coarser converter gives coarser readings
    coarse = Sensors(adc_bits=8)
    res8 = qw.simulate(None, road=qw.CamRoad(3.5), duration_s=2.0, sensors=coarse)
    sp8 = coarse.kernel_params(DT)
    counts8 = res8.measurements[:, MEAS_DEFLECTION] * sp8[S.SP_LVDT_V_PER_M] / sp8[S.SP_ADC_LSB_V]
    assert np.max(np.abs(counts8 - np.round(counts8))) < 1e-9
    assert np.unique(np.round(counts8)).size < np.unique(np.round(counts)).size


def test_noise_is_the_only_random_element():
    quiet = Sensors(accel_noise_m_s2=0.0, lvdt_noise_m=0.0)
    a = qw.simulate(qw.LeadLag(), duration_s=1.0, sensors=quiet, seed=1)
    b = qw.simulate(qw.LeadLag(), duration_s=1.0, sensors=quiet, seed=2)
    np.testing.assert_array_equal(a.measurements, b.measurements)   # same process, same path
    noisy = [qw.simulate(qw.LeadLag(), duration_s=1.0, seed=k).measurements for k in (1, 2)]
    assert np.any(noisy[0] != noisy[1])


def test_ideal_mode_ignores_the_sensor_chain():
    a = qw.simulate(qw.LeadLag(), duration_s=1.0, ideal=True)
    b = qw.simulate(qw.LeadLag(), duration_s=1.0, ideal=True,
                    sensors=Sensors(accel_highpass_hz=20.0, adc_bits=4))
    np.testing.assert_array_equal(a.measurements, b.measurements)
    np.testing.assert_array_equal(a.measurements[:, MEAS_SPRUNG_VEL], a.sprung_velocity)
