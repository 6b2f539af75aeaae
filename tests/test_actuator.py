import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qcar_web.actuator import Actuator, drive, forward_park, inverse_park

ACT = Actuator()
forces = st.floats(-200, 200, allow_nan=False)
positions = st.floats(-0.1, 0.1, allow_nan=False)
#: No per-example wall-clock deadline: speed is measured in benchmarks, never asserted here.
NO_DEADLINE = settings(deadline=None)


@NO_DEADLINE
@given(forces, positions)
def test_phase_currents_sum_to_zero(f, z):
    i = inverse_park(f, z)
    assert abs(i.sum()) <= 1e-12 * max(1.0, abs(f))


@NO_DEADLINE
@given(st.floats(-10, 10, allow_nan=False), positions)
def test_forward_after_inverse_is_identity(f, z):
    assert forward_park(inverse_park(f, z), z) == pytest.approx(f, abs=1e-12)


def test_peak_phase_current_bound():
    z = np.linspace(-0.1, 0.1, 2001)
    i = inverse_park(np.ones_like(z), z)
    assert np.max(np.abs(i)) <= 2 * ACT.c_inv_a_per_n + 1e-12
    assert np.max(np.abs(i)) == pytest.approx(2 * ACT.c_inv_a_per_n, rel=1e-4)


@settings(max_examples=300, deadline=None)
@given(forces, positions)
def test_limits_respected_and_force_from_clipped_currents(f, z):
    f_lim, v, i, f_out = drive(f, z)
    assert np.all(np.abs(v) <= ACT.dac_limit_v + 1e-12)
    assert np.all(np.abs(i) <= ACT.amp_limit_a + 1e-12)
    assert np.all(np.abs(i) <= ACT.design_limit_a + 1e-3)   # design limit binds first
    assert abs(i[..., 2]) <= 10.0 * 0.457 + 1e-12          # phase C's D/A ceiling
    # the force is what the clipped currents give, never more than asked
    assert f_out == pytest.approx(forward_park(i, z))
    assert abs(f_out) <= abs(f) + 1e-3
    assert abs(f_lim) <= abs(f) + 1e-12


def test_design_limit_scales_whole_current_set():
    f_lim, _, i, _ = drive(100.0, 0.0)
    # at z = 0 phase A carries 2 C f: the scale is 4 A / (2 C 100 N)
    assert f_lim == pytest.approx(4.0 / (2 * ACT.c_inv_a_per_n))
    assert np.max(np.abs(i)) == pytest.approx(4.0, abs=2e-3)


def test_phase_c_dac_clips_alone_when_design_limit_raised():
    act = Actuator(design_limit_a=6.0)
    z = (np.pi / 3) / act.gamma_rad_per_m          # phase C carries the largest share, 2 C f
    f = 5.0 / (2 * act.c_inv_a_per_n)               # asks 5 A of phase C, 2.5 A of A and B
    i_cmd = inverse_park(f, z, act)
    assert abs(i_cmd[2]) == pytest.approx(5.0)
    _, v, i, f_out = drive(f, z, act)
    assert abs(v[2]) == pytest.approx(10.0)
    assert abs(i[2]) == pytest.approx(4.57, abs=1e-6)
    np.testing.assert_allclose(np.abs(i[:2]), 2.5, atol=2e-4)  # A and B untouched (to the D/A step)
    assert abs(f_out) < abs(f)                       # the distorted set gives less force
    assert abs(i.sum()) > 0.1                        # and no longer sums to zero


def test_ideal_drive_has_no_limits():
    _, _, i, f_out = drive(500.0, 0.01, limits=False)
    assert f_out == 500.0 and np.max(np.abs(i)) > 6.0


@pytest.mark.parametrize("kw, value", [("c_inv_a_per_n", 0.0), ("design_limit_a", -4.0),
                                       ("amp_limit_a", float("nan")), ("pitch_m", 0.0)])
def test_bad_parameters_raise(kw, value):
    with pytest.raises(ValueError, match=kw):
        Actuator(**{kw: value})


def test_phase_limits_are_the_lowest_of_design_d_a_and_amplifier():
    act = Actuator(design_limit_a=6.0)
    np.testing.assert_allclose(act.phase_limits_a(), [5.12, 5.23, 4.57])
    np.testing.assert_allclose(act.phase_limits_a(hardware=False), [6.0, 6.0, 6.0])
    np.testing.assert_allclose(Actuator().phase_limits_a(), [4.0, 4.0, 4.0])


def test_time_at_the_limit_counts_the_d_a_caps_on_the_bed():
    """With 6 A allowed the D/A clips phase C at 4.57 A: those samples are at the limit."""
    import qcar_web as qw
    act = Actuator(design_limit_a=6.0)
    res = qw.simulate(qw.SlidingMode(), actuator=act)
    caps = act.phase_limits_a()
    at = np.any(np.abs(res.phase_currents) >= caps - 1e-3, axis=1)
    w = qw.metrics.steady_window(res.t, res.controller_on)
    assert at[w].mean() > 0.5
    assert res.metrics().fraction_at_limit == pytest.approx(at[w].mean())


def test_amplifier_gains_given_as_a_list_make_the_same_actuator():
    a, b = Actuator(amp_gains_a_per_v=[0.5, 0.6, 0.7]), Actuator(amp_gains_a_per_v=(0.5, 0.6, 0.7))
    assert a == b and np.array_equal(a.kernel_params(), b.kernel_params())
