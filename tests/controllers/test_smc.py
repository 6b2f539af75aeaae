"""Sliding-mode controller (thesis Section III.D, eq. 29): the law, its guards, chatter measures."""
import math

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.actuator import drive
from qcar_web.controllers.base import Controller
from qcar_web.controllers.smc import GUARDS, SlidingMode, high_frequency_fraction, switching_rate_hz
from qcar_web.loopform import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    GUARD_SIGN,
    MEAS_DEFLECTION,
    MEAS_SPRUNG_POS,
    MEAS_SPRUNG_VEL,
    N_MEAS,
    N_OUT,
    STAGE_SWITCH,
)
from qcar_web.plant import QuarterCar

PLANT = QuarterCar()


# --- the design ----------------------------------------------------------------------------
def test_protocol_key_and_defaults():
    c = SlidingMode()
    assert isinstance(c, Controller)
    assert SlidingMode.key == "smc" and SlidingMode.label == "Sliding mode"
    assert (c.w1, c.w2, c.alpha, c.eps, c.guard) == (300.0, 0.1, 0.001, 0.004, "deadband")


def test_slope_and_switching_gain():
    c = SlidingMode(w1=300.0, w2=0.1, alpha=0.001)
    assert c.slope == pytest.approx(-3000.0, rel=1e-15)
    assert SlidingMode(w1=50.0, w2=2.0).slope == pytest.approx(-25.0, rel=1e-15)
    # Ms alpha / w2, N: 2.299 kg * 0.001 / 0.1
    assert c.switching_gain_n(PLANT) == pytest.approx(PLANT.ms * 0.001 / 0.1, rel=1e-15)
    assert c.switching_gain_n(QuarterCar(ms=4.0)) == pytest.approx(0.04, rel=1e-15)
    assert SlidingMode(alpha=0.0).switching_gain_n(PLANT) == 0.0


def test_switching_function_is_zero_on_the_sliding_line():
    c = SlidingMode()
    y = np.linspace(-0.01, 0.01, 21)
    np.testing.assert_allclose(c.switching_function(y, c.slope * y), 0.0, atol=1e-12)
    assert c.switching_function(0.002, 0.5) == pytest.approx(300 * 0.002 + 0.1 * 0.5)


@pytest.mark.parametrize("guard", sorted(GUARDS))
def test_loop_form_structure(guard):
    c = SlidingMode(w1=250.0, w2=0.2, alpha=0.003, eps=0.01, guard=guard)
    lf = c.loop(PLANT, dt_s=5e-4)
    assert lf.stage == STAGE_SWITCH and lf.n_states == 0 and lf.dt_s == 5e-4
    assert lf.dc.shape == (N_OUT, N_MEAS)
    # v0: the equivalent control k (xs - xus) - (Ms w1 / w2) xs'; v1: s = w1 xs + w2 xs'
    expected = np.zeros((N_OUT, N_MEAS))
    expected[0, MEAS_DEFLECTION] = PLANT.k
    expected[0, MEAS_SPRUNG_VEL] = -PLANT.ms * 250.0 / 0.2
    expected[1, MEAS_SPRUNG_POS] = 250.0
    expected[1, MEAS_SPRUNG_VEL] = 0.2
    np.testing.assert_allclose(lf.dc, expected, rtol=1e-15, atol=0)
    assert lf.switch_gain_n == pytest.approx(c.switching_gain_n(PLANT), rel=1e-15)
    assert lf.eps == 0.01
    assert lf.guard == {"deadband": GUARD_DEADBAND, "boundary": GUARD_BOUNDARY,
                        "sign": GUARD_SIGN}[guard]


def test_equivalent_control_gain_is_far_beyond_the_actuator():
    """Module docstring: Ms w1 / w2 = 6897 N s/m with the defaults."""
    lf = SlidingMode().loop(PLANT)
    assert -lf.dc[0, MEAS_SPRUNG_VEL] == pytest.approx(6897.0, abs=1.0)


def test_phase_plane_line_lies_on_the_slope_and_spans_the_trajectory():
    c = SlidingMode()
    t = np.linspace(0, 1, 500)
    y, yd = 0.003 * np.sin(7 * t), 0.05 * np.cos(7 * t)
    py, pyd, ly, lyd = c.phase_plane(y, yd, n_line=41)
    np.testing.assert_array_equal(py, y)
    np.testing.assert_array_equal(pyd, yd)
    assert ly.size == lyd.size == 41
    np.testing.assert_allclose(lyd, c.slope * ly, rtol=1e-15)
    span = max(np.max(np.abs(yd)) / abs(c.slope), np.max(np.abs(y)))
    assert ly[0] == pytest.approx(-span) and ly[-1] == pytest.approx(span)


@pytest.mark.parametrize("kwargs, word", [
    ({"w1": 0.0}, "w1"), ({"w1": -1.0}, "w1"), ({"w1": math.nan}, "w1"),
    ({"w2": 0.0}, "w2"), ({"w2": math.inf}, "w2"), ({"alpha": -0.001}, "alpha"),
    ({"eps": -0.1}, "eps"), ({"eps": 11.0}, "eps"), ({"eps": True}, "eps"),
    ({"guard": "saturate"}, "guard"),
])
def test_invalid_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=rf"^{word}\b"):
        SlidingMode(**kwargs)


