"""A room's own lesson (issue 29, item 6): the teacher's upload is checked by the shipped
lessons' validator (its size cap first), kept in the room store (SQLite and Redis, beside the
room's state, expiring and closing with it), replaced or removed by the teacher only, and
offered to that room's members only (``lesson=room``)."""
import base64
import json

import pytest

from qcar_web import validation as V
from qcar_web.params import DEFAULTS
from qcar_web.ui.panels import classroom, roomview
from qcar_web.ui.server import classlive
from qcar_web.ui.server import rooms as R
from qcar_web.ui.viewmodels import lessons as L
from qcar_web.ui.viewmodels import state


def _lesson(title="A lesson of our own", gain=5.0, **step):
    return json.dumps({"format": L.FORMAT, "version": L.VERSION, "title": title, "steps": [
        {"title": "Try a gain", "controller": "leadlag", "params": {"ll-gain": gain},
         "text": "Look at the velocity graph.",
         "goal": {"check": "attenuation_pct > 0", "text": "Any attenuation at all.",
                  "hints": ["The gain is the first slider."]}, **step},
        {"title": "Then the fuzzy one", "controller": "fuzzy", "text": "Compare."}]})


def _data_url(text) -> str:
    raw = text if isinstance(text, bytes) else text.encode("utf-8")
    return "data:application/json;base64," + base64.b64encode(raw).decode("ascii")


@pytest.fixture(params=["sqlite", pytest.param("redis", marks=pytest.mark.redis)])
def store(request, tmp_path):
    if request.param == "sqlite":
        return R.SqliteRooms(str(tmp_path / "rooms.sqlite3"))
    return R.RedisRooms(request.getfixturevalue("redis_server").url)


def test_the_lesson_round_trips_through_the_store(store):
    code, key = store.create("t")
    assert store.info(code)["lesson"] is None and store.lesson_text(code) is None
    text = _lesson()
    meta = store.set_lesson(code, key, text.encode("utf-8"))
    assert meta == {"version": 1, "title": "A lesson of our own", "steps": 2,
                    "bytes": len(text.encode("utf-8"))}
    assert store.lesson_text(code) == text                  # kept as sent
    assert store.info(code)["lesson"] == meta and store.info(code)["lesson_version"] == 1
    # the members' polls read the room's state, which does not carry the lesson's text
    assert "Look at the velocity graph" not in store._load(code).to_json()
    # replaced: a new version, the new text; removed: gone, and said when there is none
    new = _lesson("The second draft", gain=7.0)
    assert store.set_lesson(code, key, new)["version"] == 2
    assert store.lesson_text(code) == new
    assert store.set_lesson(code, key, None) is None
    assert store.lesson_text(code) is None and store.info(code)["lesson_version"] == 3
    with pytest.raises(R.RoomError, match="no lesson of its own to remove"):
        store.set_lesson(code, key, None)


def test_only_the_teacher_gives_and_only_its_room_has_it(store):
    code, key = store.create("t")
    other, other_key = store.create("t")
    for wrong in (None, "", other_key):
        with pytest.raises(R.RoomError, match="teacher"):
            store.set_lesson(code, wrong, _lesson())
    store.set_lesson(code, key, _lesson())
    assert store.lesson_text(other) is None and store.info(other)["lesson"] is None
    store.close(code, key)
    with pytest.raises(R.RoomError, match="no open room"):
        store.lesson_text(code)


def test_a_closed_rooms_lesson_is_gone_from_the_store(tmp_path):
    rooms = R.SqliteRooms(str(tmp_path / "rooms.sqlite3"))
    code, key = rooms.create("t")
    rooms.set_lesson(code, key, _lesson())
    rooms.close(code, key)
    with rooms._conn() as db:
        assert db.execute("SELECT COUNT(*) FROM lessons").fetchone()[0] == 0


