"""The scorecard: each requirement's pass/fail against the design's measures."""
import math

import pytest

from qcar_web import requirements as R
from qcar_web.params import DEFAULTS, REQUIREMENT_PARAMS, clean_params
from qcar_web.ui.viewmodels import views

MEASURES = {"pm_deg": 45.0, "gm_db": 12.0, "s_peak_db": 3.0, "loop_stable": True,
            "att_pct": 60.0, "current_peak_a": 3.5, "travel_mm": 20.0}


def _rows(measures, **bounds):
    params, notes = clean_params({**DEFAULTS, **bounds})
    assert not notes
    return {r["pid"]: r for r in R.scorecard(measures, params)}


def test_every_requirement_parameter_has_one_row():
    rows = R.scorecard(MEASURES, DEFAULTS)
    assert [r["pid"] for r in rows] == [p.id for p in REQUIREMENT_PARAMS]


@pytest.mark.parametrize(("pid", "value", "lo", "hi"), [
    ("req-pm-min", 45.0, 44.0, 46.0), ("req-gm-min", 12.0, 11.0, 13.0),
    ("req-att-min", 60.0, 59.0, 61.0), ("req-current-max", 3.5, 3.6, 3.4),
    ("req-travel-max", 20.0, 21.0, 19.0), ("req-s-peak-max", 3.0, 3.5, 2.5)])
def test_rows_flip_when_the_bound_passes_the_design_value(pid, value, lo, hi):
    assert _rows(MEASURES, **{pid: lo})[pid]["passed"] is True
    assert _rows(MEASURES, **{pid: hi})[pid]["passed"] is False
    assert _rows(MEASURES, **{pid: value})[pid]["passed"] is True     # the bound itself passes


def test_infinite_margins_pass_and_an_unstable_loop_fails_both():
    rows = _rows({**MEASURES, "gm_db": math.inf}, **{"req-gm-min": 40.0})
    assert rows["req-gm-min"]["passed"] and rows["req-gm-min"]["text"] == "infinite"
    rows = _rows({**MEASURES, "loop_stable": False})
    assert not rows["req-pm-min"]["passed"] and not rows["req-gm-min"]["passed"]
    assert "unstable" in rows["req-pm-min"]["text"]


def test_missing_measures_fail_with_the_reason():
    rows = _rows({"att_pct": None, "current_peak_a": 1.0, "travel_mm": 5.0})
    assert not rows["req-pm-min"]["passed"] and rows["req-pm-min"]["text"] == R.NO_LOOP
    assert not rows["req-att-min"]["passed"] and "cam" in rows["req-att-min"]["text"]
    assert all(not r["passed"] for r in R.scorecard("junk", DEFAULTS))


def test_a_nonlinear_controller_has_no_loop_rows_to_fail():
    """Issue 27: no phase margin, gain margin or |S| for a nonlinear controller: n/a with
    the reason, neither passed nor failed; its run's measures are still checked."""
    rows = _rows({"linear": False, "att_pct": 60.0, "current_peak_a": 1.0, "travel_mm": 5.0})
    for pid in ("req-pm-min", "req-gm-min", "req-s-peak-max"):
        assert rows[pid]["passed"] is None and rows[pid]["text"] == f"n/a: {R.NO_LOOP}"
    assert rows["req-att-min"]["passed"] is True and rows["req-current-max"]["passed"] is True
    # a linear design whose loop was not analysed still fails: nothing unchecked passes
    rows = _rows({"linear": True, "att_pct": 60.0, "current_peak_a": 1.0, "travel_mm": 5.0})
    assert rows["req-pm-min"]["passed"] is False


@pytest.mark.parametrize("key", list(views.UI_KINDS))
def test_every_kind_fails_only_what_it_can_have(key):
    from qcar_web.kinds import KINDS
    rows = R.scorecard(views.evaluate(key, DEFAULTS)["measures"], DEFAULTS)
    loop = {r["pid"]: r for r in rows if r["pid"] in ("req-pm-min", "req-gm-min",
                                                       "req-s-peak-max")}
    if KINDS[key].is_linear():
        assert all(r["passed"] is not None for r in loop.values())
    else:
        assert all(r["passed"] is None and "n/a" in r["text"] for r in loop.values())


def test_the_evaluation_carries_the_measures_the_scorecard_reads():
    out = views.evaluate("leadlag", DEFAULTS)
    m = out["measures"]
    assert m["att_pct"] == pytest.approx(out["attenuation_pct"])
    assert f"phase margin {m['pm_deg']:.1f} deg" in " ".join(out["lines"])
    assert m["current_peak_a"] > 0 and m["travel_mm"] > 0 and m["loop_stable"]
    assert set(m["windows"]) == {"on", "off"}
    fz = views.evaluate("fuzzy", DEFAULTS)["measures"]
    assert "pm_deg" not in fz and fz["att_pct"] is not None
