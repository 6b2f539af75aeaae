"""Road inputs: exact derivatives, shapes, ISO 8608 spectrum, reproducibility, validation."""
import itertools
import json

import numpy as np
import pytest
from scipy import signal

from qcar_web.road import (
    CAM_PRESETS,
    CAM_TURNS_HZ,
    ISO8608_GD0_M3,
    BumpRoad,
    CamRoad,
    IsoRoad,
    StepRoad,
    road_from_dict,
)

ROADS = [CamRoad(), CamRoad(5.0, 0.01), BumpRoad(), BumpRoad(-0.03, 0.4, 1.0), StepRoad(),
         StepRoad(0.05, 0.2, 0.1), IsoRoad(), IsoRoad("E", 30.0, seed=3, n_components=50)]


@pytest.mark.parametrize("road", ROADS, ids=lambda r: r.label)
def test_derivative_matches_numerical_differentiation(road):
    dt = 1e-5
    t = np.arange(0.0, 1.5, dt)
    x, xd = road.profile(t)
    assert x.shape == t.shape and xd.shape == t.shape
    num = np.gradient(x, dt)
    scale = max(np.max(np.abs(xd)), 1e-12)
    # central differences: O(dt^2) error; a jump in x or x' (not C1) would fail by far
    assert np.max(np.abs(num[1:-1] - xd[1:-1])) < 1e-3 * scale


def test_cam_values_and_presets():
    r = CamRoad(3.5, 0.03)
    t = np.arange(0.0, 2.0, 1e-3)  # 7 whole periods
    x, xd = r.profile(t)
    assert np.ptp(x) == pytest.approx(0.06, rel=1e-4)
    assert np.max(xd) == pytest.approx(0.03 * 2 * np.pi * 3.5, rel=1e-4)
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(0.03 / np.sqrt(2), rel=1e-3)
    assert CamRoad.from_turns(3).freq_hz == 3.5
    assert CamRoad.from_turns(4.5).freq_hz == 4.0
    assert CamRoad.from_turns(5).freq_hz == 5.0
    assert sorted(CAM_PRESETS.values()) == sorted(CAM_TURNS_HZ.values())
    with pytest.raises(ValueError, match="turns"):
        CamRoad.from_turns(4)


def test_bump_shape():
    r = BumpRoad(0.02, 0.1, 0.5)
    t = np.array([0.0, 0.499, 0.5, 0.525, 0.55, 0.6, 0.7])
    x, xd = r.profile(t)
    np.testing.assert_allclose(x, [0, 0, 0, 0.01, 0.02, 0, 0], atol=1e-12)
    assert xd[3] == pytest.approx(0.01 * 2 * np.pi / 0.1)
    assert xd[0] == xd[-1] == 0.0
    assert abs(xd[4]) < 1e-12


def test_step_shape():
    r = StepRoad(0.01, 0.5, 0.01)
    x, xd = r.profile(np.array([0.4, 0.5, 0.505, 0.51, 3.0]))
    np.testing.assert_allclose(x, [0, 0, 0.005, 0.01, 0.01], atol=1e-12)
    assert xd[2] == pytest.approx(np.pi * 0.01 / (2 * 0.01))
    assert xd[0] == xd[-1] == 0.0


def test_iso_psd_matches_class_in_octave_bands():
    """Welch PSD of the road in the spatial domain vs Gd(n): band powers within +-10 %."""
    road = IsoRoad("C", speed_m_s=10.0, seed=1)
    dx = 0.1                                   # m, Nyquist 5 cycles/m > 2.83
    x_m = np.arange(0.0, 20_000.0, dx)
    z, _ = road.profile(x_m / road.speed_m_s)  # through the time mapping
    f, pxx = signal.welch(z, fs=1.0 / dx, nperseg=2 ** 14)  # df = 6.1e-4 cycles/m
    lo, hi = road.band_cyc_m
    edges = 0.0125 * 2.0 ** np.arange(0, 9)   # octaves 0.0125 .. 3.2
    errs = []
    for a, b in itertools.pairwise(edges):
        if a < 1.5 * lo or b > hi / 1.2:
            continue
        sel = (f >= a) & (f < b)
        measured = np.trapezoid(pxx[sel], f[sel])
        nn = np.linspace(f[sel][0], f[sel][-1], 2001)
        target = np.trapezoid(road.gd_m3(nn), nn)
        errs.append(measured / target - 1.0)
    assert len(errs) >= 5
    assert np.max(np.abs(errs)) < 0.10, errs
    # variance is the exact integral of Gd over the band (cross terms average out)
    assert np.var(z) == pytest.approx(road.variance_m2, rel=0.05)