def test_an_expired_rooms_lesson_goes_with_it(tmp_path, monkeypatch):
    rooms = R.SqliteRooms(str(tmp_path / "rooms.sqlite3"))
    code, key = rooms.create("t")
    rooms.set_lesson(code, key, _lesson())
    t = rooms.now()
    monkeypatch.setattr(rooms, "now", lambda: t + R.ROOM_TTL_S + 10)
    assert rooms._load_lesson(code) is None and rooms._count() == 0
    with rooms._conn() as db:
        assert db.execute("SELECT COUNT(*) FROM lessons").fetchone()[0] == 0


@pytest.mark.redis
def test_on_redis_the_lesson_expires_and_closes_with_its_room(redis_server):
    rooms = R.RedisRooms(redis_server.url)
    code, key = rooms.create("t")
    rooms.set_lesson(code, key, _lesson())
    r = redis_server.client
    lesson_key, room_key = rooms._lesson_key(code), R.RedisRooms.PREFIX + code
    assert 0 < r.ttl(lesson_key) <= r.ttl(room_key) + 1
    r.expire(lesson_key, 100)
    rooms.push(code, key, "lq", R.clean_design("lq", {})[1])     # any change renews both
    assert r.ttl(lesson_key) > 100
    rooms.close(code, key)
    assert not r.exists(lesson_key)


def test_too_large_is_refused_naming_the_cap_before_parsing(store, monkeypatch):
    code, key = store.create("t")
    parsed = []                                 # the JSON parser is never reached
    monkeypatch.setattr(V, "loads_bounded", lambda *a: parsed.append(a))
    big = _lesson(text="x" * L.MAX_LESSON_BYTES)
    data = {"code": code, "role": "teacher", "key": key}
    cap = f"{L.MAX_LESSON_BYTES / 1000:g} KB"
    said = roomview.lesson_upload_outcome(store, data, {"contents": _data_url(big)})
    assert said == f"The lesson was not accepted: the file is larger than {cap}."
    # the browser's gate keeps a file over the cap back and sends its size only
    said = roomview.lesson_upload_outcome(store, data, {"too_large_bytes": 10**7})
    assert said == f"The lesson was not accepted: the file is larger than {cap}."
    # just over the cap, past the base64 check: the validator's own cap refuses it
    with pytest.raises(R.RoomError) as err:
        store.set_lesson(code, key, " " * (L.MAX_LESSON_BYTES + 1))
    assert str(err.value) == f"The lesson was not accepted: The lesson file is larger than {cap}."
    assert store.lesson_text(code) is None and parsed == []


BAD = [b"\xff\xfe", "{", "[]", json.dumps({"format": "x"}),
       _lesson(params={"ll-gain": 1e9}), _lesson(params={"no-such-id": 1}),
       _lesson(controller="pid"), _lesson(goal={"check": "__import__('os')", "text": "t"}),
       _lesson(title="")]


@pytest.mark.parametrize("text", BAD)
def test_a_bad_lesson_gets_the_validators_own_sentence(store, text):
    code, key = store.create("t")
    with pytest.raises(L.LessonError) as want:
        L.parse_lesson(text)
    said = roomview.lesson_upload_outcome(store, {"code": code, "role": "teacher", "key": key},
                                          {"contents": _data_url(text), "filename": "x.json"})
    assert said == f"The lesson was not accepted: {want.value}"
    assert "Traceback" not in said and said.endswith(".")
    assert store.lesson_text(code) is None


def test_the_upload_outcome_says_what_was_stored(store):
    code, key = store.create("t")
    said = roomview.lesson_upload_outcome(store, {"code": code, "role": "teacher", "key": key},
                                          {"contents": _data_url(_lesson())})
    assert said.startswith("The room's lesson is now A lesson of our own (2 steps)")
    student = {"code": code, "role": "student", "student": "s" * 22}
    assert roomview.lesson_upload_outcome(store, student, {"contents": _data_url(_lesson(
        "Mine"))}) == "Only the room's teacher can give it a lesson."
    assert roomview.lesson_upload_outcome(store, None, None) == \
        "Only the room's teacher can give it a lesson."
    assert "no file content" in roomview.lesson_upload_outcome(
        store, {"code": code, "role": "teacher", "key": key}, {"contents": 5})


