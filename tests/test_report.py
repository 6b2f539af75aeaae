"""The reproduction report: the thesis's numbers out of the model, the JSON shape, the CLI."""
import io
import json
import math
import runpy
import sys
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import report
from qcar_web.__main__ import main


@pytest.fixture(scope="module")
def data():
    return report.reproduce()


def test_eq5_coefficients(data):
    num, den = data["plant"]["num"], data["plant"]["den"]
    np.testing.assert_allclose(num[:3], [0.435, 9.547, 29.79], rtol=2e-3)
    assert num[3] == 0.0                        # the zero at s = 0 is exact
    np.testing.assert_allclose(den, [1.0, 21.95, 1398.0, 1.452e4, 4.531e4], rtol=2e-3)


def test_eq15_gains(data):
    g = data["controllers"]["lq"]["gains"]
    np.testing.assert_allclose(g[1:3], [147.58, -25.7212], rtol=1e-4)
    np.testing.assert_allclose(g[4], 272.5471, rtol=1e-4)
    assert abs(g[0]) < 2e-3 and abs(g[3]) < 1e-3    # Gi and Gr2 near zero, as printed
    assert data["controllers"]["lq"]["integrator_uncontrollable"] is True


def test_eq19_kalman_gain(data):
    np.testing.assert_allclose(data["controllers"]["lq"]["kalman_gain"],
                               [46.9286, 41.9643, -1.6644, -28.9742], rtol=1e-5)


def test_fuzzy_forces(data):
    fz = data["controllers"]["fuzzy"]
    assert fz["force_at_error"]["-0.1"] == pytest.approx(-4.04, abs=0.05)
    assert fz["force_at_error"]["0.1"] == pytest.approx(8.01, abs=0.05)
    assert sorted(fz["fired_at_-0.1"]) == ["NME", "NSE"]


def test_leadlag_crossovers_and_margins(data):
    ll = data["controllers"]["leadlag"]
    lo, hi = ll["crossover_rad_s"]
    assert lo == pytest.approx(10.77, abs=0.05) and hi == pytest.approx(80.77, abs=0.05)
    assert ll["gain_margin_db"] is None                 # unbounded in continuous time
    assert ll["phase_margin_deg"] == pytest.approx(71.0, abs=0.3)
    d = ll["discrete_1khz"]
    assert d["phase_margin_deg"] == pytest.approx(68.7, abs=0.3)
    assert d["gain_margin_db"] == pytest.approx(51.6, abs=0.3)
    assert ll["loop_gain_at_22_rad_s_db"] == pytest.approx(6.4, abs=0.1)
    # the thesis's "56 dB" matches the controller's DC gain, not |L(j22)|
    assert ll["controller_dc_gain_db"] == pytest.approx(56.5, abs=0.1)


def test_json_shape(data):
    text = json.dumps(data, allow_nan=False)          # strict JSON: no NaN / inf
    d = json.loads(text)
    assert set(d["plant"]) >= {"num", "den"}
    want = {"leadlag": {"attenuation_pct", "peak_phase_current_a", "crossover_rad_s",
                        "gain_margin_db", "phase_margin_deg"},
            "lq": {"attenuation_pct", "peak_phase_current_a", "gains", "kalman_gain"},
            "fuzzy": {"attenuation_pct", "peak_phase_current_a", "force_at_error"},
            "smc": {"attenuation_pct", "peak_phase_current_a"},
            # a kind the thesis did not run: its run rows, no thesis figures
            "skyhook": {"attenuation_pct", "peak_phase_current_a"}}
    assert set(d["controllers"]) == set(want)
    for key, keys in want.items():
        assert keys <= set(d["controllers"][key]), key
    assert set(d["controllers"]["fuzzy"]["force_at_error"]) == {"-0.1", "0.1"}
    assert len(d["controllers"]["lq"]["gains"]) == 5
    assert len(d["controllers"]["lq"]["kalman_gain"]) == 4
    assert len(d["controllers"]["leadlag"]["crossover_rad_s"]) == 2
    assert d["thesis"] == {"leadlag": 76, "lq": 70, "fuzzy": 78, "smc": 55}


