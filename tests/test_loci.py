"""Root locus gains, Nyquist encirclements and the LQ pole paths (qcar_web.loci)."""
import dataclasses

import control
import numpy as np
import pytest

from qcar_web import analysis, loci
from qcar_web.controllers import LeadLag, LQServo
from qcar_web.plant import QuarterCar

PLANT = QuarterCar()


def test_clicked_point_gain_matches_python_controls_root_locus():
    loop1 = loci.unit_gain_loop(PLANT, LeadLag())
    gains = np.logspace(-1, 3, 40)
    data = control.root_locus_map(loop1, gains)       # python-control's own locus
    checked = 0
    for k, row in zip(data.gains, data.loci, strict=True):
        for s in row:
            if abs(s) > 1e4:                           # the branch leaving for -infinity
                continue
            assert loci.gain_at_point(loop1, s) == pytest.approx(k, rel=1e-6)
            checked += 1
    assert checked > 200
    # and a click a little off the locus still gives nearly the gain of the nearest point
    s = data.loci[20, 0]
    assert loci.gain_at_point(loop1, s + 1e-4 * abs(s)) == pytest.approx(data.gains[20], rel=1e-2)


def test_the_loops_gain_is_k_times_the_unit_gain_loop():
    ctrl = LeadLag(gain=7.5)
    w = np.logspace(-1, 4, 50)
    full = analysis.freq_resp(analysis.continuous_loop(PLANT, ctrl), w)
    unit = analysis.freq_resp(loci.unit_gain_loop(PLANT, ctrl), w)
    np.testing.assert_allclose(full, 7.5 * unit, rtol=1e-9)


def test_no_positive_gain_at_poles_or_on_the_complementary_locus():
    loop1 = loci.unit_gain_loop(PLANT, LeadLag())
    with pytest.raises(ValueError):
        loci.gain_at_point(loop1, 0.0)                # G's zero at s = 0: L1 = 0
    with pytest.raises(ValueError):
        loci.gain_at_point(loop1, -500.0 + 0j)        # 8 real roots to its right: K < 0 there


@pytest.mark.parametrize("loop", [
    control.tf([1.0], [1.0, 3.0, 3.0, 1.0]),                     # 1/(s+1)^3
    control.tf([2.0, 4.0], [1.0, 4.0, -5.0]),                    # (s+2)/((s-1)(s+5)): P = 1
    control.tf([3.0, 1.5], [1.0, 0.2, 4.0]) * control.tf([1.0], [1.0, 10.0]),  # resonant
])
@pytest.mark.parametrize("k", [0.5, 2.0, 9.0, 40.0])
def test_encirclements_give_the_closed_loop_poles_by_the_nyquist_criterion(loop, k):
    loop = k * loop
    ny = loci.nyquist_data(loop, None, omega=np.logspace(-4, 5, 20000))
    z = int(np.sum(analysis.closed_loop_poles(loop).real > 0))
    assert ny.closed_unstable == z


@pytest.mark.parametrize("gain", [1.0, 12.0, 300.0, 5000.0])
def test_encirclements_of_the_lead_lag_loops_continuous_and_sampled(gain):
    ctrl = LeadLag(gain=gain)
    loop = analysis.continuous_loop(PLANT, ctrl)
    loop_d = analysis.discrete_loop(PLANT, ctrl)
    ny = loci.nyquist_data(loop, loop_d)
    assert ny.closed_unstable == int(np.sum(analysis.closed_loop_poles(loop).real > 0))
    assert ny.closed_unstable_d == int(np.sum(np.abs(analysis.closed_loop_poles(loop_d)) > 1))
    # the distance from -1 is 1 / max|S| on the same grid
    s_db = analysis.sensitivity(loop, ny.omega_rad_s)
    assert ny.modulus_margin == pytest.approx(10 ** (-np.max(s_db) / 20), rel=1e-9)


def test_some_gain_destabilizes_the_sampled_loop_and_the_count_says_so():
    ny = loci.nyquist_data(analysis.continuous_loop(PLANT, LeadLag(gain=5000.0)),
                           analysis.discrete_loop(PLANT, LeadLag(gain=5000.0)))
    assert ny.closed_unstable_d >= 1 and ny.closed_unstable == 0


def test_lq_pole_paths_pass_through_the_design():
    servo = LQServo()
    paths = loci.lq_pole_paths(servo, PLANT, n=5)
    d = servo.design(PLANT)
    np.testing.assert_allclose(np.sort_complex(paths.feedback_now),
                               np.sort_complex(d.state_feedback_poles))
    assert paths.feedback.shape[0] == paths.r_values.size > 0
    assert paths.estimator.shape[0] == paths.xi_values.size > 0
    at = dataclasses.replace(servo, r=float(paths.r_values[2])).design(PLANT)
    np.testing.assert_allclose(paths.feedback[2], np.sort_complex(at.state_feedback_poles))
    assert np.all(paths.feedback.real < 0) and np.all(paths.estimator.real < 0)


def test_lq_poles_depend_on_the_weight_ratios_only():
    """What the LQ pole map's title says: scaling Q with R, or Theta with Xi, moves no pole."""
    s, p = LQServo(), QuarterCar()
    d0 = s.design(p)
    d1 = dataclasses.replace(s, q=tuple(3.0 * x for x in s.q), r=3.0 * s.r,
                             xi=5.0 * s.xi, theta=5.0 * s.theta).design(p)
    np.testing.assert_allclose(np.sort_complex(d1.state_feedback_poles),
                               np.sort_complex(d0.state_feedback_poles), rtol=1e-6)
    np.testing.assert_allclose(np.sort_complex(d1.observer_poles),
                               np.sort_complex(d0.observer_poles), rtol=1e-6)
