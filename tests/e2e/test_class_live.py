"""A three-student class in four browsers: the teacher opens a room on lesson 2 and holds the
class at step 2; one student meets the step's goal, one works on it, one keeps failing it;
the class grid says done / working / stuck; the teacher releases the step, takes a snapshot
and shows its scatter; a basics link opens narrowed in a fresh browser."""
import pytest
from dash.testing.wait import until
from selenium import webdriver

from tests.conftest import pytest_setup_options
from tests.helpers import driver_text as _text
from tests.helpers import param_selector

pytestmark = pytest.mark.browser


@pytest.fixture
def class_app(tmp_path, monkeypatch):
    from qcar_web.ui import create_app
    from qcar_web.ui.server import classlive

    monkeypatch.setenv("QCAR_ROOMS_DIR", str(tmp_path / "rooms"))
    monkeypatch.setattr(classlive, "STUCK_TRIES", 2)     # stuck after two failing tries
    # and never for the time alone: on a loaded machine the drill can outlast the 2 min a
    # quiet student is given, which would make a working student look stuck
    monkeypatch.setattr(classlive, "STUCK_AFTER_S", 3600.0)
    return create_app()


@pytest.fixture
def students():
    drivers = [webdriver.Chrome(options=pytest_setup_options()) for _ in range(3)]
    try:
        yield drivers
    finally:
        for d in drivers:
            d.quit()


def _shown(drv, sel) -> bool:
    found = drv.find_elements("css selector", sel)
    return bool(found) and found[0].is_displayed()


def _commit(drv, pid, value):
    from selenium.webdriver.common.keys import Keys

    box = drv.find_element("css selector", param_selector(pid))
    box.click()
    drv.execute_script(
        "const el = arguments[0];"
        "const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;"
        "set.call(el, arguments[1]); el.dispatchEvent(new Event('input', {bubbles: true}));",
        box, str(value))
    box.send_keys(Keys.ENTER)
    box.send_keys(Keys.TAB)


def _row(teacher, name) -> tuple[str, str]:
    """``(data-state, text)`` of the grid's row of ``name`` ("", "" if not there yet)."""
    return teacher.execute_script(
        "for (const tr of document.querySelectorAll('#room-class-grid tbody tr')) {"
        "  if (tr.cells[0].textContent === arguments[0])"
        "    return [tr.getAttribute('data-state'), tr.textContent]; }"
        "return ['', ''];", name)


def test_a_class_of_three(dash_duo, class_app, students):
    dash_duo.start_server(class_app)
    url = dash_duo.server_url
    teacher = dash_duo.driver
    teacher.get(url + "/?lesson=2&step=2")
    until(lambda: "step 2 of 3" in _text(teacher, "#lesson-step"), timeout=120)
    teacher.find_element("css selector", "#room-entry summary").click()
    teacher.find_element("id", "room-create").click()
    until(lambda: _shown(teacher, "#room-link"), timeout=30)
    code = teacher.find_element("id", "room-link").get_attribute("href").split("room=")[1]
    teacher.find_element("id", "room-lock").click()
    until(lambda: "held at step 2" in _text(teacher, "#room-status"), timeout=30)

    names = ["Ada", "Bo", "Cy"]
    for drv, name in zip(students, names, strict=True):
        drv.get(f"{url}/?room={code}&lesson=2&step=3")     # ahead of the class
        until(lambda d=drv: _shown(d, "#room-name"), timeout=120)
        drv.find_element("id", "room-name").send_keys(name)
    for drv in students:                                     # held back at step 2
        until(lambda d=drv: "step 2 of 3" in _text(d, "#lesson-step")
              and "holds the class" in _text(d, "#lesson-step"), timeout=120)
    for name in names:
        until(lambda n=name: _row(teacher, n)[0] != "", timeout=120)

    ada, _bo, cy = students
    _commit(ada, "ll-gain", 6)                               # meets the goal
    until(lambda: ada.find_element("id", "lesson-goal-status").get_attribute("data-met")
          == "true", timeout=120)
    until(lambda: _row(teacher, "Ada")[0] == "done", timeout=120)
    _commit(cy, "ll-gain", 2)                                # fails it, twice
    until(lambda: "18.9 %" in _row(teacher, "Cy")[1], timeout=120)
    _commit(cy, "ll-gain", 20)
    until(lambda: _row(teacher, "Cy")[0] == "stuck", timeout=120)
    assert _row(teacher, "Bo")[0] == "working"
    assert ada.find_element("id", "lesson-next").get_attribute("disabled") is not None  # held

    teacher.find_element("id", "room-lock").click()          # release the step
    until(lambda: "move on" in _text(teacher, "#room-status"), timeout=30)
    until(lambda: ada.find_element("id", "lesson-next").get_attribute("disabled") is None,
          timeout=120)
    assert cy.find_element("id", "lesson-next").get_attribute("disabled") is not None  # goal

    teacher.find_element("id", "room-snapshot").click()
    until(lambda: "Snapshot of 3 students" in _text(teacher, "#room-status"), timeout=30)
    until(lambda: "3 students" in teacher.execute_script(
        "const g = document.querySelector('#room-scatter .js-plotly-plot');"
        "return g && g.layout && g.layout.title ? g.layout.title.text : '';"), timeout=30)
    assert not teacher.find_elements("css selector", "#room-scatter .textpoint")  # no names

    fresh = webdriver.Chrome(options=pytest_setup_options())
    try:
        fresh.get(f"{url}/?controller=leadlag&ll-gain=3.0&show=ll-gain&lesson=2&step=2")
        until(lambda: "Basics view: 1 control shown." in _text(fresh, "#narrow-text"),
              timeout=120)
        until(lambda: "34 %" in _text(fresh, "#lesson-goal"), timeout=120)
    finally:
        fresh.quit()