def test_iso_time_domain_psd_maps_by_speed():
    """In time, G(f) = Gd(f / v) / v: check one octave band at two speeds."""
    for v in (5.0, 20.0):
        road = IsoRoad("B", speed_m_s=v, seed=2)
        fs = 150.0                                       # > 2 * 20 m/s * 2.83 cycles/m
        t = np.arange(0.0, 1000.0, 1 / fs)
        z, _ = road.profile(t)
        f, p = signal.welch(z, fs=fs, nperseg=2 ** 14)
        a, b = 0.2 * v, 0.4 * v                          # 0.2-0.4 cycles/m
        sel = (f >= a) & (f < b)
        measured = np.trapezoid(p[sel], f[sel])
        ff = np.linspace(f[sel][0], f[sel][-1], 2001)
        target = np.trapezoid(road.gd_m3(ff / v) / v, ff)
        assert measured == pytest.approx(target, rel=0.10)


def test_iso_reproducible_and_class_scaling():
    t = np.linspace(0.0, 5.0, 5001)
    a = IsoRoad("C", 10.0, seed=7).profile(t)
    b = IsoRoad("C", 10.0, seed=7).profile(t)
    c = IsoRoad("C", 10.0, seed=8).profile(t)
    d = IsoRoad("D", 10.0, seed=7).profile(t)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[0], c[0])
    np.testing.assert_allclose(d[0], 2.0 * a[0], rtol=1e-12, atol=1e-15)  # 4x PSD
    assert ISO8608_GD0_M3["A"] == 16e-6 and ISO8608_GD0_M3["H"] == pytest.approx(262144e-6)
    assert IsoRoad("c").road_class == "C"


@pytest.mark.parametrize("road", ROADS, ids=lambda r: r.label)
def test_dict_round_trip(road):
    d = json.loads(json.dumps(road.to_dict()))
    back = road_from_dict(d)
    assert back == road
    t = np.linspace(0, 1, 101)
    np.testing.assert_array_equal(back.profile(t)[0], road.profile(t)[0])
    assert isinstance(road.label, str) and road.label


@pytest.mark.parametrize("make, word", [
    (lambda: CamRoad(freq_hz=0.0), "freq_hz"), (lambda: CamRoad(freq_hz=60.0), "freq_hz"),
    (lambda: CamRoad(amplitude_m=-0.01), "amplitude_m"),
    (lambda: CamRoad(freq_hz=float("nan")), "freq_hz"),
    (lambda: BumpRoad(length_s=0.0), "length_s"),
    (lambda: BumpRoad(height_m=0.5), "height_m"), (lambda: StepRoad(rise_s=0.0), "rise_s"),
    (lambda: StepRoad(start_s=-1.0), "start_s"), (lambda: IsoRoad(road_class="Z"), "road_class"),
    (lambda: IsoRoad(speed_m_s=0.1), "speed_m_s"), (lambda: IsoRoad(seed=-1), "seed"),
    (lambda: IsoRoad(seed=1.5), "seed"), (lambda: IsoRoad(n_components=0), "n_components"),
    (lambda: IsoRoad(n_components=2.5), "n_components"),
    (lambda: IsoRoad(band_cyc_m=(2.0, 1.0)), r"band_cyc_m\[1\]"),
    (lambda: IsoRoad(band_cyc_m=(0.0, 1.0)), r"band_cyc_m\[0\]"),
    (lambda: IsoRoad(band_cyc_m=3.0), "band_cyc_m"),
    (lambda: road_from_dict({"kind": "wave"}), "kind"),
    (lambda: road_from_dict({"kind": "cam", "speed": 3}), "speed"),
    (lambda: road_from_dict([1]), "dict"),
    (lambda: CamRoad().profile(np.array([0.0, np.inf])), "finite"),
])
def test_bad_parameters_raise(make, word):
    with pytest.raises(ValueError, match=word):
        make()
