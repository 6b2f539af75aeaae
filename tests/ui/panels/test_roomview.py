"""The class room's callbacks over HTTP (the Dash test client, the app's own rooms in a temp
SQLite file): only the teacher's key pushes, reads the board and loads; a student's forged
store gets a sentence; junk gets a sentence, never a 5xx."""

import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui.server.dashreq import discover
from tests.helpers import post_update


@pytest.fixture
def app_client(isolated_env, monkeypatch):
    monkeypatch.setenv("QCAR_ROOMS_DIR", str(isolated_env / "rooms"))
    from qcar_web.ui import create_app

    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    return client, {cb.name: cb for cb in discover(client)}


def _call(client, callbacks, output_part, overrides, changed):
    cid, prop = changed.split(".")
    cb = next(c for c in callbacks.values()
              if output_part in c.output and c.listens_to(cid, prop))
    return post_update(client, cb.body(overrides, changed=changed))


def test_only_the_teachers_key_pushes(app_client):
    client, cbs = app_client
    out = _call(client, cbs, "room-store.data", {"room-create.n_clicks": 1},
                "room-create.n_clicks")
    teacher = out["room-store"]["data"]
    assert teacher["role"] == "teacher" and len(teacher["key"]) >= 30
    assert "is open" in out["room-join-status"]["children"]
    design = {"controller": "smc", "params": dict(DEFAULTS)}

    def push(store):
        return _call(client, cbs, "room-status", {"room-push.n_clicks": 1,
                                                  "room-store.data": store,
                                                  "design-store.data": design},
                     "room-push.n_clicks")["room-status"]["children"]
    assert push(teacher).startswith("Pushed to the class")
    student = {"code": teacher["code"], "role": "student", "student": "x" * 20, "seen": 0}
    assert push(student) == "Only the room's teacher can push a design."
    forged = {**teacher, "key": "not-the-key"}
    assert push(forged) == "Not pushed: Only the room's teacher can do that."
    # the student's poll brings the pushed design as the page's link
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": student, "url.search": ""},
                "room-poll.n_intervals")
    assert "controller=smc" in out["url"]["search"]
    assert out["room-store"]["data"]["seen"] == 1
    # a forged teacher store cannot read the board
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": forged, "url.search": ""},
                "room-poll.n_intervals")
    assert out["room-join-status"]["children"] == "Only the room's teacher can do that."
    assert out["room-entry"]["open"] is True


@pytest.mark.parametrize("code", ["", "nope", "<script>", "A" * 300, 5])
def test_joining_a_bad_code_is_a_sentence(app_client, code):
    client, cbs = app_client
    out = _call(client, cbs, "room-store.data",
                {"room-join.n_clicks": 1, "room-code.value": code}, "room-join.n_clicks")
    msg = out["room-join-status"]["children"]     # beside the join box, which opens
    assert msg.endswith(".") and ("code" in msg or "room" in msg)
    assert out["room-entry"]["open"] is True


def test_the_teacher_closes_the_room_and_students_are_told(app_client):
    client, cbs = app_client
    teacher = _call(client, cbs, "room-store.data", {"room-create.n_clicks": 1},
                    "room-create.n_clicks")["room-store"]["data"]
    student = {"code": teacher["code"], "role": "student", "student": "y" * 20, "seen": 0}
    out = _call(client, cbs, "room-store.data",
                {"room-leave.n_clicks": 1, "room-store.data": student}, "room-leave.n_clicks")
    assert out["room-join-status"]["children"] == "You left the room."   # a student cannot close it
    out = _call(client, cbs, "room-store.data",
                {"room-leave.n_clicks": 1, "room-store.data": teacher}, "room-leave.n_clicks")
    assert out["room-join-status"]["children"].endswith("is closed.")
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": student, "url.search": ""},
                "room-poll.n_intervals")
    # the student is told beside the join box (the bar hides), and the entry opens
    assert "no open room" in out["room-join-status"]["children"]
    assert out["room-entry"]["open"] is True
    assert out["room-store"]["data"] is None


def _create(client, cbs):
    return _call(client, cbs, "room-store.data", {"room-create.n_clicks": 1},
                 "room-create.n_clicks")


