"""Parameter studies: one-parameter sweeps, the road-frequency sweep and an auto-tune.

Pure functions over the backend (no Dash).  Each takes an optional ``progress(done, total)``
callback, called after every run; raising from it (e.g. a cancelled background job) stops
the study.  Runs that cannot be designed, diverge or lose stability are kept in the result
with ``valid = False`` and a reason, never as NaN.
"""
from __future__ import annotations

import dataclasses
import math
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
    """A copy of ``controller`` with one parameter changed; ``"q[1]"`` addresses a tuple item.

    A controller whose fields depend on each other provides ``replaced(**changes)`` (the fuzzy
    controller scales its sets with a domain); the others are copied by
    ``dataclasses.replace``."""
    replace = getattr(controller, "replaced", None)
    if replace is None:
        def replace(**kw):
            return dataclasses.replace(controller, **kw)
    m = _INDEXED.match(name)
    if m:
        field, idx = m.group(1), int(m.group(2))
        items = list(getattr(controller, field))
        if not 0 <= idx < len(items):
            raise ValueError(f"{name}: index {idx} outside 0..{len(items) - 1}")
        items[idx] = value
        return replace(**{field: tuple(items)})
    if name not in {f.name for f in dataclasses.fields(controller)}:
        raise ValueError(f"{type(controller).__name__} has no parameter {name!r}")
    return replace(**{name: value})


@dataclass(frozen=True)
class Point:
    """One run of a study.

    ``attenuation_pct`` (%); ``peak_current_a``: the largest phase current the run reports
    (what the motor draws, after every limit) over the whole run, A; ``fraction_at_limit``:
    the fraction of the steady controller-on window with a phase at its limit (0..1).
    """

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
    peak = float(np.max(np.abs(res.phase_currents))) if res.t.size else 0.0
    if m.attenuation_pct is None:
        return Point(False, 0.0, peak, m.fraction_at_limit, "no on/off segments")
    reason = ("linear loop unstable (limit cycle at the current limit)" if res.unstable else "")
    return Point(not res.unstable, float(m.attenuation_pct), peak,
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


#: Slack on the current constraint, A: the drive's own rounding (D/A step, amplifier gains)
#: lets a clipped phase current exceed the design limit by about 1e-4 A.
CURRENT_TOL_A = 1e-2


@dataclass(frozen=True)
class Constraint:
    """What an auto-tuned design must satisfy, on the run of the chosen scenario.

    ``current_limit_a``: the peak of the phase currents the run reports (what the motor
    actually draws, after every limit, over the whole run) must not exceed it (A, with
    :data:`CURRENT_TOL_A` of slack); ``max_fraction_at_limit``: the fraction of the steady
    controller-on window during which a phase sits at the design limit (0..1); and the
    linear loop must be stable (a valid :class:`Point`).
    """

    current_limit_a: float = 4.0
    max_fraction_at_limit: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.current_limit_a) and self.current_limit_a > 0):
            raise ValueError(f"current_limit_a must be > 0 A, got {self.current_limit_a!r}")
        if not 0.0 <= self.max_fraction_at_limit <= 1.0:
            raise ValueError("max_fraction_at_limit must lie in [0, 1], got "
                             f"{self.max_fraction_at_limit!r}")

    def violation(self, p: Point) -> float:
        """0 when ``p`` satisfies the constraint, else a positive measure of how far off."""
        if not p.valid:
            return math.inf
        return (max(0.0, p.peak_current_a - self.current_limit_a - CURRENT_TOL_A)
                + max(0.0, p.fraction_at_limit - self.max_fraction_at_limit))

    def admits(self, p: Point) -> bool:
        """True when ``p`` is valid (stable) and within both limits."""
        return self.violation(p) == 0.0

    def breaks(self, p: Point) -> str:
        """How ``p`` breaks the constraint, in words ("" when it meets it)."""
        if not p.valid:
            return p.reason or "the run is not valid"
        out = []
        if p.peak_current_a > self.current_limit_a + CURRENT_TOL_A:
            out.append(f"it draws {p.peak_current_a:.2f} A, over {self.current_limit_a:g} A")
        if p.fraction_at_limit > self.max_fraction_at_limit:
            out.append(f"it sits at the limit {100 * p.fraction_at_limit:.0f} % of the time, "
                       f"over {100 * self.max_fraction_at_limit:g} %")
        return "; ".join(out)

    def describe(self) -> str:
        """The constraint as one sentence (what the screen says)."""
        return (f"stable linear loop, phase currents drawn at most {self.current_limit_a:g} A "
                f"over the whole run, and at the limit at most "
                f"{100 * self.max_fraction_at_limit:g} % of the steady controller-on window")


@dataclass(frozen=True)
class TuneResult:
    """Best design found: its parameters, its point, and the evaluations used.

    ``feasible``: whether any evaluated design met the constraint (if none did, ``controller``
    is the starting design, unchanged); ``seed_best``: ``(parameters, point)`` of the best
    feasible seed (the sweep points the search started from), or None; ``start_point``: the
    starting design's own run (None only for results made by hand), which a feasible start
    bounds the result by: the result is never worse than a start that meets the constraint.
    """

    controller: object
    parameters: dict
    point: Point
    evaluations: int
    constraint: Constraint = Constraint()
    feasible: bool = True
    seed_best: tuple | None = None
    start_point: Point | None = None

    @property
    def start_feasible(self) -> bool:
        """Whether the starting design itself meets the constraint."""
        return self.start_point is not None and self.constraint.admits(self.start_point)


