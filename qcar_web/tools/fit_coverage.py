"""Coverage of :func:`qcar_web.fit`'s 95 % intervals: ``python -m qcar_web.tools.fit_coverage``.

Two studies, each over many noise seeds (``--seeds``, default 100), a known truth, a
synthetic record and a fit:

- **ideal**: the open loop on an ISO 8608 class C road at 10 m/s, 2 s, perfect states; the
  truth is a plant with ``ms 2.6, k 1400, cw 60, kw 170``; the record is its sprung velocity
  and deflection plus white noise (5 % of each channel's spread, seed ``s``); the fit frees
  the four.  Its intervals are the Jacobian's (``intervals="auto"``).
- **bed**: the lead-lag on the test bed (sensor chain, quantization, limits) on the 3.5 Hz
  cam, 4 s; the truth is ``ms 2.5``, ``C 0.12 A/N`` and a guide asymmetry of 20 N s/m with the
  bed's sensor noise drawn from seed ``1000 + s``; the record adds 2 % white noise (seed
  ``s``) to velocity, deflection and force; the fit (its own sensor-noise seed 0, not the
  truth's) frees the three.  ``fit`` refuses intervals there (``intervals="auto"``); the study
  records the refusal and, to show why, the coverage the Jacobian's intervals would have
  (``intervals="jacobian"``) and the spread of the standardized errors.

A study's coverage is the share of (seed, parameter) intervals that hold the truth.
Figures go to stdout and ``bench-results/fit-coverage.json`` (``--json``); nothing here
asserts.  ``tests/test_calibration.py`` runs a cheaper seed count of the same studies
(:func:`ideal_case`, :func:`bed_case`) and holds the coverage to 88-99 %.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings

import numpy as np

from ..actuator import Actuator
from ..calibration import IntervalsRefusedWarning, NotIdentifiableWarning, fit
from ..controllers import LeadLag
from ..plant import QuarterCar
from ..record import Record
from ..road import CamRoad, IsoRoad
from ..simulation import simulate

#: The ideal study's truth, road and record noise (fraction of each channel's spread).
IDEAL_TRUTH = {"ms": 2.6, "k": 1400.0, "cw": 60.0, "kw": 170.0}
IDEAL_ROAD = IsoRoad("C", 10.0, seed=1)
IDEAL_NOISE = 0.05
#: The bed study's truth (fit names -> values), road, record noise.
BED_TRUTH = {"ms": 2.5, "c_inv_a_per_n": 0.12, "asymmetry_n_s_per_m": 20.0}
BED_ROAD = CamRoad(3.5, 0.03)
BED_NOISE = 0.02
#: The nominal level and the band a study's coverage must fall in to call it valid.
NOMINAL = 0.95
VALID_BAND = (0.88, 0.99)


def noisy_record(res, channels, noise: float, seed: int) -> Record:
    """``res``'s channels plus white noise of ``noise`` times each one's spread (seed)."""
    rng = np.random.default_rng(seed)
    return Record(t=res.t, channels={c: np.asarray(getattr(res, c)) + noise
                                     * np.std(getattr(res, c)) * rng.standard_normal(res.t.size)
                                     for c in channels})


def ideal_truth_run():
    """The ideal study's true run (the same for every seed: only the record's noise moves)."""
    return simulate(None, road=IDEAL_ROAD, plant=QuarterCar(**IDEAL_TRUTH), duration_s=2.0,
                    ideal=True)


def ideal_case(seed: int, truth_run=None):
    """One ideal-mode fit: ``(fit result, truth dict)``."""
    truth_run = ideal_truth_run() if truth_run is None else truth_run
    rec = noisy_record(truth_run, ("sprung_velocity", "deflection"), IDEAL_NOISE, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotIdentifiableWarning)
        return fit(rec, free=tuple(IDEAL_TRUTH), road=IDEAL_ROAD, ideal=True), IDEAL_TRUTH


def bed_case(seed: int, intervals: str = "auto"):
    """One bed-mode fit: ``(fit result, truth dict)``; the truth's sensor noise is drawn with
    seed ``1000 + seed``, the fit's with its own default (0)."""
    truth = simulate(LeadLag(), road=BED_ROAD, duration_s=4.0,
                     actuator=Actuator(c_inv_a_per_n=BED_TRUTH["c_inv_a_per_n"]),
                     asymmetry_n_s_per_m=BED_TRUTH["asymmetry_n_s_per_m"],
                     plant=QuarterCar(ms=BED_TRUTH["ms"]), seed=1000 + seed)
    rec = noisy_record(truth, ("sprung_velocity", "deflection", "force"), BED_NOISE, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotIdentifiableWarning)
        warnings.simplefilter("ignore", IntervalsRefusedWarning)
        f = fit(rec, free=("ms", "c_inv_a_per_n", "asymmetry"), controller=LeadLag(),
                road=BED_ROAD, intervals=intervals)
    return f, BED_TRUTH


