"""The fuzzy system as data: validation, the .fis format, and an independent Mamdani check.

The cross-check evaluates eq. (20) with scikit-fuzzy's own membership functions
(``skfuzzy.trimf``/``trapmf``) and defuzzifier (``skfuzzy.defuzz(..., "centroid")``), the
clipped sets summed (eq. (20)'s aggregation).  skfuzzy's centroid integrates the sampled
aggregate as a polyline, exactly; the aggregate is piecewise linear with kinks only at the
output sets' breakpoints and at the clip points (where a set crosses its rule's strength), so
a universe holding all of those (computed here from the geometry, plus a uniform grid) makes
the sampled polyline the aggregate itself and the centroid exact to rounding: the 1e-9 N
tolerance is rounding headroom, not discretization error.
"""
from pathlib import Path

import numpy as np
import pytest
import skfuzzy
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from qcar_web import sweeps
from qcar_web.controllers.fis import read_fis, to_fis
from qcar_web.controllers.fuzzy import Fuzzy, FuzzyRule, FuzzySet

F = Fuzzy()
MATLAB_FIS = (Path(__file__).parent / "data" / "thesis_matlab.fis").read_text()


def _mf(s: FuzzySet, x):
    x = np.atleast_1d(np.asarray(x, float))
    return skfuzzy.trimf(x, s.points) if s.shape == "tri" else skfuzzy.trapmf(x, s.points)


def _clip_points(s: FuzzySet, h: float):
    a, b, c, d = s.trapezoid
    return [a + h * (b - a), d - h * (d - c)]


def skfuzzy_force(ctrl: Fuzzy, e: float, aggregate=np.add) -> float:
    """Eq. (20) by scikit-fuzzy: membership, min implication, sum (or ``aggregate``) over the
    rules, centroid."""
    x = float(np.clip(e, -ctrl.in_domain_m_s, ctrl.in_domain_m_s))   # the Toolbox clips too
    ins = {s.name: s for s in ctrl.inputs}
    outs = {s.name: s for s in ctrl.outputs}
    d = ctrl.out_domain_n
    strengths = [r.weight * float(_mf(ins[r.input], x)[0]) for r in ctrl.rules]
    y = [np.linspace(-d, d, 2001)]
    for r, h in zip(ctrl.rules, strengths, strict=True):
        y.append(np.asarray(outs[r.output].points))
        y.append(np.asarray(_clip_points(outs[r.output], h)))
    y = np.unique(np.concatenate(y))
    agg = np.zeros_like(y)
    for r, h in zip(ctrl.rules, strengths, strict=True):
        agg = aggregate(agg, np.fmin(h, _mf(outs[r.output], y)))
    return float(skfuzzy.defuzz(y, agg, "centroid"))


# --- scikit-fuzzy cross-check -----------------------------------------------------------------
def test_force_map_matches_skfuzzy_within_1e_9():
    errs = np.concatenate([np.linspace(-0.9, 0.9, 181), [-0.1, 0.1, 0.05, -0.05, 0.0]])
    ours = F.force(errs)
    ref = np.array([skfuzzy_force(F, e) for e in errs])
    assert np.max(np.abs(ours - ref)) < 1e-9
    assert skfuzzy_force(F, -0.1) == pytest.approx(-4.0426, abs=1e-4)
    assert skfuzzy_force(F, 0.1) == pytest.approx(8.0089, abs=1e-4)


def test_max_aggregation_differs_where_clipped_sets_overlap():
    """What a .fis with AggMethod='max' would compute: not eq. (20) at -0.1 m/s, where the
    clipped NSF and NMF overlap on [-6, -3.99] N; equal where one rule fires alone."""
    f_max = skfuzzy_force(F, -0.1, aggregate=np.fmax)
    assert abs(f_max - F.force(-0.1)) > 0.05
    assert skfuzzy_force(F, 0.0, aggregate=np.fmax) == pytest.approx(F.force(0.0), abs=1e-9)