@pytest.mark.parametrize("key", ["leadlag", "lq", "fuzzy"])
def test_stable_in_ideal_mode_and_attenuating(data, key):
    c = data["controllers"][key]
    ideal = c["runs"]["ideal"]
    assert not ideal["unstable"] and not ideal["diverged"]
    assert ideal["attenuation_pct"] > 10.0
    assert c["attenuation_pct"] > 10.0                 # test-bed mode too
    assert c["peak_phase_current_a"] <= 4.0 + 1e-3     # the design limit holds on the bed


def test_smc_unstable_without_limit_stable_with_it(data):
    smc = data["controllers"]["smc"]
    # equivalent control Ms w1/w2 = 6897 N s/m: sampled pole near 1 - 6897 dt / Ms = -2
    assert smc["equivalent_velocity_gain_n_s_per_m"] == pytest.approx(6897, abs=1)
    assert smc["equivalent_control_max_pole_modulus"] == pytest.approx(2.0, abs=0.01)
    re = [p[0] for p in smc["equivalent_control_poles_1khz"]]
    assert min(re) == pytest.approx(1 - 6897.0 * 1e-3 / 2.299, abs=0.01)
    assert smc["runs"]["ideal"]["diverged"] and smc["attenuation_ideal_pct"] is None
    lim = smc["runs"]["ideal_with_limit"]
    assert not lim["diverged"] and lim["attenuation_pct"] > 10.0
    assert lim["fraction_at_limit"] > 0.9               # it lives at the current limit
    assert smc["attenuation_pct"] > 5.0
    assert smc["runs"]["bed"]["fraction_at_limit"] > 0.9


def test_open_loop_p2p_agrees_with_measured(data):
    # eq. (3) road: the thesis measured 0.88-1.0 m/s with the controller off
    for c in data["controllers"].values():
        assert 0.85 < c["runs"]["bed"]["p2p_off_m_s"] < 1.1


def test_force_at_6a(data):
    a = data["actuator"]
    assert a["force_at_6a_n"] == pytest.approx(6.0 / (2 * 0.1383), rel=1e-9)
    assert a["force_at_6a_n"] < a["thesis_force_at_6a_n"]


def test_library_report_and_dashboard_open_on_the_same_reading(data):
    """One default (issue 24): qw.Actuator(), the report and the dashboard read the thesis as
    printed."""
    from qcar_web import assumptions
    from qcar_web.params import DEFAULTS, scenario_from_params
    assert data["reading"] == {"name": "printed", "label": "as printed"}
    assert "Reading: as printed" in report.format_table(data)
    scen = scenario_from_params(DEFAULTS)
    assert scen.assumptions == assumptions.DEFAULT == "printed"
    assert scen.actuator == qw.Actuator() == assumptions.get("printed").actuator()
    assert report.reading_of_actuator(assumptions.AS_RUN.actuator(4.0))["name"] == "as-run"


def test_eps_sweep():
    eps = [0.002, 0.005, 0.009]
    rows = report.eps_sweep(eps, duration_s=6.0)
    assert [r["eps"] for r in rows] == eps
    for r in rows:
        assert math.isfinite(r["attenuation_pct"]) and r["attenuation_pct"] > 0
        assert r["fraction_at_limit"] > 0.9
        assert 0.0 <= r["fraction_in_band"] < 0.05      # |s| >> eps: the band is rarely entered
        # s follows the 3.5 Hz road: the switch term flips at least at its two zero
        # crossings per period (jumping over a narrow band in one sample)
        assert r["switching_rate_hz"] >= 0.9 * 2 * 3.5
    # a wide guard does regulate less: many samples in the band, less attenuation
    wide = report.eps_sweep([2.0], duration_s=6.0)[0]
    # ... and s now stops inside the band on each crossing: +1 -> 0 -> -1, twice the changes
    assert wide["switching_rate_hz"] >= 0.9 * 4 * 3.5
    assert wide["fraction_in_band"] > rows[-1]["fraction_in_band"]
    assert wide["attenuation_pct"] < rows[0]["attenuation_pct"]
    assert "eps" in report.format_eps_table(rows)


def test_format_table(data):
    text = report.format_table(data)
    for key in ("leadlag", "lq", "fuzzy", "smc", "thesis", "diverged"):
        assert key in text
    assert f"{data['controllers']['leadlag']['attenuation_pct']:.1f}" in text


def test_reproduce_honours_a_custom_controller():
    d = report.reproduce(controllers={"leadlag": qw.LeadLag(gain=6.0)}, duration_s=4.0)
    _, hi = d["controllers"]["leadlag"]["crossover_rad_s"]
    assert hi < 80.0                                   # half the gain: lower upper crossover
    assert set(d["controllers"]) == {"leadlag"}


