"""Parameter registry validation and URL/JSON state round-trips."""
import json
import math

import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.ui.viewmodels import state


def test_defaults_build_every_controller_and_the_scenario():
    for key in P.CONTROLLER_KEYS:
        ctrl = P.controller_from_params(key, P.DEFAULTS)
        assert ctrl.key == key
    scen = P.scenario_from_params(P.DEFAULTS)
    assert scen.road.freq_hz == 3.5 and scen.duration_s == 10.0 and not scen.ideal
    assert scen.road_freq_rad_s == pytest.approx(2 * math.pi * 3.5)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1e308, 1e308, None, [1, 2],
                                 {"a": 1}, "x" * 10_000, True, "abc"])
def test_clean_params_never_raises_and_stays_in_range(bad):
    flat = {pid: bad for pid in P.ALL_PARAMS}
    out, notices = P.clean_params(flat)
    for pid, spec in P.ALL_PARAMS.items():
        if spec.kind == "choice":
            assert out[pid] in spec.choices
        elif spec.kind == "text":
            assert out[pid] == spec.default         # none of them is a valid design text
        else:
            assert spec.min <= out[pid] <= spec.max and math.isfinite(out[pid])
    if bad is not None:
        assert notices
    for key in P.CONTROLLER_KEYS:  # the cleaned values always build
        P.controller_from_params(key, out)
    P.scenario_from_params(out)


def test_out_of_range_is_clamped_with_a_notice():
    out, notices = P.clean_params({"smc-epsilon": 5.0, "duration": 10.0, "switch-off": 9.9})
    assert out["smc-epsilon"] == P.ALL_PARAMS["smc-epsilon"].max
    assert out["switch-off"] == pytest.approx(9.0)
    assert any("clamped" in n for n in notices) and any("outside the run" in n for n in notices)


def test_query_round_trip_and_only_non_defaults():
    params = dict(P.DEFAULTS, **{"smc-epsilon": 0.006, "lq-r": 0.0123, "road": "iso"})
    q = state.to_query("smc", params)
    assert q.startswith("?controller=smc") and "smc-epsilon=0.006" in q and "ll-gain" not in q
    ctrl, back, notices = state.from_query(q)
    assert ctrl == "smc" and back == params and notices == []


def test_bad_query_gives_defaults_and_notices():
    ctrl, back, notices = state.from_query("?controller=evil&smc-epsilon=nan&zzz=1")
    assert ctrl == "leadlag" and back["smc-epsilon"] == P.DEFAULTS["smc-epsilon"]
    assert len(notices) == 3
    assert state.from_query("?" + "a" * 10_000)[1] == P.DEFAULTS


def test_json_export_import_round_trip():
    params = dict(P.DEFAULTS, **{"fz-psf-widening": 0.2, "mode": "ideal"})
    text = state.export_design("fuzzy", params)
    assert json.loads(text)["controller"] == "fuzzy"
    ctrl, back, notices = state.import_design(text)
    n = len(P.ALL_PARAMS)
    assert (ctrl, back, notices) == ("fuzzy", params, [
        f"The file set the controller (fuzzy) and every parameter ({n})."])
    import base64
    url = "data:application/json;base64," + base64.b64encode(text.encode()).decode()
    assert state.import_design(state.decode_upload(url))[1] == params
    for bad, why in (("not json", "the design file is not valid JSON (Expecting value at "
                                  "line 1)"),
                     ("[]", "the design file is not a JSON object"),
                     (b"\xff{}", "the design file is not UTF-8 text"),
                     (json.dumps({"format": "other"}), "the file is not a qcar-web-design JSON"),
                     (42, "the design file is not text")):
        with pytest.raises(ValueError) as err:
            state.import_design(bad)
        assert str(err.value).startswith(why), str(err.value)


