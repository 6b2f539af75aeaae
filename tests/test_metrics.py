"""Metrics on synthetic signals with known answers."""
import math

import numpy as np
import pytest
from scipy import signal

from qcar_web.metrics import (
    FS_REL_TOL,
    WK_BAND_HZ,
    WK_MIN_FS_HZ,
    WK_TRANSITION_HZ,
    Metrics,
    SteadyWindows,
    attenuation_pct,
    dynamic_tire_load_n,
    max_abs,
    peak_to_peak,
    phase_current_stats,
    rms,
    steady_figures,
    steady_window,
    steady_windows,
    summarize,
    suspension_travel,
    wk_analog,
    wk_deviation,
    wk_filter,
    wk_rate_problem,
    wk_tolerance,
    wk_weighted_rms,
)

DT = 1e-3
FS = 1.0 / DT

#: ISO 2631-1:1997 Table 3, Wk weighting factors (x 1000 in the standard).
WK_TABLE = {0.5: 0.418, 1.0: 0.482, 1.25: 0.484, 2.0: 0.531, 2.5: 0.631, 4.0: 0.967,
            5.0: 1.039, 6.3: 1.054, 8.0: 1.036, 10.0: 0.988, 12.5: 0.902, 16.0: 0.768,
            20.0: 0.636, 31.5: 0.405, 50.0: 0.246}


def _onoff(amp_on=0.12, amp_off=0.5, f=3.5, t_on=6.0, t_off=6.0, on_first=True):
    t = np.arange(0.0, t_on + t_off, DT)
    on = t < t_on if on_first else t >= t_off
    v = np.where(on, amp_on, amp_off) * np.sin(2 * np.pi * f * t)
    return t, v, on


def test_sine_p2p_rms():
    t = np.arange(0.0, 2.0, DT)
    x = 0.7 * np.sin(2 * np.pi * 5.0 * t) + 0.1
    assert peak_to_peak(x) == pytest.approx(1.4, rel=1e-6)
    assert rms(x - 0.1) == pytest.approx(0.7 / math.sqrt(2), rel=1e-9)
    assert rms(x) == pytest.approx(math.sqrt(0.7 ** 2 / 2 + 0.01), rel=1e-9)
    assert max_abs(x) == pytest.approx(0.8, rel=1e-6)
    with pytest.raises(ValueError, match="NaN or infinite"):
        rms([1.0, np.nan])
    with pytest.raises(ValueError, match="empty"):
        peak_to_peak([])


def test_steady_window_long_and_short_segments():
    t = np.arange(0.0, 10.0, DT)
    on = t < 6.0                       # 6 s on, then 4 s off
    w = steady_window(t, on, 2.0)
    assert (w.stop - w.start) == 2000 and w.stop == 6000 and on[w].all()
    off = steady_window(t, ~on, 2.0)   # exactly 2 * window long -> last window_s
    assert off.stop == t.size and (off.stop - off.start) == 2000
    short = steady_window(t, (t >= 1.0) & (t < 3.0), 2.0)  # 2 s < 4 s: last half
    assert (short.start, short.stop) == (2000, 3000)
    # the last of several on segments is used
    mask = ((t >= 1) & (t < 2)) | ((t >= 5) & (t < 9))
    w2 = steady_window(t, mask, 1.0)
    assert (w2.start, w2.stop) == (8000, 9000)
    with pytest.raises(ValueError, match="never true"):
        steady_window(t, np.zeros_like(t, bool))
    with pytest.raises(ValueError, match="window_s"):
        steady_window(t, on, 0.0)


def _window_or_none(t, mask, window_s):
    try:
        return steady_window(t, mask, window_s)
    except ValueError:
        return None


@pytest.mark.parametrize("mask_of", [
    lambda t: t < 6.0,                                   # on, then off
    lambda t: t >= 3.0,                                  # off, then on
    lambda t: ((t >= 1) & (t < 2)) | ((t >= 5) & (t < 9)),  # several on segments
    lambda t: np.ones_like(t, bool),                     # never off
    lambda t: np.zeros_like(t, bool),                    # never on
    lambda t: t < 0.0025,                                # on for 3 samples: too short
    lambda t: (t >= 0.002) & (t < 0.006),                # on for 4 samples: just enough
])
@pytest.mark.parametrize("window_s", [2.0, 0.7])
def test_steady_windows_are_steady_window_s_own(mask_of, window_s):
    """Both windows at once are exactly the two steady_window calls (None where that one
    refuses), and the window the per-window figures use follows the on -> off -> all rule."""
    t = np.arange(0.0, 10.0, DT)
    on = mask_of(t)
    sw = steady_windows(t, on, window_s)
    assert sw.on == _window_or_none(t, on, window_s)
    assert sw.off == _window_or_none(t, ~on, window_s)
    expected = (("on", sw.on) if sw.on is not None else ("off", sw.off) if sw.off is not None
                else ("all", slice(0, t.size)))
    assert (sw.which, sw.window) == expected


