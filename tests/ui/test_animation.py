"""The car in motion's data: decimated, quantized, faithful to the run, small."""
import json

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.ui import animation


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
