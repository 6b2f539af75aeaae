"""Guided lessons: every shipped lesson loads, and every number its text states is what the
model shows in that step's state (checked through the dashboard's own evaluation); bad lesson
files are refused with a sentence naming the step and the parameter."""
import json

import numpy as np
import pytest

from qcar_web.params import DEFAULTS, controller_from_params, scenario_from_params
from qcar_web.simulation import simulate
from qcar_web.ui.viewmodels import lessons as L
from qcar_web.ui.viewmodels import views

SHIPPED = L.lesson_files()


def test_the_five_lessons_ship():
    assert sorted(SHIPPED) == [1, 2, 3, 4, 5]
    titles = [L.load_lesson(n).title for n in sorted(SHIPPED)]
    for word, title in zip(("open loop", "lead-lag", "current limit", "fuzzy", "eps"), titles,
                           strict=True):
        assert word in title.lower(), title


def _readout(controller, params) -> str:
    out = views.evaluate(controller, params)
    return " ".join([out["headline"], str(out.get("lower")), str(out.get("ceiling")),
                     *out["lines"], *out["warnings"]])


def _p2p(controller, params, on: bool) -> float:
    res = simulate(controller_from_params(controller, params),
                   **scenario_from_params(params).kwargs())
    t_off = params["switch-off"]
    sel = (res.t > t_off - 2.0) & (res.t < t_off) if on else (res.t > t_off + 2.0)
    return float(np.ptp(res.sprung_velocity[sel]))


@pytest.mark.parametrize("number", sorted(SHIPPED))
def test_every_sentence_is_true_of_the_model(number):
    lesson = L.load_lesson(number)
    for step in lesson.steps:
        ex = step.expect
        assert ex, f"lesson {number} step {step.title!r} states nothing checkable"
        if "readout" in ex:
            text = _readout(step.controller, step.params)
            for claim in ex["readout"]:
                assert claim in text, (number, step.title, claim, text)
                assert claim in step.text or claim.split()[-2] in step.text, (claim, step.text)
        if "readout_default" in ex:
            base = {**step.params}
            for pid in step.changes:
                if pid != "fz-error":
                    base[pid] = DEFAULTS[pid]
            text = _readout(step.controller, base)
            for claim in ex["readout_default"]:
                assert claim in text and claim in step.text
        for key, on in (("p2p_on_m_s", True), ("p2p_off_m_s", False)):
            if key in ex:
                lo, hi = ex[key]
                assert lo <= _p2p(step.controller, step.params, on) <= hi, (number, key)
        if "fuzzy_force_n" in ex:
            e, f = ex["fuzzy_force_n"]
            got = controller_from_params("fuzzy", step.params).force(e)
            assert got == pytest.approx(f, abs=0.005)
            assert f"{f:+.2f} N".lstrip("+") in step.text or f"{f:+.2f} N" in step.text


def _doc(**step):
    base = {"title": "t", "controller": "leadlag", "params": {}, "text": "x"}
    return json.dumps({"format": L.FORMAT, "version": 1, "title": "T",
                       "steps": [{**base, **step}]})


@pytest.mark.parametrize("step, words", [
    ({"params": {"ll-gian": 3}}, ["Step 1", "ll-gian", "not a parameter id"]),
    ({"params": {"ll-gain": 5000.0}}, ["Step 1", "ll-gain", "outside its range"]),
    ({"params": {"ll-gain": "big"}}, ["ll-gain must be a number"]),
    ({"params": {"road": "moon"}}, ["road", "not one of"]),
    ({"controller": "pid"}, ["controller", "pid"]),
    ({"text": ""}, ["needs a text"]),
    ({"params": [1, 2]}, ["params must be an object"]),
])
def test_bad_lessons_are_refused_with_a_sentence(step, words):
    with pytest.raises(L.LessonError) as err:
        L.parse_lesson(_doc(**step))
    for w in words:
        assert w in str(err.value), str(err.value)


@pytest.mark.parametrize("text", ["", "{", "[]", json.dumps({"format": "x"}), b"\xff",
                                  json.dumps({"format": L.FORMAT, "version": 1, "title": "T",
                                              "steps": []})])