def _param_value(controller, name: str) -> float:
    m = _INDEXED.match(name)
    return float(getattr(controller, m.group(1))[int(m.group(2))] if m
                 else getattr(controller, name))


def _log_bounds(bounds: dict, names: list) -> tuple[np.ndarray, np.ndarray]:
    """The search box in log: ``(log low, log high)`` per name; ``ValueError`` unless every
    pair is positive with low < high."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.log([bounds[n][0] for n in names])
        hi = np.log([bounds[n][1] for n in names])
    if np.any(~np.isfinite(lo)) or np.any(~np.isfinite(hi)) or np.any(hi <= lo):
        raise ValueError("autotune bounds must be positive (low, high) pairs with low < high")
    return lo, hi


def _penalized(constraint: Constraint, p) -> float:
    """The search's objective: the attenuation, %, less 100 per unit of the constraint's
    violation (200 for a run that is invalid: unstable or diverged)."""
    v = constraint.violation(p)
    return p.attenuation_pct - (200.0 if math.isinf(v) else 100.0 * v)


def _seed_point(seed: dict, names: list, start_x: np.ndarray, lo: np.ndarray,
                hi: np.ndarray) -> np.ndarray:
    """A seed design as a point of the log search box: the start where the seed says
    nothing, its values clipped into the box."""
    unknown = set(seed) - set(names)
    if unknown:
        raise ValueError(f"seed parameter(s) {sorted(unknown)} are not tuned")
    x = start_x.copy()
    for i, n in enumerate(names):
        if n in seed:
            x[i] = np.clip(np.log(float(seed[n])), lo[i], hi[i])
    return x


def autotune(controller, bounds: dict, constraint: Constraint | None = None,
             max_evals: int = 60, seeds=(), progress=None, current_limit_a=None,
             **sim_kwargs) -> TuneResult:
    """Maximize attenuation over ``bounds = {param: (low, high)}`` (positive, searched in log).

    Parameters
    ----------
    controller : the starting design.
    bounds : ``{field or "field[i]": (low, high)}``, ``0 < low < high``.
    constraint : :class:`Constraint` (default: the 4 A limit, no bound on the time at it).
    max_evals : Nelder-Mead evaluations after the start and the seeds (bounded work).
    seeds : iterable of ``{param: value}`` designs evaluated first (for example the grid of
        the sweep of the same parameter); values outside ``bounds`` are clipped into them.
    current_limit_a : shorthand for ``Constraint(current_limit_a, 1.0)``.

    The search starts from the best design that meets the constraint among the start and
    the seeds, and the result is the best feasible design of every evaluation, so it is
    never worse than the start or a seed that meets the constraint (the start is run as
    given, and a parameter the search did not move keeps the start's value exactly).
    Infeasible runs are penalized by how far they are off (:meth:`Constraint.violation`),
    invalid ones (unstable, diverged) heavily.
    """
    if constraint is None:
        constraint = Constraint(4.0 if current_limit_a is None else float(current_limit_a))
    seeds = [dict(s) for s in seeds]
    _check_size(max_evals)
    _check_size(len(seeds) + 1)
    names = list(bounds)
    lo, hi = _log_bounds(bounds, names)

    def x_of(ctrl):
        return np.clip(np.log([_param_value(ctrl, n) for n in names]), lo, hi)

    start_x = x_of(controller)

    def build(x):
        ctrl = controller
        for i, n in enumerate(names):
            if x[i] != start_x[i]:       # where the search left it: the start's own value
                ctrl = with_param(ctrl, n, float(np.exp(np.clip(x[i], lo[i], hi[i]))))
        return ctrl

    evals = [0]
    best = {"ctrl": None, "point": None}

    def consider(ctrl, p):
        if constraint.admits(p) and (best["point"] is None
                                     or p.attenuation_pct > best["point"].attenuation_pct):
            best.update(ctrl=ctrl, point=p)
        return ctrl, p

    def run(x):
        ctrl = build(x)
        return consider(ctrl, evaluate(ctrl, **sim_kwargs))

    start_ctrl, start_point = consider(controller, evaluate(controller, **sim_kwargs))
    candidates = [(_penalized(constraint, start_point), start_x)]
    seed_best = None
    for s in seeds:
        x = _seed_point(s, names, start_x, lo, hi)
        ctrl, p = run(x)
        candidates.append((_penalized(constraint, p), x))
        if constraint.admits(p) and (seed_best is None
                                     or p.attenuation_pct > seed_best[1].attenuation_pct):
            seed_best = ({n: _param_value(ctrl, n) for n in names}, p)
    total = max_evals

    def cost(x):
        if evals[0] >= total:
            return 1e6
        evals[0] += 1
        _, p = run(x)
        if progress is not None:
            progress(evals[0], total)
        return -_penalized(constraint, p)

    x0 = max(candidates, key=lambda c: c[0])[1]
    minimize(cost, x0, method="Nelder-Mead",
             options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 0.05})
    if progress is not None and evals[0] < total:
        progress(total, total)
    feasible = best["ctrl"] is not None
    ctrl, point = (best["ctrl"], best["point"]) if feasible else (start_ctrl, start_point)
    params = {n: _param_value(ctrl, n) for n in names}
    return TuneResult(ctrl, params, point, evals[0] + 1 + len(seeds), constraint, feasible,
                      seed_best, start_point)
