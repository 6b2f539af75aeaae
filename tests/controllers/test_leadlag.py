"""Tests of the modified lead-lag controller (thesis eq. 6, Section III.A)."""
import math

import control
import numpy as np
import pytest

from qcar_web.controllers.base import Controller
from qcar_web.controllers.leadlag import THESIS_HIGH_LAG, THESIS_LEAD, THESIS_LOW_LAG, LeadLag
from qcar_web.loopform import MEAS_SPRUNG_VEL, N_MEAS, N_OUT
from qcar_web.plant import QuarterCar


def _eval(tf, x):
    return np.polyval(tf.num[0][0], x) / np.polyval(tf.den[0][0], x)


def test_protocol_and_names():
    c = LeadLag()
    assert isinstance(c, Controller)
    assert LeadLag.key == "leadlag" and LeadLag.label == "Modified lead-lag"


def test_eq6_poles_zeros_gain():
    tf = LeadLag().tf()
    assert np.allclose(np.sort(tf.zeros().real), [-2147.0, -51.31, -5.107], rtol=1e-9)
    assert np.allclose(np.sort(tf.poles().real), [-100.54, -100.02, -1.005], rtol=1e-9)
    assert np.allclose(tf.zeros().imag, 0) and np.allclose(tf.poles().imag, 0)
    num, den = tf.num[0][0], tf.den[0][0]
    assert num[0] / den[0] == pytest.approx(12.0)          # high-frequency gain
    # DC gain from eq. (6) written out
    dc = 12 * 2147 * 51.31 * 5.107 / (100.54 * 100.02 * 1.005)
    assert abs(_eval(tf, 0.0)) == pytest.approx(dc, rel=1e-9)


def test_from_stages_is_the_product_of_the_printed_stages():
    c = LeadLag.from_stages()
    w = np.array([0.3, 3.0, 22.0, 80.0, 700.0, 5e3])
    prod = np.ones_like(w, dtype=complex)
    for b1, b0, a0 in (THESIS_HIGH_LAG, THESIS_LEAD, THESIS_LOW_LAG):
        prod *= (b1 * 1j * w + b0) / (1j * w + a0)
    assert np.allclose(_eval(c.tf(), 1j * w), prod, rtol=1e-12)
    # corners agree with eq. (6) to the printed digits, the gain does not (MODEL.md §4)
    eq6 = LeadLag()
    assert np.allclose(c.zeros_rad_s, eq6.zeros_rad_s, rtol=2e-4)
    assert c.poles_rad_s == eq6.poles_rad_s
    assert eq6.gain / c.gain > 100.0
    scaled = LeadLag.from_stages(gain_factor=eq6.gain / c.gain)
    assert np.allclose(_eval(scaled.tf(), 1j * w), _eval(eq6.tf(), 1j * w), rtol=2e-4)


def test_stages_are_two_lags_and_a_lead():
    c = LeadLag.from_stages()
    kinds = ["lag" if z > p else "lead" for z, p in zip(c.zeros_rad_s, c.poles_rad_s, strict=True)]
    assert kinds == ["lag", "lead", "lag"]


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
def test_tustin_matches_continuous_well_below_nyquist(dt):
    c = LeadLag()
    cd = c.discrete(dt)
    assert cd.dt == dt
    w = np.logspace(-1, math.log10(0.03 * math.pi / dt), 60)
    hc = _eval(c.tf(), 1j * w)
    hd = _eval(cd, np.exp(1j * w * dt))
    assert np.max(np.abs(hd / hc - 1)) < 2e-3
    # and it is a different thing close to Nyquist (frequency warping)
    wn = 0.8 * math.pi / dt
    assert abs(_eval(cd, np.exp(1j * wn * dt)) / _eval(c.tf(), 1j * wn) - 1) > 1e-2


def test_prewarp_exact_at_prewarp_frequency():
    dt, f0 = 0.01, 3.5            # coarse sampling so that warping is visible
    w0 = 2 * math.pi * f0
    plain = LeadLag().discrete(dt)
    warped = LeadLag(prewarp_hz=f0).discrete(dt)
    hc = _eval(LeadLag().tf(), 1j * w0)
    assert _eval(warped, np.exp(1j * w0 * dt)) == pytest.approx(hc, rel=1e-10)
    assert abs(_eval(plain, np.exp(1j * w0 * dt)) / hc - 1) > 1e-4