def test_not_a_lesson(text):
    with pytest.raises(L.LessonError):
        L.parse_lesson(text)


@pytest.mark.parametrize(("text", "sentence"), [
    ("{", "The lesson file is not valid JSON (Expecting property name enclosed in double "
          "quotes at line 1)."),
    (b"\xff", "The lesson file is not UTF-8 text."),
    ("[]", "The lesson file is not a JSON object."),
    (" " * (L.MAX_LESSON_BYTES + 1), "The lesson file is larger than 64 KB."),
])
def test_unreadable_lesson_files_say_why_in_one_sentence(text, sentence):
    with pytest.raises(L.LessonError) as err:
        L.parse_lesson(text)
    assert str(err.value) == sentence


def test_lesson_numbers_and_steps():
    with pytest.raises(L.LessonError, match="no lesson 99"):
        L.load_lesson(99)
    with pytest.raises(L.LessonError, match="not a lesson number"):
        L.load_lesson("x")
    les = L.load_lesson(2)
    assert L.step_of(les, "2") == 2 and L.step_of(les, "99") == len(les.steps)
    assert L.step_of(les, None) == 1 and L.step_of(les, "-3") == 1


def test_a_step_is_applied_once_so_a_slider_change_during_it_is_kept():
    from qcar_web.ui.panels.classroom import lesson_state

    first = lesson_state("?lesson=2", None)
    assert first["search"].endswith("lesson=2&step=1") and first["applied"] == [2, 1]
    # the link now names the step (and a student moved the gain): nothing is re-applied
    moved = lesson_state("?controller=leadlag&ll-gain=5.0&lesson=2&step=1", [2, 1])
    assert moved["search"] is None and "80.8 rad/s" in moved["text"]
    nxt = lesson_state("?controller=leadlag&ll-gain=5.0&lesson=2&step=1", [2, 1], move=1)
    assert "ll-gain=3.0" in nxt["search"] and nxt["search"].endswith("lesson=2&step=2")
    assert lesson_state("?lesson=2&step=3", [2, 3], move=1)["applied"] == [2, 3]
    assert lesson_state("?view=present", None)["hidden"] is True
    bad = lesson_state("?lesson=9", None)
    assert bad["hidden"] is False and "no lesson 9" in bad["text"] and bad["search"] is None


# --- goals ----------------------------------------------------------------------------------
GOAL_STEPS = [(n, k, step) for n in sorted(SHIPPED)
              for k, step in enumerate(L.load_lesson(n).steps, 1) if step.goal is not None]


def test_every_lesson_has_a_goal():
    assert {n for n, _k, _s in GOAL_STEPS} == set(SHIPPED)


def _candidates(step):
    """The step's own design, then a sweep of each numeric parameter the student can move in
    this step (the controller's own, and the scenario's the goal reads), one at a time."""
    from qcar_web.goals import PARAM_NAMES
    from qcar_web.kinds import KINDS
    from qcar_web.params import ALL_PARAMS

    yield dict(step.params)
    pids = [p.id for p in KINDS[step.controller].params]
    pids += [PARAM_NAMES[n] for n in step.goal.check.names() if n in PARAM_NAMES]
    for pid in dict.fromkeys(pids):
        spec = ALL_PARAMS[pid]
        if spec.kind not in ("float", "int"):
            continue
        if spec.log and spec.min > 0:
            grid = np.geomspace(spec.min, spec.max, 9)
        else:
            grid = np.linspace(spec.min, spec.max, 9)
        for v in grid:
            yield {**step.params, pid: round(float(v)) if spec.kind == "int" else float(v)}


@pytest.mark.parametrize(("number", "k", "step"), GOAL_STEPS,
                         ids=[f"lesson{n}-step{k}" for n, k, _s in GOAL_STEPS])
def test_every_shipped_goal_is_reachable(number, k, step):
    """A design meeting the goal exists: found by a search from the step's own design."""
    from qcar_web.goals import goal_values

    for params in _candidates(step):
        out = views.evaluate(step.controller, params, detail=False)
        check = step.goal.check.check(goal_values(out["measures"], step.controller, params))
        if check.met:
            return
    pytest.fail(f"lesson {number} step {k}: no design found meeting {step.goal.check.source}")


