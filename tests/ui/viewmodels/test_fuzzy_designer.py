"""The fuzzy designer's pure part: tables, drags, the design text in the link, the viewer."""
import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.controllers import Fuzzy, fuzzytext
from qcar_web.controllers.fis import read_fis, to_fis
from qcar_web.controllers.fuzzy import MAX_SETS, FuzzyRule, FuzzySet
from qcar_web.ui import ids
from qcar_web.ui.viewmodels import fuzzy_designer as D
from qcar_web.ui.viewmodels import state, views

F = Fuzzy()


def _shapes():
    return D.sets_figure(F)["layout"]["shapes"]


def _drag(name, x):
    shapes = _shapes()
    i = next(k for k, s in enumerate(shapes) if s["name"] == name)
    return {f"shapes[{i}].xanchor": x, f"shapes[{i}].yanchor": 0.5}, shapes


def test_tables_round_trip():
    assert D.fuzzy_from_rows(D.set_rows(F), D.rule_rows(F), 0.8, 30.0) == F
    rows = D.set_rows(F)
    assert rows[0] == dict(variable="input", name="NLE", shape="trap", a=-0.8, b=-0.8, c=-0.8,
                           d=-0.4)
    assert rows[2]["d"] is None and len(rows) == 14


def test_table_errors_name_the_row_or_set():
    rows = D.set_rows(F)
    rows[2] = dict(rows[2], b="abc")
    with pytest.raises(ValueError, match=r"sets table row 3 \(NSE\): breakpoint b"):
        D.fuzzy_from_rows(rows, D.rule_rows(F), 0.8, 30.0)
    rules = D.rule_rows(F)
    rules[1]["output"] = "XXF"
    with pytest.raises(ValueError, match=r"rule 2 .*no output set named 'XXF'"):
        D.fuzzy_from_rows(D.set_rows(F), rules, 0.8, 30.0)


def test_every_breakpoint_has_a_named_handle():
    names = [s["name"] for s in _shapes()]
    assert len(names) == sum(len(s.points) for s in (*F.inputs, *F.outputs))
    assert "input:PSE:1" in names and "output:PLF:3" in names
    assert all(s["editable"] for s in _shapes())


def test_a_drag_moves_one_side_only_and_stays_in_order():
    params = dict(P.DEFAULTS)
    edit, note = D.apply_edit(params, "drag", _drag("output:PSF:2", 25.0))
    assert note == "Moved output:PSF:2."
    new = fuzzytext.decode(edit["fz-sets"], edit["fz-in-domain"], edit["fz-out-domain"])
    assert new.outputs[4].points == pytest.approx((0.0, 3.0, 25.0), abs=1e-4)
    assert new.outputs[2] == F.outputs[2]               # NSF, the mirror, untouched
    e = np.linspace(-0.8, 0.0, 81)
    assert np.allclose(new.force(e), F.force(e), rtol=0, atol=1e-9)   # negative side as it was
    assert new.force(0.1) > F.force(0.1)
    # a peak dragged past its foot stops at the foot; an output past the range at its edge
    moved = D.apply_moves(F, {"input:PSE:1": (0.9, 1.0), "output:PMF:2": (99.0, 0.0)})
    assert moved.inputs[4].points == (0.0, 0.4, 0.4)
    assert moved.outputs[5].points[2] == 30.0


def test_a_drag_that_opens_a_gap_is_refused_naming_it():
    edit, note = D.apply_edit(dict(P.DEFAULTS), "drag", _drag("input:NLE:3", -0.78))
    assert edit is None
    assert note == ("Edit not applied: the input range is not covered between e = -0.78 and "
                    "-0.75 m/s (after NLE, before NME): no rule fires there; widen or move a "
                    "set.")


