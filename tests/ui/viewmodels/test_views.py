"""The readout's figures fit what was run: the bounds, the live breakdown, other roads."""
import re

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.params import DEFAULTS, scenario_from_params
from qcar_web.ui.viewmodels import views


def _params(**change):
    p = dict(DEFAULTS)
    p.update(change)
    return p


@pytest.mark.parametrize("aset", ["printed", "as-run"])
def test_default_readout_carries_the_bounds_and_the_breakdown(aset):
    out = views.evaluate("leadlag", _params(assumptions=aset))
    assert re.fullmatch(r"\d+\.\d %", out["ceiling"])
    assert re.fullmatch(r"\d+\.\d %", out["lower"])
    ceiling = float(out["ceiling"].rstrip(" %"))
    lower = float(out["lower"].rstrip(" %"))
    act = scenario_from_params(_params(assumptions=aset)).actuator
    assert ceiling == pytest.approx(
        qw.analysis.attenuation_ceiling(qw.CamRoad(), actuator=act), abs=0.05)
    assert lower == pytest.approx(
        qw.analysis.lower_bound(qw.CamRoad(), actuator=act).attenuation_pct, abs=0.05)
    assert out["attenuation_pct"] <= ceiling and lower < ceiling
    why = " ".join(out["why"])
    assert f"Upper bound {out['ceiling']}" in why and f"Lower bound {out['lower']}" in why
    assert "No controller can pass" not in why and "ceiling" not in why
    # the breakdown (computed only while its box is open) is its own view
    parts = views.breakdown("leadlag", _params(assumptions=aset))
    for phrase in ("current limit removed", "ideal sensors"):
        assert phrase in " ".join(parts)
    # the breakdown's own figure for this design is the headline
    assert any(x.startswith(f"This design here: {out['headline']} (reading: ") for x in parts)
    assert not any("current limit removed" in x for x in out["why"])


def test_breakdown_numbers_are_the_runs_they_name():
    line = next(x for x in views.breakdown("smc", _params())
                if x.startswith("With the current limit removed"))
    scen = scenario_from_params(_params())
    free = qw.Actuator(**views.NO_LIMIT)
    res = qw.simulate(qw.SlidingMode(), **{**scen.kwargs(), "actuator": free})
    assert line == f"With the current limit removed: {res.attenuation_pct:.1f} %."


def test_thesis_figure_only_on_the_thesis_cam():
    assert views.thesis_applies(qw.CamRoad())
    assert not views.thesis_applies(qw.CamRoad(freq_hz=4.0))
    assert not views.thesis_applies(qw.CamRoad(amplitude_m=0.02))
    assert not views.thesis_applies(qw.BumpRoad())
    line = views.evaluate("fuzzy", _params(**{"road-freq": 5.0}))["lines"][0]
    assert "measured only on its 3.5 Hz" in line


@pytest.mark.parametrize("road", ["bump", "step", "iso"])
def test_other_roads_are_measured_against_the_passive_run(road):
    out = views.evaluate("leadlag", _params(road=road))
    assert out["attenuation_pct"] is None and out["ceiling"] == "—"
    assert out["headline_label"] == "RMS sprung-acceleration reduction vs passive"
    value = float(out["headline"].rstrip(" %"))
    assert -100.0 < value < 100.0
    scen = scenario_from_params(_params(road=road))
    res = qw.simulate(qw.LeadLag(), **scen.kwargs())
    passive = qw.simulate(None, **scen.kwargs())
    on = res.controller_on

    def rms(x):
        return np.sqrt(np.mean(x * x))

    expected = 100 * (1 - rms(res.sprung_acceleration[on]) / rms(passive.sprung_acceleration[on]))
    assert value == pytest.approx(expected, abs=0.05)


def test_peak_current_covers_the_whole_run():
    out = views.evaluate("leadlag", _params(road="bump"))
    scen = scenario_from_params(_params(road="bump"))
    res = qw.simulate(qw.LeadLag(), **scen.kwargs())
    peak = float(np.max(np.abs(res.phase_currents)))
    assert any(f"peak phase current {peak:.2f} A over the whole run" in x for x in out["lines"])


def test_ideal_mode_has_no_bounds():
    out = views.evaluate("leadlag", _params(mode="ideal"))
    assert out["ceiling"] == "none" and out["lower"] == "none"


def test_a_flagged_guideline_warns_and_a_clamp_does_not():
    from qcar_web.ui.viewmodels import views as V
    warn = "thermal guideline"
    as_run = V.evaluate("leadlag", {"assumptions": "as-run"})
    printed = V.evaluate("leadlag", {"assumptions": "printed"})
    hits = [w for w in as_run["warnings"] if warn in w]
    assert len(hits) == 1 and "4 A" in hits[0] and "flagged, not clamped" in hits[0]
    assert not any(warn in w for w in printed["warnings"])
    assert as_run["attenuation_pct"] > printed["attenuation_pct"] + 20.0
    # the ceiling follows the set's hard limit and still bounds the design
    assert as_run["attenuation_pct"] < float(as_run["ceiling"].rstrip(" %"))
    assert float(printed["ceiling"].rstrip(" %")) < float(as_run["ceiling"].rstrip(" %"))


