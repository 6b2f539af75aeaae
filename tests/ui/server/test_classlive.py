"""The teacher's live view: reports bounded and throttled, the grid's done / working / stuck,
pacing, snapshots and loading a student's current design (teacher only)."""
import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui.server import classlive as C
from qcar_web.ui.server import rooms as R


@pytest.fixture
def room(tmp_path):
    rooms = R.SqliteRooms(str(tmp_path / "rooms.sqlite3"))
    t = [1000.0]
    rooms.now = lambda: t[0]
    code, key = rooms.create("teacher")
    return rooms, code, key, t


def rep(sig="a1", step=2, met=None, att=30.0, peak=4.0):
    return {"lesson": 2, "step": step, "goal_met": met, "attenuation_pct": att,
            "peak_a": peak, "sig": sig}


def test_reports_reach_the_grid_and_tokens_never_do(room):
    rooms, code, key, _t = room
    assert C.report(rooms, code, "token-aaaaaaaa", "Ada", "leadlag", dict(DEFAULTS), rep())
    assert C.report(rooms, code, "token-bbbbbbbb", "Bo", "fuzzy", dict(DEFAULTS),
                    rep(met=True))
    version, rows = C.class_grid(rooms, code, key, sort="name")
    assert version > 0 and [r["name"] for r in rows] == ["Ada", "Bo"]
    assert {r["name"]: r["state"] for r in rows} == {"Ada": "working", "Bo": "done"}
    assert all("token" not in str(r) for r in rows)
    with pytest.raises(R.RoomError, match="teacher"):
        C.class_grid(rooms, code, "not-the-key")


def test_a_report_too_soon_that_changes_nothing_is_not_saved(room):
    rooms, code, _key, t = room
    args = (rooms, code, "token-aaaaaaaa", "Ada", "leadlag", dict(DEFAULTS))
    assert C.report(*args, rep())
    t[0] += C.REPORT_MIN_S / 2
    assert not C.report(*args, rep())               # unchanged, too soon: nothing written
    assert C.report(*args, rep(sig="b2"))           # a change always goes through
    t[0] += C.REPORT_MIN_S
    assert C.report(*args, rep(sig="b2"))           # the heartbeat, once the gap has passed


def test_stuck_after_two_idle_minutes_or_many_failing_tries(room):
    rooms, code, key, t = room
    C.report(rooms, code, "token-idle0000", "Idle", "leadlag", dict(DEFAULTS), rep(met=False))
    for k in range(C.STUCK_TRIES + 1):              # a new design each time, goal failing
        t[0] += 5.0
        C.report(rooms, code, "token-trier000", "Trier", "leadlag", dict(DEFAULTS),
                 rep(sig=f"s{k}", met=False))
    t[0] += C.STUCK_AFTER_S - 5.0 * (C.STUCK_TRIES + 1) + 1.0
    C.report(rooms, code, "token-busy0000", "Busy", "leadlag", dict(DEFAULTS), rep(met=False))
    _v, rows = C.class_grid(rooms, code, key)       # stuck first
    states = {r["name"]: r["state"] for r in rows}
    assert states == {"Idle": "stuck", "Trier": "stuck", "Busy": "working"}
    assert [r["state"] for r in rows] == ["stuck", "stuck", "working"]
    # a new step starts the tries again
    C.report(rooms, code, "token-trier000", "Trier", "leadlag", dict(DEFAULTS),
             rep(sig="new", step=3, met=False))
    assert {r["name"]: r["state"] for r in C.class_grid(rooms, code, key)[1]}["Trier"] == \
        "working"


def test_the_teacher_loads_a_students_current_design(room):
    rooms, code, key, _t = room
    mine = {**DEFAULTS, "ll-gain": 6.0}
    C.report(rooms, code, "token-aaaaaaaa", "Ada", "leadlag", mine, rep())
    row = C.class_grid(rooms, code, key)[1][0]
    controller, params, name = C.student_design(rooms, code, key, row["id"])
    assert (controller, name) == ("leadlag", "Ada") and params["ll-gain"] == 6.0
    assert params == mine
    with pytest.raises(R.RoomError):
        C.student_design(rooms, code, key, "nobody")
    with pytest.raises(R.RoomError, match="teacher"):
        C.student_design(rooms, code, "x" * 32, row["id"])


def test_pacing_and_snapshots(room):
    rooms, code, key, _t = room
    assert rooms.info(code)["lock_step"] is None
    assert C.lock(rooms, code, key, 2) == 2 and rooms.info(code)["lock_step"] == 2
    assert C.lock(rooms, code, key, None) is None and rooms.info(code)["lock_step"] is None
    with pytest.raises(R.RoomError, match="teacher"):
        C.lock(rooms, code, "wrong-key", 2)
    C.report(rooms, code, "token-aaaaaaaa", "Ada", "leadlag", dict(DEFAULTS), rep(att=40.0))
    C.report(rooms, code, "token-bbbbbbbb", "", "leadlag", dict(DEFAULTS), rep(att=None))
    points = C.snapshot(rooms, code, key)
    assert sorted(p["name"] for p in points) == ["(no name yet)", "Ada"]
    assert rooms.teacher_room(code, key).snapshot["points"] == points


@pytest.mark.parametrize("bad", [None, [], "x", {"step": 1e9, "lesson": -3, "goal_met": "yes",
                                                 "attenuation_pct": float("nan"),
                                                 "peak_a": -1, "sig": "<script>"}])
def test_reports_are_bounded(bad):
    if not isinstance(bad, dict):
        with pytest.raises(R.RoomError):
            C.clean_report(bad)
        return
    assert C.clean_report(bad) == {"lesson": 0, "step": 0, "goal_met": None,
                                   "attenuation_pct": None, "peak_a": None, "sig": ""}


def test_a_room_follows_at_most_its_cap_of_students(room, monkeypatch):
    rooms, code, _key, _t = room
    monkeypatch.setattr(C, "MAX_STUDENTS", 3)
    for k in range(3):
        C.report(rooms, code, f"token-{k:08d}", f"S{k}", "leadlag", dict(DEFAULTS), rep())
    with pytest.raises(R.RoomError, match="as many students"):
        C.report(rooms, code, "token-99999999", "S9", "leadlag", dict(DEFAULTS), rep())


def test_the_scatter_shows_names_only_when_asked_and_as_text():
    from qcar_web.ui.plots.figures import class_scatter_figure

    pts = [{"name": "<b>Ada</b>", "attenuation_pct": 40.0, "peak_a": 3.0},
           {"name": "Bo", "attenuation_pct": None, "peak_a": 4.0}]
    hidden = class_scatter_figure(pts)
    assert hidden["data"][0]["text"] is None and "1 student" in hidden["layout"]["title"]["text"]
    shown = class_scatter_figure(pts, names=True)
    assert shown["data"][0]["text"] == ["&lt;b&gt;Ada&lt;/b&gt;"]
    assert "No student" in str(class_scatter_figure([])["layout"]["annotations"])
