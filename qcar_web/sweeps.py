"""Parameter studies: one-parameter sweeps, the road-frequency sweep and an auto-tune.

Pure functions over the backend (no Dash).  Each takes an optional ``progress(done, total)``
callback, called after every run; raising from it (e.g. a cancelled background job) stops
the study.  Runs that cannot be designed, diverge or lose stability are kept in the result
with ``valid = False`` and a reason, never as NaN.
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from .road import CamRoad
from .simulation import simulate

#: Bounded work: at most this many runs in one study.
MAX_RUNS = 400

_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


def with_param(controller, name: str, value):
    """A copy of ``controller`` with one parameter changed; ``"q[1]"`` addresses a tuple item."""
    m = _INDEXED.match(name)
    if m:
        field, idx = m.group(1), int(m.group(2))
        items = list(getattr(controller, field))
        if not 0 <= idx < len(items):
            raise ValueError(f"{name}: index {idx} outside 0..{len(items) - 1}")
        items[idx] = value
        return dataclasses.replace(controller, **{field: tuple(items)})
    if name not in {f.name for f in dataclasses.fields(controller)}:
        raise ValueError(f"{type(controller).__name__} has no parameter {name!r}")
    return dataclasses.replace(controller, **{name: value})


@dataclass(frozen=True)
class Point:
    """One run of a study: attenuation (%), peak phase current (A), time at the limit (0..1)."""

    valid: bool
    attenuation_pct: float
    peak_current_a: float
    fraction_at_limit: float
    reason: str = ""


def evaluate(controller, **sim_kwargs) -> Point:
    """Run one scenario and reduce it to a :class:`Point` (the unit of every study)."""
    try:
        res = simulate(controller, **sim_kwargs)
    except ValueError as exc:
        return Point(False, 0.0, 0.0, 0.0, f"cannot be designed: {exc}")
    if res.diverged:
        return Point(False, 0.0, 0.0, 0.0, f"diverged at t = {res.t[-1]:.2f} s")
    m = res.metrics()
    if m.attenuation_pct is None:
        return Point(False, 0.0, m.current_peak_a, m.fraction_at_limit, "no on/off segments")
    reason = ("linear loop unstable (limit cycle at the current limit)" if res.unstable else "")
    return Point(not res.unstable, float(m.attenuation_pct), float(m.current_peak_a),
                 float(m.fraction_at_limit), reason)


@dataclass(frozen=True)
class Sweep:
    """A one-parameter study: ``values`` and one :class:`Point` per value."""

    parameter: str
    values: np.ndarray
    points: tuple

    def column(self, name: str) -> np.ndarray:
        """``attenuation_pct``, ``peak_current_a`` or ``fraction_at_limit`` as an array."""
        return np.array([getattr(p, name) for p in self.points], dtype=float)

    @property
    def valid(self) -> np.ndarray:
        return np.array([p.valid for p in self.points], dtype=bool)


def _check_size(n: int):
    if not 1 <= n <= MAX_RUNS:
        raise ValueError(f"a study needs 1 to {MAX_RUNS} runs, got {n}")


def sweep(controller, parameter: str, values, progress=None, reduce=None, **sim_kwargs) -> Sweep:
    """Attenuation, peak current and time at the limit as one parameter varies.

    ``parameter`` is a field of the controller (``"eps"``, ``"r"``, ``"gain"``) or a tuple item
    (``"q[1]"``); ``sim_kwargs`` go to :func:`~qcar_web.simulation.simulate`.  ``reduce``
    (default :func:`evaluate`) turns one varied controller and ``sim_kwargs`` into the point
    kept for it, for studies that want more than a :class:`Point` (the report's eps sweep).
    A value the controller refuses becomes an invalid :class:`Point` naming the reason.
    """
    reduce = evaluate if reduce is None else reduce
    values = np.asarray(values, dtype=float).ravel()
    _check_size(values.size)
    points = []
    for i, v in enumerate(values):
        try:
            ctrl = with_param(controller, parameter, float(v))
        except ValueError as exc:
            points.append(Point(False, 0.0, 0.0, 0.0, str(exc)))
        else:
            points.append(reduce(ctrl, **sim_kwargs))
        if progress is not None:
            progress(i + 1, values.size)
    return Sweep(parameter, values, tuple(points))


def frequency_sweep(controllers: dict, freqs_hz, amplitude_m: float = 0.03, progress=None,
                    **sim_kwargs) -> dict:
    """Attenuation against cam frequency for several controllers: ``{key: Sweep}``."""
    freqs = np.asarray(freqs_hz, dtype=float).ravel()
    _check_size(freqs.size * len(controllers))
    total = freqs.size * len(controllers)
    out, done = {}, 0
    for key, ctrl in controllers.items():
        points = []
        for f in freqs:
            try:
                road = CamRoad(freq_hz=float(f), amplitude_m=amplitude_m)
            except ValueError as exc:
                points.append(Point(False, 0.0, 0.0, 0.0, str(exc)))
            else:
                points.append(evaluate(ctrl, road=road, **sim_kwargs))
            done += 1
            if progress is not None:
                progress(done, total)
        out[key] = Sweep("freq_hz", freqs, tuple(points))
    return out


@dataclass(frozen=True)
class TuneResult:
    """Best design found: its parameters, its point, and the evaluations used."""

    controller: object
    parameters: dict
    point: Point
    evaluations: int


def autotune(controller, bounds: dict, current_limit_a: float = 4.0, max_evals: int = 60,
             progress=None, **sim_kwargs) -> TuneResult:
    """Maximize attenuation over ``bounds = {param: (low, high)}`` (positive, searched in log).

    Constraints: the loop stays stable and the peak phase current of an unlimited run
    (ideal mode, no limit at all: what the design asks of the motor) does not exceed
    ``current_limit_a``; violations are penalized.  Nelder-Mead from the current design,
    at most ``max_evals`` runs (bounded work).
    """
    _check_size(max_evals)
    names = list(bounds)
    lo = np.log([bounds[n][0] for n in names])
    hi = np.log([bounds[n][1] for n in names])
    if np.any(~np.isfinite(lo)) or np.any(hi <= lo):
        raise ValueError("autotune bounds must be positive (low, high) pairs with low < high")

    def build(x):
        ctrl = controller
        for n, v in zip(names, np.exp(np.clip(x, lo, hi)), strict=True):
            ctrl = with_param(ctrl, n, float(v))
        return ctrl

    evals = [0]
    best = [None, None, -np.inf]

    def cost(x):
        if evals[0] >= max_evals:
            return 1e6
        evals[0] += 1
        ctrl = build(x)
        p = evaluate(ctrl, **sim_kwargs)
        unlimited = evaluate(ctrl, **{**sim_kwargs, "ideal": True, "limit_in_ideal": False})
        penalty = 0.0 if p.valid else 200.0
        penalty += 50.0 * max(0.0, unlimited.peak_current_a - current_limit_a)
        score = p.attenuation_pct - penalty
        if p.valid and unlimited.peak_current_a <= current_limit_a and score > best[2]:
            best[:] = [ctrl, p, score]
        if progress is not None:
            progress(evals[0], max_evals)
        return -score

    x0 = []
    for n in names:
        m = _INDEXED.match(n)
        v = getattr(controller, m.group(1))[int(m.group(2))] if m else getattr(controller, n)
        x0.append(np.clip(np.log(float(v)), lo[len(x0)], hi[len(x0)]))
    minimize(cost, np.array(x0), method="Nelder-Mead",
             options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 0.05})
    if best[0] is None:
        ctrl = controller
        point = evaluate(ctrl, **sim_kwargs)
    else:
        ctrl, point = best[0], best[1]
    params = {}
    for n in names:
        m = _INDEXED.match(n)
        params[n] = float(getattr(ctrl, m.group(1))[int(m.group(2))] if m else getattr(ctrl, n))
    return TuneResult(ctrl, params, point, evals[0])