@pytest.mark.parametrize("aset", ["printed", "as-run"])
def test_breakdown_gives_the_figure_under_every_other_reading(aset):
    from qcar_web import assumptions
    parts = views.breakdown("leadlag", _params(assumptions=aset))
    others = [r for r in assumptions.ALL_READINGS.values() if r.name != aset]
    assert len(others) == 5
    for other in others:
        line = next(x for x in parts
                    if x.startswith(f"Under the reading {other.reading_label} (current limit"))
        res = qw.simulate(qw.LeadLag(), **{**scenario_from_params(_params()).kwargs(),
                                           "actuator": other.actuator(4.0)})
        assert line.endswith(f": {res.attenuation_pct:.1f} %.")
    # the sentences for and against the reading in force, verbatim from the thesis
    fc = assumptions.get(aset).force_constant
    line = next(x for x in parts if x.startswith("The force constant"))
    for q, _why in (*assumptions.FORCE_CONSTANTS[fc].for_,
                    *assumptions.FORCE_CONSTANTS[fc].against):
        assert q in line
    assert "For: " in line and "Against: " in line


def test_the_readout_names_the_reading_in_force():
    assert views.evaluate("leadlag", _params())["lines"][1].startswith("reading: as printed (")
    line = views.evaluate("leadlag", _params(assumptions="as-run"))["lines"][1]
    assert line.startswith("reading: as run (C = 0.1014 A/N from the 29.6 N rating")
    line = views.evaluate("leadlag", _params(**{"force-constant": "rated-best"}))["lines"][1]
    assert "0.117 A/N from the 29.6 N rating at the best angle" in line and "clamp" in line


@pytest.mark.parametrize("aset, shown", [
    ("printed", "(the 4 A clamp on every phase)"),
    ("as-run", "(the D/A's caps through the amplifiers, 5.12 A on phase A, 5.23 A on phase B, "
               "4.57 A on phase C (the 4 A is a flagged guideline))")])
def test_limit_warning_names_the_limit_that_binds(aset, shown):
    warnings = views.evaluate("smc", _params(assumptions=aset))["warnings"]
    assert any(w.startswith(f"The current limit {shown} binds") for w in warnings), warnings


@pytest.mark.parametrize("mode", ["testbed", "ideal-limited"])
@pytest.mark.parametrize("fc", ["measured", "rated-best", "rated-worst"])
@pytest.mark.parametrize("role", ["clamp", "guideline"])
def test_bands_readout_and_why_name_the_same_limits(fc, role, mode):
    """One story: the current graph's bands are the limits the readout and the why box name,
    with the same numbers, and a rated C is never called eq. (1)'s."""
    p = _params(**{"force-constant": fc, "limit-role": role, "mode": mode})
    out = views.evaluate("smc", p)
    scen = scenario_from_params(p)
    story = views.limit_story(scen)
    caps = scen.actuator.phase_limits_a(hardware=mode == "testbed")
    labels = [a["text"] for a in out["current"]["layout"]["annotations"]]
    levels = sorted({round(float(c), 3) for c in caps})
    for level in levels:
        assert any(f"±{level:g} A" in t for t in labels), (level, labels)
    assert (scen.guideline_a is not None) == any("guideline" in t for t in labels)
    text = " ".join([*out["warnings"], *out["why"]])
    assert story.words in text
    for level in levels:
        assert f"{level:.3g} A" in story.words
    if fc != "measured":
        assert "eq. (1)" not in " ".join(out["why"] + out["lines"])


def test_a_nonlinear_controller_s_loop_figure_is_the_plant_s_bode_reused_across_changes():
    """The fuzzy and sliding-mode loop figure depends on the plant, the name and the road
    only: two designs share it, and it is the plant's Bode figure with its title."""
    from qcar_web.params import controller_from_params
    from qcar_web.ui.plots import figures as fg
    scen = scenario_from_params(DEFAULTS)
    for key, pid, values in (("fuzzy", "fz-in-width", (0.8, 1.6)),
                             ("smc", "smc-epsilon", (0.003, 0.007))):
        loops = [views.loop_analysis(key, controller_from_params(key, {**DEFAULTS, pid: v}),
                                     scen)[0] for v in values]
        assert loops[0] is loops[1]
        omega, gm, gp = views._plant_bode(qw.QuarterCar(), views.BODE_POINTS)
        label = "fuzzy" if key == "fuzzy" else "sliding-mode"
        assert loops[0] == fg.bode_figure(
            [("G", omega, gm, gp)], road_rad_s=scen.road_freq_rad_s,
            title=f"Plant G(s); the {label} controller is nonlinear: no loop transfer "
                  f"function")
