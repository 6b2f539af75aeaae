"""The sliding figures on synthetic signals with known answers, and on a real run."""
import numpy as np
import pytest

from qcar_web import sliding
from qcar_web.controllers import SlidingMode
from qcar_web.controllers.smc import high_frequency_fraction, switching_rate_hz
from qcar_web.road import CamRoad
from qcar_web.simulation import simulate


def test_reaching_time_of_a_decaying_surface():
    t = np.arange(0.0, 1.0, 1e-3)
    s = 0.1 * np.exp(-t / 0.05)                      # |s| <= 0.001 from t = 0.05 ln 100
    on = t >= 0.2
    s = np.where(on, 0.1 * np.exp(-(t - 0.2) / 0.05), 0.1)
    assert sliding.reaching_time_s(t, s, 0.001, on) == pytest.approx(0.05 * np.log(100),
                                                                      abs=1e-3)
    assert sliding.reaching_index(s, 0.001, on) == int(np.ceil((0.2 + 0.05 * np.log(100)) / 1e-3))
    assert sliding.reaching_time_s(t, s, 1e-9, on) is None
    assert sliding.reaching_time_s(t, np.zeros_like(t), 0.0, on) == 0.0


def test_fraction_on_surface_of_a_sine():
    t = np.arange(0.0, 1.0, 1e-5)
    s = np.sin(2 * np.pi * 5 * t)
    # |sin| <= 0.5 a third of the time
    assert sliding.fraction_on_surface(s, 0.5) == pytest.approx(1 / 3, abs=1e-4)
    assert sliding.fraction_on_surface([], 0.5) == 0.0


def test_phase_labels_of_a_sine():
    dt = 1e-4
    t = np.arange(0.0, 1.0, dt)
    s = np.sin(2 * np.pi * t)
    ph = sliding.phase_labels(s, 0.5, dt)
    # |s| > 0.5 two thirds of the time, split evenly between moving toward 0 and away from it
    assert np.mean(ph == sliding.SLIDING) == pytest.approx(1 / 3, abs=1e-3)
    assert np.mean(ph == sliding.REACHING) == pytest.approx(1 / 3, abs=1e-3)
    assert np.mean(ph == sliding.LEAVING) == pytest.approx(1 / 3, abs=1e-3)
    k = int(0.3 / dt)                                 # s = 0.95, falling: reaching
    assert ph[k] == sliding.REACHING and ph[int(0.2 / dt)] == sliding.LEAVING
    off = sliding.phase_labels(s, 0.5, dt, on=t < 0.5)
    assert np.all(off[t >= 0.5] == sliding.OFF)


def test_switching_rate_and_chattering_of_known_signals():
    dt = 1e-3
    t = np.arange(0.0, 2.0, dt)
    # a square wave at 10 Hz beyond the band: 20 band changes per second
    s = np.where(np.sin(2 * np.pi * 10 * t + 0.1) > 0, 1.0, -1.0)
    assert switching_rate_hz(s, 0.5, t) == pytest.approx(20.0, rel=0.01)
    f = np.sin(2 * np.pi * 5 * t) + 0.5 * np.sin(2 * np.pi * 200 * t)
    assert high_frequency_fraction(f, dt) == pytest.approx(0.25 / 1.25, abs=1e-6)


def test_at_limit_mask():
    i = np.array([[0.0, 1.0, -4.0], [3.9995, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert sliding.at_limit_mask(i, [4.0, 4.0, 4.0]).tolist() == [True, True, False]
    assert sliding.at_limit_mask(i, [5.0, 5.0, 4.57]).tolist() == [False, False, False]


def test_run_figures_of_the_thesis_design():
    c = SlidingMode()
    res = simulate(c, road=CamRoad(3.5), duration_s=4.0, switch_off_s=2.0)
    fig = sliding.run_figures(c, res)
    s = sliding.surface_signal(c, res.measurements)
    assert s.shape == res.t.shape
    assert fig["reaching_time_s"] == 0.0               # the run starts at rest, s = 0
    for k in ("fraction_on_surface", "hf_force_fraction", "fraction_at_limit"):
        assert 0.0 <= fig[k] <= 1.0
    assert fig["fraction_at_limit"] > 0.5              # the default lives at the limit
    assert fig["switching_rate_hz"] >= 0.0
