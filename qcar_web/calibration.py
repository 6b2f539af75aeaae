"""Calibration: fit the model's uncertain parameters to a measured run.

:func:`fit` adjusts any free physical parameter (:data:`qcar_web.params.PHYSICAL_PARAMS`: the
plant's masses, spring and tire, the actuator's force constant and current limits, the sensor
chain's corners, the guide asymmetry) or any numeric field of the controller, so that the
simulated run of the record's scenario matches the record, by nonlinear least squares
(``scipy.optimize.least_squares``, trust-region reflective, bounds from the parameter registry)
on the simulated run itself.  Parameters are scaled to O(1) by their starting values; each
channel's residual is weighted by the inverse of its own residual RMS (found by a first pass),
so channels in different units count by how well the model can follow them.

The 95 % intervals come from the Jacobian at the solution: ``cov = s^2 (J^T J)^-1`` with the
Student-t quantile for ``m - p`` degrees of freedom.  They assume white residuals, a smooth
objective and a model that can reproduce the record: that holds in ideal mode (perfect
states, white record noise), where a study over 100 noise seeds finds them covering the truth
at their nominal rate (``python -m qcar_web.tools.fit_coverage``,
``bench-results/fit-coverage.json``).
It does not hold in bed mode: the residuals of a closed-loop bed run are correlated (the
sensor filters, the loop, the integrators) and the objective is not smooth (the A/D and D/A
steps, the current limits), and the same study finds the Jacobian's intervals covering far
below 95 %.  There :func:`fit` refuses intervals (``ci95`` and ``stderr`` are None for every
parameter, :attr:`FitResult.intervals_refused` says why) with an
:class:`IntervalsRefusedWarning`; the point estimates stand.  A parameter the record cannot
tell apart (near-singular ``J^T J``, or an interval wider than the value) raises a
:class:`NotIdentifiableWarning` and is listed in :attr:`FitResult.unidentifiable`.

:func:`fit_thesis` does the same for the eight peak-to-peak velocities the thesis measured on
its bed (Section IV, :data:`qcar_web.report.THESIS_P2P_M_S`).  No Dash in here.
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from .actuator import Actuator
from .params import CONTROLLER_PARAMS, PHYSICAL_PARAMS, physical_spec
from .plant import QuarterCar
from .record import Record, on_record_time
from .road import CamRoad
from .sensors import Sensors
from .simulation import default_schedule, design_loop, run
from .validation import check_choice, check_range

#: ``J^T J`` (scaled parameters) with a condition number above this is near-singular.
SINGULAR_COND = 1e10
#: A 95 % half-width above this fraction of the value means the record does not pin it down.
MAX_RELATIVE_HALF_WIDTH = 0.5
#: Relative finite-difference step of the Jacobian (the bed's A/D and D/A steps make a
#: smaller one see quantization, not slope).
DIFF_STEP = 1e-3


class NotIdentifiableWarning(UserWarning):
    """A free parameter the record cannot determine."""


class IntervalsRefusedWarning(UserWarning):
    """A fit whose Jacobian intervals would not hold (bed mode): none are given."""


#: Why :func:`fit` gives no intervals in bed mode (the warning's and the result's sentence).
BED_INTERVALS_REFUSED = (
    "no 95 % intervals in bed mode: the residuals of a bed run are correlated (sensor filters, "
    "integrators, the closed loop) and the objective is not smooth (A/D and D/A steps, the "
    "current limits), so s^2 (J^T J)^-1 understates the spread (bench-results/"
    "fit-coverage.json measures its coverage far below 95 %); the fitted values stand, "
    "without intervals")
#: What :func:`fit`'s ``intervals`` may be: "auto" (the Jacobian's in ideal mode, refused in
#: bed mode) or "jacobian" (the Jacobian's everywhere, for a coverage study).
INTERVALS = ("auto", "jacobian")


@dataclass(frozen=True, eq=False)
class FitResult:
    """What :func:`fit` found.

    ``values`` and ``ci95`` by parameter name (``ci95[name]`` a ``(low, high)`` pair, SI, or
    None when intervals were refused: ``intervals_refused`` then says why, else "");
    ``stderr`` their standard errors (None likewise);
    ``plant``/``actuator``/``sensors``/``controller`` the
    fitted objects; ``residual_rms`` by channel (SI units) and ``run`` the fitted simulation;
    ``unidentifiable`` the names the record cannot determine; ``correlation`` the parameters'
    correlation matrix (order of ``values``); ``success``/``message``/``n_evaluations`` from
    the solver.
    """

    values: dict
    ci95: dict
    stderr: dict
    plant: QuarterCar
    actuator: Actuator
    sensors: Sensors
    controller: object
    asymmetry_n_s_per_m: float
    residual_rms: dict
    run: object
    unidentifiable: tuple
    correlation: np.ndarray
    success: bool
    message: str
    n_evaluations: int
    dof: int
    intervals_refused: str = ""


@dataclass(frozen=True)
class _Free:
    """One free parameter: where it lives, its start, bounds and scale."""

    name: str
    owner: str        # plant, actuator, sensors, run, controller
    field: str
    start: float
    low: float
    high: float

    @property
    def scale(self) -> float:
        return abs(self.start) if self.start != 0 else (self.high - self.low) / 10.0


def _controller_bounds(controller, name: str, value: float) -> tuple[float, float]:
    for spec in CONTROLLER_PARAMS.get(getattr(controller, "key", ""), ()):
        if spec.field == name and spec.kind == "float":
            return float(spec.min), float(spec.max)
    return (0.1 * value, 10.0 * value) if value > 0 else (10.0 * value, 0.1 * value)


def resolve_free(free, objs: dict) -> list[_Free]:
    """The free parameters by name, with starts from ``objs`` (plant, actuator, sensors,
    run, controller) and bounds from the registry; ``ValueError`` for an unknown name."""
    out = []
    for name in free:
        ctrl = objs["controller"]
        try:
            spec = physical_spec(name)
        except ValueError:
            if ctrl is None or not hasattr(ctrl, name) or isinstance(getattr(ctrl, name), bool) \
                    or not isinstance(getattr(ctrl, name), (int, float)):
                raise
            v = float(getattr(ctrl, name))
            lo, hi = _controller_bounds(ctrl, name, v)
            out.append(_Free(name, "controller", name, v, lo, hi))
            continue
        start = (objs["run"] if spec.owner == "run" else getattr(objs[spec.owner], spec.field))
        out.append(_Free(spec.name, spec.owner, spec.field, float(start), spec.min, spec.max))
    names = [f.name for f in out]
    if len(set(names)) != len(names):
        raise ValueError(f"free lists a parameter twice: {names}")
    return out


def _build(objs: dict, frees: list[_Free], theta) -> dict:
    """``objs`` with the free parameters set to ``theta``."""
    changes = {"plant": {}, "actuator": {}, "sensors": {}, "controller": {}}
    new = dict(objs)
    for f, v in zip(frees, theta, strict=True):
        if f.owner == "run":
            new["run"] = float(v)
        else:
            changes[f.owner][f.field] = float(v)
    for owner, ch in changes.items():
        if ch:
            new[owner] = _replaced(objs[owner], ch)
    return new


def _replaced(obj, changes: dict):
    """``obj`` with fields changed: a controller's own ``replaced`` when it has one (the fuzzy
    controller scales its sets with its domains), else ``dataclasses.replace``."""
    if hasattr(obj, "replaced"):
        return obj.replaced(**changes)
    return dataclasses.replace(obj, **changes)


def least_squares_ci(residuals, frees: list[_Free], diff_step: float = DIFF_STEP,
                     max_nfev: int | None = None):
    """Bounded least squares in scaled parameters and the Jacobian's 95 % intervals.

    Returns ``(theta, ci95 dict, stderr dict, unidentifiable tuple, correlation, solver
    result, dof)``.
    """
    scale = np.array([f.scale for f in frees])
    x0 = np.array([f.start for f in frees]) / scale
    lo = np.array([f.low for f in frees]) / scale
    hi = np.array([f.high for f in frees]) / scale
    x0 = np.clip(x0, lo, hi)

    def fun(x):
        return residuals(x * scale)

    sol = optimize.least_squares(fun, x0, bounds=(lo, hi), diff_step=diff_step, method="trf",
                                 x_scale=1.0, max_nfev=max_nfev)
    theta = sol.x * scale
    m, p = sol.fun.size, len(frees)
    dof = max(m - p, 1)
    s2 = float(np.sum(sol.fun ** 2)) / dof
    jtj = sol.jac.T @ sol.jac
    cond = np.linalg.cond(jtj) if p else 1.0
    cov = s2 * np.linalg.pinv(jtj)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scale
    tq = float(stats.t.ppf(0.975, dof))
    names = [f.name for f in frees]
    ci = {n: (float(v - tq * e), float(v + tq * e)) for n, v, e in zip(names, theta, se,
                                                                        strict=True)}
    stderr = {n: float(e) for n, e in zip(names, se, strict=True)}
    # near-null directions of J^T J: the parameters that move in them are not identifiable
    lam, vec = np.linalg.eigh(jtj) if p else (np.ones(0), np.ones((0, 0)))
    weak = np.zeros(p, dtype=bool)
    for i in np.flatnonzero(lam <= max(float(lam.max()), 1e-300) / SINGULAR_COND if p else []):
        weak |= np.abs(vec[:, i]) > 0.3
    bad = []
    for i, (n, v, e) in enumerate(zip(names, theta, se, strict=True)):
        ref = abs(v) if v != 0 else 1.0
        if weak[i] or not math.isfinite(e) or tq * e > MAX_RELATIVE_HALF_WIDTH * ref:
            bad.append(n)
    d = np.sqrt(np.maximum(np.diag(cov), 1e-300))
    corr = cov / np.outer(d, d)
    if bad:
        warnings.warn(f"not identifiable from these data: {', '.join(bad)} (J^T J condition "
                      f"{cond:.3g}; a 95 % interval wider than "
                      f"{100 * MAX_RELATIVE_HALF_WIDTH:g} % of the value)",
                      NotIdentifiableWarning, stacklevel=3)
    return theta, ci, stderr, tuple(bad), corr, sol, dof


def fit(record: Record, free=("ms", "k", "cw", "kw"), controller=None, road=None, *,
        channels=None, plant: QuarterCar = QuarterCar(), actuator: Actuator = Actuator(),
        sensors: Sensors = Sensors(), asymmetry_n_s_per_m: float = 0.0, ideal: bool = False,
        switch_off_s: float | None = None, schedule=None, seed: int = 0,
        limit_in_ideal: bool = False, dt_s: float = 1e-3, diff_step: float = DIFF_STEP,
        max_nfev: int | None = None, intervals: str = "auto") -> FitResult:
    """Fit the free parameters so the simulated run of the scenario matches ``record``.

    Parameters
    ----------
    record : Record
        The measured run; its time is the run's (t = 0 at the start of the simulation).
    free : sequence of str
        Parameter names: physical (``ms``, ``mus``, ``k``, ``cw``, ``kw``,
        ``c_inv_a_per_n``, ``design_limit_a``, ``amp_limit_a``, ``accel_highpass_hz``,
        ``velocity_leak_hz``, ``lvdt_antialias_hz``, ``asymmetry_n_s_per_m``, ...) or a
        numeric field of ``controller`` (``out_domain_n``, ``gain``, ...).
    controller : a controller design or None (open loop)
        Designed once for the nominal ``plant`` (the bed's controller does not change with
        the fit), or at every step when one of its own fields is free.
    road, plant, actuator, sensors, asymmetry_n_s_per_m, ideal, switch_off_s, schedule,
    seed, limit_in_ideal, dt_s : as in :func:`qcar_web.simulate`; the starting point.
    channels : sequence of str, optional
        The record channels to fit (default every channel of the record).
    intervals : {"auto", "jacobian"}
        ``"auto"``: the Jacobian's 95 % intervals in ideal mode without a current limit, and
        none in bed mode or with ``limit_in_ideal`` (an :class:`IntervalsRefusedWarning`
        says why: they do not hold there).  ``"jacobian"``: the Jacobian's intervals
        regardless (for studying their coverage, ``qcar_web.tools.fit_coverage``).

    Returns
    -------
    FitResult
    """
    check_choice("intervals", intervals, INTERVALS)
    road = CamRoad() if road is None else road
    chans = tuple(record.names if channels is None else channels)
    for c in chans:
        if c not in record.channels:
            raise ValueError(f"channel {c!r} is not in the record (it has "
                             f"{', '.join(record.names)})")
    if not chans:
        raise ValueError("the record has no channel to fit")
    if record.t[0] < -1e-12:
        raise ValueError(f"the record starts at t = {record.t[0]:g} s, before the run")
    duration = check_range("the record's length (s)", float(record.t[-1]) + dt_s, 0.05, 120.0)
    objs = {"plant": plant, "actuator": actuator, "sensors": sensors, "run": asymmetry_n_s_per_m,
            "controller": controller}
    frees = resolve_free(free, objs)
    redesign = any(f.owner == "controller" for f in frees)
    nominal_loop = None if controller is None or redesign else design_loop(controller, plant, dt_s)
    if schedule is None:
        schedule = (((0.0, False),) if controller is None
                    else default_schedule(duration, switch_off_s))
    data = np.concatenate([record[c] for c in chans])
    weights = np.concatenate([np.full(record.t.size, 1.0 / max(float(np.std(record[c])),
                                                              1e-300)) for c in chans])

    def simulate_with(o):
        loop = (None if o["controller"] is None else
                design_loop(o["controller"], plant, dt_s) if redesign else nominal_loop)
        return run(loop, road, o["plant"], duration, ideal, schedule=schedule,
                   sensors=o["sensors"], actuator=o["actuator"], asymmetry_n_s_per_m=o["run"],
                   seed=seed, limit_in_ideal=limit_in_ideal)

    def model(theta):
        res = simulate_with(_build(objs, frees, theta))
        sim = np.concatenate([on_record_time(record, res, c) for c in chans])
        # a diverged run or a record beyond the run: a large, finite residual
        return np.where(np.isfinite(sim), sim, 1e3 * (np.abs(data).max() + 1.0)), res

    def residuals(theta):
        return (model(theta)[0] - data) * weights

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotIdentifiableWarning)
        theta, *_ = least_squares_ci(residuals, frees, diff_step, max_nfev)
    # second pass: weight each channel by its own residual RMS, from the first pass's answer
    sim0 = model(theta)[0]
    n = record.t.size
    for i, _c in enumerate(chans):
        seg = slice(i * n, (i + 1) * n)
        r = float(np.sqrt(np.mean((sim0[seg] - data[seg]) ** 2)))
        weights[seg] = 1.0 / max(r, 1e-12 * (float(np.std(data[seg])) + 1e-300))
    frees = [dataclasses.replace(f, start=float(v)) for f, v in zip(frees, theta, strict=True)]
    theta, ci, se, bad, corr, sol, dof = least_squares_ci(residuals, frees, diff_step, max_nfev)
    sim, res = model(theta)
    rms = {c: float(np.sqrt(np.mean((sim[i * n:(i + 1) * n] - data[i * n:(i + 1) * n]) ** 2)))
           for i, c in enumerate(chans)}
    o = _build(objs, frees, theta)
    refused = ""
    if intervals == "auto" and (not ideal or (limit_in_ideal and controller is not None)):
        refused = BED_INTERVALS_REFUSED if not ideal else BED_INTERVALS_REFUSED.replace(
            "in bed mode", "with the current limit in ideal mode")
        warnings.warn(refused, IntervalsRefusedWarning, stacklevel=2)
        ci = {n: None for n in ci}
        se = {n: None for n in se}
    return FitResult(values={f.name: float(v) for f, v in zip(frees, theta, strict=True)},
                     ci95=ci, stderr=se, intervals_refused=refused, plant=o["plant"],
                     actuator=o["actuator"],
                     sensors=o["sensors"], controller=o["controller"],
                     asymmetry_n_s_per_m=o["run"], residual_rms=rms, run=res,
                     unidentifiable=bad, correlation=corr, success=bool(sol.success),
                     message=str(sol.message), n_evaluations=int(sol.nfev), dof=dof)


# --- the thesis's eight measured velocities as the record -------------------------------------
#: The fuzzy controller's output scale: a factor on its force domain (``out_domain_n``).
FUZZY_OUTPUT_SCALE = "fuzzy_output_scale"
#: What :func:`fit_thesis` frees by default: the assumptions the thesis leaves uncertain.
THESIS_FREE = ("c_inv_a_per_n", "design_limit_a", "accel_highpass_hz", "velocity_leak_hz",
               FUZZY_OUTPUT_SCALE)


@dataclass(frozen=True, eq=False)
class ThesisFit:
    """:func:`fit_thesis`'s answer: the fitted values with 95 % intervals, the model's eight
    peak-to-peak velocities at the fit (``{controller: {"on": , "off": }}``, m/s), the
    residuals (model minus thesis, m/s), their RMS, and what cannot be identified."""

    values: dict
    ci95: dict
    stderr: dict
    model_p2p_m_s: dict
    residual_m_s: dict
    residual_rms_m_s: float
    start_residual_rms_m_s: float
    unidentifiable: tuple
    correlation: np.ndarray
    dof: int
    success: bool
    n_evaluations: int


def thesis_velocities(values: dict, base: str = "as-run", duration_s: float = 10.0) -> dict:
    """The model's on/off peak-to-peak sprung velocity (m/s) of the four controllers on the
    thesis's 3.5 Hz, 30 mm cam in bed mode, with ``values`` applied over assumption set
    ``base`` (:func:`fit_thesis`'s names)."""
    from . import assumptions
    from .kinds import KINDS
    from .simulation import simulate

    aset = assumptions.get(base)
    act_fields = {k: v for k, v in values.items()
                  if k in PHYSICAL_PARAMS and PHYSICAL_PARAMS[k].owner == "actuator"}
    sen_fields = {k: v for k, v in values.items()
                  if k in PHYSICAL_PARAMS and PHYSICAL_PARAMS[k].owner == "sensors"}
    act = aset.actuator(4.0, **act_fields)
    sen = dataclasses.replace(Sensors(), **sen_fields)
    out = {}
    for key, kind in KINDS.items():
        if kind.thesis_p2p_m_s is None:
            continue                     # the thesis measured only its own four
        ctrl = kind.cls()
        if key == "fuzzy" and FUZZY_OUTPUT_SCALE in values:
            ctrl = _replaced(ctrl, {"out_domain_n": ctrl.out_domain_n
                                    * values[FUZZY_OUTPUT_SCALE]})
        res = simulate(ctrl, road=CamRoad(3.5, 0.03), duration_s=duration_s, actuator=act,
                       sensors=sen)
        m = res.metrics()
        out[key] = {"on": m.v_p2p_on_m_s, "off": m.v_p2p_off_m_s}
    return out


def fit_thesis(free=THESIS_FREE, base: str = "as-run", diff_step: float = 1e-2,
               max_nfev: int | None = 60) -> ThesisFit:
    """Fit the uncertain assumptions to the thesis's eight measured velocities.

    ``free``: names of :data:`THESIS_FREE` (physical parameters of the actuator and the
    sensors, and :data:`FUZZY_OUTPUT_SCALE`, a factor on the fuzzy force domain), started
    from the assumption set ``base`` and the default sensors.  Residuals are model minus
    thesis, m/s, for the four controllers on and off.
    """
    from . import assumptions
    from .report import THESIS_P2P_M_S

    aset = assumptions.get(base)
    objs = {"plant": QuarterCar(), "actuator": aset.actuator(4.0), "sensors": Sensors(),
            "run": 0.0, "controller": None}
    frees = []
    for name in free:
        if name == FUZZY_OUTPUT_SCALE:
            frees.append(_Free(name, "fuzzy", name, 1.0, 0.2, 5.0))
        else:
            frees.extend(resolve_free((name,), objs))
    keys = tuple(THESIS_P2P_M_S)
    target = np.array([THESIS_P2P_M_S[k][s] for k in keys for s in ("on", "off")])

    def model(theta):
        p2p = thesis_velocities({f.name: float(v) for f, v in zip(frees, theta, strict=True)},
                                base)
        return np.array([p2p[k][s] for k in keys for s in ("on", "off")]), p2p

    start = model(np.array([f.start for f in frees]))[0]
    theta, ci, se, bad, corr, sol, dof = least_squares_ci(lambda th: model(th)[0] - target,
                                                          frees, diff_step, max_nfev)
    vals, p2p = model(theta)
    resid = vals - target
    return ThesisFit(values={f.name: float(v) for f, v in zip(frees, theta, strict=True)},
                     ci95=ci, stderr=se, model_p2p_m_s=p2p,
                     residual_m_s={f"{k} {s}": float(r) for (k, s), r in zip(
                         ((k, s) for k in keys for s in ("on", "off")), resid, strict=True)},
                     residual_rms_m_s=float(np.sqrt(np.mean(resid ** 2))),
                     start_residual_rms_m_s=float(np.sqrt(np.mean((start - target) ** 2))),
                     unidentifiable=bad, correlation=corr, dof=dof, success=bool(sol.success),
                     n_evaluations=int(sol.nfev))