def test_steady_windows_refuse_what_steady_window_refuses():
    t = np.arange(0.0, 1.0, DT)
    on = t < 0.5
    with pytest.raises(ValueError, match="window_s"):
        steady_windows(t, on, 0.0)
    with pytest.raises(ValueError, match="fixed rate"):
        steady_windows(t ** 2, on)
    with pytest.raises(ValueError, match="shape"):
        steady_windows(t, on[:-1])
    with pytest.raises(ValueError, match="two samples"):
        steady_windows(t[:1], on[:1])


def test_figures_over_given_windows_equal_the_ones_found_and_misfits_are_refused():
    t, v, on = _onoff()
    i3 = np.column_stack([np.sin(2 * np.pi * 3.5 * t + k) * 3.0 for k in range(3)])
    sw = steady_windows(t, on)
    assert steady_figures(t, v, i3, on, 2.5, windows=sw) == steady_figures(t, v, i3, on, 2.5)
    args = (t, v, v, v, v, v, i3, on, 2.5)
    assert (summarize(*args, kw=156.0, cw=50.0, windows=sw)
            == summarize(*args, kw=156.0, cw=50.0))
    misfit = SteadyWindows(on=slice(0, t.size + 5), off=None, which="on",
                           window=slice(0, t.size + 5))
    with pytest.raises(ValueError, match="do not fit"):
        steady_figures(t, v, i3, on, 2.5, windows=misfit)
    with pytest.raises(ValueError, match="SteadyWindows"):
        steady_figures(t, v, i3, on, 2.5, windows=(slice(0, 5), None))


@pytest.mark.parametrize("on_first", [True, False])
def test_attenuation_thesis_example(on_first):
    t, v, on = _onoff(on_first=on_first)       # p2p 0.24 on, 1.0 off
    assert attenuation_pct(t, v, on) == pytest.approx(76.0, abs=0.01)


def test_attenuation_ignores_switching_transient():
    t, v, on = _onoff()
    v = v + np.where((t > 6.0) & (t < 7.0), 5.0 * np.exp(-(t - 6.0) * 10), 0.0)
    assert attenuation_pct(t, v, on) == pytest.approx(76.0, abs=0.01)


def test_attenuation_errors_name_the_missing_segment():
    t, v, on = _onoff()
    with pytest.raises(ValueError, match="no controller-off"):
        attenuation_pct(t, v, np.ones_like(on))
    with pytest.raises(ValueError, match="no controller-on"):
        attenuation_pct(t, v, np.zeros_like(on))
    with pytest.raises(ValueError, match="off is 0"):
        attenuation_pct(t, np.where(on, v, 0.0), on)
    with pytest.raises(ValueError, match="same length"):
        attenuation_pct(t, v[:-1], on)


def test_wk_analog_matches_iso_table():
    f = np.array(list(WK_TABLE))
    np.testing.assert_allclose(wk_analog(f), list(WK_TABLE.values()), rtol=0.005)


@pytest.mark.parametrize("f_hz", [1.0, 2.0, 4.0, 5.0, 8.0, 10.0, 16.0])
def test_wk_weighted_rms_of_sinusoids(f_hz):
    t = np.arange(0.0, 30.0, DT)
    a = 2.0 * math.sqrt(2) * np.sin(2 * np.pi * f_hz * t)  # RMS 2 m/s^2
    aw = wk_weighted_rms(a, FS, discard_s=10.0)
    assert aw == pytest.approx(2.0 * WK_TABLE[f_hz], rel=0.02)


@pytest.mark.parametrize("fs", [WK_MIN_FS_HZ, 1000.0, 5000.0])
def test_wk_digital_response(fs):
    f = np.array([0.5, 1.0, 2.0, 4.0, 8.0, 16.0])
    _, h = signal.sosfreqz(wk_filter(fs), worN=f, fs=fs)
    np.testing.assert_allclose(np.abs(h), [WK_TABLE[x] for x in f], rtol=0.02)
    with pytest.raises(ValueError, match="fs_hz"):
        wk_filter(100.0)


