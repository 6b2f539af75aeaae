"""The named assumption sets: each documented mapping onto the actuator, measured."""
import math
from pathlib import Path

import numpy as np
import pytest

from qcar_web import CamRoad, LeadLag, analysis, assumptions, inverse_park, simulate
from qcar_web.actuator import Actuator

THESIS_DIR = Path("/work/shared/seed")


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


def test_every_choice_quotes_the_thesis_verbatim():
    files = sorted(THESIS_DIR.glob("*.txt")) if THESIS_DIR.is_dir() else []
    text = " ".join(f.read_text(encoding="utf-8") for f in files)
    for s in assumptions.SETS.values():
        topics = [c.topic for c in s.choices]
        assert {"force constant", "current limit", "amplifiers"} <= set(topics)
        assert len(topics) == len(set(topics))
        for c in s.choices:
            assert c.thesis and c.value and c.reading
            if text:
                for sentence in c.thesis.split(". "):
                    assert sentence.rstrip(".") in text, (s.name, c.topic)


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