def test_a_required_goal_keeps_next_shut_until_it_holds():
    from qcar_web.goals import goal_values
    from qcar_web.ui.panels.classroom import goal_state, lesson_state

    step = L.load_lesson(2).steps[1]
    assert step.goal.required
    assert lesson_state("?lesson=2&step=2", None)["last"] is True     # shut on arrival
    at_3 = views.evaluate("leadlag", step.params, detail=False)["measures"]
    shut = goal_state([2, 2], "leadlag", step.params, at_3, 0)
    assert shut["met"] is False and shut["next_disabled"] is True and shut["status"] == "not yet"
    assert "attenuation" in shut["parts"] and ": no" in shut["parts"]
    six = {**step.params, "ll-gain": 6.0}
    at_6 = views.evaluate("leadlag", six, detail=False)["measures"]
    assert step.goal.check.check(goal_values(at_6, "leadlag", six)).met
    open_ = goal_state([2, 2], "leadlag", six, at_6, 0)
    assert open_["met"] is True and open_["next_disabled"] is False


def test_hints_come_one_at_a_time():
    from qcar_web.ui.panels.classroom import goal_state

    hints = L.load_lesson(2).steps[1].goal.hints
    seen = [goal_state([2, 2], "leadlag", dict(DEFAULTS), {}, n) for n in range(5)]
    assert [len(s["hints"]) for s in seen] == [0, 1, 2, 3, 3]
    assert seen[3]["hints"] == list(hints) and seen[3]["hint_disabled"] is True
    assert seen[0]["hint_label"] == f"Hint ({len(hints)} left)"
    none = goal_state([2, 1], "leadlag", dict(DEFAULTS), {}, 0)      # a step without a goal
    assert none["hidden"] is True and none["next_disabled"] is None
    assert goal_state(None, "leadlag", dict(DEFAULTS), {}, 0)["hidden"] is True
    assert goal_state(["x", 1], "leadlag", dict(DEFAULTS), {}, 0)["hidden"] is True


@pytest.mark.parametrize("goal, words", [
    ({"check": "phase_margin >= 55", "text": "t"}, ["Step 1", "'phase_margin' is not a name"]),
    ({"check": "phase_margin_deg >= 55"}, ["Step 1 needs a goal text"]),
    ({"check": "phase_margin_deg >= 55", "text": "t", "hints": ["a", "b", "c", "d"]},
     ["at most 3 hints"]),
    ({"check": "phase_margin_deg >= 55", "text": "t", "required": "yes"}, ["true or false"]),
    ({"check": "phase_margin_deg >= 55", "text": "t", "when": 1}, ["no field 'when'"]),
    ("phase_margin_deg >= 55", ["goal is an object"]),
])
def test_bad_goals_are_refused_naming_the_step(goal, words):
    with pytest.raises(L.LessonError) as err:
        L.parse_lesson(_doc(goal=goal))
    for w in words:
        assert w in str(err.value), str(err.value)


def test_a_room_holds_the_class_at_a_step():
    from qcar_web.ui.panels.classroom import goal_state, held, lesson_state

    ahead = lesson_state("?lesson=2&step=3", None, lock=2)
    assert ahead["applied"] == [2, 2] and ahead["search"].endswith("step=2")
    assert "holds the class" in ahead["step"] and ahead["last"] is True
    assert lesson_state("?lesson=2&step=2", [2, 2], move=1, lock=2)["applied"] == [2, 2]
    assert lesson_state("?lesson=2&step=1", [2, 1], lock=2)["last"] is False
    assert lesson_state("?lesson=2&step=3", [2, 3], lock=None)["applied"] == [2, 3]
    assert held(2, 2) and not held(2, 1) and not held(None, 3) and not held(True, 3)
    six = {**DEFAULTS, "ll-gain": 6.0}
    at_6 = views.evaluate("leadlag", six, detail=False)["measures"]
    assert goal_state([2, 2], "leadlag", six, at_6, 0)["next_disabled"] is False
    assert goal_state([2, 2], "leadlag", six, at_6, 0, lock=2)["next_disabled"] is True
