"""Every control visibly acts, or its note says why not (ui/viewmodels/notes.py)."""
import pytest

import qcar_web as qw
from qcar_web.params import ALL_PARAMS, DEFAULTS, scenario_from_params
from qcar_web.ui.viewmodels import notes


def _params(**change):
    p = dict(DEFAULTS)
    p.update(change)
    return p


def test_probe_spans():
    eps = ALL_PARAMS["smc-epsilon"]
    assert notes.probe_values(eps, 0.004) == pytest.approx([0.002, 0.009])   # Figs. 20-22
    gain = ALL_PARAMS["ll-gain"]
    lo, hi = notes.probe_values(gain, 12.0)
    assert lo == pytest.approx(4.0) and hi == pytest.approx(36.0)
    assert notes.probe_values(ALL_PARAMS["smc-guard"], "deadband") == ["boundary", "sign"]


def test_eps_at_the_limit_gets_a_note_naming_cause_and_lever():
    found = notes.control_notes("smc", _params())
    note = found["smc-epsilon"]
    assert "No visible effect here" in note and "current limit" in note
    assert "choose the ideal mode" in note
    # the claim is measured: eps 0.002 vs 0.009 really moves the attenuation by < a point
    scen = scenario_from_params(_params())
    a = [qw.simulate(qw.SlidingMode(eps=e), **scen.kwargs()).attenuation_pct
         for e in (0.002, 0.009)]
    assert abs(a[0] - a[1]) < notes.EFFECT_MIN_PCT


def test_the_note_goes_when_the_lever_is_pulled():
    """In ideal mode without the limit the guard shapes the force: no note for eps."""
    found = notes.control_notes("smc", _params(mode="ideal-limited", **{"current-limit": 20.0}))
    assert found["smc-epsilon"] == ""


def test_lq_integrator_note_names_the_uncontrollable_mode():
    note = notes.control_notes("lq", _params())["lq-integrator"]
    assert "uncontrollable" in note and "Q weight z" in note


def test_lead_lag_controls_all_act():
    assert all(v == "" for v in notes.control_notes("leadlag", _params()).values())


def test_display_only_and_scenario_parameters_get_no_note():
    """Display-only controls get no note; of the scenario's, only the current limit (it can
    change nothing under some readings and modes) is measured."""
    found = notes.control_notes("fuzzy", _params())
    assert found["fz-error"] == ""
    assert set(found) == {s.id for s in notes.CONTROLLER_PARAMS["fuzzy"]} | {"current-limit"}


@pytest.mark.parametrize("fc", ["measured", "rated-best", "rated-worst"])
@pytest.mark.parametrize("role", ["clamp", "guideline"])
@pytest.mark.parametrize("mode", ["testbed", "ideal", "ideal-limited"])
def test_the_current_limit_changes_the_run_or_its_note_says_why(fc, role, mode):
    """Under every reading and mode: moving the current limit over 1-6 A changes the run
    (attenuation by a point, or the velocity), or the note beside it says why not."""
    p = _params(**{"force-constant": fc, "limit-role": role, "mode": mode})
    note = notes.control_notes("leadlag", p)["current-limit"]
    atts = []
    for v in notes.CURRENT_LIMIT_PROBES:
        att, _ = notes.measured_run(notes.controller_from_params("leadlag", p),
                                    **notes.scenario_from_params({**p, "current-limit": v})
                                    .kwargs())
        atts.append(att)
    changes = max(atts) - min(atts) >= notes.EFFECT_MIN_PCT
    assert changes == (note == ""), (note, atts)
    if role == "guideline" and mode != "ideal":
        assert "guideline" in note and "Choose 'a clamp'" in note
    if mode == "ideal":
        assert "ideal mode applies no current limit" in note
