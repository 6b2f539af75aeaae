"""The public API of issue 2: shapes, units, schedule, modes, errors."""
import dataclasses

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


def test_steady_windows_are_found_once_and_are_the_metrics_windows(leadlag_run):
    res = leadlag_run
    sw = res.steady_windows
    assert sw is res.steady_windows                       # found once per run
    assert sw == qw.metrics.steady_windows(res.t, res.controller_on)
    assert sw.on == qw.metrics.steady_window(res.t, res.controller_on)
    assert sw.off == qw.metrics.steady_window(res.t, ~res.controller_on)
    m = res.metrics()
    assert (m.window, m.window_t0_s, m.window_t1_s) == (
        "on", float(res.t[sw.on][0]), float(res.t[sw.on][-1]))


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


# --- the guide asymmetry in the derived acceleration ------------------------------------------
ASYM_N_S_PER_M = 20.0


@pytest.fixture(scope="module", params=[(None, True), ("leadlag", False), ("leadlag", True)],
            ids=["open-ideal", "leadlag-bed", "leadlag-ideal"])
def asym_run(request):
    ctrl, ideal = request.param
    return qw.simulate(None if ctrl is None else qw.LeadLag(), ideal=ideal,
                       asymmetry_n_s_per_m=ASYM_N_S_PER_M)


def _spring_half_step(res):
    """(k / 2 Ms) (d[k+1] - d[k]): the sample-start acceleration minus the sample's mean one
    when the forces are held and only the spring term moves (trapezoid on the deflection)."""
    p = res.plant
    return p.k / (2.0 * p.ms) * np.diff(res.deflection)


def _trapezoid_bound(res):
    """Largest error of the trapezoid on the spring term over one sample, m/s^2:
    (k/Ms) h^2/12 max|d''|, with max|d''| taken from second differences (x 2 for its
    variation within a sample)."""
    p, h = res.plant, res.dt_s
    d2_max = np.abs(np.diff(res.deflection, 2)).max() / h ** 2
    return 2.0 * p.k / p.ms * h ** 2 / 12.0 * d2_max


def test_sprung_acceleration_includes_the_guide_force_per_sample(asym_run):
    """Each sample's velocity step of the exact sampled plant is the held-force acceleration
    averaged over the sample: sprung_acceleration minus the spring term's half step."""
    res = asym_run
    assert res.asymmetry_n_s_per_m == ASYM_N_S_PER_M
    h, p = res.dt_s, res.plant
    mean_acc = np.diff(res.sprung_velocity) / h
    err = np.abs(mean_acc - (res.sprung_acceleration[:-1] - _spring_half_step(res)))
    tol = _trapezoid_bound(res)
    guide = res.guide_force[:-1] / p.ms
    assert guide.max() > 100.0 * tol                 # the guide force is far above the tolerance
    assert err.max() <= tol
    without = (-p.k * res.deflection + res.force) / p.ms          # the guide force left out
    assert np.abs(mean_acc - (without[:-1] - _spring_half_step(res))).max() > 50.0 * tol


def test_sprung_acceleration_integrates_to_the_velocity(asym_run):
    """Over the whole run, v0 + sum(a h) equals v up to the spring term's telescoped half
    step (k/Ms)(h/2)|d - d0| and the per-sample trapezoid errors."""
    res = asym_run
    h, p = res.dt_s, res.plant
    v = res.sprung_velocity
    integrated = v[0] + np.concatenate([[0.0], np.cumsum(res.sprung_acceleration[:-1] * h)])
    d = res.deflection
    bound = p.k / p.ms * h / 2.0 * np.abs(d - d[0]).max() + v.size * h * _trapezoid_bound(res)
    assert np.abs(integrated - v).max() <= bound
    assert bound < 0.05 * np.ptp(v)


def test_wk_weighted_acceleration_follows_the_guide_force(asym_run):
    """The reported Wk RMS is that of the acceleration rebuilt from the velocity record, and
    leaving the guide force out (the old figure) overstates it by more than 1 %."""
    res = asym_run
    h, p = res.dt_s, res.plant
    rebuilt = np.diff(res.sprung_velocity) / h + _spring_half_step(res)
    rebuilt = np.append(rebuilt, res.sprung_acceleration[-1])
    on = res.controller_on if res.controller_on.any() else ~res.controller_on
    w = qw.metrics.steady_window(res.t, on)
    fs = 1.0 / h
    m = res.metrics()
    assert m.acc_wk_rms_m_s2 == pytest.approx(
        qw.metrics.rms(qw.metrics.wk_weighted(rebuilt, fs)[w]), rel=1e-3)
    without = (-p.k * res.deflection + res.force) / p.ms
    old = qw.metrics.rms(qw.metrics.wk_weighted(without, fs)[w])
    assert old / m.acc_wk_rms_m_s2 - 1.0 > 0.01


def test_symmetric_guides_add_no_force():
    res = qw.simulate(qw.LeadLag(), duration_s=2.0)
    assert res.asymmetry_n_s_per_m == 0.0 and np.all(res.guide_force == 0.0)
    p = res.plant
    np.testing.assert_array_equal(res.sprung_acceleration,
                                  (-p.k * res.deflection + res.force) / p.ms)
    defaults = {f.name: f.default for f in dataclasses.fields(qw.Results)}
    assert defaults["asymmetry_n_s_per_m"] == 0.0     # older constructions keep working


@pytest.mark.parametrize("dt_s", [4e-3, 1e-2])
def test_metrics_below_the_wk_floor_do_not_raise(dt_s):
    """1/0.004 s rounds to 249.99999 Hz, below the Wk floor: the weighted figure is None with
    the reason, every other figure is computed."""
    m = qw.simulate(qw.LeadLag(), dt_s=dt_s).metrics()
    assert m.acc_wk_rms_m_s2 is None and "ISO 8041-1" in m.acc_wk_unavailable
    assert np.isfinite(m.attenuation_pct) and np.isfinite(m.acc_rms_m_s2)
    assert np.isfinite(m.travel_p2p_m) and np.isfinite(m.current_peak_a)


def test_metrics_at_the_wk_floor_give_the_weighted_figure():
    m = qw.simulate(qw.LeadLag(), dt_s=1.0 / qw.metrics.WK_MIN_FS_HZ).metrics()
    assert np.isfinite(m.acc_wk_rms_m_s2) and m.acc_wk_unavailable == ""


def test_metrics_of_the_shortest_coarsest_run_do_not_raise():
    m = qw.simulate(qw.LeadLag(), dt_s=1e-2, duration_s=0.05).metrics()
    assert m.window == "all" and m.attenuation_pct is None and np.isfinite(m.v_rms_m_s)
