"""Robustness: one design run on many plants at once (Monte Carlo), in the compiled kernel.

:func:`monte_carlo` draws ``n`` test beds around the nominal one (sprung mass, spring,
any physical parameter of :data:`qcar_web.params.PHYSICAL_PARAMS`, and the motor's force
constant), keeps the controller as designed for the nominal plant (the bed's controller does
not know the load), and runs every sample's 1 kHz closed loop in parallel: a numba
``prange`` over the samples calls the same compiled per-sample loop
:func:`qcar_web.simulation.simulate` uses (``engine._LOOPS``) and reduces each run to its
figures on the spot, so nothing of size ``n x samples`` is ever stored.  The per-sample
plant is sampled beforehand (batched matrix exponentials): no design in the kernel.

The draws are made for all ``n`` samples from ``seed`` before any run, so a study split in
chunks (:func:`monte_carlo_chunk`, the celery task of :mod:`qcar_web.ui.server.background`) gives
the arrays of the unsplit study, bit for bit.

Spread names: a physical parameter's name (``ms``, ``k``, ``cw``, ``kw``, ``mus``,
``design_limit_a``, ``accel_highpass_hz``, ...), or ``c_inv``: the motor's true inverse force
constant C (A/N per N) relative to the one the drive's eq. (1) uses, so the force produced per
newton commanded is ``C_drive / C_true`` (``c_inv_a_per_n`` instead changes both, which only
moves where the current limit binds).  A spread is a relative standard deviation (normal
draw, clipped to the parameter's physical range) or an explicit ``(low, high)`` range
(uniform draw).  No Dash in here.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np

from . import engine
from .actuator import N_ACTUATOR_PARAMS, Actuator
from .engine import N_PLANT, continuous_matrices
from .linearloop import measurement_map
from .loopform import N_MEAS, STAGE_LINEAR, LoopForm, static_gain
from .metrics import steady_window
from .params import PHYSICAL_PARAMS, physical_spec
from .plant import QuarterCar
from .road import CamRoad
from .sensors import (
    N_SENSOR_PARAMS,
    SP_ACCEL_NOISE_M_S2,
    SP_ADC_LIMIT_V,
    SP_ADC_LSB_V,
    SP_LVDT_NOISE_M,
    SP_LVDT_V_PER_M,
    Sensors,
)
from .simulation import MAX_DURATION_S, default_schedule, design_loop, road_samples, schedule_mask
from .validation import check_range

#: The spread name of the motor's force-constant mismatch (module doc).
FORCE_CONSTANT = "c_inv"
#: Range of the force-constant ratio C_true / C_drive a draw is clipped to.
FORCE_CONSTANT_RANGE = (0.2, 5.0)
#: Most samples one call runs (memory is O(threads x run length), time O(n)).
MAX_SAMPLES = 1_000_000
#: Percentiles reported for every figure.
PERCENTILES = (5.0, 50.0, 95.0)
#: The default spread: the load (passengers, cargo: tens of percent), spring and motor.
DEFAULT_SPREAD = {"ms": 0.3, "k": 0.1, "c_inv": 0.1}
# Columns of the per-sample summary the kernel writes.
(_S_P2P_ON, _S_P2P_OFF, _S_PEAK_A, _S_AT_LIMIT, _S_DONE) = range(5)
_N_SUMMARY = 5


@dataclass(frozen=True, eq=False)
class MonteCarloResult:
    """Per-sample figures of a robustness study (arrays of length ``n``) and the draws.

    ``attenuation_pct``: the thesis metric of each sample (NaN when the run diverged);
    ``peak_current_a``: whole-run largest phase current, A; ``fraction_at_limit``: share of
    the samples of :data:`~qcar_web.metrics.AT_LIMIT_SPAN` with a phase at its limit, as
    ``Results.metrics().fraction_at_limit`` (the same window, the same limits);
    ``stable``: no divergence and (for
    a linear controller) every pole of the sampled ideal loop inside the unit circle;
    ``max_pole_abs``: the largest such pole's modulus (NaN for nonlinear controllers);
    ``samples``: the drawn values by parameter name (``c_inv``: the ratio C_true / C_drive).
    """

    attenuation_pct: np.ndarray
    peak_current_a: np.ndarray
    fraction_at_limit: np.ndarray
    stable: np.ndarray
    max_pole_abs: np.ndarray
    samples: dict
    seed: int
    spread: dict

    @property
    def n(self) -> int:
        return int(self.attenuation_pct.size)

    def percentiles(self, q=PERCENTILES) -> dict:
        """``{figure: {q: value}}`` over the samples that did not diverge (NaN if none)."""
        out = {}
        for name in ("attenuation_pct", "peak_current_a", "fraction_at_limit"):
            a = getattr(self, name)
            a = a[np.isfinite(a)]
            out[name] = {float(p): (float(np.percentile(a, p)) if a.size else math.nan)
                         for p in q}
        return out

    def share_meeting(self, current_limit_a: float, min_attenuation_pct: float) -> float:
        """Share of the samples that are stable, stay within ``current_limit_a`` and reach
        ``min_attenuation_pct``."""
        ok = (self.stable & (self.peak_current_a <= current_limit_a + 1e-9)
              & (np.nan_to_num(self.attenuation_pct, nan=-np.inf) >= min_attenuation_pct))
        return float(np.mean(ok)) if ok.size else 0.0

    @staticmethod
    def concatenate(parts) -> "MonteCarloResult":
        """One result of chunks in order (the arrays joined)."""
        parts = list(parts)
        first = parts[0]
        cat = {f.name: np.concatenate([getattr(p, f.name) for p in parts])
               for f in dataclasses.fields(MonteCarloResult)
               if f.name not in ("samples", "seed", "spread")}
        samples = {k: np.concatenate([p.samples[k] for p in parts]) for k in first.samples}
        return MonteCarloResult(**cat, samples=samples, seed=first.seed, spread=first.spread)

    def to_json(self) -> dict:
        """Plain lists and numbers (what a celery task returns)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}
        out["samples"] = {k: v.tolist() for k, v in self.samples.items()}
        out["spread"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.spread.items()}
        return out

    @staticmethod
    def from_json(d: dict) -> "MonteCarloResult":
        arr = {k: np.asarray(d[k], dtype=bool if k == "stable" else float)
               for k in ("attenuation_pct", "peak_current_a", "fraction_at_limit", "stable",
                         "max_pole_abs")}
        return MonteCarloResult(**arr, samples={k: np.asarray(v, float)
                                                for k, v in d["samples"].items()},
                                seed=int(d["seed"]), spread=dict(d["spread"]))


