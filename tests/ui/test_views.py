"""The readout's figures fit what was run: the ceiling, the live breakdown, other roads."""
import re

import numpy as np
import pytest

import qcar_web as qw
from qcar_web.params import DEFAULTS, scenario_from_params
from qcar_web.ui import views


def _params(**change):
    p = dict(DEFAULTS)
    p.update(change)
    return p


@pytest.mark.parametrize("aset", ["printed", "as-run"])
def test_default_readout_carries_the_ceiling_and_the_breakdown(aset):
    out = views.evaluate("leadlag", _params(assumptions=aset))
    assert re.fullmatch(r"\d+\.\d %", out["ceiling"])
    ceiling = float(out["ceiling"].rstrip(" %"))
    act = scenario_from_params(_params(assumptions=aset)).actuator
    assert ceiling == pytest.approx(
        qw.analysis.attenuation_ceiling(qw.CamRoad(), actuator=act), abs=0.05)
    assert out["attenuation_pct"] <= ceiling
    assert "No controller can pass" in " ".join(out["why"])
    # the breakdown (computed only while its box is open) is its own view
    parts = views.breakdown("leadlag", _params(assumptions=aset))
    for phrase in ("current limit removed", "ideal sensors"):
        assert phrase in " ".join(parts)
    # the breakdown's own figure for this design is the headline
    assert f"This design here: {out['headline']}." in parts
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


def test_ideal_mode_has_no_ceiling():
    out = views.evaluate("leadlag", _params(mode="ideal"))
    assert out["ceiling"] == "none"


def test_a_flagged_guideline_warns_and_a_clamp_does_not():
    from qcar_web.ui import views as V
    warn = "thermal guideline"
    as_run = V.evaluate("leadlag", {"assumptions": "as-run"})
    printed = V.evaluate("leadlag", {"assumptions": "printed"})
    hits = [w for w in as_run["warnings"] if warn in w]
    assert len(hits) == 1 and "4 A" in hits[0] and "not clamped at it" in hits[0]
    assert not any(warn in w for w in printed["warnings"])
    assert as_run["attenuation_pct"] > printed["attenuation_pct"] + 20.0
    # the ceiling follows the set's hard limit and still bounds the design
    assert as_run["attenuation_pct"] < float(as_run["ceiling"].rstrip(" %"))
    assert float(printed["ceiling"].rstrip(" %")) < float(as_run["ceiling"].rstrip(" %"))


@pytest.mark.parametrize("aset, other", [("printed", "as-run"), ("as-run", "printed")])
def test_breakdown_names_the_other_assumption_set(aset, other):
    line = next(x for x in views.breakdown("leadlag", _params(assumptions=aset))
                if x.startswith(f"Under the '{other}' assumptions"))
    scen = scenario_from_params(_params(assumptions=other))
    res = qw.simulate(qw.LeadLag(), **scen.kwargs())
    assert line.endswith(f": {res.attenuation_pct:.1f} %.")


@pytest.mark.parametrize("aset, shown", [("printed", "(4 A)"),
                                         ("as-run", "(4.57-5.23 A per phase, D/A and amplifiers)")])
def test_limit_warning_names_the_limit_that_binds(aset, shown):
    warnings = views.evaluate("smc", _params(assumptions=aset))["warnings"]
    assert any(w.startswith(f"The current limit {shown} binds") for w in warnings), warnings


def test_a_nonlinear_controller_s_loop_figure_is_the_plant_s_bode_reused_across_changes():
    """The fuzzy and sliding-mode loop figure depends on the plant, the name and the road
    only: two designs share it, and it is the plant's Bode figure with its title."""
    from qcar_web.params import controller_from_params
    from qcar_web.ui import figures as fg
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