def test_edits_add_and_remove_rules_and_read_a_fis():
    params = dict(P.DEFAULTS)
    edit, _ = D.apply_edit(params, "add-rule", None)
    assert len(fuzzytext.decode(edit["fz-sets"], 0.8, 30.0).rules) == 8
    # removing the added rule again is an edit: back to the seven
    back_edit, note = D.apply_edit({**params, **edit}, "remove-rule", None)
    assert note == "Removed the last rule."
    assert len(fuzzytext.decode(back_edit["fz-sets"], 0.8, 30.0).rules) == 7
    # removing the default's last rule (PME's) leaves 0.75-0.8 m/s with no rule: refused
    edit, note = D.apply_edit(params, "remove-rule", None)
    assert edit is None
    assert note == ("Edit not applied: the input range is not covered between e = 0.75 and "
                    "0.8 m/s (after PME): no rule fires there; widen or move a set.")
    g = Fuzzy.from_knobs(in_domain_m_s=0.5, out_domain_n=40.0, psf_widening=0.2)
    edit, note = D.apply_edit(params, "fis", to_fis(g))
    assert note.startswith("Loaded the .fis system") and edit["fz-in-domain"] == 0.5
    back = fuzzytext.decode(edit["fz-sets"], edit["fz-in-domain"], edit["fz-out-domain"])
    assert np.allclose(back.table()[2], g.table()[2], atol=1e-4)
    edit, note = D.apply_edit(params, "fis", to_fis(Fuzzy.from_knobs(in_domain_m_s=5.0)))
    assert edit is None and "outside the error domain" in note
    for junk in (None, 3, "", "[System]"):
        assert D.apply_edit(params, "fis", junk)[0] is None
    assert D.apply_edit(params, "drag", ({"xaxis.range[0]": 1}, _shapes())) == (None, "")


def _row(variable, name):
    return [{"variable": variable, "name": name, "shape": "tri"}]


def _decoded(edit):
    return fuzzytext.decode(edit["fz-sets"], edit["fz-in-domain"], edit["fz-out-domain"])


def test_an_added_input_set_sits_between_peaks_with_a_copy_of_its_rule():
    new, note = D.add_set(F, "input", "NSE")
    assert new.input_names == ("NLE", "NME", "NSE", "E1", "ESE", "PSE", "PME", "PLE")
    assert new.inputs[3] == FuzzySet("E1", "tri", (-0.2, -0.1, 0.0))   # NSE's peak to ESE's
    assert [(r.input, r.output) for r in new.rules][2:4] == [("NSE", "NSF"), ("E1", "NSF")]
    assert note == ("Added input set E1 (-0.2, -0.1, 0 m/s) beside NSE, with the rule "
                    "E1 → NSF (a copy of NSE's).")
    # the new rule fires where the set lies, and only there
    e = np.linspace(-0.8, 0.8, 161)
    inside = (e > -0.2) & (e < 0.0)
    assert not np.allclose(new.force(e[inside]), F.force(e[inside]))
    assert np.allclose(new.force(e[~inside]), F.force(e[~inside]), atol=1e-12)
    # the right end set (peak on the edge): the new set goes to its left; names stay unique
    again, _ = D.add_set(new, "input", "PLE")
    assert again.inputs[-1] == FuzzySet("E2", "tri", (0.4, 0.6, 0.8))


def test_an_added_output_set_has_no_rule_until_one_names_it():
    new, note = D.add_set(F, "output", "PSF")
    assert new.outputs[5] == FuzzySet("F1", "tri", (3.0, 4.995, 6.99))
    assert new.rules == F.rules and note.endswith("no rule names it yet: pick it as a rule's "
                                                  "output.")
    e = np.linspace(-0.8, 0.8, 161)
    assert np.array_equal(new.force(e), F.force(e))