def _clean_spread(spread) -> dict:
    """``{name: sigma or (low, high)}`` checked; names resolved to their physical spec."""
    spread = dict(DEFAULT_SPREAD if spread is None else spread)
    out = {}
    for name, v in spread.items():
        if name != FORCE_CONSTANT:
            name = physical_spec(name).name
        if isinstance(v, (tuple, list)):
            if len(v) != 2:
                raise ValueError(f"spread[{name!r}] must be a relative std dev or (low, high), "
                                 f"got {v!r}")
            lo = check_range(f"spread[{name!r}] low", v[0])
            hi = check_range(f"spread[{name!r}] high", v[1])
            if not lo <= hi:
                raise ValueError(f"spread[{name!r}] = ({lo:g}, {hi:g}) has low > high")
            out[name] = (lo, hi)
        else:
            out[name] = check_range(f"spread[{name!r}] (relative std dev)", v, 0.0, 5.0)
    return out


def draw_samples(n: int, spread: dict, seed: int, nominal: dict) -> tuple[dict, np.ndarray]:
    """The drawn value of every spread parameter for samples ``0..n-1`` and their noise
    seeds.  Deterministic in ``seed``; the same for any chunking."""
    rng = np.random.default_rng(int(seed))
    noise_seeds = rng.integers(1, 2 ** 62, size=n)
    out = {}
    for name, v in spread.items():
        if name == FORCE_CONSTANT:
            lo, hi, nom = *FORCE_CONSTANT_RANGE, 1.0
        else:
            spec = PHYSICAL_PARAMS[name]
            lo, hi, nom = spec.min, spec.max, nominal[name]
        if isinstance(v, tuple):
            x = rng.uniform(v[0], v[1], size=n)
        else:
            x = nom * (1.0 + v * rng.standard_normal(n))
        out[name] = np.clip(x, lo, hi)
    return out, noise_seeds


