"""Calibration against synthetic records the model makes with known parameters plus sensor
noise (fixed seeds): recovery, interval coverage, identifiability warnings, refusals."""
import warnings

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import calibration as cal
from qcar_web.record import Record

TRUTH = dict(ms=2.6, k=1400.0, cw=60.0, kw=170.0)
ROAD = qw.IsoRoad("C", 10.0, seed=1)


def _record(res, chans, noise, seed):
    rng = np.random.default_rng(seed)
    return Record(t=res.t, channels={c: np.asarray(getattr(res, c))
                                     + noise * np.std(getattr(res, c))
                                     * rng.standard_normal(res.t.size) for c in chans})


@pytest.fixture(scope="module")
def open_loop_run():
    return qw.simulate(None, road=ROAD, plant=qw.QuarterCar(**TRUTH), duration_s=2.0, ideal=True)


def test_recovers_the_plant_and_the_intervals_cover_it(open_loop_run):
    rec = _record(open_loop_run, ("sprung_velocity", "deflection"), 0.05, seed=0)
    f = cal.fit(rec, free=("ms", "k", "cw", "kw"), road=ROAD, ideal=True)
    assert f.success and not f.unidentifiable
    for name, true in TRUTH.items():
        assert f.values[name] == pytest.approx(true, rel=0.02), name
        lo, hi = f.ci95[name]
        assert lo <= true <= hi, (name, lo, hi)
        assert lo < f.values[name] < hi
    assert f.plant == qw.QuarterCar(**{k: f.values[k] for k in TRUTH})
    # the residual is the noise that was added (5 % of each channel's spread)
    for c in rec.names:
        assert f.residual_rms[c] == pytest.approx(0.05 * np.std(open_loop_run.__getattribute__(c)),
                                                  rel=0.1)
    assert f.run.t.size >= rec.t.size


#: Seeds of the coverage test: 25 x 4 intervals (the full study, 100 seeds, is
#: ``python -m qcar_web.tools.fit_coverage``, its figures in bench-results/fit-coverage.json).
COVERAGE_SEEDS = 25


def test_nominal_95_intervals_cover_88_to_99_percent_of_the_truths():
    """Over 25 noise seeds, the 100 nominal-95 % intervals hold the truth 88-99 % of the time:
    neither too narrow (binomial(100, 0.05) passes 12 misses with probability 0.2 %) nor too
    wide (no miss at all has probability 0.6 %); every fit within 2 %."""
    from qcar_web.tools import fit_coverage as fc
    run = fc.ideal_truth_run()
    fits = [fc.ideal_case(seed, run) for seed in range(1, COVERAGE_SEEDS + 1)]
    for f, truth in fits:
        for name, true in truth.items():
            assert f.values[name] == pytest.approx(true, rel=0.02)
    got = fc.coverage(fits)
    assert got["intervals"] == 4 * COVERAGE_SEEDS
    assert 0.88 <= got["coverage"] <= 0.99, got


def test_the_coverage_check_fails_on_intervals_too_narrow_or_too_wide():
    """The 88-99 % band has teeth both ways: the same fits with their intervals shrunk to a
    third or widened threefold leave it."""
    import dataclasses

    from qcar_web.tools import fit_coverage as fc
    run = fc.ideal_truth_run()
    fits = [fc.ideal_case(seed, run) for seed in range(1, 9)]

    def scaled(f, k):
        ci = {n: (v - k * (v - lo), v + k * (hi - v))
              for (n, (lo, hi)), v in zip(f.ci95.items(), f.values.values(), strict=True)}
        return dataclasses.replace(f, ci95=ci)
    assert not fc.coverage([(scaled(f, 1 / 3), t) for f, t in fits])["in_valid_band"]
    assert fc.coverage([(scaled(f, 3.0), t) for f, t in fits])["coverage"] == 1.0
    assert not fc.coverage([(scaled(f, 3.0), t) for f, t in fits])["in_valid_band"]


def test_actuator_and_guide_parameters_in_bed_mode():
    """Closed loop on the test bed (sensors, D/A, limits): the force constant, the guide
    asymmetry and the load are recovered from velocity, deflection and force, with the
    record's sensor noise drawn from another seed than the fit's; intervals are refused,
    with a warning that says why."""
    from qcar_web.tools import fit_coverage as fc
    with pytest.warns(cal.IntervalsRefusedWarning, match="bed mode.*correlated"):
        truth = fc.BED_TRUTH
        run = qw.simulate(qw.LeadLag(), road=fc.BED_ROAD, duration_s=4.0,
                          actuator=qw.Actuator(c_inv_a_per_n=truth["c_inv_a_per_n"]),
                          asymmetry_n_s_per_m=truth["asymmetry_n_s_per_m"],
                          plant=qw.QuarterCar(ms=truth["ms"]), seed=1001)
        rec = _record(run, ("sprung_velocity", "deflection", "force"), 0.02, seed=1)
        f = cal.fit(rec, free=("ms", "c_inv_a_per_n", "asymmetry"), controller=qw.LeadLag(),
                    road=fc.BED_ROAD, seed=0)
    assert f.values["ms"] == pytest.approx(2.5, rel=0.02)
    assert f.values["c_inv_a_per_n"] == pytest.approx(0.12, rel=0.02)
    assert f.values["asymmetry_n_s_per_m"] == pytest.approx(20.0, rel=0.02)
    assert f.actuator.c_inv_a_per_n == f.values["c_inv_a_per_n"]
    assert all(v is None for v in f.ci95.values()) and all(v is None for v in f.stderr.values())
    assert f.intervals_refused == cal.BED_INTERVALS_REFUSED
    # the same record, the same noise seed for the fit as the truth's: what the old test did
    g = cal.fit(rec, free=("ms",), controller=qw.LeadLag(), road=fc.BED_ROAD, seed=1001,
                intervals="jacobian")
    assert g.ci95["ms"] is not None and g.intervals_refused == ""


def test_a_parameter_the_record_cannot_see_is_flagged(open_loop_run):
    """The open loop draws no current: the force constant leaves the record untouched."""
    rec = _record(open_loop_run, ("sprung_velocity",), 0.05, seed=0)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        f = cal.fit(rec, free=("ms", "c_inv_a_per_n"), road=ROAD, ideal=True)
    assert "c_inv_a_per_n" in f.unidentifiable
    assert any(issubclass(x.category, cal.NotIdentifiableWarning) for x in w)


def test_refusals():
    rec = Record(t=np.arange(100) * 1e-3, channels={"force": np.zeros(100)})
    with pytest.raises(ValueError, match="not a physical parameter"):
        cal.fit(rec, free=("mass",))
    with pytest.raises(ValueError, match="channel 'deflection' is not in the record"):
        cal.fit(rec, channels=("deflection",))
