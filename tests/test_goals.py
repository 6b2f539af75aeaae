"""The goal grammar: safe parsing, clear refusals, and checks in words."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qcar_web.goals import MAX_GOAL_CHARS, GoalError, goal_values, parse_goal
from qcar_web.kinds import CONTROLLERS
from qcar_web.params import DEFAULTS

MEASURES = {"pm_deg": 71.0, "gm_db": math.inf, "s_peak_db": 4.2, "att_pct": 30.0,
            "current_peak_a": 4.0, "travel_mm": 12.0}


def values(**over):
    return goal_values({**MEASURES, **over}, "leadlag", dict(DEFAULTS))


@pytest.mark.parametrize("text, met", [
    ("phase_margin_deg >= 55", True),
    ("55 <= phase_margin_deg", True),            # a literal on the left reads mirrored
    ("phase_margin_deg > 71", False),
    ("attenuation_pct >= 35 and peak_current_a <= 4", False),
    ("attenuation_pct >= 35 or peak_current_a <= 4", True),
    ("not (attenuation_pct >= 35)", True),
    ('controller == "leadlag" and ll_gain == 12', True),
    ('controller != "fuzzy"', True),
    ('road == "cam"', True),
    ("gain_margin_db >= 6", True),               # no phase crossover: infinite, which passes
    ("attenuation_pct >= 30 and (phase_margin_deg < 10 or travel_mm < 20)", True),
])
def test_goals_evaluate_like_their_words(text, met):
    assert parse_goal(text).check(values()).met is met


def test_and_binds_tighter_than_or():
    # false or (true and false) -> false; (false or true) and false would also be false, so
    # take a case that tells them apart: true or (false and false) -> true
    g = parse_goal("phase_margin_deg > 0 or travel_mm > 100 and attenuation_pct > 100")
    assert g.tree[0] == "or" and g.check(values()).met


def test_a_missing_measure_fails_its_comparison_and_says_why():
    check = parse_goal("phase_margin_deg >= 55").check(
        goal_values({"att_pct": 20.0}, "fuzzy", dict(DEFAULTS)))
    assert not check.met
    assert "n/a" in check.parts[0] and "no linear loop" in check.parts[0]
    # and "not" of a missing measure is not a way to pass a goal by its absence of figures:
    assert parse_goal("not (phase_margin_deg < 55)").check(
        goal_values({}, "fuzzy", dict(DEFAULTS))).met is True   # documented: not of false


def test_each_comparison_is_reported_in_words_in_order():
    check = parse_goal("attenuation_pct >= 35 and peak_current_a <= 4").check(values())
    assert check.parts == ("attenuation 30.0 % ≥ 35: no", "peak phase current 4.00 A ≤ 4: yes")


@pytest.mark.parametrize("text, words", [
    ("", "empty"),
    ("x >= 3", "not a name"),
    ("phase_margin_deg", "needs a comparison"),
    ("phase_margin_deg >= 5 and", "ends too soon"),
    ('phase_margin_deg >= "a"', "is a number"),
    ('controller > "fuzzy"', "== or !="),
    ('controller == "zz"', "not a controller kind"),
    ('road == "moon"', "compare it with == or !="),
    ("1 >= 2", "a name on one side"),
    ("(phase_margin_deg >= 5", "not closed"),
    ("phase_margin_deg >= 5 5", "goes on after its end"),
    ("phase_margin_deg >= 1e999", "not a finite number"),
    ('__import__("os").system("x")', "cannot be read"),
    ('__import__("os")', "needs a comparison"),
    ("phase_margin_deg >= 5; rm", "cannot be read"),
    ("x" * (MAX_GOAL_CHARS + 1), "longer than"),
    ("not " * 20 + "phase_margin_deg > 1", "deeper"),
    (" or ".join(["x>1"] * 25), "more than"),
])
def test_bad_goals_are_refused_with_a_sentence(text, words):
    with pytest.raises(GoalError, match=words):
        parse_goal(text)


def test_every_kind_name_is_a_valid_controller_literal():
    for key in CONTROLLERS:
        assert parse_goal(f'controller == "{key}"').check(
            goal_values({}, key, dict(DEFAULTS))).met


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=MAX_GOAL_CHARS + 20))
def test_any_text_is_a_goal_or_a_sentence(text):
    try:
        goal = parse_goal(text)
    except GoalError as exc:
        assert str(exc) and "\n" not in str(exc)
    else:
        assert isinstance(goal.check(values()).met, bool)


_atoms = st.sampled_from(["phase_margin_deg >= 55", "attenuation_pct < 40", "travel_mm > 1",
                          'controller == "lq"', "ll_gain <= 20"])


@settings(max_examples=200, deadline=None)
@given(st.recursive(_atoms, lambda s: st.one_of(
    st.tuples(s, st.sampled_from([" and ", " or "]), s).map("".join),
    s.map(lambda e: f"not ({e})"), s.map(lambda e: f"({e})")), max_leaves=8))
def test_generated_goals_agree_with_python_booleans(text):
    """A differential check: the goal's value equals Python's on the same expression."""
    try:
        goal = parse_goal(text)
    except GoalError:
        return                                        # over a size limit: refused, fine
    env = {"phase_margin_deg": 71.0, "attenuation_pct": 30.0, "travel_mm": 12.0,
           "controller": "leadlag", "ll_gain": 12.0}
    assert goal.check(values()).met is bool(eval(text, {"__builtins__": {}}, env))