@numba.njit(cache=True)
def _expm_batch(m):
    """Matrix exponential of each ``m[s]`` (small, well-scaled blocks): scaling to a norm
    below 1/2, an 18-term Taylor series (truncation below 1e-20 relative), then squaring.
    Plain loops, no BLAS: SciPy's ``expm`` per 7x7 block costs more than the run itself."""
    ns, d, _ = m.shape
    out = np.empty_like(m)
    for s in range(ns):
        a = m[s]
        norm = 0.0
        for i in range(d):
            row = 0.0
            for j in range(d):
                row += abs(a[i, j])
            norm = max(norm, row)
        sq = 0
        while norm > 0.5:
            norm *= 0.5
            sq += 1
        a = a * (0.5 ** sq)
        e = np.eye(d)
        term = np.eye(d)
        for k in range(1, 19):
            term = (term @ a) / k
            e += term
        for _ in range(sq):
            e = e @ e
        out[s] = e
    return out


def _sampled_plants(plants, ratio: np.ndarray, dt_s: float):
    """Batched exact sampling of every sample's plant (``engine.discretize`` for a stack),
    with the force columns scaled by the force-constant ratio; the kernel's plant arrays."""
    ns = len(plants)
    n = N_PLANT
    m1 = np.zeros((ns, n + 2, n + 2))
    m2 = np.zeros((ns, n + 2, n + 2))
    a_b = np.empty((ns, n, n))
    bc_b = np.empty((ns, 3, n))
    for s, p in enumerate(plants):
        a, bf, bs, br = continuous_matrices(p)
        bf = bf * ratio[s]
        m1[s, :n, :n] = a * dt_s
        m1[s, :n, n] = bf * dt_s
        m1[s, :n, n + 1] = bs * dt_s
        m2[s, :n, :n] = a * dt_s
        m2[s, :n, n] = br * dt_s
        m2[s, n, n + 1] = 1.0
        a_b[s] = a
        bc_b[s] = (bf, bs, br)
    e1 = _expm_batch(m1)
    e2 = _expm_batch(m2)
    phi_b = np.ascontiguousarray(e1[:, :n, :n])
    gam_b = np.ascontiguousarray(np.stack([e1[:, :n, n], e1[:, :n, n + 1], e2[:, :n, n],
                                           e2[:, :n, n + 1]], axis=1))
    return phi_b, gam_b, a_b, bc_b


@numba.njit(cache=True)
def _p2p(out_x, w0, w1, n_done):
    """Peak-to-peak sprung velocity over rows ``w0..w1-1`` (NaN if the run ended before)."""
    if w1 > n_done or w1 <= w0:
        return np.nan
    lo = out_x[w0, 0]
    hi = lo
    for k in range(w0, w1):
        v = out_x[k, 0]
        lo = min(lo, v)
        hi = max(hi, v)
    return hi - lo


def _compile_batch(ideal: bool, design_limit: bool, stage_kind: int):
    """The batch over samples for one mode: ``prange`` over the compiled per-sample loop."""
    loop = engine._LOOPS[ideal, design_limit, stage_kind]

    @numba.njit(parallel=True, cache=True)
    def batch(phi_b, gam_b, a_b, bc_b, ctrl, stage, ap_b, sp_b, dt, r_dot, enabled, seeds,
              asym_b, lim_b, on_win, off_win, comm_table, summary):
        ns = phi_b.shape[0]
        n = enabled.shape[0]
        nc = ctrl[0].shape[0]
        x0 = np.zeros(N_PLANT)
        for s in numba.prange(ns):
            out = engine.new_outputs(n, nc)
            out_x, _, _, out_i, _, _, _ = out
            noise = np.empty((0 if ideal else n, engine.N_NOISE))
            engine.fill_noise(seeds[s], sp_b[s][SP_ACCEL_NOISE_M_S2], sp_b[s][SP_LVDT_NOISE_M],
                              noise)
            # one commutation table for all when no sample's actuator or converter differs
            run = (dt, r_dot, x0, enabled, noise, asym_b[s], comm_table)
            n_done, _ = loop((phi_b[s], gam_b[s], a_b[s], bc_b[s]), ctrl, stage, ap_b[s],
                             sp_b[s], run, out)
            peak = 0.0
            at = 0
            n_on = 0
            for k in range(n_done):
                hit = False
                for p in range(3):
                    a = abs(out_i[k, p])
                    if a > peak:
                        peak = a
                    if a >= lim_b[s, p] - 1e-3:
                        hit = True
                if on_win[0] <= k < on_win[1]:      # the steady controller-on window
                    n_on += 1
                    if hit:
                        at += 1
            summary[s, _S_PEAK_A] = peak
            summary[s, _S_AT_LIMIT] = at / n_on if n_on > 0 else 0.0
            summary[s, _S_DONE] = n_done
            summary[s, _S_P2P_ON] = _p2p(out_x, on_win[0], on_win[1], n_done)
            summary[s, _S_P2P_OFF] = _p2p(out_x, off_win[0], off_win[1], n_done)

    return batch


