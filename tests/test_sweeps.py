import math

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.sweeps import (
    CURRENT_TOL_A,
    MAX_RUNS,
    Constraint,
    Point,
    autotune,
    evaluate,
    frequency_sweep,
    sweep,
    with_param,
)


def test_with_param_plain_and_indexed():
    assert with_param(qw.SlidingMode(), "eps", 0.006).eps == 0.006
    lq = with_param(qw.LQServo(), "q[1]", 100.0)
    assert lq.q[1] == 100.0 and lq.q[0] == qw.LQServo().q[0]
    with pytest.raises(ValueError, match="no parameter"):
        with_param(qw.SlidingMode(), "nope", 1.0)


def test_eps_sweep_reports_each_value_and_progress():
    calls = []
    s = sweep(qw.SlidingMode(), "eps", [0.002, 0.005, 0.009], duration_s=4.0,
              progress=lambda d, n: calls.append((d, n)))
    assert calls == [(1, 3), (2, 3), (3, 3)]
    att = s.column("attenuation_pct")
    assert att.shape == (3,) and np.all(np.isfinite(att))
    assert np.all(s.column("peak_current_a") <= 4.0 + 1e-3)


def test_invalid_values_are_flagged_not_nan():
    s = sweep(qw.SlidingMode(), "eps", [0.004, -1.0], duration_s=2.0)
    assert s.valid.tolist() == [True, False]
    assert "eps" in s.points[1].reason
    assert np.all(np.isfinite(s.column("attenuation_pct")))


def test_diverging_design_is_a_point_with_reason():
    p = evaluate(qw.SlidingMode(), duration_s=2.0, ideal=True)   # no limit at all: diverges
    assert not p.valid and "diverged" in p.reason


def test_frequency_sweep_all_controllers():
    ctrls = {k: c() for k, c in qw.CONTROLLERS.items()}
    out = frequency_sweep(ctrls, [2.0, 5.0, 8.0], duration_s=4.0)
    assert set(out) == set(ctrls)
    for s in out.values():
        assert s.values.tolist() == [2.0, 5.0, 8.0]


def test_study_size_is_bounded():
    with pytest.raises(ValueError, match="runs"):
        sweep(qw.SlidingMode(), "eps", np.linspace(0.001, 0.01, MAX_RUNS + 1))


def test_cancel_by_raising_from_progress():
    class Cancelled(Exception):
        pass

    def progress(done, total):
        if done == 2:
            raise Cancelled

    with pytest.raises(Cancelled):
        sweep(qw.SlidingMode(), "eps", [0.002, 0.003, 0.004, 0.005], duration_s=1.0,
              progress=progress)


def test_autotune_improves_lead_lag_within_current_limit():
    base = qw.LeadLag(gain=2.0)          # feasible start, well inside the 4 A limit
    kw = dict(duration_s=4.0, ideal=True, limit_in_ideal=False)   # nothing clips the current
    start = evaluate(base, **kw)
    res = autotune(base, {"gain": (1.0, 40.0)}, current_limit_a=4.0, max_evals=25, **kw)
    assert res.evaluations <= 25 + 1 and res.feasible
    assert res.point.attenuation_pct > start.attenuation_pct + 1.0
    assert res.parameters["gain"] > 2.0
    # the constraint is on the current the run draws (here unclipped: the design's own)
    assert evaluate(res.controller, **kw).peak_current_a <= 4.0 + CURRENT_TOL_A


def test_autotune_is_never_worse_than_its_seeds_and_bounds_the_time_at_the_limit():
    base, kw = qw.LeadLag(), dict(duration_s=4.0, switch_off_s=2.0)
    grid = np.geomspace(1.0, 100.0, 7)
    con = Constraint(4.0, 0.5)
    pts = [evaluate(with_param(base, "gain", g), **kw) for g in grid]
    best = max(p.attenuation_pct for p in pts if con.admits(p))
    res = autotune(base, {"gain": (1.0, 100.0)}, con, max_evals=3,
                   seeds=[{"gain": g} for g in grid], **kw)
    assert res.feasible and res.point.attenuation_pct >= best
    assert res.seed_best[1].attenuation_pct == best and res.point.fraction_at_limit <= 0.5
    assert res.evaluations <= 3 + 1 + grid.size
    # nothing feasible: the start is returned, marked infeasible
    none = autotune(base, {"gain": (1.0, 100.0)}, Constraint(4.0, 0.0), max_evals=3,
                    seeds=[{"gain": 50.0}], **kw)
    assert not none.feasible and none.controller == base
    with pytest.raises(ValueError):
        Constraint(4.0, 1.5)
    with pytest.raises(ValueError):
        autotune(base, {"gain": (1.0, 100.0)}, con, seeds=[{"zeros": 1.0}], **kw)
    assert "40 %" in Constraint(4.0, 0.4).describe()
    assert math.isinf(con.violation(Point(False, 0.0, 0.0, 0.0)))



def test_autotune_is_never_worse_than_a_start_that_meets_its_constraint():
    """Issue 27: a feasible start bounds the result; an infeasible one is said; a parameter
    the search leaves alone keeps the start's value exactly (no "1.005 -> 1.005")."""
    kw = dict(duration_s=4.0, switch_off_s=2.0)
    base = qw.LeadLag(gain=3.0)
    loose = Constraint(10.0, 1.0)
    start = evaluate(base, **kw)
    assert loose.admits(start) and loose.breaks(start) == ""
    # a search that can only go the wrong way (gains below the start) keeps the start
    res = autotune(base, {"gain": (0.05, 3.0)}, loose, max_evals=6, **kw)
    assert res.start_feasible and res.start_point == start
    assert res.point.attenuation_pct >= start.attenuation_pct
    assert res.parameters["gain"] == 3.0 or res.point.attenuation_pct > start.attenuation_pct
    # every tuned value is the start's, bit for bit, or a real move (never exp(log(x)) noise)
    two = autotune(base, {"gain": (1.0, 10.0), "poles_rad_s[2]": (0.5, 2.0)}, loose,
                   max_evals=4, **kw)
    assert two.point.attenuation_pct >= start.attenuation_pct
    for name, v0 in (("gain", 3.0), ("poles_rad_s[2]", base.poles_rad_s[2])):
        v = two.parameters[name]
        assert v == v0 or abs(v - v0) > 1e-9 * v0, (name, v, v0)
    # a start over the current the constraint holds: said, and the result meets it
    tight = Constraint(0.5, 1.0)
    hard = autotune(qw.LeadLag(), {"gain": (0.01, 20.0)}, tight, max_evals=6, **kw)
    assert not hard.start_feasible and "over 0.5 A" in tight.breaks(hard.start_point)
    assert not hard.feasible or tight.admits(hard.point)
