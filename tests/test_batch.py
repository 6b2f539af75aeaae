"""Monte Carlo over test beds: determinism under a seed, chunking, agreement with single runs,
the force-constant spread and the loop's frequency response over samples."""
import numpy as np
import pytest

import qcar_web as qw
from qcar_web import analysis, batch
from qcar_web.simulation import design_loop, run

SHORT = dict(duration_s=2.0)


def test_same_seed_same_arrays_and_chunked_equals_unchunked():
    a = qw.monte_carlo(qw.LeadLag(), n=24, seed=5, **SHORT)
    b = qw.monte_carlo(qw.LeadLag(), n=24, seed=5, **SHORT)
    c = qw.monte_carlo(qw.LeadLag(), n=24, seed=5, chunk_size=7, **SHORT)
    d = qw.monte_carlo(qw.LeadLag(), n=24, seed=6, **SHORT)
    for f in ("attenuation_pct", "peak_current_a", "fraction_at_limit", "stable",
              "max_pole_abs"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
        np.testing.assert_array_equal(getattr(a, f), getattr(c, f))
        assert getattr(a, f).shape == (24,)
    assert not np.array_equal(a.attenuation_pct, d.attenuation_pct)
    for k in a.samples:
        np.testing.assert_array_equal(a.samples[k], c.samples[k])
    # the JSON round trip a celery task makes is exact
    e = batch.MonteCarloResult.from_json(a.to_json())
    np.testing.assert_array_equal(e.attenuation_pct, a.attenuation_pct)


@pytest.mark.parametrize("cls", [qw.LeadLag, qw.LQServo, qw.Fuzzy, qw.SlidingMode])
def test_each_sample_is_the_single_run_of_its_bed(cls):
    """A sample's figures are those of ``run`` with the nominal design on the drawn plant and
    the sample's noise seed (the batch adds no model of its own)."""
    ctrl = cls()
    study = batch.make_study(ctrl, n=3, spread={"ms": 0.3, "k": 0.1}, seed=2, **SHORT)
    res = batch.run_study(study)
    drawn, seeds = batch.draw_samples(3, study.spread, 2, batch._nominal(study))
    loop = design_loop(ctrl, qw.QuarterCar(), 1e-3)
    for s in range(3):
        plant = qw.QuarterCar(ms=drawn["ms"][s], k=drawn["k"][s])
        one = run(loop, qw.CamRoad(), plant, 2.0, False, schedule=((0.0, True), (1.0, False)),
                  seed=int(seeds[s]))
        assert res.attenuation_pct[s] == pytest.approx(one.attenuation_pct, abs=1e-9)
        assert res.peak_current_a[s] == pytest.approx(np.abs(one.phase_currents).max(), abs=1e-12)
        lim = qw.Actuator().phase_limits_a()
        at = np.any(np.abs(one.phase_currents) >= lim - 1e-3, axis=1)[one.steady_windows.on]
        assert res.fraction_at_limit[s] == pytest.approx(at.mean(), abs=1e-12)
        # one meaning: the single run's own metrics count the same span
        assert res.fraction_at_limit[s] == pytest.approx(one.metrics().fraction_at_limit,
                                                         abs=1e-12)
        if cls in (qw.LeadLag, qw.LQServo):
            assert res.max_pole_abs[s] == pytest.approx(
                np.abs(one.closed_loop_poles).max(), abs=1e-9)
        assert res.stable[s] == (not one.unstable)


def test_spread_forms_and_force_constant():
    # explicit ranges are uniform draws inside them; sigma 0 is the nominal bed
    r = qw.monte_carlo(qw.LeadLag(), n=50, spread={"ms": (2.0, 3.0)}, seed=1, **SHORT)
    assert r.samples["ms"].min() >= 2.0 and r.samples["ms"].max() <= 3.0
    r0 = qw.monte_carlo(qw.LeadLag(), n=3, spread={"ms": 0.0, "c_inv": 0.0}, seed=1, **SHORT)
    nominal = qw.simulate(qw.LeadLag(), **SHORT)
    assert np.ptp(r0.attenuation_pct) < 1.0   # only the sensor noise differs
    assert r0.attenuation_pct[0] == pytest.approx(nominal.attenuation_pct, abs=1.0)
    # a motor twice as strong as the drive believes doubles the loop gain: in ideal mode,
    # unlimited, the lead-lag attenuates more
    hi = qw.monte_carlo(qw.LeadLag(), n=2, spread={"c_inv": (0.5, 0.5)}, ideal=True, **SHORT)
    lo = qw.monte_carlo(qw.LeadLag(), n=2, spread={"c_inv": (2.0, 2.0)}, ideal=True, **SHORT)
    assert hi.attenuation_pct.min() > lo.attenuation_pct.max()
    with pytest.raises(ValueError, match="not a physical parameter"):
        qw.monte_carlo(qw.LeadLag(), n=2, spread={"mass": 0.1})
    with pytest.raises(ValueError, match="low > high"):
        qw.monte_carlo(qw.LeadLag(), n=2, spread={"ms": (3.0, 2.0)})


def test_an_unstable_sample_is_flagged():
    """The LQ servo designed for 2.3 kg loses its sampled loop's stability below about 0.7 kg
    of sprung mass: the batch flags those samples and keeps the others."""
    r = qw.monte_carlo(qw.LQServo(), n=40, spread={"ms": (0.5, 3.0)}, seed=0, **SHORT)
    assert (~r.stable).any() and r.stable.any()
    assert r.samples["ms"][~r.stable].max() < r.samples["ms"][r.stable].min()
    assert np.all(r.max_pole_abs[~r.stable] > 1.0)
    assert 0.0 <= r.share_meeting(6.0, 0.0) <= np.mean(r.stable)
    p = r.percentiles()
    assert set(p) == {"attenuation_pct", "peak_current_a", "fraction_at_limit"}


def test_loop_response_and_envelope():
    ll = qw.LeadLag()
    loop = design_loop(ll, qw.QuarterCar(), 1e-3)
    w = np.logspace(0, 3, 9)
    ref = analysis.freq_resp(analysis.discrete_loop(qw.QuarterCar(), ll), w)
    np.testing.assert_allclose(batch.loop_response(loop, qw.QuarterCar(), w), ref, rtol=1e-8)
    study = batch.make_study(ll, n=30, spread={"ms": 0.3}, seed=0)
    env = batch.bode_envelope(study)
    assert np.all(env.mag_db[0] <= env.mag_db[1]) and np.all(env.mag_db[1] <= env.mag_db[2])
    _, pm = batch.grid_margins(env.omega, batch.loop_response(loop, qw.QuarterCar(),
                                                               env.omega))
    assert pm == pytest.approx(analysis.margins(analysis.discrete_loop(qw.QuarterCar(),
                                                                       ll)).phase_margin_deg,
                               abs=0.5)
    assert env.phase_margin_deg.shape == (30,)
    with pytest.raises(ValueError, match="nonlinear"):
        batch.bode_envelope(batch.make_study(qw.Fuzzy(), n=2))
