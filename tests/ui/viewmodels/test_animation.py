"""The car in motion's data: decimated, quantized, faithful to the run, small."""
import json

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.ui.viewmodels import animation


@pytest.fixture(scope="module")
def run():
    return qw.simulate(qw.LeadLag(), road=qw.CamRoad(freq_hz=3.5, amplitude_m=0.03),
                       duration_s=10.0, ideal=False)


def test_positions_and_force_follow_the_run(run):
    data = animation.animation_data(run, cam_hz=3.5)
    assert data["fps"] == animation.FPS and data["n"] == 600
    grid = np.arange(data["n"]) / data["fps"]
    xs = animation.unpack(data["xs"], animation.POSITION_STEP_M)
    xus = animation.unpack(data["xus"], animation.POSITION_STEP_M)
    xr = animation.unpack(data["xr"], animation.POSITION_STEP_M)
    force = animation.unpack(data["force"], animation.FORCE_STEP_N)
    assert np.max(np.abs(xs - np.interp(grid, run.t, run.sprung_position))) <= 6e-6
    assert np.max(np.abs(xr - 0.03 * np.sin(2 * np.pi * 3.5 * grid))) <= 6e-6 + 1e-4
    # the wheel is the body minus the suspension deflection, the tire sits between it and xr
    assert np.max(np.abs((xus - xr) - np.interp(grid, run.t, run.tire_deflection))) <= 2e-5
    assert np.max(np.abs(force - np.interp(grid, run.t, run.force))) <= 0.051
    assert data["on"] == [[0.0, pytest.approx(5.0, abs=2e-3)]]
    assert data["cam_hz"] == 3.5 and data["duration_s"] == pytest.approx(run.t[-1])


def test_payload_is_small(run):
    data = animation.animation_data(run, cam_hz=3.5)
    assert len(json.dumps(data)) < 8_000      # four int16 channels of 600 samples, base64


def test_nothing_finite_nothing_to_animate(run):
    class Bad:
        t = run.t
        sprung_position = np.full(run.t.shape, np.nan)
        deflection = run.deflection
        road_position = run.road_position
        force = run.force
        controller_on = run.controller_on
        ideal = False
    assert animation.animation_data(Bad()) is None


def test_on_spans():
    t = np.arange(6) * 1.0
    assert animation.on_spans(t, [1, 1, 0, 0, 1, 1]) == [[0.0, 2.0], [4.0, 5.0]]
    assert animation.on_spans(t, [0] * 6) == []


def test_the_tire_in_tension_is_where_its_contact_force_is_negative():
    """Issue 27: the drawing says when the linear tire pulls the wheel down (8 Hz)."""
    from qcar_web.metrics import dynamic_tire_load_n
    from qcar_web.sensors import G_M_S2

    calm = qw.simulate(qw.LeadLag(), road=qw.CamRoad(freq_hz=3.5, amplitude_m=0.03),
                       duration_s=4.0)
    assert animation.animation_data(calm, cam_hz=3.5)["tension"] == []
    fast = qw.simulate(qw.LeadLag(), road=qw.CamRoad(freq_hz=8.0, amplitude_m=0.03),
                       duration_s=4.0)
    p = fast.plant
    contact = (p.ms + p.mus) * G_M_S2 + dynamic_tire_load_n(
        fast.tire_deflection, fast.tire_deflection_rate, p.kw, p.cw)
    mask = animation.tire_in_tension(fast)
    assert mask.any() and np.array_equal(mask, contact < 0)
    spans = animation.animation_data(fast, cam_hz=8.0)["tension"]
    assert spans == animation.on_spans(fast.t, mask)