def test_sets_up_to_the_fis_limit_then_a_sentence():
    fz = F
    for _ in range(MAX_SETS - len(F.inputs)):
        fz, _ = D.add_set(fz, "input", "NLE")
    assert len(fz.inputs) == MAX_SETS
    with pytest.raises(ValueError, match=rf"^the input already has {MAX_SETS} sets, the most a "
                                         "design holds; remove one first$"):
        D.add_set(fz, "input", "NLE")
    # the same limit as a .fis import's: what the grid makes, a .fis carries back
    assert read_fis(to_fis(fz)).fuzzy == fz


def test_a_removed_set_takes_its_rules_and_a_gap_is_refused_naming_it():
    new, note = D.remove_set(F, "input", "NSE")
    assert "NSE" not in new.input_names and all(r.input != "NSE" for r in new.rules)
    assert note == "Removed input set NSE and its rule NSE → NSF."
    new, note = D.remove_set(F, "output", "PSF")
    assert "PSF" not in new.output_names and len(new.rules) == 6
    assert note == "Removed output set PSF and its rule PSE → PSF."
    # ESE alone covers e = 0 (NSE and PSE end there): removing it opens a gap, in the words of
    # the design's own check
    with pytest.raises(ValueError) as err:
        D.remove_set(F, "input", "ESE")
    assert str(err.value) == ("without input set ESE and its rule ESE → ESF, the input range "
                              "is not covered at e = 0 m/s (after NSE, before PSE): no rule "
                              "fires there; widen or move a set")
    one = Fuzzy(0.8, 30.0, (FuzzySet("ALL", "trap", (-0.8, -0.8, 0.8, 0.8)),), F.outputs,
                (FuzzyRule("ALL", "ESF"),))
    with pytest.raises(ValueError, match="ALL is the only input set"):
        D.remove_set(one, "input", "ALL")
    with pytest.raises(ValueError, match="the rule table needs 1 to"):
        D.remove_set(one, "output", "ESF")


def test_set_edits_through_the_designer_keep_the_design_or_say_why():
    params = dict(P.DEFAULTS)
    edit, note = D.apply_edit(params, "add-set", _row("output", "NMF"))
    assert "F1" in _decoded(edit).output_names and note.startswith("Added output set F1")
    edit, note = D.apply_edit(params, "remove-set", _row("input", "PSE"))
    assert "PSE" not in _decoded(edit).input_names and note.startswith("Removed input set PSE")
    assert D.apply_edit(params, "remove-set", _row("input", "ESE"))[1].startswith(
        "Edit not applied: without input set ESE and its rule ESE → ESF, the input range is "
        "not covered at e = 0 m/s")
    for junk, why in ((None, "select a set first (click its row in the sets table)"),
                      ([], "select a set first"), (["x"], "select a set first"),
                      (_row("input", "XXE"), "the design has no input set named 'XXE'"),
                      (_row("output", "NSE"), "the design has no output set named 'NSE'"),
                      (_row("both", "NSE"), "the design has no set named 'NSE'")):
        for kind in ("add-set", "remove-set"):
            edit, note = D.apply_edit(params, kind, junk)
            assert edit is None and note.startswith(f"Edit not applied: {why}"), note
            assert note.endswith(".") and note.count(".") == 1, note      # one sentence


def test_a_set_renamed_in_the_table_is_renamed_in_the_rules():
    rows = D.set_rows(F)
    rows[2] = dict(rows[2], name="NSMALL")
    rows[7 + 4] = dict(rows[7 + 4], name="PSFW")
    edit, _ = D.apply_edit(dict(P.DEFAULTS), "sets", rows)
    new = _decoded(edit)
    assert new.input_names[2] == "NSMALL" and new.output_names[4] == "PSFW"
    assert (new.rules[2].input, new.rules[4].output) == ("NSMALL", "PSFW")
    e = np.linspace(-0.8, 0.8, 81)
    assert np.allclose(new.force(e), F.force(e), atol=1e-9)         # the same system renamed