@lru_cache(maxsize=None)
def _batch_for(ideal: bool, design_limit: bool, stage_kind: int):
    """The compiled batch of one mode, compiled (or loaded from numba's disk cache) on first
    use: compiled code only, nothing per user."""
    return _compile_batch(bool(ideal), bool(design_limit), int(stage_kind))


def _loop_poles_max(loop: LoopForm, phi_b, gam_b) -> np.ndarray:
    """Largest |pole| of the sampled ideal closed loop per sample (``linearloop`` batched)."""
    cm = measurement_map()
    k_x = loop.dc[0] @ cm
    k_c = loop.cc[0]
    ns, npl, nc = phi_b.shape[0], N_PLANT, loop.n_states
    gam = gam_b[:, engine.G_FORCE, :]
    a = np.zeros((ns, npl + nc, npl + nc))
    a[:, :npl, :npl] = phi_b + gam[:, :, None] * k_x[None, None, :]
    a[:, :npl, npl:] = gam[:, :, None] * k_c[None, None, :]
    a[:, npl:, :npl] = loop.bc @ cm + np.outer(loop.bu, k_x)
    a[:, npl:, npl:] = loop.ac + np.outer(loop.bu, k_c)
    # the sprung-position integrator (z = 1) is a pole of the loop only if the controller reads it
    if not (np.any(loop.bc[:, 3]) or np.any(loop.dc[0, 3])):
        a = np.delete(np.delete(a, 4, axis=1), 4, axis=2)
    return np.abs(np.linalg.eigvals(a)).max(axis=1)


@dataclass(frozen=True)
class Study:
    """Everything a Monte Carlo run needs besides the sample range (picklable, JSON-able
    through :func:`study_to_json`)."""

    controller: object
    n: int
    spread: dict
    seed: int
    road: object
    plant: QuarterCar
    duration_s: float
    ideal: bool
    switch_off_s: float | None
    sensors: Sensors
    actuator: Actuator
    asymmetry_n_s_per_m: float
    limit_in_ideal: bool
    dt_s: float = 1e-3


def make_study(controller, n: int = 1000, spread=None, seed: int = 0, road=None, *,
               plant: QuarterCar = QuarterCar(), duration_s: float = 10.0, ideal: bool = False,
               switch_off_s: float | None = None, sensors: Sensors = Sensors(),
               actuator: Actuator = Actuator(), asymmetry_n_s_per_m: float = 0.0,
               limit_in_ideal: bool = False, dt_s: float = 1e-3) -> Study:
    """A checked :class:`Study` (the arguments of :func:`monte_carlo`)."""
    n = int(check_range("n (samples)", n, 1, MAX_SAMPLES))
    duration_s = check_range("duration_s (s)", duration_s, 0.05, MAX_DURATION_S)
    return Study(controller, n, _clean_spread(spread), int(seed),
                 CamRoad() if road is None else road, plant, duration_s, bool(ideal),
                 switch_off_s, sensors, actuator, float(asymmetry_n_s_per_m),
                 bool(limit_in_ideal), float(dt_s))


def _nominal(study: Study) -> dict:
    """The nominal value of every physical parameter of the study's bed."""
    owners = {"plant": study.plant, "actuator": study.actuator, "sensors": study.sensors}
    return {s.name: (study.asymmetry_n_s_per_m if s.owner == "run"
                     else getattr(owners[s.owner], s.field)) for s in PHYSICAL_PARAMS.values()}


