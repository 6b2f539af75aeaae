"""The class room's callbacks over HTTP (the Dash test client, the app's own rooms in a temp
SQLite file): only the teacher's key pushes, reads the board and loads; a student's forged
store gets a sentence; junk gets a sentence, never a 5xx."""

import pytest

from qcar_web.params import DEFAULTS
from qcar_web.ui.dashreq import discover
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
    assert "is open" in out["room-status"]["children"]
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
    assert push(forged) == "Only the room's teacher can do that."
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
    assert out["room-status"]["children"] == "Only the room's teacher can do that."


@pytest.mark.parametrize("code", ["", "nope", "<script>", "A" * 300, 5])
def test_joining_a_bad_code_is_a_sentence(app_client, code):
    client, cbs = app_client
    out = _call(client, cbs, "room-store.data",
                {"room-join.n_clicks": 1, "room-code.value": code}, "room-join.n_clicks")
    msg = out["room-status"]["children"]
    assert msg.endswith(".") and ("code" in msg or "room" in msg)


def test_the_teacher_closes_the_room_and_students_are_told(app_client):
    client, cbs = app_client
    teacher = _call(client, cbs, "room-store.data", {"room-create.n_clicks": 1},
                    "room-create.n_clicks")["room-store"]["data"]
    student = {"code": teacher["code"], "role": "student", "student": "y" * 20, "seen": 0}
    out = _call(client, cbs, "room-store.data",
                {"room-leave.n_clicks": 1, "room-store.data": student}, "room-leave.n_clicks")
    assert out["room-status"]["children"] == "You left the room."   # a student cannot close it
    out = _call(client, cbs, "room-store.data",
                {"room-leave.n_clicks": 1, "room-store.data": teacher}, "room-leave.n_clicks")
    assert out["room-status"]["children"].endswith("is closed.")
    out = _call(client, cbs, "room-board.children",
                {"room-poll.n_intervals": 1, "room-store.data": student, "url.search": ""},
                "room-poll.n_intervals")
    assert "no open room" in out["room-status"]["children"]
    assert out["room-store"]["data"] is None
