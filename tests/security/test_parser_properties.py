"""Property tests (hypothesis) of every parser of user input: a value or a sentence, never an
exception.

Each parser (``.fis``, the fuzzy design text, CSV records and uploads, design files, lessons,
goals and room challenges, links and pins, room codes and names, callback bodies) gets random
text and adversarial text: a valid document with one of its lines,
fields or numbers replaced by hostile tokens (huge counts, 5000-digit integers, ``1e999``,
``nan``, 5e-324, brackets, thousands of separators).  The property: the parser returns a
value, or raises its own ``ValueError`` whose message is one short sentence (no line break, no
traceback, no interpreter internals such as "sys.set_int_max_str_digits" or "cannot convert
float infinity").  Time and memory per input (the 1 s / 50 MB budget) are measured by
``python -m qcar_web.tools.parser_bench``, never asserted here.  The ``repro`` profile of
``tests/conftest.py`` runs the same examples everywhere, with no deadline.
"""
import base64
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qcar_web.controllers import fuzzytext
from qcar_web.controllers.fis import read_fis, to_fis
from qcar_web.controllers.fuzzy import Fuzzy
from qcar_web.goals import MEASURES, GoalError, goal_values, parse_goal
from qcar_web.params import DEFAULTS
from qcar_web.record import parse_csv
from qcar_web.ui.server import callshape, security
from qcar_web.ui.server import rooms as R
from qcar_web.ui.viewmodels import dataview, designtools, lessons, state
from qcar_web.validation import check_json_object, json_depth

SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
INTERNALS = ("Traceback", "set_int_max_str_digits", "float infinity", "object has no attribute",
             "unhashable", "NoneType", "index out of range", "codec can't")

#: Tokens an attacker puts where a number, a name or a count should be.
HOSTILE = ["3e7", "1e18", "1e999", "-1e999", "nan", "inf", "-1", "0", "2.5", "5e-324", "",
           "9" * 5000, "1" + "0" * 400, "[", "]", "[[[[", "'", '"', ",", "," * 2000, "~" * 500,
           "_", "=", ":", "(", ")", "<a href='x'>y</a>", "\x00", "é", "\u202e", "\r", " " * 50]
hostile = st.sampled_from(HOSTILE)
junk_text = st.one_of(st.text(max_size=300),
                      st.text(alphabet="0123456789.,-+eE[]{}()=:'\"_~ \n\t#%", max_size=300),
                      st.lists(hostile, max_size=8).map("".join))


def _sentence_or_value(fn, *args, errors=(ValueError,)):
    """Call ``fn``; a refusal must be one of ``errors`` with a one-sentence message."""
    try:
        return fn(*args)
    except errors as exc:
        msg = str(exc)
        assert 0 < len(msg) < 400, msg[:400]
        assert "\n" not in msg, msg
        assert not any(w in msg for w in INTERNALS), msg
        return None


def _mutate_lines(text: str, data) -> str:
    """``text`` with some of its lines, or a value inside them, replaced by hostile tokens."""
    lines = text.splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(lines) - 1))
        how = data.draw(st.sampled_from(["line", "value", "append", "double"]))
        tok = data.draw(hostile)
        if how == "line":
            lines[k] = tok
        elif how == "value" and "=" in lines[k]:
            lines[k] = lines[k].split("=", 1)[0] + "=" + tok
        elif how == "value" and "," in lines[k]:
            parts = lines[k].split(",")
            parts[data.draw(st.integers(0, len(parts) - 1))] = tok
            lines[k] = ",".join(parts)
        elif how == "append":
            lines[k] += tok
        else:
            lines.insert(k, lines[k])
    return "\n".join(lines) + "\n"


# --- .fis ------------------------------------------------------------------------------------
FIS = to_fis(Fuzzy())


@SETTINGS
@given(st.data())
def test_read_fis_gives_a_system_or_a_sentence(data):
    text = data.draw(st.one_of(junk_text, st.just(FIS).map(lambda t: t)))
    if data.draw(st.booleans()):
        text = _mutate_lines(FIS, data)
    out = _sentence_or_value(read_fis, text)
    if out is not None:
        assert 1 <= len(out.fuzzy.inputs) <= 15 and len(out.fuzzy.rules) <= 40