class _PhaseClock:
    """Adds the seconds since the last lap to ``timings[name]`` (nothing when None)."""

    def __init__(self, timings: dict | None):
        self.timings = timings
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        if self.timings is not None:
            now = time.perf_counter()
            self.timings[name] = self.timings.get(name, 0.0) + now - self.t
            self.t = now


def _shared_commutation_table(ap_b: np.ndarray, sp_b: np.ndarray) -> np.ndarray:
    """The commutation table every sample can use (:func:`engine.commutation_table`): the
    one of the first when no sample's actuator or LVDT converter differs from it, else the
    empty table (each sample computes its commutation).  The table's rows are what the
    kernel computes without it, so the runs are the same either way; the table saves the
    two trigonometric calls per sample of every run."""
    if not len(ap_b):
        return engine.NO_COMMUTATION_TABLE
    cols = [SP_ADC_LSB_V, SP_ADC_LIMIT_V, SP_LVDT_V_PER_M]
    if np.all(ap_b == ap_b[0]) and np.all(sp_b[:, cols] == sp_b[0, cols]):
        return engine.commutation_table(ap_b[0], sp_b[0])
    return engine.NO_COMMUTATION_TABLE


def run_study(study: Study, start: int = 0, stop: int | None = None,
              timings: dict | None = None) -> MonteCarloResult:
    """Samples ``start..stop-1`` of ``study`` (all by default).  ``timings``, when given, gets
    the seconds of each phase (``draw``, ``plants``, ``params``, ``runs``, ``poles``): where
    a study's time goes (``python -m qcar_web montecarlo --celery``)."""
    clock = _PhaseClock(timings)
    stop = study.n if stop is None else int(stop)
    if not 0 <= start <= stop <= study.n:
        raise ValueError(f"samples {start}..{stop} outside 0..{study.n}")
    dt = study.dt_s
    drawn, seeds = draw_samples(study.n, study.spread, study.seed, _nominal(study))
    drawn = {k: v[start:stop] for k, v in drawn.items()}
    seeds = seeds[start:stop]
    ns = stop - start
    clock.lap("draw")
    ctrl = study.controller
    loop = (static_gain(np.zeros(N_MEAS), dt) if ctrl is None
            else design_loop(ctrl, study.plant, dt))
    n = round(study.duration_s / dt)
    t = np.arange(n) * dt
    _, xr_dot = road_samples(study.road, n, dt)
    sched = (((0.0, False),) if ctrl is None
             else default_schedule(study.duration_s, study.switch_off_s))
    on = schedule_mask(t, sched)
    by_owner = {"plant": {}, "actuator": {}, "sensors": {}, "run": {}}
    for name in drawn:
        if name != FORCE_CONSTANT:
            by_owner[PHYSICAL_PARAMS[name].owner][PHYSICAL_PARAMS[name].field] = drawn[name]

    def objs(owner, base):
        fields = by_owner[owner]
        if not fields:
            return [base] * ns
        return [dataclasses.replace(base, **{f: float(v[s]) for f, v in fields.items()})
                for s in range(ns)]

    plants = objs("plant", study.plant)
    acts = objs("actuator", study.actuator)
    sens = objs("sensors", study.sensors)
    ratio = 1.0 / drawn.get(FORCE_CONSTANT, np.ones(ns))
    phi_b, gam_b, a_b, bc_b = _sampled_plants(plants, ratio, dt)
    clock.lap("plants")
    ap_b = np.empty((ns, N_ACTUATOR_PARAMS))
    lim_b = np.empty((ns, 3))
    sp_b = np.empty((ns, N_SENSOR_PARAMS))
    for s in range(ns):
        ap_b[s] = acts[s].kernel_params()
        lim_b[s] = acts[s].phase_limits_a(hardware=not study.ideal)
        sp_b[s] = sens[s].kernel_params(dt)
    asym_b = np.ascontiguousarray(by_owner["run"].get("asymmetry_n_s_per_m",
                                                      np.full(ns, study.asymmetry_n_s_per_m)),
                                  dtype=float)
    wins = []
    for mask in (on, ~on):
        try:
            w = steady_window(t, mask)
            wins.append(np.array([w.start, w.stop], dtype=np.int64))
        except ValueError:
            wins.append(np.array([0, 0], dtype=np.int64))
    summary = np.zeros((ns, _N_SUMMARY))
    clock.lap("params")
    table = _shared_commutation_table(ap_b, sp_b) if not study.ideal else (
        engine.NO_COMMUTATION_TABLE)
    if ns:
        batch = _batch_for(bool(study.ideal), bool((not study.ideal) or study.limit_in_ideal),
                           int(loop.kernel_stage()[0]))
        batch(phi_b, gam_b, a_b, bc_b, loop.kernel_arrays(), loop.kernel_stage(), ap_b, sp_b,
              dt, xr_dot, on.astype(np.uint8), seeds.astype(np.int64), asym_b, lim_b,
              wins[0], wins[1], table, summary)
    clock.lap("runs")
    diverged = summary[:, _S_DONE] < n
    with np.errstate(divide="ignore", invalid="ignore"):
        att = (1.0 - summary[:, _S_P2P_ON] / summary[:, _S_P2P_OFF]) * 100.0
    att[diverged | ~np.isfinite(att)] = np.nan
    if loop.stage == STAGE_LINEAR and ctrl is not None and ns:
        poles = _loop_poles_max(loop, phi_b, gam_b)
        stable = ~diverged & (poles <= 1.0 + 1e-9)
    else:
        poles = np.full(ns, np.nan)
        stable = ~diverged
    clock.lap("poles")
    return MonteCarloResult(attenuation_pct=att, peak_current_a=summary[:, _S_PEAK_A].copy(),
                            fraction_at_limit=summary[:, _S_AT_LIMIT].copy(), stable=stable,
                            max_pole_abs=poles, samples=drawn, seed=study.seed,
                            spread=study.spread)


