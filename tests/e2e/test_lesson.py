"""A guided lesson in the browser: lesson=2 opens its first step, Next applies the second
step's state (the readout then says what the step's text says), Back returns; a bad lesson
number is a sentence, not an error."""
import pytest
from dash.testing.wait import until

from tests.helpers import text_of

pytestmark = pytest.mark.browser


def test_lesson_steps_forward_and_back(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    drv = dash_duo.driver
    drv.get(dash_duo.server_url + "/?lesson=2")
    until(lambda: "step 1 of 3" in text_of(dash_duo, "#lesson-step"), timeout=30)
    assert "Bode" in text_of(dash_duo, "#lesson-title")
    until(lambda: "step=1" in drv.current_url and "lesson=2" in drv.current_url, timeout=20)
    assert dash_duo.find_element("#lesson-prev").get_attribute("disabled") is not None
    dash_duo.find_element("#lesson-next").click()
    until(lambda: "ll-gain=3.0" in drv.current_url and "step=2" in drv.current_url,
          timeout=20)
    until(lambda: text_of(dash_duo, "#attenuation-value") == "27.0 %", timeout=30)
    assert "27.0 %" in text_of(dash_duo, "#lesson-text")
    # Back returns to the first step's state
    dash_duo.find_element("#lesson-prev").click()
    until(lambda: "step=1" in drv.current_url and "ll-gain" not in drv.current_url,
          timeout=20)
    until(lambda: text_of(dash_duo, "#attenuation-value") == "30.0 %", timeout=30)
    drv.get(dash_duo.server_url + "/?lesson=42")
    until(lambda: "There is no lesson 42" in text_of(dash_duo, "#lesson-text"), timeout=30)


def test_a_required_goal_opens_next_when_the_student_meets_it(dash_duo, dash_app):
    """Lesson 2 step 2 asks for a gain that attenuates >= 34 % with >= 60 deg: at the step's
    gain of 3 the goal fails and Next is shut; a hint comes on request; at a gain of 6 the
    goal's mark turns to met and Next opens."""
    from tests.helpers import commit_number, param_selector

    dash_duo.start_server(dash_app)
    drv = dash_duo.driver
    drv.get(dash_duo.server_url + "/?lesson=2&step=2")
    until(lambda: "34 %" in text_of(dash_duo, "#lesson-goal"), timeout=30)
    status = "#lesson-goal-status"
    until(lambda: dash_duo.find_element(status).get_attribute("data-met") == "false"
          and "not yet" in text_of(dash_duo, status), timeout=30)
    assert "attenuation" in text_of(dash_duo, "#lesson-goal-parts")
    assert dash_duo.find_element("#lesson-next").get_attribute("disabled") is not None
    assert text_of(dash_duo, "#lesson-hint") == ""
    dash_duo.find_element("#lesson-hint-button").click()
    until(lambda: len(drv.find_elements("css selector", "#lesson-hint li")) == 1, timeout=20)
    commit_number(dash_duo, param_selector("ll-gain"), 6)
    until(lambda: dash_duo.find_element(status).get_attribute("data-met") == "true", timeout=40)
    assert "met" in text_of(dash_duo, status)
    until(lambda: dash_duo.find_element("#lesson-next").get_attribute("disabled") is None,
          timeout=20)
