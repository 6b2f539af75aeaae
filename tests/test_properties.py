"""Property-based tests over the backend's parameter space (hypothesis): no crash, no NaN,
the physical invariants hold whatever the design."""
import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import qcar_web as qw

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])

roads = st.one_of(
    st.builds(qw.CamRoad, freq_hz=st.floats(0.5, 20), amplitude_m=st.floats(0, 0.05)),
    st.builds(qw.BumpRoad, height_m=st.floats(-0.05, 0.05), length_s=st.floats(0.02, 0.5),
              start_s=st.floats(0, 0.5)),
    st.builds(qw.IsoRoad, road_class=st.sampled_from("ABCDE"), speed_m_s=st.floats(1, 30),
              seed=st.integers(0, 1000), n_components=st.integers(10, 60)),
)
controllers = st.one_of(
    st.none(),
    st.builds(qw.LeadLag, gain=st.floats(0.1, 60)),
    st.builds(qw.SlidingMode, w1=st.floats(1, 1000), w2=st.floats(0.01, 1),
              eps=st.floats(0, 0.05), guard=st.sampled_from(["deadband", "boundary", "sign"])),
    st.builds(qw.LQServo, r=st.floats(1e-4, 1.0), integrator=st.booleans()),
    st.builds(qw.Fuzzy.from_knobs, psf_widening=st.floats(0, 0.4)),
)
plants = st.builds(qw.QuarterCar, ms=st.floats(0.5, 10), mus=st.floats(0.5, 10),
                   k=st.floats(100, 5000), cw=st.floats(0, 200), kw=st.floats(50, 5000))


@FAST
@given(ctrl=controllers, road=roads, plant=plants, limit=st.floats(0.5, 6.0),
       seed=st.integers(0, 2**31))
def test_testbed_runs_are_finite_and_respect_limits(ctrl, road, plant, limit, seed):
    act = qw.Actuator(design_limit_a=limit)
    res = qw.simulate(ctrl, road=road, plant=plant, duration_s=1.0, actuator=act, seed=seed)
    for arr in (res.state, res.force, res.phase_currents, res.dac_voltages, res.measurements):
        assert np.all(np.isfinite(arr))
    assert np.all(np.abs(res.phase_currents) <= limit + 1e-3)     # design limit, then D/A
    assert np.all(np.abs(res.phase_currents) <= 6.0)
    assert np.all(np.abs(res.dac_voltages) <= 10.0)
    # each phase's produced force comes from the currents that flow: never more than asked
    assert np.all(np.abs(res.force) <= np.abs(res.force_command) + 1e-2)


@FAST
@given(ctrl=controllers, road=roads)
def test_ideal_runs_are_balanced_or_flagged(ctrl, road):
    res = qw.simulate(ctrl, road=road, duration_s=1.0, ideal=True)
    assert np.all(np.isfinite(res.state)) and np.all(np.isfinite(res.phase_currents))
    if not res.diverged:
        scale = max(1.0, float(np.max(np.abs(res.phase_currents))))
        np.testing.assert_allclose(res.phase_currents.sum(axis=1), 0.0, atol=1e-9 * scale)


@FAST
@given(ctrl=controllers)
def test_attenuation_is_finite_unless_the_run_diverged(ctrl):
    res = qw.simulate(ctrl, duration_s=2.0)    # on, then off at 1 s: both segments exist
    if ctrl is None:                            # open loop: the controller is never on
        with pytest.raises(ValueError, match="no controller-on segment"):
            _ = res.attenuation_pct
    elif res.diverged:
        with pytest.raises(ValueError, match="diverged"):
            _ = res.attenuation_pct
    else:
        assert np.isfinite(res.attenuation_pct)


#: The plant's documented ranges (QuarterCar's checks): value inside -> accepted.
PLANT_RANGES = {"ms": (0.01, 1e4), "mus": (0.01, 1e4), "k": (0.0, 1e7), "cw": (0.0, 1e5),
                "kw": (0.0, 1e7)}


@settings(max_examples=60, deadline=None)
@given(f=st.floats(allow_nan=True, allow_infinity=True), name=st.sampled_from(
    sorted(PLANT_RANGES)))
def test_plant_parameters_accepted_exactly_inside_their_range(f, name):
    lo, hi = PLANT_RANGES[name]
    if math.isfinite(f) and lo <= f <= hi:
        p = qw.QuarterCar(**{name: f})
        assert np.all(np.isfinite(p.a))
    else:
        with pytest.raises(ValueError, match=rf"^{name} .*{re.escape(repr(f))}"):
            qw.QuarterCar(**{name: f})
