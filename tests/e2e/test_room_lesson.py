"""A room's own lesson in three browsers: the teacher's bad file gets the validator's sentence
beside the upload, a good one is stored in the room; a student in the room finds it in the
lesson choice and opens it (its text shown as text); a page outside the room is not offered
it and cannot open ``lesson=room``; the teacher replaces it (the same file, edited) and the
student's page follows; the teacher removes it and the student's choice drops it."""
import json

import pytest
from dash.testing.wait import until
from selenium import webdriver

from tests.conftest import pytest_setup_options
from tests.helpers import driver_text as _text

pytestmark = pytest.mark.browser
TITLE = "<b>Our</b> gain & the goal"


@pytest.fixture
def room_app(tmp_path, monkeypatch):
    from qcar_web.ui import create_app

    monkeypatch.setenv("QCAR_ROOMS_DIR", str(tmp_path / "rooms"))
    return create_app()


@pytest.fixture
def browsers():
    drivers = [webdriver.Chrome(options=pytest_setup_options()) for _ in range(2)]
    try:
        yield drivers
    finally:
        for d in drivers:
            d.quit()


def _file(tmp_path, name, doc) -> str:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
    return str(path)


def _upload(drv, path):
    drv.find_element("css selector", "#room-lesson-upload input[type=file]").send_keys(path)


def _options(drv) -> list[str]:
    return drv.execute_script(
        "return Array.from(document.querySelectorAll('#room-lesson-choice input'))"
        ".map(i => i.value);")


def _shown(drv, sel) -> bool:
    found = drv.find_elements("css selector", sel)
    return bool(found) and found[0].is_displayed()


def test_the_teachers_lesson_reaches_the_room_only(dash_duo, room_app, browsers, tmp_path):
    dash_duo.start_server(room_app)
    url = dash_duo.server_url
    teacher = dash_duo.driver
    teacher.get(url + "/")
    until(lambda: _shown(teacher, "#room-entry summary"), timeout=120)
    teacher.find_element("css selector", "#room-entry summary").click()
    teacher.find_element("id", "room-create").click()
    until(lambda: _shown(teacher, "#room-link"), timeout=60)
    code = teacher.find_element("id", "room-link").get_attribute("href").split("room=")[1]

    lesson = {"format": "qcar-web-lesson", "version": 1, "title": TITLE, "steps": [
        {"title": "A gain of 5", "controller": "leadlag", "params": {"ll-gain": 5.0},
         "text": "Watch <i>the</i> velocity graph.",
         "goal": {"check": "attenuation_pct > 0", "text": "Any attenuation.", "hints": []}},
        {"title": "Fuzzy", "controller": "fuzzy", "text": "Compare."}]}
    bad = dict(lesson, steps=[dict(lesson["steps"][0], params={"ll-gain": 1e9})])
    _upload(teacher, _file(tmp_path, "bad.json", bad))
    until(lambda: "not accepted: Step 1: ll-gain" in _text(teacher, "#room-lesson-upload-status"),
          timeout=60)
    assert "Traceback" not in _text(teacher, "#room-lesson-upload-status")
    _upload(teacher, _file(tmp_path, "ours.json", lesson))
    until(lambda: "The room's lesson is now" in _text(teacher, "#room-lesson-upload-status"),
          timeout=60)
    assert TITLE in _text(teacher, "#room-lesson-upload-status")

    student, outsider = browsers
    student.get(f"{url}/?room={code}")
    until(lambda: "room" in _options(student), timeout=120)
    assert _options(student)[:5] == ["1", "2", "3", "4", "5"]
    assert f"This room's lesson: {TITLE}" in _text(student, "#room-lesson-choice")
    student.find_element("css selector", "#room-lesson-choice input[value='room']").click()
    student.find_element("id", "room-lesson-open").click()
    until(lambda: _text(student, "#lesson-title") == TITLE, timeout=120)   # text, not markup
    until(lambda: "step 1 of 2" in _text(student, "#lesson-step"), timeout=60)
    assert "lesson=room" in student.current_url
    assert _text(student, "#lesson-text") == "Watch <i>the</i> velocity graph."
    assert not student.find_elements("css selector", "#lesson-title b, #lesson-text i")
    until(lambda: _text(student, "#lesson-goal") == "Any attenuation.", timeout=120)

    outsider.get(f"{url}/?lesson=room")           # the same link, outside the room
    until(lambda: "join the room" in _text(outsider, "#lesson-text"), timeout=120)
    assert not _shown(outsider, "#room-bar") and "room" not in _options(outsider)
    assert TITLE not in outsider.find_element("tag name", "body").text

    # the same file, edited and chosen again, replaces the lesson
    _upload(teacher, _file(tmp_path, "ours.json", dict(lesson, title="Second draft")))
    until(lambda: "now Second draft" in _text(teacher, "#room-lesson-upload-status"), timeout=60)
    until(lambda: "This room's lesson: Second draft" in _text(student, "#room-lesson-choice"),
          timeout=120)
    until(lambda: _text(student, "#lesson-title") == "Second draft", timeout=120)

    teacher.find_element("id", "room-lesson-remove").click()
    until(lambda: "is removed" in _text(teacher, "#room-lesson-upload-status"), timeout=60)
    until(lambda: "room" not in _options(student), timeout=120)
    assert _options(student) == ["1", "2", "3", "4", "5"]
    assert [e for e in dash_duo.get_logs() or [] if e.get("level") == "SEVERE"] == []
