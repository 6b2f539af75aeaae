"""The readings of the thesis: two choices, their named sets, each mapping onto the actuator
measured, every sentence quoted verbatim."""
import math
import os
from pathlib import Path

import numpy as np
import pytest

from qcar_web import CamRoad, LeadLag, analysis, assumptions, inverse_park, simulate
from qcar_web.actuator import Actuator

#: Where the thesis text lives (the quote test fails, loudly, without it).
THESIS_DIR = Path(os.environ.get("QCAR_THESIS_DIR", "/work/shared/seed"))


def _worst_angle_force(aset, current_a):
    """Largest force whose phase currents stay within ``current_a`` at every angle (eq. 1)."""
    z = np.linspace(0.0, 0.0633, 4001)
    peak_per_newton = np.max(np.abs(inverse_park(np.ones_like(z), z, aset.actuator())), axis=1)
    return current_a / peak_per_newton.max()


def test_printed_is_eq1_with_the_measured_constant_and_a_4a_clamp():
    s = assumptions.get("printed")
    act = s.actuator()
    assert act == Actuator()                      # today's model, unchanged
    assert act.c_inv_a_per_n == 0.1383 and act.design_limit_a == 4.0
    assert s.guideline_a() is None
    assert _worst_angle_force(s, 6.0) == pytest.approx(21.69, abs=0.01)
    assert s.force_at_n(6.0) == pytest.approx(_worst_angle_force(s, 6.0), rel=1e-6)


def test_as_run_gives_29_6_n_at_6_a_by_eq1_and_flags_the_limit():
    s = assumptions.get("as-run")
    assert s.c_inv_a_per_n == pytest.approx(6.0 / (2.0 * 29.6))
    assert _worst_angle_force(s, 6.0) == pytest.approx(29.6, rel=1e-6)
    assert s.force_at_n(6.0) == pytest.approx(29.6)
    act = s.actuator(limit_a=4.0)
    assert act.design_limit_a == act.amp_limit_a == 6.0 and act.dac_limit_v == 10.0
    assert s.guideline_a(4.0) == 4.0
    # 29.6 N at the worst angle needs exactly 6 A in phase A
    assert np.max(np.abs(inverse_park(29.6, 0.0, act))) == pytest.approx(6.0)


def _thesis_text() -> str:
    files = sorted(THESIS_DIR.glob("*.txt")) if THESIS_DIR.is_dir() else []
    text = " ".join(f.read_text(encoding="utf-8") for f in files)
    if not text.strip():
        pytest.fail(f"the thesis text is missing: no *.txt under {THESIS_DIR} (set "
                    f"QCAR_THESIS_DIR); the quotes cannot be checked")
    return text


def _quoted(text, quote):
    for sentence in quote.split(". "):
        assert sentence.rstrip(".") in text, sentence


def test_every_choice_quotes_the_thesis_verbatim():
    text = _thesis_text()
    for s in assumptions.ALL_READINGS.values():
        topics = [c.topic for c in s.choices]
        assert {"force constant", "current limit", "amplifiers"} <= set(topics)
        assert len(topics) == len(set(topics))
        for c in s.choices:
            assert c.thesis and c.value and c.reading
            _quoted(text, c.thesis)
    for group in (assumptions.FORCE_CONSTANTS, assumptions.LIMIT_ROLES):
        for opt in group.values():
            assert opt.for_ and opt.against, opt.key      # sentences for *and* against
            for quote, why in (*opt.for_, *opt.against):
                assert why
                _quoted(text, quote)


def test_the_lq_sentence_for_the_clamp_is_quoted():
    """The strongest sentence for the clamp reading is one of its sentences for, and one
    against the guideline."""
    lq = "The maximum current flow is constrained at ± 4 A"
    assert any(lq in q for q, _ in assumptions.LIMIT_ROLES["clamp"].for_)
    assert any(lq in q for q, _ in assumptions.LIMIT_ROLES["guideline"].against)


def test_two_independent_choices_make_six_readings_and_printed_is_the_default():
    assert assumptions.DEFAULT == "printed"
    assert len(assumptions.ALL_READINGS) == 6
    assert assumptions.reading() is assumptions.PRINTED or \
        assumptions.reading() == assumptions.PRINTED
    assert assumptions.reading().actuator() == Actuator()          # the library's default
    cs = {o.key: o.value for o in assumptions.FORCE_CONSTANTS.values()}
    assert cs["measured"] == 0.1383
    assert cs["rated-best"] == pytest.approx(0.1170, abs=5e-5)
    assert cs["rated-worst"] == pytest.approx(0.10135, abs=5e-6)
    best = assumptions.reading("rated-best", "clamp")
    # 29.6 N at 6 A at eq. (1)'s best angle: the largest phase current is sqrt(3) C |f| there
    z = np.linspace(0.0, 0.0633, 4001)
    peak = np.max(np.abs(inverse_park(np.full_like(z, 29.6), z, best.actuator(6.0))), axis=1)
    assert peak.min() == pytest.approx(6.0, rel=1e-4)
    for fc in assumptions.FORCE_CONSTANT_KEYS:
        for role in assumptions.LIMIT_ROLE_KEYS:
            r = assumptions.reading(fc, role)
            assert r.c_inv_a_per_n == cs[fc] and r.limit_is_clamp == (role == "clamp")
            assert assumptions.get(r.name) == r
    with pytest.raises(ValueError, match="force_constant"):
        assumptions.reading("guess", "clamp")


def test_unknown_set_and_bad_limit_raise():
    with pytest.raises(ValueError, match="assumptions"):
        assumptions.get("literal")
    with pytest.raises(ValueError):
        assumptions.AS_RUN.actuator(limit_a=-1.0)


def test_exceedance_fraction_counts_any_phase_over_the_guideline():
    i = np.array([[1.0, -4.5, 3.0], [0.0, 0.0, 0.0], [3.9, -3.9, 0.0], [0.0, 0.0, -4.01]])
    on = np.array([True, True, True, False])
    assert assumptions.exceedance_fraction(i, on, 4.0) == pytest.approx(1 / 3)
    assert assumptions.exceedance_fraction(i, np.zeros(4, bool), 4.0) == 0.0
    with pytest.raises(ValueError):
        assumptions.exceedance_fraction(i, on[:2], 4.0)


def test_exceedance_fraction_is_the_share_of_masked_samples_whose_largest_phase_exceeds():
    """Phase by phase, it counts what the largest |i| of each masked sample says."""
    rng = np.random.default_rng(7)
    i = rng.normal(0.0, 3.0, (2001, 3))
    mask = rng.random(2001) < 0.6
    expected = float(np.mean(np.max(np.abs(i[mask]), axis=1) > 4.0))
    assert assumptions.exceedance_fraction(i, mask, 4.0) == expected
    assert 0.0 < expected < 1.0


def test_as_run_lets_the_current_pass_the_guideline_and_the_ceiling_still_bounds():
    road = CamRoad(3.5, 0.03)
    act = assumptions.AS_RUN.actuator(4.0)
    res = simulate(LeadLag(), road=road, actuator=act)
    peak = float(np.max(np.abs(res.phase_currents[res.controller_on])))
    assert 4.0 < peak <= 5.23 + 1e-9                 # past 4 A, held by the D/A (0.523 A/V x 10 V)
    assert assumptions.exceedance_fraction(res.phase_currents, res.controller_on, 4.0) > 0.1
    att = res.metrics().attenuation_pct
    ceiling = analysis.attenuation_ceiling(road, None, act)
    assert att < ceiling and math.isfinite(ceiling)
    assert att > simulate(LeadLag(), road=road).metrics().attenuation_pct + 20.0