def coverage(fits) -> dict:
    """Coverage figures of ``[(fit, truth), ...]``: overall and per parameter, the
    standardized errors' spread, the worst relative error."""
    hits, z, rel, per = 0, [], [], {}
    n = 0
    for f, truth in fits:
        for name, true in truth.items():
            lo, hi = f.ci95[name]
            ok = lo <= true <= hi
            hits += ok
            n += 1
            row = per.setdefault(name, [0, 0])
            row[0] += ok
            row[1] += 1
            se = f.stderr[name]
            if se and se > 0:
                z.append((f.values[name] - true) / se)
            rel.append(abs(f.values[name] - true) / abs(true))
    z = np.array(z)
    return {"intervals": n, "covered": hits, "coverage": hits / n if n else None,
            "per_parameter": {k: {"covered": v[0], "intervals": v[1], "coverage": v[0] / v[1]}
                              for k, v in per.items()},
            "standardized_error_sd": float(np.std(z)) if z.size else None,
            "worst_relative_error": float(max(rel)) if rel else None,
            "in_valid_band": bool(n and VALID_BAND[0] <= hits / n <= VALID_BAND[1])}


def study(seeds: int = 100) -> dict:
    """Both studies over ``seeds`` seeds each (see the module docstring)."""
    t0 = time.time()
    run = ideal_truth_run()
    ideal = coverage([ideal_case(s, run) for s in range(1, seeds + 1)])
    ideal.update(seeds=seeds, truth=IDEAL_TRUTH, noise=IDEAL_NOISE,
                 seconds=round(time.time() - t0, 1))
    t0 = time.time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        auto, _ = bed_case(1, intervals="auto")
    refused = [str(w.message) for w in caught if issubclass(w.category, IntervalsRefusedWarning)]
    jac = coverage([bed_case(s, intervals="jacobian") for s in range(1, seeds + 1)])
    bed = {"seeds": seeds, "truth": BED_TRUTH, "noise": BED_NOISE,
           "refused": bool(auto.intervals_refused) and all(v is None for v in auto.ci95.values()),
           "refusal": auto.intervals_refused, "warned": refused,
           "jacobian_intervals_if_given": jac, "seconds": round(time.time() - t0, 1)}
    return {"nominal": NOMINAL, "valid_band": list(VALID_BAND), "ideal": ideal, "bed": bed,
            "python": platform.python_version(), "machine": platform.machine()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m qcar_web.tools.fit_coverage")
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--json", default=os.path.join("bench-results", "fit-coverage.json"))
    args = ap.parse_args(argv)
    res = study(args.seeds)
    i, b = res["ideal"], res["bed"]
    print(f"ideal: {i['covered']} of {i['intervals']} nominal-95 % intervals hold the truth "
          f"({100 * i['coverage']:.1f} %), standardized errors sd {i['standardized_error_sd']:.2f}"
          f", in 88-99 %: {i['in_valid_band']}")
    j = b["jacobian_intervals_if_given"]
    print(f"bed: intervals refused: {b['refused']} ({b['refusal'][:60]}...); the Jacobian's "
          f"would cover {j['covered']} of {j['intervals']} ({100 * j['coverage']:.1f} %), "
          f"standardized errors sd {j['standardized_error_sd']:.2f}, worst relative error "
          f"{100 * j['worst_relative_error']:.2f} %")
    os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
    with open(args.json, "w") as fh:
        json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
