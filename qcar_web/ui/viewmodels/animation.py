"""The car in motion: a run's positions decimated for playback in the browser.

Pure (no Dash).  :func:`animation_data` turns a :class:`qcar_web.simulation.Results` into a
small dict that ``assets/animation.js`` plays without asking the server again: the road
(cam follower) position xr, the wheel (unsprung) position xus = xs - (xs - xus), the body
(sprung) position xs and the motor force F, sampled at :data:`FPS` samples per second of
*simulated* time (the browser interpolates between them: Catmull-Rom, so a 3.5 Hz motion at
60 samples per second is drawn smoothly at any playback speed), quantized to int16
(0.01 mm, 0.1 N) and sent as base64: 10 s of run cost about 6.4 KB.
"""
from __future__ import annotations

import base64
from itertools import pairwise

import numpy as np

from ...metrics import dynamic_tire_load_n
from ...sensors import G_M_S2

#: Samples per second of simulated time sent to the browser.
FPS = 60
#: Quantization steps: positions in units of 10 um (0.01 mm), force in 0.1 N.
POSITION_STEP_M = 1e-5
FORCE_STEP_N = 0.1
_I16 = np.iinfo(np.int16)


def _pack(values: np.ndarray, step: float) -> str:
    q = np.clip(np.rint(np.asarray(values, float) / step), _I16.min, _I16.max)
    return base64.b64encode(q.astype("<i2").tobytes()).decode("ascii")


def unpack(text: str, step: float) -> np.ndarray:
    """The inverse of the packing (for tests and notebooks): base64 int16 -> float array."""
    return np.frombuffer(base64.b64decode(text), dtype="<i2").astype(float) * step


def on_spans(t_s: np.ndarray, on: np.ndarray) -> list[list[float]]:
    """``[[t_start, t_end], ...]`` of the spans where the controller is on, s."""
    on = np.asarray(on, bool)
    if on.size == 0:
        return []
    edges = np.flatnonzero(np.diff(on.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [on.size]])
    return [[float(t_s[a]), float(t_s[min(b, on.size - 1)])]
            for a, b in pairwise(bounds) if on[a]]


def tire_in_tension(res) -> np.ndarray | None:
    """Where the linear tire pulls the wheel down (bool per sample): its dynamic load
    (:func:`qcar_web.metrics.dynamic_tire_load_n`) below minus the static load
    ``(ms + mus) g``, so the contact force is negative and a real wheel would leave the road.
    None when the run has no plant or tire signals."""
    plant = getattr(res, "plant", None)
    try:
        load = dynamic_tire_load_n(res.tire_deflection, res.tire_deflection_rate, plant.kw,
                                   plant.cw if plant.road_input == "eq3" else 0.0)
    except (AttributeError, ValueError):
        return None
    return load < -(plant.ms + plant.mus) * G_M_S2


def animation_data(res, cam_hz: float | None = None, fps: int = FPS) -> dict | None:
    """The run ``res`` for the browser's animation, or None if it has nothing finite to show.

    Returns ``{"fps", "n", "duration_s", "xr", "xus", "xs", "force"}`` (the four signals packed
    as base64 little-endian int16: positions in :data:`POSITION_STEP_M`, force in
    :data:`FORCE_STEP_N`), ``"on"`` (:func:`on_spans`), ``"tension"`` (the spans where the
    tire is in tension, :func:`tire_in_tension`: the drawing says so), ``"cam_hz"`` (the
    cam's frequency, None on other roads: the drawing turns the cam only then), ``"ideal"``.
    """
    t = np.asarray(res.t, float)
    if t.size < 2:
        return None
    xs = np.asarray(res.sprung_position, float)
    xus = xs - np.asarray(res.deflection, float)
    xr = np.asarray(res.road_position, float)
    force = np.asarray(res.force, float)
    if not all(np.all(np.isfinite(a)) for a in (xs, xus, xr, force)):
        return None
    grid = np.arange(0.0, float(t[-1]) + 1e-12, 1.0 / fps)
    out = {"fps": int(fps), "n": int(grid.size), "duration_s": float(t[-1]),
           "on": on_spans(t, res.controller_on), "ideal": bool(res.ideal),
           "tension": [] if (tension := tire_in_tension(res)) is None
           else on_spans(t, tension),
           "cam_hz": None if cam_hz is None else float(cam_hz)}
    for name, sig, step in (("xr", xr, POSITION_STEP_M), ("xus", xus, POSITION_STEP_M),
                            ("xs", xs, POSITION_STEP_M), ("force", force, FORCE_STEP_N)):
        out[name] = _pack(np.interp(grid, t, sig), step)
    return out