@SETTINGS
@given(st.data())
def test_fuzzy_design_text_gives_a_system_or_a_sentence(data):
    good = fuzzytext.encode(Fuzzy())
    text = data.draw(st.one_of(st.text(alphabet="abcNLE0123456789_.~-", max_size=400),
                               st.lists(hostile, max_size=6).map("".join)))
    if data.draw(st.booleans()):
        parts = good.split("_")
        k = data.draw(st.integers(0, len(parts) - 1))
        parts[k] = data.draw(st.sampled_from(["9" * 30, "1e999", "nan", "", "~" * 40, "x"]))
        text = "_".join(parts)
    _sentence_or_value(fuzzytext.decode, text, 0.8, 4000.0)


# --- CSV records ------------------------------------------------------------------------------
CSV = "# units: deflection=mm\nt_s,force_n,deflection,ia_a\n" + "".join(
    f"{k * 0.001:.3f},{k % 7},{k % 5},{(k % 3) * 0.1:.1f}\n" for k in range(12))


@SETTINGS
@given(st.data())
def test_csv_records_give_a_record_or_a_sentence(data):
    text = data.draw(junk_text)
    if data.draw(st.booleans()):
        text = _mutate_lines(CSV, data)
    rec = _sentence_or_value(parse_csv, text)
    if rec is not None:
        assert rec.t.size >= 2 and all(v.shape == rec.t.shape for v in rec.channels.values())


@SETTINGS
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200).map(
    lambda b: "data:text/csv;base64," + base64.b64encode(b).decode())))
def test_uploads_give_a_record_or_a_sentence(contents):
    _sentence_or_value(dataview.decode_upload, contents)


# --- JSON: design files, lessons, pins --------------------------------------------------------
json_scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=20),
                         st.builds(lambda: 10 ** 5000), st.builds(lambda: -(10 ** 400)),
                         st.just(5e-324))
json_values = st.recursive(json_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=10)


def _dump(value) -> str:
    import sys

    old = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)            # the attacker's encoder has no limit
    try:
        return json.dumps(value)
    finally:
        sys.set_int_max_str_digits(old)


@SETTINGS
@given(st.data())
def test_design_files_give_a_design_or_a_sentence(data):
    doc = {"format": "qcar-web-design", "version": 1,
           "controller": data.draw(json_values), "params": data.draw(st.one_of(
               json_values, st.dictionaries(st.sampled_from(["duration", "ll-gain", "road"]),
                                            json_values, max_size=3)))}
    text = data.draw(st.one_of(st.just(_dump(doc)), junk_text,
                               st.integers(1, 20_000).map(lambda n: "[" * n + "]" * n),
                               st.just('{"params": {"duration": ' + "9" * 5000 + "}}")))
    _sentence_or_value(state.import_design, text)
    _sentence_or_value(check_json_object, "the file", text, 64_000)
    assert json_depth(text) >= 0


LESSON = json.dumps({"format": lessons.FORMAT, "version": lessons.VERSION, "title": "T",
                     "steps": [{"title": "a", "text": "b", "controller": "smc",
                                "params": {"duration": 3.0}}]})


@SETTINGS
@given(st.data())
def test_lesson_files_give_a_lesson_or_a_sentence(data):
    doc = json.loads(LESSON)
    step = doc["steps"][0]
    where = data.draw(st.sampled_from(["title", "text", "controller", "params", "expect",
                                       "goal", "steps", "version", "format"]))
    value = data.draw(json_values)
    if where in ("steps", "version", "format"):
        doc[where] = value
    else:
        step[where] = value
    text = data.draw(st.one_of(st.just(_dump(doc)), junk_text))
    _sentence_or_value(lessons.parse_lesson, text, errors=(lessons.LessonError,))
    _sentence_or_value(lessons.load_lesson, data.draw(st.one_of(
        st.text(max_size=20), st.integers(), st.just("9" * 5000))),
        errors=(lessons.LessonError,))