def _design(draw_pts, n_in, n_out, d_in, d_out):
    """A random system: sorted breakpoints, input sets chained so they cover the range."""
    inputs, left = [], -d_in
    for k in range(n_in):
        last = k == n_in - 1
        a, b, c = sorted(draw_pts[3 * k: 3 * k + 3])
        peak = left + (d_in * 2) * a / n_in
        right = d_in if last else min(d_in, peak + 0.05 + (d_in * 2) * c / n_in)
        foot = left - 0.01
        shape = "trap" if k in (0, n_in - 1) else "tri"
        pts = ((foot, peak, right) if shape == "tri"
               else (foot, min(peak, right), right, right + (0.1 if last else 0.05)))
        inputs.append(FuzzySet(f"I{k}", shape, pts))
        left = right - 0.02 - 0.01 * b
    outputs = []
    for k in range(n_out):
        a, b, c = sorted(draw_pts[3 * k + 1: 3 * k + 4])
        pts = tuple(-d_out + 2 * d_out * v for v in (a, b, c))
        if pts[0] < pts[2]:
            outputs.append(FuzzySet(f"O{k}", "tri", pts))
    return inputs, outputs


@settings(max_examples=30, deadline=None)
@given(pts=st.lists(st.floats(0.0, 1.0), min_size=40, max_size=40),
       n_in=st.integers(2, 6), n_out=st.integers(2, 6), d_in=st.floats(0.2, 2.0),
       d_out=st.floats(5.0, 60.0), w=st.lists(st.floats(0.1, 1.0), min_size=8, max_size=8),
       e=st.floats(-2.5, 2.5))
def test_random_systems_match_skfuzzy(pts, n_in, n_out, d_in, d_out, w, e):
    inputs, outputs = _design(pts, n_in, n_out, d_in, d_out)
    assume(outputs)
    rules = tuple(FuzzyRule(s.name, outputs[(k * 5) % len(outputs)].name, w[k])
                  for k, s in enumerate(inputs))
    try:
        ctrl = Fuzzy(d_in, d_out, tuple(inputs), tuple(outputs), rules)
    except ValueError:
        assume(False)
    assert ctrl.force(e) == pytest.approx(skfuzzy_force(ctrl, e), abs=1e-9 * d_out)


# --- the default is the thesis's system -----------------------------------------------------
def test_default_is_seven_sets_and_table_4():
    assert F.input_names == ("NLE", "NME", "NSE", "ESE", "PSE", "PME", "PLE")
    assert F.output_names == ("NLF", "NMF", "NSF", "ESF", "PSF", "PMF", "PLF")
    assert [(r.input, r.output, r.weight) for r in F.rules] == [
        (a, b, 1.0) for a, b in zip(F.input_names, F.output_names, strict=True)]
    assert Fuzzy.from_knobs() == F
    assert round(F.force(-0.1), 3) == -4.043 and round(F.force(0.1), 3) == 8.009
    psf = F.outputs[4]
    assert psf.shape == "tri" and psf.points[2] - psf.points[1] > 5 * (psf.points[1] - 0.0)


def test_input_outside_the_range_is_clipped():
    assert F.force(5.0) == F.force(0.8) and F.force(-1e9) == F.force(-0.8)
    assert np.isnan(F.force(float("nan")))


def test_domain_change_scales_the_sets():
    g = sweeps.with_param(F, "in_domain_m_s", 1.6)
    assert g.inputs[2].points == pytest.approx((-0.8, -0.4, 0.0))
    assert g.force(-0.2) == pytest.approx(F.force(-0.1), abs=1e-12)
    h = sweeps.with_param(F, "out_domain_n", 60.0)
    assert h.force(0.1) == pytest.approx(2 * F.force(0.1), rel=1e-12)


# --- .fis ------------------------------------------------------------------------------------
def test_fis_round_trip_is_exact():
    assert read_fis(to_fis(F)).fuzzy == F
    g = Fuzzy.from_knobs(in_domain_m_s=0.63, out_domain_n=41.7, psf_widening=0.123456789)
    assert read_fis(to_fis(g)).fuzzy == g


def test_fis_round_trip_of_an_edited_asymmetric_system():
    ins = list(F.inputs)
    ins[4] = FuzzySet("PSE", "trap", (0.0, 0.13, 0.21, 0.43))
    outs = list(F.outputs)
    outs[2] = FuzzySet("NSF", "tri", (-7.25, -2.5, 0.0))
    rules = (*F.rules[:6], FuzzyRule("PLE", "PLF", 0.75), FuzzyRule("PSE", "PMF", 0.3))
    g = Fuzzy(inputs=tuple(ins), outputs=tuple(outs), rules=rules)
    text = to_fis(g)
    assert "MF5='PSE':'trapmf',[0 0.13 0.21 0.43]" in text and "7, 7 (0.75) : 1" in text
    assert "AggMethod='sum'" in text and "NumRules=8" in text
    assert read_fis(text).fuzzy == g