# --- the guards, through a run ----------------------------------------------------------------
def _expected_command(c, guard, m, s):
    """The eq. (29) law for each guard, from the measurements the controller saw."""
    v0 = PLANT.k * m[:, MEAS_DEFLECTION] - PLANT.ms * c.w1 / c.w2 * m[:, MEAS_SPRUNG_VEL]
    g = c.switching_gain_n(PLANT)
    if guard == "deadband":
        return np.where(np.abs(s) > c.eps, v0 - g * np.sign(s), 0.0)
    if guard == "boundary":
        return v0 - g * np.clip(s / c.eps, -1.0, 1.0)
    return v0 - g * np.sign(s)


@pytest.mark.parametrize("guard", sorted(GUARDS))
def test_guard_law_in_an_ideal_run(guard):
    """Ideal measurements, design current limit on: the applied command is the guard's law
    (then scaled by the design limit, as ``drive`` does); the dead band applies no force at
    all while ``|s| <= eps``."""
    c = SlidingMode(eps=2.0, guard=guard)   # a wide band: many samples inside it
    res = qw.simulate(c, duration_s=4.0, ideal=True, limit_in_ideal=True)
    assert not res.diverged
    m = res.measurements
    s = c.switching_function(m[:, MEAS_SPRUNG_POS], m[:, MEAS_SPRUNG_VEL])
    # away from the band edges only (the kernel's s may differ from numpy's in the last bit)
    on = res.controller_on
    inside = on & (np.abs(s) <= c.eps * (1 - 1e-9))
    outside = on & (np.abs(s) > c.eps * (1 + 1e-9))
    assert inside.sum() > 100 and outside.sum() > 100
    want = drive(_expected_command(c, guard, m, s), m[:, MEAS_DEFLECTION], limits=True)[0]
    scale = (np.abs(PLANT.k * m[:, MEAS_DEFLECTION])
             + PLANT.ms * c.w1 / c.w2 * np.abs(m[:, MEAS_SPRUNG_VEL]) + 1.0)
    sel = inside | outside
    assert np.all(np.abs(res.force_command - want)[sel] <= 1e-9 * scale[sel])
    if guard == "deadband":
        assert np.all(res.force_command[inside] == 0.0)     # no control at all in the band
    else:
        assert np.count_nonzero(res.force_command[inside]) > 0.9 * inside.sum()
    assert np.all(res.force_command[~on] == 0.0)             # switched off: nothing applied


# --- chatter measures ---------------------------------------------------------------------------
def test_switching_rate_counts_band_changes_of_known_sequences():
    t = np.arange(5.0)                                        # 4 s
    # eps = 0: the sign; 4 sign changes in 4 s
    assert switching_rate_hz([1.0, -1.0, 1.0, -1.0, 1.0], 0.0, t) == pytest.approx(1.0)
    # through the band: +1 -> 0 -> -1 -> -1 -> 0 is 3 changes
    assert switching_rate_hz([1.0, 0.2, -1.0, -2.0, 0.0], 0.5, t) == pytest.approx(0.75)
    # staying on one side, or inside the band, is no switching at all
    assert switching_rate_hz([1.0, 2.0, 3.0, 2.0, 1.0], 0.5, t) == 0.0
    assert switching_rate_hz([0.1, -0.4, 0.3, -0.2, 0.0], 0.5, t) == 0.0
    # a jump over the band in one sample is one change, not two
    assert switching_rate_hz([1.0, -1.0, -1.0, -1.0, -1.0], 0.5, t) == pytest.approx(0.25)
    # no duration: no rate
    assert switching_rate_hz([1.0], 0.0, [0.0]) == 0.0


@pytest.mark.parametrize("f_hz", [3.5, 10.0])
def test_switching_rate_of_a_sine(f_hz):
    t = np.arange(0.0, 4.0, 1e-4)
    s = np.sin(2 * np.pi * f_hz * t + 0.1)              # phase: no sample exactly on an edge
    # the sign flips twice per period; with a band, +1 -> 0 -> -1 -> 0 -> +1: four times
    assert switching_rate_hz(s, 0.0, t) == pytest.approx(2 * f_hz, rel=0.02)
    assert switching_rate_hz(s, 0.5, t) == pytest.approx(4 * f_hz, rel=0.02)
    assert switching_rate_hz(s, 1.5, t) == 0.0           # never leaves the band


def test_high_frequency_fraction_of_sines():
    dt = 1e-3
    t = np.arange(0.0, 2.0, dt)                          # whole periods of both: no leakage
    low = np.sin(2 * np.pi * 5.0 * t)
    high = np.sin(2 * np.pi * 200.0 * t)
    assert high_frequency_fraction(low, dt) < 1e-12
    assert high_frequency_fraction(high, dt) == pytest.approx(1.0, abs=1e-12)
    # power adds: 3^2 : 1^2 -> 1/10 above 50 Hz; a DC offset is not AC power
    mix = 3.0 * low + high + 7.0
    assert high_frequency_fraction(mix, dt) == pytest.approx(0.1, rel=1e-9)
    # the cutoff is a parameter: above 250 Hz neither sine counts
    assert high_frequency_fraction(mix, dt, cutoff_hz=250.0) < 1e-12
    assert high_frequency_fraction(np.full(100, 4.0), dt) == 0.0