def monte_carlo(controller, n: int = 1000, spread=None, seed: int = 0, road=None, *,
                chunk_size: int | None = None, progress=None, **sim) -> MonteCarloResult:
    """Run ``controller`` (designed once for the nominal ``plant``) on ``n`` drawn test beds.

    Parameters
    ----------
    controller : a controller design or None (open loop)
    n : int
        Number of samples.
    spread : dict, default :data:`DEFAULT_SPREAD`
        ``{name: relative std dev}`` or ``{name: (low, high)}`` (module doc for the names).
    seed : int
        Seed of the draws and of each sample's sensor noise: same seed, same arrays.
    road : road object, default the 3.5 Hz, 30 mm cam
    chunk_size : int, optional
        Run the samples in chunks of this size (``progress(done, n)`` is called after each);
        the result is the same as unchunked.
    **sim : the keywords of :func:`qcar_web.simulate` (``plant``, ``duration_s``, ``ideal``,
        ``switch_off_s``, ``sensors``, ``actuator``, ``asymmetry_n_s_per_m``,
        ``limit_in_ideal``, ``dt_s``).

    Returns
    -------
    MonteCarloResult
        Per-sample arrays (attenuation, whole-run peak current, time at the limit,
        stability) and :meth:`~MonteCarloResult.percentiles`.
    """
    study = make_study(controller, n, spread, seed, road, **sim)
    if chunk_size is None:
        res = run_study(study)
        if progress is not None:
            progress(study.n, study.n)
        return res
    chunk_size = int(check_range("chunk_size", chunk_size, 1, MAX_SAMPLES))
    parts = []
    for start in range(0, study.n, chunk_size):
        parts.append(run_study(study, start, min(study.n, start + chunk_size)))
        if progress is not None:
            progress(min(study.n, start + chunk_size), study.n)
    return MonteCarloResult.concatenate(parts)


# --- frequency domain over the samples (linear controllers) ----------------------------------
def loop_response(loop: LoopForm, plant: QuarterCar, omega_rad_s, dt_s: float = 1e-3,
                  force_ratio: float = 1.0) -> np.ndarray:
    """Frequency response of the sampled loop broken at the plant input, ``L = -u/f``, for
    the (linear) ``loop`` on ``plant`` (force gain ``force_ratio``), at ``omega_rad_s``.

    The controller's ``bu`` input sees the applied force (the break), its measurements are
    the ideal ones; the loop closes as ``f = u``, so ``1 + L`` is its return difference.
    """
    if loop.stage != STAGE_LINEAR:
        raise ValueError("a loop response needs a linear controller")
    phi_b, gam_b, _, _ = _sampled_plants([plant], np.array([force_ratio]), dt_s)
    return _loop_response_batch(loop, phi_b, gam_b, np.asarray(omega_rad_s, float), dt_s)[0]


