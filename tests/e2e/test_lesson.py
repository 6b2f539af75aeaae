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
    until(lambda: text_of(dash_duo, "#attenuation-value") == "63.7 %", timeout=30)
    drv.get(dash_duo.server_url + "/?lesson=42")
    until(lambda: "There is no lesson 42" in text_of(dash_duo, "#lesson-text"), timeout=30)