def test_forty_students_join_through_the_page_from_one_address(app_client):
    client, cbs = app_client
    teacher = _create(client, cbs)["room-store"]["data"]
    stores = []
    for _ in range(40):        # the test client is one address: 127.0.0.1
        out = _call(client, cbs, "room-store.data",
                    {"room-join.n_clicks": 1, "room-code.value": teacher["code"]},
                    "room-join.n_clicks")
        assert out["room-join-status"]["children"].startswith("You joined"), out
        stores.append(out["room-store"]["data"])
    assert len({s["student"] for s in stores}) == 40
    for k, store in enumerate(stores):
        out = _call(client, cbs, "room-submit-status", {
            "room-submit.n_clicks": 1, "room-name.value": f"Student {k}",
            "room-store.data": store,
            "design-store.data": {"controller": "leadlag", "params": dict(DEFAULTS)}},
            "room-submit.n_clicks")
        assert out["room-submit-status"]["children"].startswith("Submitted as"), out


def test_the_teachers_recovery_link_brings_the_room_back(app_client):
    client, cbs = app_client
    out = _create(client, cbs)
    teacher = out["room-store"]["data"]
    shown = str(out["room-recovery"]["children"])
    fragment = f"#teach={teacher['code']}.{teacher['key']}"
    assert fragment in shown                   # shown once, as the room opens
    # a new tab (no store) opening the link manages the room again; the key leaves the URL
    out = _call(client, cbs, "room-store.data",
                {"room-search.data": "", "url.hash": fragment}, "room-search.data")
    assert out["room-store"]["data"]["role"] == "teacher"
    assert out["room-store"]["data"]["key"] == teacher["key"]
    assert out["url"]["hash"] == ""
    out = _call(client, cbs, "room-store.data",
                {"room-search.data": "", "url.hash": f"#teach={teacher['code']}.wrong"},
                "room-search.data")
    assert "teacher" in out["room-join-status"]["children"] and out["url"]["hash"] == ""


def test_the_teacher_removes_a_submission_from_the_page(app_client):
    client, cbs = app_client
    teacher = _create(client, cbs)["room-store"]["data"]
    student = {"code": teacher["code"], "role": "student", "student": "z" * 20, "seen": 0}
    design = {"controller": "leadlag", "params": dict(DEFAULTS)}
    for name in ("Ada", "Ada Lovelace"):      # a rename replaces the name
        _call(client, cbs, "room-submit-status", {
            "room-submit.n_clicks": 1, "room-name.value": name, "room-store.data": student,
            "design-store.data": design}, "room-submit.n_clicks")
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": teacher, "url.search": ""},
                "room-poll.n_intervals")
    assert [o["value"] for o in out["room-pick"]["options"]] == ["Ada Lovelace"]
    out = _call(client, cbs, "room-status", {"room-remove.n_clicks": 1,
                                             "room-pick.value": "Ada Lovelace",
                                             "room-store.data": teacher},
                "room-remove.n_clicks")
    assert out["room-status"]["children"] == "Removed Ada Lovelace's submission."
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 2, "room-store.data": teacher, "url.search": ""},
                "room-poll.n_intervals")
    assert out["room-pick"]["options"] == []


@pytest.fixture
def stalled_app(isolated_env, monkeypatch):
    from tests.ui.server.test_rooms import StalledServer

    stalled = StalledServer()
    monkeypatch.setenv("QCAR_ROOMS_REDIS_URL", stalled.url)
    from qcar_web.ui import create_app

    app = create_app(background_callback_manager=None)
    client = app.server.test_client()
    yield client, {cb.name: cb for cb in discover(client)}, stalled
    stalled.close()


def test_a_stalled_store_is_said_where_the_student_looks(stalled_app):
    client, cbs, stalled = stalled_app
    student = {"code": "ABCDEFGH", "role": "student", "student": "s" * 20, "seen": 0}
    out = _call(client, cbs, "room-submit-status", {
        "room-submit.n_clicks": 1, "room-name.value": "Ada", "room-store.data": student,
        "design-store.data": {"controller": "leadlag", "params": dict(DEFAULTS)}},
        "room-submit.n_clicks")
    assert out["room-submit-status"]["children"].startswith("Not submitted, try again")
    # the poll keeps the membership and says so in the bar
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": student, "url.search": ""},
                "room-poll.n_intervals")
    assert "room-store" not in out and "cannot be reached" in out["room-status"]["children"]
    out = _call(client, cbs, "room-store.data",
                {"room-join.n_clicks": 1, "room-code.value": "ABCD-EFGH"}, "room-join.n_clicks")
    assert "cannot be reached" in out["room-join-status"]["children"]
    assert len(stalled.accepted) <= 1          # one timeout, then the breaker answered