#: Dense log grid over the band the weighting is used for, with the transition ft3 on it.
BAND_F_HZ = np.unique(np.concatenate([np.geomspace(*WK_BAND_HZ, 4001), [WK_TRANSITION_HZ[2]]]))


def _worst_margin(fs):
    """Smallest distance of the digital Wk's deviation to an ISO 8041-1 limit over the band
    (negative = outside)."""
    dev = wk_deviation(fs, BAND_F_HZ)
    lower, upper = wk_tolerance(BAND_F_HZ)
    return float(min(np.min(dev - lower), np.min(upper - dev)))


def test_wk_tolerance_regions():
    """ISO 8041-1:2017 Table 5 read across the Table 4 corners of Wk."""
    ft1, ft2, ft3, ft4 = WK_TRANSITION_HZ
    assert (ft1, ft2, ft3, ft4) == pytest.approx((0.2512, 0.631, 63.1, 158.5), rel=1e-3)
    lower, upper = wk_tolerance([0.2, 0.5, ft2, 16.0, ft3, 80.0, 200.0])
    np.testing.assert_allclose(lower, [-1.0, -0.21, -0.11, -0.11, -0.11, -0.21, -1.0])
    np.testing.assert_allclose(upper, [0.26, 0.26, 0.12, 0.12, 0.12, 0.26, 0.26])


def test_wk_floor_is_within_iso_8041_and_chosen_by_measurement():
    """At the floor the digital Wk meets the tolerance over 0.5-80 Hz; the lowest rate that
    does (found by root-finding on the measured deviation) lies between 250 Hz, which fails,
    and the floor."""
    assert _worst_margin(WK_MIN_FS_HZ) > 0.0
    assert _worst_margin(250.0) < 0.0
    assert wk_deviation(250.0, [80.0])[0] < -0.21        # about -2.7 dB at 80 Hz
    from scipy.optimize import brentq
    lowest = brentq(_worst_margin, 250.0, WK_MIN_FS_HZ, xtol=1e-3)
    assert 250.0 < lowest < WK_MIN_FS_HZ
    # the error only shrinks as the rate rises (the bilinear map's compression near Nyquist)
    margins = [_worst_margin(fs) for fs in (WK_MIN_FS_HZ, 500.0, 1000.0, 5000.0)]
    assert margins == sorted(margins)


def test_wk_refuses_a_rate_just_below_the_floor_and_says_why():
    below = WK_MIN_FS_HZ * (1.0 - 100 * FS_REL_TOL)
    with pytest.raises(ValueError, match=r"fs_hz = .* Hz is below 300 Hz.*ISO 8041-1"):
        wk_filter(below)
    assert "dt_s <=" in wk_rate_problem(below)
    with pytest.raises(ValueError, match="fs_hz"):
        wk_rate_problem(0.0)


def test_wk_rate_compared_with_slack_not_rounding():
    """A rate from a sampled time vector carries rounding (1/0.004 = 249.99999...): the floor is
    compared with a relative slack, so the floor's own period is accepted."""
    t = np.arange(0, 2000) * (1.0 / WK_MIN_FS_HZ)
    fs = 1.0 / float(np.median(np.diff(t)))
    assert wk_rate_problem(fs) is None
    assert wk_filter(fs).shape == (4, 6)
    assert wk_rate_problem(WK_MIN_FS_HZ * (1.0 - 0.1 * FS_REL_TOL)) is None


def test_summarize_below_the_wk_floor_reports_it_unavailable():
    """At 250 Hz every figure but the Wk one is computed; that one is None with the reason."""
    t = np.arange(0.0, 12.0, 4e-3)
    on = t < 6.0
    w = 2 * np.pi * 3.5
    amp = np.where(on, 0.12, 0.5)
    v = amp * np.sin(w * t)
    i = np.stack([np.where(on, 3.0, 0.0) * np.sin(w * t - k * 2 * np.pi / 3)
                  for k in range(3)], axis=1)
    m = summarize(t, v, amp * w * np.cos(w * t), 0.004 * np.sin(w * t),
                  0.002 * np.sin(w * t), 0.002 * w * np.cos(w * t), i, on, 4.0,
                  kw=156.0, cw=50.0)
    assert m.acc_wk_rms_m_s2 is None and "below 300 Hz" in m.acc_wk_unavailable
    assert m.attenuation_pct == pytest.approx(76.0, abs=0.05)
    assert m.acc_rms_m_s2 == pytest.approx(0.12 * w / math.sqrt(2), rel=1e-3)
    for name, val in vars(m).items():
        if name not in ("acc_wk_rms_m_s2", "acc_wk_unavailable", "window"):
            assert val is not None, name