def test_matlab_written_fis_loads_with_a_note_on_aggregation():
    read = read_fis(MATLAB_FIS)
    g = read.fuzzy
    assert read.name == "thesis_asym" and g.input_names == F.input_names
    assert g.inputs[0] == FuzzySet("NLE", "trap", (-1.44, -0.96, -0.8, -0.4))
    assert len(read.notes) == 1 and "max" in read.notes[0] and "eq. (20)" in read.notes[0]
    e = np.linspace(-1.0, 1.0, 401)
    # the thesis's system as typed into MATLAB (shoulders beyond the range): the same map
    assert np.max(np.abs(g.force(e) - F.force(e))) < 1e-9


@pytest.mark.parametrize("edit, words", [
    (("MF3='NSE':'trimf',[-0.4 -0.2 0]", "MF3='NSE':'trimf',[-0.2 -0.4 0]"),
     "input set NSE: breakpoints out of order"),
    (("3, 3 (1) : 1", "3, 9 (1) : 1"), "names set 9, which does not exist"),
    (("MF5='PSF':'trimf',[0 3 19.17]", "MF5='PSF':'trimf',[0 3 31]"),
     "output set PSF: breakpoint 31 N is outside the force range"),
    (("MF4='ESE':'trimf',[-0.1 0 0.1]", "MF4='ESE':'trimf',[-0.01 0 0.01]",
      "MF3='NSE':'trimf',[-0.4 -0.2 0]", "MF3='NSE':'trimf',[-0.4 -0.2 -0.02]"),
     "not covered between e = -0.02 and -0.01 m/s (after NSE, before ESE)"),
    (("MF2='NME':'trimf',[-0.75 -0.4 -0.05]", "MF2='NME':'gaussmf',[0.1 -0.4]"),
     "set 'NME' is a gaussmf"),
    (("Type='mamdani'", "Type='sugeno'"), "only Mamdani"),
    (("ImpMethod='min'", "ImpMethod='prod'"), "ImpMethod='prod'"),
    (("DefuzzMethod='centroid'", "DefuzzMethod='mom'"), "DefuzzMethod='mom'"),
    (("NumRules=7", "NumRules=6"), "NumRules=6 but the [Rules] section has 7"),
    (("Range=[-0.8 0.8]", "Range=[0 0.8]"), "must be symmetric"),
    (("NumMFs=7\nMF1='NLE'", "NumMFs=8\nMF1='NLE'"), "NumMFs=8"),
    (("MF7='PLE'", "MF7='NSE'"), "input set NSE: the name is used twice"),
    (("1, 1 (1) : 1", "-1, 1 (1) : 1"), "NOT (negative)"),
    (("2, 2 (1) : 1", "2, 2 (0) : 1"), "rule 2 (NME -> NMF): weight"),
])
def test_bad_fis_names_the_set_or_rule(edit, words):
    text = MATLAB_FIS
    for old, new in zip(edit[::2], edit[1::2], strict=True):
        assert old in text
        text = text.replace(old, new, 1)
    with pytest.raises(ValueError) as info:
        read_fis(text)
    assert words in str(info.value)


@pytest.mark.parametrize("text", ["", "hello", "[System]\nType='mamdani'", "[Input1]\n" * 3,
                                  "x" * 30_000, b"\xff\xfe"])
def test_junk_is_a_value_error(text):
    with pytest.raises(ValueError):
        read_fis(text)


def test_rules_naming_unknown_sets_are_refused():
    with pytest.raises(ValueError, match=r"rule 8 \(PSE -> XXF\): no output set named 'XXF'"):
        Fuzzy(rules=(*F.rules, FuzzyRule("PSE", "XXF")))
    with pytest.raises(ValueError, match=r"rule 1 \(QQ -> NLF\): no input set named 'QQ'"):
        Fuzzy(rules=(FuzzyRule("QQ", "NLF"), *F.rules[1:]))
    with pytest.raises(ValueError, match="input set NSE: a tri has 3 breakpoints, got 2"):
        Fuzzy(inputs=(*F.inputs[:2], FuzzySet("NSE", "tri", (0.0, 1.0)), *F.inputs[3:]))