def test_cli_report_json():
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["report", "--json"])
    assert rc == 0
    d = json.loads(buf.getvalue())
    assert d["thesis"]["fuzzy"] == 78


def test_cli_bench_missing_module(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "qcar_web.tools.bench", None)   # import now fails
    assert main(["bench"]) == 2
    assert "qcar_web.tools.bench" in capsys.readouterr().err


def test_fuzzy_defaults_are_the_fit_of_the_two_stated_forces():
    """Root-finding on F(-0.1) = -4.04 N and F(+0.1) = +8.01 N gives the NMF/PMF peak and the
    PSF widening; the package defaults are that fit to their three decimals."""
    fit = report.fit_fuzzy_defaults()
    tol = 0.5 * 10.0 ** -report.FUZZY_FIT_DECIMALS
    assert fit["max_abs_difference"] <= tol
    for k, v in fit["fitted"].items():
        assert v == pytest.approx(fit["defaults"][k], abs=tol), k
    for e, f_n in report.THESIS_FUZZY_FORCE_N.items():
        assert fit["forces_n"]["fit"][e] == pytest.approx(f_n, abs=1e-9)
        assert fit["forces_n"]["defaults"][e] == pytest.approx(f_n, abs=0.005)   # 2 decimals
    assert fit["fired_at_-0.1"] == ["NME", "NSE"]


def test_fit_fuzzy_defaults_script_runs(capsys):
    script = Path(__file__).resolve().parents[1] / "docs" / "fit_fuzzy_defaults.py"
    with pytest.raises(SystemExit) as exit_info:
        runpy.run_path(str(script), run_name="__main__")
    assert exit_info.value.code == 0
    out = capsys.readouterr().out
    assert "pmf_peak" in out and "psf_widening" in out and "reproduced" in out and "NO" not in out


def _tire_amplitudes_m(res, f_hz=3.5):
    """3.5 Hz amplitudes of the true tire deflection and of the LQ estimate's error, m, over
    the last 2 s on (least squares on sin, cos, offset)."""
    from qcar_web.controllers.lq import TIRE_DEFLECTION_STATE
    w = qw.metrics.steady_window(res.t, res.controller_on)
    t = res.t[w]
    basis = np.column_stack([np.sin(2 * np.pi * f_hz * t), np.cos(2 * np.pi * f_hz * t),
                             np.ones_like(t)])
    true = res.tire_deflection[w]
    err = res.controller_states[w, TIRE_DEFLECTION_STATE] - true
    amp = [np.hypot(*np.linalg.lstsq(basis, x, rcond=None)[0][:2]) for x in (true, err)]
    return float(amp[0]), float(amp[1])


def test_lq_diagnosis_of_reproduction_section_5():
    """REPRODUCTION.md §5: the eq. (16) filter's tire-deflection error is several times the
    true deflection; the attenuation is the same under both road models (nothing measured
    carries the road); the 'plant' option changes H (not G) and with it the result."""
    eq3, eq4 = qw.QuarterCar(), qw.QuarterCar(road_input="eq4")
    lq, lq_plant = qw.LQServo(), qw.LQServo(noise_input="plant")
    r3 = qw.simulate(lq, plant=eq3, ideal=True)
    true_m, err_m = _tire_amplitudes_m(r3)
    assert err_m > 5.0 * true_m
    a3 = r3.attenuation_pct
    a4 = qw.simulate(lq, plant=eq4, ideal=True).attenuation_pct
    assert a4 == pytest.approx(a3, abs=0.01) and a3 < 20.0     # percentage points
    np.testing.assert_array_equal(lq.gains(eq3), lq_plant.gains(eq3))
    assert np.max(np.abs(lq_plant.kalman_gain(eq3) - lq.kalman_gain(eq3))) > 10.0
    np.testing.assert_allclose(lq_plant.kalman_gain(eq4), lq.kalman_gain(eq4), rtol=1e-9)
    rp = qw.simulate(lq_plant, plant=eq3, ideal=True)
    true_p, err_p = _tire_amplitudes_m(rp)
    assert err_p < true_p and rp.attenuation_pct > 3.0 * a3