def test_summarize_short_segments_give_none_not_an_error():
    """Segments under 4 samples give no p2p/attenuation; the window falls back to the record."""
    t = np.arange(5) * 1e-2
    on = t < 0.025                                   # 3 samples on, 2 off
    z = np.zeros(5)
    m = summarize(t, np.sin(t), z, z, z, z, np.zeros((5, 3)), on, 4.0, kw=156.0, cw=50.0)
    assert m.window == "all" and m.attenuation_pct is None
    assert m.v_p2p_on_m_s is None and m.v_p2p_off_m_s is None
    assert (m.window_t0_s, m.window_t1_s) == pytest.approx((0.0, 0.04))


def test_dynamic_tire_load_and_travel():
    d = np.array([0.01, -0.02, 0.0])
    r = np.array([0.1, 0.0, -0.2])
    np.testing.assert_allclose(dynamic_tire_load_n(d, r, kw=156.0, cw=50.0),
                               [-(1.56 + 5.0), 3.12, 10.0])
    t = np.arange(0.0, 1.0, DT)
    s = suspension_travel(0.004 * np.sin(2 * np.pi * 4 * t) - 0.001)
    assert s["p2p_m"] == pytest.approx(0.008, rel=2e-4)     # sampled peaks, 1 kHz
    assert s["max_abs_m"] == pytest.approx(0.005, rel=2e-4)
    assert s["rms_m"] == pytest.approx(math.sqrt(0.004 ** 2 / 2 + 0.001 ** 2), rel=1e-6)
    with pytest.raises(ValueError, match="kw"):
        dynamic_tire_load_n(d, r, kw=-1.0, cw=50.0)


def test_phase_current_stats_clipped_sines():
    theta = np.linspace(0.0, 2 * np.pi, 200_000, endpoint=False)
    amp, lim = 5.0, 4.5
    c = lim / amp                                     # > sin 60 deg: arcs do not overlap
    i3 = np.stack([np.clip(amp * np.sin(theta - k * 2 * np.pi / 3), -lim, lim)
                   for k in range(3)], axis=1)
    st = phase_current_stats(i3, lim, tol_a=0.0)
    one_phase = 1.0 - 2.0 * math.asin(c) / math.pi     # time with |sin| >= c
    assert st.fraction_at_limit == pytest.approx(3.0 * one_phase, abs=1e-4)
    single = i3.copy()
    single[:, 1:] = 0.0
    assert phase_current_stats(single, lim, tol_a=0.0).fraction_at_limit == pytest.approx(
        one_phase, abs=1e-4)
    # the tolerance widens the band: |i| >= lim - tol
    c_tol = (lim - 0.05) / amp
    assert phase_current_stats(single, lim, tol_a=0.05).fraction_at_limit == pytest.approx(
        1.0 - 2.0 * math.asin(c_tol) / math.pi, abs=1e-4)
    assert st.peak_a == pytest.approx(lim) and st.peak_phase_a[2] == pytest.approx(lim)
    # unclipped: RMS per phase amp / sqrt 2, overall the same
    free = phase_current_stats(amp * np.stack([np.sin(theta - k * 2 * np.pi / 3)
                                               for k in range(3)], axis=1), 10.0)
    np.testing.assert_allclose(free.rms_phase_a, amp / math.sqrt(2), rtol=1e-6)
    assert free.rms_a == pytest.approx(amp / math.sqrt(2), rel=1e-6)
    assert free.fraction_at_limit == 0.0
    # per-phase limits: phase C (4.57 A D/A limit) alone
    perph = phase_current_stats(i3, [6.0, 6.0, 4.5], tol_a=0.0)
    assert perph.fraction_at_limit == pytest.approx(one_phase, abs=1e-4)
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        phase_current_stats(i3[:, :2], lim)
    with pytest.raises(ValueError, match=r"limit_a\[0\]"):
        phase_current_stats(i3, 0.0)


