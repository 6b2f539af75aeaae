"""qcar_web.design: the one validated design and the one pipeline to a measured run."""
import dataclasses

import pytest

import qcar_web as qw
from qcar_web.design import DESIGN_ERRORS, Design, run_design
from qcar_web.kinds import KINDS
from qcar_web.params import ALL_PARAMS, DEFAULTS, params_key


def test_a_design_is_validated_once_and_is_a_value():
    d = Design.of("smc", {"smc-epsilon": 1.0, "junk": 3, "duration": "x"})
    p = d.params
    assert list(p) == list(ALL_PARAMS) and p["smc-epsilon"] == ALL_PARAMS["smc-epsilon"].max
    assert p["duration"] == DEFAULTS["duration"]
    assert len(d.notices) == 2 and all(n.endswith(".") for n in d.notices)
    again = Design.of("smc", p)
    assert again == d and hash(again) == hash(d) and again.notices == ()
    assert d.key() == params_key("smc", p)
    assert Design.of("nonsense", {}).controller == "leadlag"
    assert Design.from_store(None) == Design.of("leadlag", {}) == Design.from_store(
        {"controller": "leadlag", "params": DEFAULTS})
    p["smc-epsilon"] = 0.0                  # the dict is a copy: the design is unchanged
    assert d.params["smc-epsilon"] == ALL_PARAMS["smc-epsilon"].max
    assert d.replace(**{"smc-epsilon": 0.003}).params["smc-epsilon"] == 0.003
    assert Design.from_store(d.store()) == d


def test_run_design_measures_on_the_cam_only():
    run = run_design(Design.of("leadlag", DEFAULTS))
    assert isinstance(run.controller, qw.LeadLag)
    assert run.attenuation_pct == pytest.approx(run.results.attenuation_pct)
    assert run.peak_current_a == pytest.approx(abs(run.results.phase_currents).max())
    bump = run_design(Design.of("leadlag", {**DEFAULTS, "road": "bump"}))
    assert not bump.on_cam and bump.attenuation_pct is None and bump.peak_current_a > 0
    ideal = run_design(Design.of("leadlag", DEFAULTS), ideal=True)
    assert ideal.results.ideal and ideal.attenuation_pct != run.attenuation_pct


def test_run_design_asks_the_kinds_preflight_and_passes_its_reason(monkeypatch):
    def refuse(ctrl, plant=None):
        raise ValueError("the LQ servo cannot be designed with these settings: no CARE")
    monkeypatch.setitem(KINDS, "lq", dataclasses.replace(KINDS["lq"], preflight=refuse))
    with pytest.raises(DESIGN_ERRORS, match="cannot be designed"):
        run_design(Design.of("lq", DEFAULTS))
    run_design(Design.of("leadlag", DEFAULTS))        # another kind's own check is untouched