# --- sliding mode: readings of the guard (REPRODUCTION.md §8) --------------------------------
def test_guard_reading_si_is_the_package_sliding_mode():
    eps = [0.002, 0.009]
    sweep = report.eps_sweep(eps, duration_s=6.0)
    data = report.smc_guard_readings(eps, readings={"si": {}}, modes=("bed",), duration_s=6.0)
    rows = data["si"]["bed"]["rows"]
    assert [r["attenuation_pct"] for r in rows] == [r["attenuation_pct"] for r in sweep]
    assert [r["fraction_in_band"] for r in rows] == [r["fraction_in_band"] for r in sweep]


def test_guard_reading_scale_is_a_wider_band():
    """|c s| <= eps is |s| <= eps / c: one scale scan covers every unit s could have."""
    a = report.smc_guard_readings([0.1], readings={"c": {"surface_scale": 0.5}},
                                  modes=("bed",), duration_s=4.0)["c"]["bed"]["rows"][0]
    b = report.smc_guard_readings([0.2], readings={"si": {}}, modes=("bed",),
                                  duration_s=4.0)["si"]["bed"]["rows"][0]
    assert a["attenuation_pct"] == b["attenuation_pct"]
    assert a["fraction_in_band"] == b["fraction_in_band"]


def test_guard_reading_delay_is_a_shift_register():
    g = report.GuardReading(eps=0.003, delay_eps_s=True)
    lf = g.loop()
    assert g.delay_samples() == 3 and lf.n_states == 12 and lf.eps == 0.0
    m0 = np.array([0.1, -0.2, 0.01, 0.02])
    xc = np.zeros(lf.n_states)
    outs = []
    for k in range(5):
        m = m0 if k == 0 else np.zeros(4)
        outs.append(lf.cc @ xc + lf.dc @ m)
        xc = lf.ac @ xc + lf.bc @ m
    direct = report.GuardReading(eps=0.0).loop().dc @ m0
    np.testing.assert_allclose(outs[3], direct)
    for k in (0, 1, 2, 4):
        np.testing.assert_allclose(outs[k], 0.0)


def test_guard_reading_alpha_in_surface_units_scales_the_switching_force():
    c = report.ACCEL_V_PER_M_S2
    plain = report.GuardReading(surface_scale=c).loop()
    both = report.GuardReading(surface_scale=c, alpha_in_surface_units=True).loop()
    assert both.switch_gain_n == pytest.approx(plain.switch_gain_n / c)
    assert both.switch_gain_n == pytest.approx(21.9, abs=0.05)
    with pytest.raises(ValueError):
        report.GuardReading(surface_scale=0.0)
    with pytest.raises(ValueError):
        report.GuardReading(guard="relay")


def test_thesis_trend_criterion():
    atten = (55, 55, 54.5, 55, 54, 50, 45, 30)
    flat_then_drop = [{"eps": 0.001 * i, "attenuation_pct": a}
                      for i, a in zip(range(2, 10), atten, strict=True)]
    assert report.thesis_trend(flat_then_drop)["reproduces"]
    steady_decline = [{"eps": 0.001 * i, "attenuation_pct": 60 - 4 * i} for i in range(2, 10)]
    assert not report.thesis_trend(steady_decline)["reproduces"]
    assert not report.thesis_trend(flat_then_drop[:3])["reproduces"]


def test_no_documented_reading_reproduces_figs_20_22():
    data = report.smc_guard_readings()
    assert set(data) == set(report.SMC_GUARD_READINGS)
    for entry in data.values():
        for mode in ("bed", "ideal_with_limit"):
            assert not entry[mode]["trend"]["reproduces"]
    text = report.format_guard_readings(data)
    assert "volts (bed)" in text and "thesis trend: no" in text


def test_no_surface_scale_reproduces_figs_20_22():
    rows = report.smc_scale_scan(np.logspace(-4, 0, 9), duration_s=6.0)
    assert len(rows) == 9 and not any(r["reproduces"] for r in rows)
    assert report.format_scale_scan(rows).startswith("bed: 0 of 9 scales reproduce")


def test_format_guard_summary():
    data = report.smc_guard_readings([0.002, 0.009], readings={"si": {}, "position":
                                     report.SMC_GUARD_READINGS["position"][0]},
                                     modes=("bed",), duration_s=4.0)
    text = report.format_guard_summary(data, "bed")
    assert text.splitlines()[0] == "attenuation %, bed"
    assert any(line.startswith("position") and line.endswith("no") for line in text.splitlines())