def _loop_response_batch(loop, phi_b, gam_b, omega, dt_s) -> np.ndarray:
    """``L(e^{j w dt})`` per sample, shape (samples, frequencies)."""
    cm = measurement_map()
    ns, npl, nc = phi_b.shape[0], N_PLANT, loop.n_states
    gam = gam_b[:, engine.G_FORCE, :]
    a = np.zeros((ns, npl + nc, npl + nc))
    a[:, :npl, :npl] = phi_b
    a[:, npl:, :npl] = loop.bc @ cm
    a[:, npl:, npl:] = loop.ac
    b = np.zeros((ns, npl + nc))
    b[:, :npl] = gam
    b[:, npl:] = loop.bu
    c = np.concatenate([loop.dc[0] @ cm, loop.cc[0]])
    z = np.exp(1j * omega * dt_s)
    eye = np.eye(npl + nc)
    m = z[None, :, None, None] * eye - a[:, None, :, :]
    rhs = np.broadcast_to(b[:, None, :, None], (*m.shape[:-1], 1))
    x = np.linalg.solve(m, rhs.astype(complex))[..., 0]
    return -(x @ c)


def grid_margins(omega, h) -> tuple[float, float]:
    """``(gain margin dB, phase margin deg)`` of one loop response on a grid (linear
    interpolation between grid points; inf when there is no crossing)."""
    mag = np.log(np.abs(h))
    pm = math.inf
    for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        f = mag[i] / (mag[i] - mag[i + 1])
        ph = np.angle(h[i]) + f * np.angle(h[i + 1] / h[i])
        pm = min(pm, 180.0 - abs(math.degrees(math.remainder(ph, 2 * math.pi))))
    gm = math.inf
    im = h.imag
    for i in np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (h.real[:-1] < 0)):
        f = im[i] / (im[i] - im[i + 1])
        g = abs(h[i] + f * (h[i + 1] - h[i]))
        if g > 0:
            gm = min(gm, -20.0 * math.log10(g), key=abs)
    return gm, pm


@dataclass(frozen=True, eq=False)
class Envelope:
    """Bode envelope of the loop over samples: ``omega`` (rad/s), min/median/max of
    ``|L|`` (dB) and of its phase (deg), the nominal curve, and the per-sample grid margins."""

    omega: np.ndarray
    mag_db: np.ndarray      # (3, n_omega): min, median, max
    phase_deg: np.ndarray   # (3, n_omega)
    nominal_mag_db: np.ndarray
    nominal_phase_deg: np.ndarray
    gain_margin_db: np.ndarray
    phase_margin_deg: np.ndarray


def bode_envelope(study: Study, omega=None, max_samples: int = 200) -> Envelope:
    """The loop's Bode envelope and margins over the first ``max_samples`` samples of a
    study of a linear controller (``ValueError`` otherwise)."""
    dt = study.dt_s
    if study.controller is None:
        raise ValueError("the open loop has no loop transfer function")
    loop = design_loop(study.controller, study.plant, dt)
    if loop.stage != STAGE_LINEAR:
        raise ValueError(f"{study.controller.label} is nonlinear: no loop transfer function")
    omega = (np.logspace(-1, math.log10(0.999 * math.pi / dt), 300) if omega is None
             else np.asarray(omega, float))
    ns = min(study.n, int(max_samples))
    drawn, _ = draw_samples(study.n, study.spread, study.seed, _nominal(study))
    fields = {PHYSICAL_PARAMS[k].field: v[:ns] for k, v in drawn.items()
              if k != FORCE_CONSTANT and PHYSICAL_PARAMS[k].owner == "plant"}
    plants = [dataclasses.replace(study.plant, **{f: float(v[s]) for f, v in fields.items()})
              for s in range(ns)]
    ratio = 1.0 / drawn.get(FORCE_CONSTANT, np.ones(study.n))[:ns]
    phi_b, gam_b, _, _ = _sampled_plants([study.plant, *plants], np.r_[1.0, ratio], dt)
    h = _loop_response_batch(loop, phi_b, gam_b, omega, dt)
    mag = 20.0 * np.log10(np.abs(h))
    ph = np.degrees(np.unwrap(np.angle(h), axis=1))
    margins = np.array([grid_margins(omega, row) for row in h[1:]])
    return Envelope(omega=omega, mag_db=np.percentile(mag[1:], (0, 50, 100), axis=0),
                    phase_deg=np.percentile(ph[1:], (0, 50, 100), axis=0),
                    nominal_mag_db=mag[0], nominal_phase_deg=ph[0],
                    gain_margin_db=margins[:, 0], phase_margin_deg=margins[:, 1])