def test_a_design_with_more_input_than_output_sets_is_drawn_everywhere():
    """Eight input sets, seven output sets: the Tune figures (the detail figure once paired
    the two lists and failed on an added set) and the designer draw it."""
    params = dict(P.DEFAULTS)
    edit, _ = D.apply_edit(params, "add-set", _row("input", "NSE"))
    key = views.design_key("fuzzy", dict(params, **edit))
    out = views.evaluate_view(key, ())
    names = [t.get("name") for t in views.detail_view(key)["data"]]
    assert "E1" in names and names.count("NSF") == 1
    assert out["attenuation_pct"] is not None
    view = D.designer_view(key)
    assert view["error"] is None and len(view["set_rows"]) == 15


def test_edited_rows_survive_junk():
    rows = D.rule_rows(F)
    out = D.edited_rows(rows, [{"rowIndex": 1, "data": {"input": "NME", "output": "NSF",
                                                        "weight": 0.5}},
                               {"rowIndex": 99, "data": {}}, {"rowIndex": True}, "x", None])
    assert out[1]["output"] == "NSF" and out[0] == rows[0] and len(out) == 7
    assert D.edited_rows("junk", [{"rowIndex": 0}]) == []


def test_design_text_travels_in_the_link_and_the_json():
    edit, _ = D.apply_edit(dict(P.DEFAULTS), "drag", _drag("output:NSF:0", -12.0))
    r = views.sync_state(ids.FUZZY_EDIT, "", None, "fuzzy", dict(P.DEFAULTS), {}, "tune", edit)
    params = r["store"]["params"]
    assert params["fz-sets"] == edit["fz-sets"] and r["values"]["fz-sets"] == edit["fz-sets"]
    query = state.to_query("fuzzy", params)
    assert "fz-sets=NLE_-1_" in query and len(query) < 400 and "%" not in query
    ctrl, back, notes = state.from_query(query)
    assert (ctrl, back["fz-sets"], notes) == ("fuzzy", params["fz-sets"], [])
    _, again, _ = state.import_design(state.export_design("fuzzy", params))
    assert again["fz-sets"] == params["fz-sets"]
    assert P.controller_from_params("fuzzy", params).outputs[2].points[0] == pytest.approx(-12.0)
    # the domain slider scales the edited design; a width knob replaces it, saying so
    wide = P.controller_from_params("fuzzy", dict(params, **{"fz-out-domain": 60.0}))
    assert wide.outputs[2].points[0] == pytest.approx(-24.0)
    knob = ids.param_id("fz-psf-widening")
    r2 = views.sync_state(knob, "", None, "fuzzy", dict(params, **{"fz-psf-widening": 0.3}),
                          {}, "tune")
    assert r2["store"]["params"]["fz-sets"] == "" and "replaced" in r2["notices"][-1]


def test_a_bad_design_text_is_refused_with_a_notice():
    out, notices = P.clean_params({"fz-sets": "NLE_0_1~~NLF_0_1_2~~NLE_NLF"})
    assert out["fz-sets"] == "" and "Edited sets and rules" in notices[0]
    out, notices = P.clean_params({"fz-sets": "a b"})
    assert out["fz-sets"] == "" and notices


def test_viewer_names_the_fired_rules_at_the_instant():
    view = D.designer_view(views.design_key("fuzzy", P.DEFAULTS))
    assert view["error"] is None and view["trace"]["t"].size == 10000
    fig, lines = D.viewer(view, dict(P.DEFAULTS), 2.0)
    k = D.cursor_index(view["trace"], 2.0)
    e = view["trace"]["e"][k]
    assert lines[0].startswith("t = 2.000 s: e = ")
    fired = [x.split(":")[0] for x in lines[1:]]
    assert fired == [f"{a} → {b}" for a, b, h in D.rule_view(F, e)[1]]
    assert fired == [f"{r.input} → {r.output}" for r, h in
                     zip(F.rules, F.inference(e).firing, strict=True) if h > 0]
    assert D.cursor_index(view["trace"], "junk") == 0
    assert D.cursor_index(view["trace"], 1e9) == 9999
    assert fig["layout"]["title"]["text"].startswith("Rule viewer: t = 2.000 s")