def test_decode_upload_takes_its_cap():
    assert state.decode_upload(_data_url("x" * 100), max_bytes=1000) == b"x" * 100
    with pytest.raises(ValueError, match="larger than 1 KB"):
        state.decode_upload(_data_url("x" * 2000), max_bytes=1000)


def test_only_the_rooms_members_open_it(store):
    code, key = store.create("t")
    other, _ = store.create("t")
    store.set_lesson(code, key, _lesson("<b>Ours</b> & theirs"))
    student = {"code": code, "role": "student", "student": "s" * 22}
    les = roomview.lesson_loader(store, student)(L.ROOM_LESSON)
    assert les.title == "<b>Ours</b> & theirs" and les.number == L.ROOM_LESSON
    assert roomview.lesson_loader(store, {**student, "role": "teacher", "key": key})(
        "room").steps[0].params["ll-gain"] == 5.0
    with pytest.raises(L.LessonError, match="join the room"):
        roomview.lesson_loader(store, None)(L.ROOM_LESSON)
    with pytest.raises(L.LessonError, match="no lesson of its own"):
        roomview.lesson_loader(store, {**student, "code": other})(L.ROOM_LESSON)
    # shipped lessons open as before, in a room or not
    assert roomview.lesson_loader(store, student)("2").number == 2
    assert roomview.lesson_loader(store, None)(2).number == 2


def test_the_lesson_choice_offers_it_in_its_room_only(store):
    shipped = roomview.lesson_options(None)
    assert [o["value"] for o in shipped] == [str(n) for n in sorted(L.lesson_files())]
    code, key = store.create("t")
    meta = store.set_lesson(code, key, _lesson("<i>Ours</i>"))
    opts = roomview.lesson_options(store.info(code)["lesson"])
    assert opts[:-1] == shipped and opts[-1] == {"label": "This room's lesson: <i>Ours</i>",
                                                 "value": "room"}
    assert meta["title"] == "<i>Ours</i>"          # text, drawn as text (never markup)
    assert roomview.lesson_link("room", "?controller=lq&room=ABCD&lesson=2&step=3") == \
        "?room=ABCD&lesson=room&step=1"
    for bad in (None, "", "x", "1234", "²", 3):
        assert roomview.lesson_link(bad, "") is None


def test_the_rooms_lesson_runs_like_a_shipped_one(store):
    code, key = store.create("t")
    store.set_lesson(code, key, _lesson())
    me = {"code": code, "role": "student", "student": "s" * 22}
    load = roomview.lesson_loader(store, me)
    r = classroom.lesson_state("?room=X&lesson=room", None, load=load)
    assert r["title"] == "A lesson of our own" and r["applied"] == ["room", 1]
    assert "lesson=room" in r["search"] and "ll-gain=5" in r["search"]
    r2 = classroom.lesson_state("?lesson=room&step=1", ["room", 1], move=1, load=load)
    assert r2["applied"] == ["room", 2] and r2["last"]
    # outside the room the same link says why, in the bar
    out = classroom.lesson_state("?lesson=room", None)
    assert out["search"] is None and "join the room" in out["text"]
    step, last = L.applied_step(["room", 1], load)
    assert step.goal is not None and not last
    assert L.applied_step(["room", 1]) == (None, True)
    rep = roomview.page_report("leadlag", DEFAULTS, ["room", 1],
                               {"att_pct": 20.0, "current_peak_a": 3.0}, load)
    assert rep["lesson"] == "room" and rep["goal_met"] is True
    assert classlive.clean_report(rep)["lesson"] == "room"
    assert classlive.clean_report({**rep, "lesson": "other"})["lesson"] == 0
    classlive.report(store, code, "s" * 22, "Ada", "leadlag", DEFAULTS, rep)
    _v, rows = classlive.class_grid(store, code, key)
    grid = roomview.class_grid_table(rows)
    assert "the room's lesson, step 1" in str(grid)