def test_an_upload_is_decoded_to_bytes_or_refused_in_a_sentence():
    import base64
    raw = "ä".encode("latin-1")                       # not UTF-8: the reader says so
    assert state.decode_upload("data:;base64," + base64.b64encode(raw).decode()) == raw
    with pytest.raises(ValueError, match="the design file is not UTF-8 text"):
        state.import_design(state.decode_upload("data:;base64," + base64.b64encode(raw).decode()))
    big = "data:;base64," + "A" * (state.MAX_UPLOAD_BYTES * 4 // 3 + 400)
    for bad, why in ((None, "no file content received"), ("nocomma", "no file content"),
                     (big, "the file is larger than 64 KB")):
        with pytest.raises(ValueError, match=why):
            state.decode_upload(bad)


def test_log_slider_mapping():
    assert state.from_slider("lq-r", state.to_slider("lq-r", 0.005)) == pytest.approx(0.005)
    assert state.from_slider("lq-r", 99) == P.ALL_PARAMS["lq-r"].max
    assert state.from_slider("lq-r", "junk") == P.ALL_PARAMS["lq-r"].default


def test_lq_disturbance_model_reaches_the_design_and_the_link():
    from qcar_web import params as P
    from qcar_web.ui.viewmodels import state
    p = dict(P.DEFAULTS, **{"lq-noise": "plant"})
    assert P.controller_from_params("lq", p).noise_input == "plant"
    controller, back, notices = state.from_query(state.to_query("lq", p))
    assert controller == "lq" and back["lq-noise"] == "plant" and not notices
    cleaned, notes = P.clean_params(dict(P.DEFAULTS, **{"lq-noise": "kalman!"}))
    assert cleaned["lq-noise"] == "eq16" and notes


def test_each_parameter_names_its_controller_field_once():
    """A spec's ``field`` is the attribute it sets: changing the parameter builds the same
    controller as changing that field (the sweeps' syntax), for every controller parameter."""
    import dataclasses

    from qcar_web.sweeps import with_param

    # no single field (see ParamSpec)
    derived = {"fz-in-width", "fz-out-width", "fz-psf-widening", "fz-error", "fz-sets"}
    for key, specs in P.CONTROLLER_PARAMS.items():
        base = P.controller_from_params(key, P.DEFAULTS)
        for spec in specs:
            assert (spec.field is None) == (spec.id in derived), spec.id
            if spec.field is None:
                continue
            if spec.kind == "choice":
                new = spec.choices[-1]
            else:
                new = spec.min if spec.default != spec.min else spec.max
            built = P.controller_from_params(key, dict(P.DEFAULTS, **{spec.id: new}))
            swept = with_param(base, spec.field, spec.field_value(new))
            if key == "fuzzy":       # a domain scales the sets: equal to rounding
                assert np.allclose(built.table()[2], swept.table()[2], rtol=1e-12, atol=1e-9)
            else:
                assert built == swept, spec.id
            assert dataclasses.is_dataclass(built)
    assert all(s.field is None for s in P.SCENARIO_PARAMS)


def test_one_number_parser():
    assert P.parse_number("0.5") == 0.5 and P.parse_number(3) == 3.0
    for bad in (True, None, "nan", "1e999", "x" * 100, [1], {"a": 1}, 10 ** 400, float("inf")):
        assert P.parse_number(bad) is None


def test_assumptions_round_trip_the_url_and_set_the_scenario():
    from qcar_web import assumptions
    assert assumptions.DEFAULT == "printed"
    p, _ = P.clean_params({"assumptions": "as-run", "current-limit": 3.5})
    assert (p["force-constant"], p["limit-role"]) == ("rated-worst", "guideline")
    q = state.to_query("leadlag", p)
    # a named reading is one word in the link; the default reading is left out
    assert "assumptions=as-run" in q and "force-constant" not in q and "limit-role" not in q
    assert "assumptions" not in state.to_query("leadlag", P.DEFAULTS)
    controller, back, notices = state.from_query(q)
    assert controller == "leadlag" and back == p and not notices
    scen = P.scenario_from_params(back)
    # the slider sets the guideline's value; the clamp is the amplifiers' 6 A
    assert scen.assumptions == "as-run" and scen.guideline_a == 3.5
    assert scen.actuator == assumptions.AS_RUN.actuator(3.5)
    assert scen.actuator.design_limit_a == 6.0
    printed = P.scenario_from_params(dict(p, assumptions="printed"))
    assert printed.guideline_a is None and printed.actuator.design_limit_a == 3.5
    assert printed.actuator == qw_actuator(3.5)


def qw_actuator(limit):
    from qcar_web.actuator import Actuator
    return Actuator(design_limit_a=limit)


def test_the_two_choices_travel_apart_in_the_link():
    from qcar_web import assumptions
    p, _ = P.clean_params({"force-constant": "rated-best", "limit-role": "guideline"})
    q = state.to_query("leadlag", p)
    assert "force-constant=rated-best" in q and "limit-role=guideline" in q
    assert "assumptions" not in q
    _, back, notices = state.from_query(q)
    assert back == p and not notices
    scen = P.scenario_from_params(back)
    assert scen.assumptions == "rated-best+guideline"
    assert scen.actuator.c_inv_a_per_n == pytest.approx(6 / (3 ** 0.5 * 29.6))
    assert scen.guideline_a == 4.0
    # one choice alone: the other keeps its default
    _, back, _ = state.from_query("?limit-role=guideline")
    assert P.scenario_from_params(back).assumptions == "measured+guideline"
    assert assumptions.get("measured+guideline").c_inv_a_per_n == 0.1383


def test_bad_assumptions_value_falls_back_with_a_notice():
    _, back, notices = state.from_query("?controller=lq&assumptions=made-up")
    assert back["force-constant"] == "measured" and back["limit-role"] == "clamp"
    assert len(notices) == 1 and "made-up" in notices[0] and "as-run" in notices[0]


def test_partial_import_merges_onto_the_current_design_and_says_what_it_set():
    current = dict(P.DEFAULTS, **{"smc-epsilon": 0.006, "duration": 20.0, "switch-off": 10.0})
    text = json.dumps({"format": state.FORMAT, "params": {"ll-gain": 6.0, "junk": 1}})
    ctrl, back, notices = state.import_design(text, base=("smc", current))
    assert ctrl == "smc" and back == dict(current, **{"ll-gain": 6.0})
    assert notices[0] == ("The file set 1 parameter: ll-gain = 6.0; everything else kept "
                          "its current value.")
    assert "junk" in notices[1]
    text = json.dumps({"format": state.FORMAT, "controller": "lq", "params": {}})
    ctrl, back, notices = state.import_design(text, base=("smc", current))
    assert ctrl == "lq" and back == current and "the controller (lq)" in notices[0]
    # through the state callback: merged onto what the controls hold
    import base64

    from qcar_web.ui import ids
    from qcar_web.ui.viewmodels import views as V
    url = "data:application/json;base64," + base64.b64encode(
        json.dumps({"format": state.FORMAT, "params": {"lq-r": 0.02}}).encode()).decode()
    r = V.sync_state(ids.UPLOAD, "", url, "smc", current, {})
    assert r["store"]["params"] == dict(current, **{"lq-r": 0.02}) and r["controller"] == "smc"
    assert r["notices"][:2] == ["Design imported.", "The file set 1 parameter: lq-r = 0.02; "
                                "everything else kept its current value."]


def test_tab_in_the_link():
    assert state.to_query("smc", P.DEFAULTS, tab="compare") == "?controller=smc&tab=compare"
    assert state.to_query("smc", P.DEFAULTS, tab="tune") == "?controller=smc"
    assert state.to_query("smc", P.DEFAULTS, tab="bogus") == "?controller=smc"
    assert state.tab_from_query("?controller=smc&tab=studies") == ("studies", [])
    assert state.tab_from_query("?controller=smc") == ("tune", [])
    tab, notes = state.tab_from_query("?tab=%3Cscript%3E")
    assert tab == "tune" and "is not a tab" in notes[0]
    for junk in (None, 42, "?" + "a" * 5000, "?tab="):
        assert state.tab_from_query(junk)[0] == "tune"
    # the tab is no unknown parameter for the design
    assert state.from_query("?controller=smc&tab=compare")[2] == []
    from qcar_web.ui import ids
    from qcar_web.ui.viewmodels import views as V
    r = V.sync_state(None, "?controller=lq&tab=compare", None, "leadlag", {}, {})
    assert r["tab"] == "compare" and r["search"] is None
    r = V.sync_state(ids.TABS, "?controller=lq", None, "lq", dict(P.DEFAULTS), {}, "studies")
    assert r["tab"] == "studies" and r["search"] == "?controller=lq&tab=studies"
    r = V.sync_state(None, "?controller=lq&tab=nope", None, "leadlag", {}, {})
    assert r["tab"] == "tune" and any("not a tab" in n for n in r["notices"])
    assert r["search"] == "?controller=lq"


def test_download_names_differ_per_design():
    a = state.download_name("leadlag", P.DEFAULTS, "csv")
    b = state.download_name("leadlag", dict(P.DEFAULTS, **{"ll-gain": 6.0}), "csv")
    assert a.startswith("qcar-leadlag-") and a.endswith(".csv") and len(a) == 25 and a != b
    assert state.download_name("leadlag", dict(P.DEFAULTS), "json") == a[:-3] + "json"
    assert state.download_name("evil/../x", P.DEFAULTS, "csv").startswith("qcar-leadlag-")


def test_the_narrowed_view_is_kept_through_every_change_and_names_only_known_controls():
    from qcar_web.ui.viewmodels import state

    search = "?controller=leadlag&ll-gain=6.0&show=ll-gain.road-freq.nonsense.requirements"
    assert state.shown_controls(search) == ("ll-gain", "road-freq", "requirements")
    assert state.shown_controls("?ll-gain=6.0") is None
    assert state.shown_controls("?show=x") == ()            # narrows to nothing named
    keep = state.classroom_query(search)
    assert ("show", "ll-gain.road-freq.nonsense.requirements") in keep
    again = state.to_query("leadlag", {**P.DEFAULTS, "ll-gain": 8.0}, keep=keep)
    assert "show=ll-gain.road-freq.nonsense.requirements" in again and "ll-gain=8.0" in again
    # a value with anything but letters, digits, - _ . is dropped, never carried
    assert state.shown_controls("?show=ll-gain%3Cscript%3E") is None