def test_map_shows_the_ghost_and_the_run():
    view = D.designer_view(views.design_key("fuzzy", P.DEFAULTS))
    from qcar_web.ui.plots import figures as fg
    data = fg.decode(view["map"])["data"]
    names = [d["name"] for d in data]
    assert names[:3] == ["negative side mirrored", "F(e)", "run (controller on)"]
    ghost, f = np.asarray(data[0]["y"], float), np.asarray(data[1]["y"], float)
    e = np.asarray(data[1]["x"], float)
    assert np.array_equal(ghost[e <= 0], f[e <= 0])
    assert np.max(f[e > 0] - ghost[e > 0]) > 1.0        # the PSF widening's hump


def test_designer_is_computed_only_for_the_fuzzy_controller(isolated_env, monkeypatch):
    from qcar_web.ui import create_app

    calls = []
    real = D.designer_view
    monkeypatch.setattr(D, "designer_view", lambda key: calls.append(key) or real(key))
    client = create_app().server.test_client()
    outs = ["fuzzy-designer.hidden", "fuzzy-sets-graph.figure", "fuzzy-map-graph.figure",
            "fuzzy-sets-grid.rowData", "fuzzy-rules-grid.rowData", "time-cursor.max"]

    def post(controller):
        body = {"output": ".." + "...".join(outs) + "..",
                "outputs": [dict(zip(("id", "property"), o.split("."), strict=True))
                            for o in outs],
                "inputs": [{"id": "fuzzy-design", "property": "data",
                            "value": {"controller": controller, "params": dict(P.DEFAULTS)}}],
                "changedPropIds": ["fuzzy-design.data"], "state": []}
        r = client.post("/_dash-update-component", json=body)
        assert r.status_code in (200, 204), r.get_data(as_text=True)[:300]
        return r.get_json()["response"] if r.status_code == 200 else {}

    out = post("smc")
    assert calls == [] and out["fuzzy-designer"]["hidden"] is True
    out = post("fuzzy")
    assert len(calls) == 1 and out["fuzzy-designer"]["hidden"] is False
    assert len(out["fuzzy-sets-grid"]["rowData"]) == 14


def test_a_click_on_the_velocity_graph_picks_the_cursor_time():
    assert D.cursor_from_click({"points": [{"x": 2.5, "y": 0.1}]}, 10.0) == 2.5
    assert D.cursor_from_click({"points": [{"x": 99}]}, 10.0) == 10.0
    assert D.cursor_from_click({"points": [{"x": -1}]}, 10.0) == 0.0
    for junk in (None, {}, {"points": []}, {"points": ["x"]}, {"points": [{"x": "abc"}]}, 3):
        assert D.cursor_from_click(junk, 10.0) is None


def test_each_designer_trigger_asks_for_its_edit():
    from qcar_web.ui import ids
    from qcar_web.ui.panels.fuzzy_panel import edit_request

    args = dict(relayout={"shapes[0].x0": 1}, fig={"layout": {"shapes": ["s"]}}, set_rows=[],
                set_change=None, rule_rows=[], rule_change=None, selected=[{"set": "Z"}],
                upload=None)
    assert edit_request(ids.FUZZY_SETS_MOVE, **args) == ("drag", ({"shapes[0].x0": 1}, ["s"]))
    assert edit_request(ids.FUZZY_ADD_RULE, **args) == ("add-rule", None)
    assert edit_request(ids.FUZZY_REMOVE_SET, **args) == ("remove-set", [{"set": "Z"}])
    assert edit_request("something-else", **args) is None
    with pytest.raises(ValueError):
        edit_request(ids.FUZZY_UPLOAD_FIS, **{**args, "upload": "not a data url"})