@SETTINGS
@given(st.data())
def test_links_and_pins_never_raise(data):
    pins = data.draw(json_values)
    search = data.draw(st.one_of(
        st.text(max_size=300),
        st.just("?" + state.urlencode({"pins": _dump(pins)[:3900]})),
        st.lists(st.tuples(st.sampled_from(["controller", "tab", "lesson", "room", "pins",
                                            "duration", "ll-gain", "fz-sets", "x"]), hostile),
                 max_size=6).map(lambda kv: "?" + state.urlencode(kv))))
    _controller, params, notes = state.from_query(search)
    assert isinstance(params, dict) and all(isinstance(n, str) for n in notes)
    assert state.tab_from_query(search)[0] in state.TABS
    for _k, v in state.classroom_query(search):
        assert len(v) <= 24
    out = designtools.pins_from_query(search)
    assert out is None or all(isinstance(p["name"], str) and len(p["name"]) <= 40
                              and p["query"].startswith("?") for p in out)
    assert designtools.clean_pins(pins) is not None


# --- goals: lesson steps and room challenges --------------------------------------------------
GOAL = 'attenuation_pct >= 35 and ( peak_current_a <= 4 or not controller == "fuzzy" )'
goal_text = st.text(alphabet='()<>=! andortphase_mrgin_degcl0123456789.eE+-"\'', max_size=400)


@SETTINGS
@given(st.data())
def test_goals_give_a_goal_or_a_sentence(data):
    """A lesson's goal and a room's challenge (the teacher's words): parsed, checked on a
    design's figures, or refused with one sentence."""
    text = data.draw(st.one_of(junk_text, goal_text, json_values,
                               st.integers(1, 400).map(lambda n: "(" * n + GOAL + ")" * n)))
    if data.draw(st.booleans()):
        words = GOAL.split(" ")
        words[data.draw(st.integers(0, len(words) - 1))] = data.draw(hostile)
        text = " ".join(words)
    goal = _sentence_or_value(parse_goal, text, errors=(GoalError,))
    if goal is not None:
        measures = {key: data.draw(st.one_of(st.none(), st.floats(), st.booleans()))
                    for key, *_ in MEASURES.values()}
        check = goal.check(goal_values(measures, "leadlag", DEFAULTS))
        assert isinstance(check.met, bool) and all(isinstance(p, str) for p in check.parts)
    _sentence_or_value(R.clean_challenge, text, data.draw(json_values), errors=(R.RoomError,))


@SETTINGS
@given(st.one_of(st.text(max_size=60), json_values))
def test_room_codes_and_names_give_a_value_or_a_sentence(value):
    _sentence_or_value(R.clean_code, value, errors=(R.RoomError,))
    _sentence_or_value(R.clean_name, value, errors=(R.RoomError,))


@SETTINGS
@given(st.one_of(st.text(max_size=200), json_values))
def test_design_uploads_give_bytes_or_a_sentence(contents):
    _sentence_or_value(state.decode_upload, contents)


# --- callback bodies --------------------------------------------------------------------------
SHAPE = callshape.Shape('..a.value...{"name":["ALL"],"type":"p"}.value..', {
    "inputs": [{"id": "b", "property": "n_clicks"},
               {"id": '{"name":["ALL"],"type":"p"}', "property": "value"}],
    "state": [{"id": "c", "property": "data"}]})


@SETTINGS
@given(st.data())
def test_callback_body_checks_answer_a_clause_or_none(data):
    good = {"output": SHAPE.output,
            "outputs": [{"id": "a", "property": "value"},
                        [{"id": {"name": "x", "type": "p"}, "property": "value"}]],
            "inputs": [{"id": "b", "property": "n_clicks", "value": 1},
                       [{"id": {"name": "x", "type": "p"}, "property": "value", "value": 2}]],
            "state": [{"id": "c", "property": "data", "value": None}],
            "changedPropIds": ["b.n_clicks"]}
    body = dict(good)
    for _ in range(data.draw(st.integers(0, 3))):
        field = data.draw(st.sampled_from(sorted(good)))
        body[field] = data.draw(json_values)
    reason = security._bad_update_body(body)
    if reason is None:
        reason = callshape.body_problem(body, SHAPE)
    assert reason is None or (isinstance(reason, str) and "\n" not in reason)
    assert callshape.body_problem(good, SHAPE) is None
