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


def test_coverage_over_seeds_is_plausible(open_loop_run):
    """Over 6 noise seeds the 24 nominal-95 % intervals miss the truth at most 4 times (a
    binomial(24, 0.05) exceeds 4 with probability 0.7 %), and every fit is within 2 %."""
    misses = 0
    for seed in range(1, 7):
        rec = _record(open_loop_run, ("sprung_velocity", "deflection"), 0.05, seed)
        f = cal.fit(rec, road=ROAD, ideal=True)
        for name, true in TRUTH.items():
            assert f.values[name] == pytest.approx(true, rel=0.02)
            lo, hi = f.ci95[name]
            misses += not lo <= true <= hi
    assert misses <= 4


def test_actuator_and_guide_parameters_in_bed_mode():
    """Closed loop on the test bed (sensors, D/A, limits): the force constant, the guide
    asymmetry and the load are recovered from velocity, deflection and force."""
    road = qw.CamRoad(3.5, 0.03)
    truth = qw.simulate(qw.LeadLag(), road=road, duration_s=4.0,
                        actuator=qw.Actuator(c_inv_a_per_n=0.12), asymmetry_n_s_per_m=20.0,
                        plant=qw.QuarterCar(ms=2.5))
    rec = _record(truth, ("sprung_velocity", "deflection", "force"), 0.02, seed=1)
    f = cal.fit(rec, free=("ms", "c_inv_a_per_n", "asymmetry"), controller=qw.LeadLag(),
                road=road)
    assert f.values["ms"] == pytest.approx(2.5, rel=0.02)
    assert f.values["c_inv_a_per_n"] == pytest.approx(0.12, rel=0.02)
    assert f.values["asymmetry_n_s_per_m"] == pytest.approx(20.0, rel=0.02)
    assert f.actuator.c_inv_a_per_n == f.values["c_inv_a_per_n"]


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