def test_discrete_poles_are_tustin_images():
    dt = 1e-3
    pd = np.sort(LeadLag().discrete(dt).poles().real)
    expect = np.sort([(1 - p * dt / 2) / (1 + p * dt / 2) for p in (100.54, 100.02, 1.005)])
    assert np.allclose(pd, expect, rtol=1e-6)


@pytest.mark.parametrize("kwargs, word", [
    (dict(gain=0.0), "gain"), (dict(gain=-1.0), "gain"), (dict(gain=float("nan")), "gain"),
    (dict(gain=float("inf")), "gain"), (dict(zeros_rad_s=(2147.0, 51.31)), "exactly 3"),
    (dict(zeros_rad_s=(2147.0, -51.31, 5.107)), r"zeros_rad_s\[1\]"),
    (dict(poles_rad_s=(100.0, 100.0, 0.0)), r"poles_rad_s\[2\]"),
    (dict(poles_rad_s=(1e6, 100.0, 1.0)), r"poles_rad_s\[0\]"),
    (dict(zeros_rad_s=(float("inf"), 1.0, 1.0)), r"zeros_rad_s\[0\]"),
    (dict(zeros_rad_s=5.0), "zeros_rad_s"), (dict(prewarp_hz=0.0), "prewarp_hz"),
    (dict(prewarp_hz=-3.5), "prewarp_hz"), (dict(gain="twelve"), "gain .*must be a number"),
])
def test_invalid_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=word):
        LeadLag(**kwargs)


def test_invalid_discretization_raises():
    with pytest.raises(ValueError, match="prewarp_hz"):
        LeadLag(prewarp_hz=600.0).discrete(1e-3)         # above the 500 Hz Nyquist
    with pytest.raises(ValueError, match="dt_s"):
        LeadLag().discrete(0.0)
    with pytest.raises(ValueError, match="lead"):
        LeadLag.from_stages(lead=(1.949, 100.0))
    with pytest.raises(ValueError, match="low_lag"):
        LeadLag.from_stages(low_lag=(0.0, 1.15, 1.005))


def test_error_message_names_parameter():
    with pytest.raises(ValueError, match=r"poles_rad_s\[1\]"):
        LeadLag(poles_rad_s=(1.0, 1e7, 1.0))


def test_lists_become_tuples_and_hashable():
    c = LeadLag(zeros_rad_s=[2147, 51.31, 5.107], poles_rad_s=[100.54, 100.02, 1.005])
    assert c == LeadLag()
    hash(c)


def test_loop_shapes():
    lf = LeadLag().loop(QuarterCar(), dt_s=1e-3)
    assert lf.n_states == 3 and lf.is_linear and lf.dt_s == 1e-3
    assert lf.ac.shape == (3, 3) and lf.bc.shape == (3, N_MEAS)
    assert lf.cc.shape == (N_OUT, 3) and lf.dc.shape == (N_OUT, N_MEAS)
    others = [i for i in range(N_MEAS) if i != MEAS_SPRUNG_VEL]
    assert np.all(lf.bc[:, others] == 0) and np.all(lf.dc[:, others] == 0)
    assert np.all(lf.cc[1] == 0) and np.all(lf.dc[1] == 0)
    assert np.all(np.abs(np.linalg.eigvals(lf.ac)) < 1)


@pytest.mark.parametrize("prewarp", [None, 3.5])
def test_loop_step_in_velocity_is_minus_discrete_step(prewarp):
    c = LeadLag(prewarp_hz=prewarp)
    dt, n = 1e-3, 12000
    lf = c.loop(QuarterCar(), dt_s=dt)
    m = np.zeros(N_MEAS)
    m[MEAS_SPRUNG_VEL] = 1.0                 # xs' steps to 1 m/s
    xc = np.zeros(lf.n_states)
    u = np.empty(n)
    for k in range(n):
        u[k] = (lf.cc @ xc + lf.dc @ m)[0]
        xc = lf.ac @ xc + lf.bc @ m
    t = np.arange(n) * dt
    _, y = control.step_response(c.discrete(dt), T=t)
    y = np.squeeze(y)
    assert np.allclose(u, -y, rtol=1e-9, atol=1e-9 * np.max(np.abs(y)))
    # the step settles at minus the DC gain of C
    assert u[-1] == pytest.approx(-np.real(_eval(c.tf(), 0.0)), rel=1e-3)