# --- JSON for the celery workers ----------------------------------------------------------------
def study_to_json(study: Study) -> dict:
    """A :class:`Study` as plain JSON (the controller, road and hardware by class name and
    fields), for a celery task."""
    def obj(o):
        return None if o is None else {"class": type(o).__name__, "fields": {
            f.name: getattr(o, f.name) for f in dataclasses.fields(o)}}

    return {"controller": obj(study.controller), "road": obj(study.road),
            "plant": obj(study.plant), "sensors": obj(study.sensors),
            "actuator": obj(study.actuator),
            "spread": {k: list(v) if isinstance(v, tuple) else v for k, v in study.spread.items()},
            **{k: getattr(study, k) for k in ("n", "seed", "duration_s", "ideal", "switch_off_s",
                                              "asymmetry_n_s_per_m", "limit_in_ideal", "dt_s")}}


def study_from_json(d: dict) -> Study:
    """The :class:`Study` of :func:`study_to_json` (only the library's own classes)."""
    from . import road as road_mod
    from .kinds import CONTROLLERS

    classes = {c.__name__: c for c in (*CONTROLLERS.values(), QuarterCar, Sensors, Actuator,
                                       road_mod.CamRoad, road_mod.BumpRoad, road_mod.StepRoad,
                                       road_mod.IsoRoad)}

    def obj(o):
        if o is None:
            return None
        cls = classes[o["class"]]
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in o["fields"].items()})

    spread = {k: tuple(v) if isinstance(v, list) else v for k, v in d["spread"].items()}
    return make_study(obj(d["controller"]), d["n"], spread, d["seed"], obj(d["road"]),
                      plant=obj(d["plant"]), duration_s=d["duration_s"], ideal=d["ideal"],
                      switch_off_s=d["switch_off_s"], sensors=obj(d["sensors"]),
                      actuator=obj(d["actuator"]), asymmetry_n_s_per_m=d["asymmetry_n_s_per_m"],
                      limit_in_ideal=d["limit_in_ideal"], dt_s=d["dt_s"])


def monte_carlo_chunk(study_json: dict, start: int, stop: int) -> dict:
    """Samples ``start..stop-1`` of a JSON study, as JSON: the body of the celery task."""
    return run_study(study_from_json(study_json), int(start), int(stop)).to_json()


#: Name of the celery task that runs :func:`monte_carlo_chunk`.
CELERY_TASK = "qcar_web.monte_carlo_chunk"


def monte_carlo_celery(celery_app, controller, n: int = 100_000, spread=None, seed: int = 0,
                       road=None, *, chunk_size: int = 10_000, timeout_s: float = 600.0,
                       progress=None, **sim) -> MonteCarloResult:
    """:func:`monte_carlo` split in chunks over the celery workers of ``celery_app`` (the
    task :data:`CELERY_TASK`, registered by :func:`qcar_web.ui.server.background.make_celery`).
    The same arrays as the local call with the same arguments."""
    study = make_study(controller, n, spread, seed, road, **sim)
    chunk_size = int(check_range("chunk_size", chunk_size, 1, MAX_SAMPLES))
    payload = study_to_json(study)
    bounds = [(s, min(study.n, s + chunk_size)) for s in range(0, study.n, chunk_size)]
    pending = [celery_app.send_task(CELERY_TASK, args=[payload, a, b]) for a, b in bounds]
    parts = []
    for done, (task, _) in enumerate(zip(pending, bounds, strict=True), start=1):
        parts.append(MonteCarloResult.from_json(task.get(timeout=timeout_s)))
        if progress is not None:
            progress(done, len(bounds))
    res = MonteCarloResult.concatenate(parts)
    return dataclasses.replace(res, spread=study.spread)
