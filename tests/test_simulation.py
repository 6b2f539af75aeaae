"""The public API of issue 2: shapes, units, schedule, modes, errors."""
import numpy as np
import pytest

import qcar_web as qw


@pytest.fixture(scope="module")
def leadlag_run():
    return qw.simulate(qw.LeadLag(), road=qw.CamRoad(freq_hz=3.5, amplitude_m=0.03),
                       plant=qw.QuarterCar(), duration_s=10.0, ideal=False)


def test_public_api_shapes(leadlag_run):
    res = leadlag_run
    n = 10000
    assert res.t.shape == (n,) and res.t[1] - res.t[0] == pytest.approx(1e-3)
    assert res.sprung_velocity.shape == (n,)
    assert res.force.shape == (n,)
    assert res.phase_currents.shape == (n, 3)
    assert res.dac_voltages.shape == (n, 3)
    assert np.isfinite(res.attenuation_pct)
    for arr in (res.state, res.force, res.phase_currents, res.measurements):
        assert np.all(np.isfinite(arr))


def test_schedule_switches_controller_off_half_way(leadlag_run):
    res = leadlag_run
    assert res.controller_on[:5000].all() and not res.controller_on[5000:].any()
    # no control input after switch-off: the LBPMM receives nothing (Fig. 9)
    assert np.all(res.phase_currents[5001:] == 0.0)
    assert np.any(res.phase_currents[:5000] != 0.0)


def test_testbed_limits_hold(leadlag_run):
    res = leadlag_run
    assert np.max(np.abs(res.phase_currents)) <= 4.0 + 1e-3
    assert np.max(np.abs(res.dac_voltages)) <= 10.0
    # the balanced set sums to zero whenever no phase was clipped on its own
    np.testing.assert_allclose(res.phase_currents.sum(axis=1), 0.0, atol=3 * 0.523 * 20 / 2**16)


def test_ideal_mode_is_exact_measurement_and_unlimited():
    res = qw.simulate(qw.LeadLag(), duration_s=4.0, ideal=True)
    np.testing.assert_array_equal(res.measurements[:, 0], res.sprung_velocity)
    np.testing.assert_array_equal(res.force, res.force_command)
    peak = np.max(np.abs(res.phase_currents))
    assert peak > 4.0                                    # the design limit is off
    # balanced to rounding (relative to the currents: the kernel's fastmath may contract)
    np.testing.assert_allclose(res.phase_currents.sum(axis=1), 0.0, atol=1e-13 * peak)


def test_testbed_differs_from_ideal_and_noise_is_seeded():
    a = qw.simulate(qw.LeadLag(), duration_s=2.0, seed=1)
    b = qw.simulate(qw.LeadLag(), duration_s=2.0, seed=1)
    c = qw.simulate(qw.LeadLag(), duration_s=2.0, seed=2)
    np.testing.assert_array_equal(a.sprung_velocity, b.sprung_velocity)
    assert np.any(a.sprung_velocity != c.sprung_velocity)


def test_open_loop_is_controller_none():
    res = qw.simulate(None, duration_s=2.0)
    assert not res.controller_on.any() and np.all(res.force == 0.0)


def test_asymmetry_slows_downward_motion():
    sym = qw.simulate(None, duration_s=6.0, ideal=True).sprung_velocity[3000:]
    asym = qw.simulate(None, duration_s=6.0, ideal=True,
                       asymmetry_n_s_per_m=20.0).sprung_velocity[3000:]
    assert -asym.min() < -sym.min()
    assert asym.max() / -asym.min() > 1.03   # faster upward than downward


def test_every_controller_runs_in_both_modes():
    for cls in qw.CONTROLLERS.values():
        for ideal in (False, True):
            res = qw.simulate(cls(), duration_s=4.0, ideal=ideal, limit_in_ideal=True)
            assert np.isfinite(res.attenuation_pct)


def test_smc_without_any_limit_diverges_and_is_reported():
    res = qw.simulate(qw.SlidingMode(), duration_s=4.0, ideal=True)
    assert res.diverged and res.unstable
    assert np.all(np.isfinite(res.state))
    with pytest.raises(ValueError, match="diverged"):
        _ = res.attenuation_pct


@pytest.mark.parametrize("kwargs, name", [
    (dict(duration_s=0.0), "duration_s"), (dict(duration_s=1e6), "duration_s"),
    (dict(duration_s=float("nan")), "duration_s"), (dict(dt_s=0.5), "dt_s"),
    (dict(switch_off_s=-1.0), "switch_off_s"), (dict(asymmetry_n_s_per_m=-1.0), "asymmetry"),
])
def test_bad_arguments_raise_value_error(kwargs, name):
    with pytest.raises(ValueError, match=name):
        qw.simulate(qw.LeadLag(), **kwargs)


def test_metrics_summary_is_finite(leadlag_run):
    m = leadlag_run.metrics()
    assert m.attenuation_pct == pytest.approx(leadlag_run.attenuation_pct)
    for name in ("acc_rms_m_s2", "acc_wk_rms_m_s2", "travel_p2p_m", "tire_load_rms_n",
                 "current_peak_a", "fraction_at_limit"):
        assert np.isfinite(getattr(m, name))