def _run(on_mask_fn):
    t = np.arange(0.0, 12.0, DT)
    on = on_mask_fn(t)
    w = 2 * np.pi * 3.5
    amp = np.where(on, 0.12, 0.5)
    v = amp * np.sin(w * t)
    acc = amp * w * np.cos(w * t)
    defl = 0.004 * np.sin(w * t)
    tire = 0.002 * np.sin(w * t)
    tire_rate = 0.002 * w * np.cos(w * t)
    i = np.stack([np.where(on, 3.0, 0.0) * np.sin(w * t - k * 2 * np.pi / 3)
                  for k in range(3)], axis=1)
    return t, v, acc, defl, tire, tire_rate, i, on


def test_summarize_on_off_run():
    t, v, acc, defl, tire, rate, i, on = _run(lambda t: t < 6.0)
    m = summarize(t, v, acc, defl, tire, rate, i, on, 4.0, kw=156.0, cw=50.0)
    assert isinstance(m, Metrics) and m.window == "on"
    assert m.attenuation_pct == pytest.approx(76.0, abs=0.01)
    assert m.v_p2p_on_m_s == pytest.approx(0.24, rel=1e-3)
    assert m.v_p2p_off_m_s == pytest.approx(1.0, rel=1e-3)
    assert (m.window_t0_s, m.window_t1_s) == pytest.approx((4.0, 5.999))
    w = 2 * np.pi * 3.5
    assert m.acc_rms_m_s2 == pytest.approx(0.12 * w / math.sqrt(2), rel=1e-3)
    # Wk at 3.5 Hz between the table's 3.15 Hz (0.804) and 4 Hz (0.967) values
    assert 0.804 < m.acc_wk_rms_m_s2 / m.acc_rms_m_s2 < 0.967
    assert m.acc_wk_rms_m_s2 / m.acc_rms_m_s2 == pytest.approx(wk_analog(3.5), rel=0.02)
    assert m.travel_p2p_m == pytest.approx(0.008, rel=1e-3)
    load_amp = 0.002 * math.hypot(156.0, 50.0 * w)
    assert m.tire_load_rms_n == pytest.approx(load_amp / math.sqrt(2), rel=1e-3)
    assert m.current_rms_a == pytest.approx(3.0 / math.sqrt(2), rel=1e-3)
    assert m.fraction_at_limit == 0.0
    assert m.acc_wk_unavailable == ""
    for name, val in vars(m).items():
        if isinstance(val, float):
            assert math.isfinite(val), name


def test_summarize_without_off_or_on_segment():
    args = _run(lambda t: np.ones_like(t, bool))
    m = summarize(*args, 4.0, kw=156.0, cw=50.0)
    assert m.window == "on" and m.attenuation_pct is None and m.v_p2p_off_m_s is None
    assert m.v_p2p_m_s == pytest.approx(0.24, rel=1e-3)
    args = _run(lambda t: np.zeros_like(t, bool))
    m = summarize(*args, 4.0, kw=156.0, cw=50.0)
    assert m.window == "off" and m.attenuation_pct is None and m.v_p2p_on_m_s is None
    assert m.v_p2p_m_s == pytest.approx(1.0, rel=1e-3)
    assert m.current_peak_a == 0.0


def test_phase_current_stats_per_phase_are_numpy_s_axis_reductions():
    """The column-by-column peaks and at-limit test give numpy's axis reductions' numbers
    exactly (a maximum and an "or" do not round), per-phase limits included."""
    rng = np.random.default_rng(4)
    i3 = rng.normal(0.0, 2.0, (3001, 3))
    lim = np.array([3.1, 2.7, 4.2])
    st = phase_current_stats(i3, lim, tol_a=0.05)
    mag = np.abs(i3)
    assert st.peak_phase_a == tuple(float(x) for x in mag.max(axis=0))
    assert st.fraction_at_limit == float(np.mean(np.any(mag >= lim - 0.05, axis=1)))
    assert 0.0 < st.fraction_at_limit < 1.0


def test_steady_figures_are_summarize_s_own():
    """The readout's subset gives exactly what the full summary gives, on and off the cam."""
    import qcar_web as qw
    for kw in ({}, {"road": qw.BumpRoad()}, {"switch_off_s": 10.0}):
        res = qw.simulate(qw.LeadLag(), duration_s=10.0, **kw)
        full, part = res.metrics(), res.steady_figures()
        assert part.attenuation_pct == full.attenuation_pct
        assert part.current_peak_a == full.current_peak_a
        assert part.fraction_at_limit == full.fraction_at_limit
