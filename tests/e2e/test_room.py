"""A teacher and a student in two browsers against gunicorn with 2 workers (the rooms live in
the host's shared store, so it does not matter which worker answers): the teacher opens a
room, the student joins by the link, the teacher's push reaches the student with its next
poll (its page records its polls: no wall-clock bound), the student's submission appears on
the teacher's board, and the teacher loads it.  The join link and the room QR code (decoded
from the screen with zbar) carry QCAR_PUBLIC_URL.  The same flow runs through Debian's nginx
with deploy/nginx.conf (QCAR_BEHIND_PROXY=1)."""
import time

import pytest
from dash.testing.wait import until
from selenium import webdriver

from tests.conftest import pytest_setup_options
from tests.helpers import driver_text as _text
from tests.helpers import text_of

pytestmark = [pytest.mark.browser, pytest.mark.gunicorn]
READOUT = "#attenuation-value"
#: The page records its room polls (``window.qcarPolls``): when each was sent
#: (``performance.now()``) and its answer's text once it arrived.
WATCH_POLLS = """
window.qcarPolls = [];
const sent = window.fetch;
window.fetch = function (url, opts) {
  const body = opts && typeof opts.body === "string" ? opts.body : "";
  const answer = sent.apply(this, arguments);
  if (body.indexOf('"room-poll"') >= 0) {
    const poll = {at: performance.now(), text: null};
    window.qcarPolls.push(poll);
    answer.then(r => r.clone().text()).then(t => { poll.text = t; }, () => { poll.text = ""; });
  }
  return answer;
};
"""


@pytest.fixture
def server(tmp_path, monkeypatch):
    from tests.security.test_gunicorn import Gunicorn
    from tests.servers import free_port

    monkeypatch.setenv("QCAR_ROOMS_DIR", str(tmp_path / "rooms"))
    port = free_port()
    # the class's address differs from the teacher's page (127.0.0.1): links and the QR
    # code must carry the public one
    g = Gunicorn(tmp_path, port=port, env={"QCAR_PUBLIC_URL": f"http://localhost:{port}"})
    g.public_url = f"http://localhost:{port}"
    try:
        g.wait_ready()
        yield g
    finally:
        g.stop()


@pytest.fixture
def second_browser():
    drv = webdriver.Chrome(options=pytest_setup_options())
    try:
        yield drv
    finally:
        drv.quit()


def decode_qr(png: bytes) -> list[str]:
    """The texts of the QR codes in a PNG (zbar, through pyzbar)."""
    import io

    from PIL import Image
    from pyzbar.pyzbar import decode

    return [d.data.decode() for d in decode(Image.open(io.BytesIO(png)).convert("L"))]


def _qr_texts(drv) -> list[str] | None:
    """The room QR code's texts from a screenshot of it (None while it is being redrawn)."""
    from selenium.common.exceptions import NoSuchElementException, StaleElementReferenceException

    try:
        return decode_qr(drv.find_element("id", "room-qr").screenshot_as_png) or None
    except (NoSuchElementException, StaleElementReferenceException):
        return None


def _shown(drv, sel) -> bool:
    found = drv.find_elements("css selector", sel)
    return bool(found) and found[0].is_displayed()


@pytest.fixture
def proxied(tmp_path, monkeypatch):
    """Debian's nginx with deploy/nginx.conf in front of gunicorn (QCAR_BEHIND_PROXY=1)."""
    import shutil
    import subprocess

    from qcar_web.tools.classdrill import nginx_conf
    from tests.security.test_gunicorn import Gunicorn
    from tests.servers import free_port

    nginx = shutil.which("nginx") or shutil.which("/usr/sbin/nginx")
    if nginx is None:
        pytest.skip("nginx is not installed (Debian package nginx-light)")
    monkeypatch.setenv("QCAR_ROOMS_DIR", str(tmp_path / "rooms"))
    port = free_port()
    g = Gunicorn(tmp_path, env={"QCAR_PUBLIC_URL": f"http://localhost:{port}",
                                "QCAR_BEHIND_PROXY": "1"})
    conf = nginx_conf(tmp_path, port, [g.port])
    proc = subprocess.Popen([nginx, "-c", str(conf), "-p", str(tmp_path), "-g",
                             f"daemon off; pid {tmp_path / 'nginx.pid'};"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        g.wait_ready()
        g.url, g.public_url = f"http://127.0.0.1:{port}", f"http://localhost:{port}"
        yield g
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        g.stop()


def test_teacher_and_student(dash_duo, server, second_browser):
    _teacher_and_student(dash_duo, server, second_browser)


def test_teacher_and_student_through_the_proxy(dash_duo, proxied, second_browser):
    _teacher_and_student(dash_duo, proxied, second_browser)


def _teacher_and_student(dash_duo, server, second_browser):
    teacher, student = dash_duo.driver, second_browser
    teacher.get(server.url + "/")
    until(lambda: "%" in text_of(dash_duo, READOUT), timeout=60)
    teacher.find_element("css selector", "#room-entry summary").click()
    teacher.find_element("id", "room-create").click()
    until(lambda: _shown(teacher, "#room-link"), timeout=20)
    href = teacher.find_element("id", "room-link").get_attribute("href")
    assert "room=" in href and href.startswith(server.public_url + "/")
    code = href.split("room=")[1]
    assert len(code) == 8
    assert teacher.find_element("id", "room-qr").get_attribute("src").startswith(
        "data:image/svg+xml")
    # the QR code as a phone reads it: decoded from the pixels on screen
    decoded = until(lambda: _qr_texts(teacher), timeout=20)
    assert decoded == [href] and decoded[0].startswith(server.public_url)
    assert "teach=" in _text(teacher, "#room-recovery")    # the teacher link, shown once
    assert _shown(teacher, "#room-push") and not _shown(teacher, "#room-submit")

    student.get(href)
    until(lambda: "%" in _text(student, READOUT), timeout=60)
    student.execute_script(WATCH_POLLS)
    until(lambda: _shown(student, "#room-submit"), timeout=20)
    assert not _shown(student, "#room-push")        # a student cannot push
    assert code.upper()[:4] in _text(student, "#room-title")

    # the teacher picks the sliding mode and pushes it
    teacher.find_element("css selector", "#controller input[value=smc]").click()
    until(lambda: "controller=smc" in teacher.current_url, timeout=20)
    teacher.find_element("id", "room-push").click()
    until(lambda: "Pushed" in _text(teacher, "#room-status"), timeout=30)
    t_pushed, pushed_at = time.monotonic(), student.execute_script("return performance.now();")
    until(lambda: "controller=smc" in student.current_url, timeout=60)
    print(f"push reached the student after {time.monotonic() - t_pushed:.2f} s")
    # it came with a poll no later than the first one the student sent after the push
    until(lambda: student.execute_script(
        "return window.qcarPolls.some(p => p.at > arguments[0] && p.text !== null);",
        pushed_at), timeout=60)
    polls = student.execute_script("return window.qcarPolls;")
    first_after = next(k for k, p in enumerate(polls) if p["at"] > pushed_at)
    assert any("controller=smc" in (p["text"] or "") for p in polls[:first_after + 1])
    until(lambda: student.find_element(
        "css selector", "#controller input[value=smc]").is_selected(), timeout=20)

    # the student submits under a name; it appears on the teacher's board
    box = student.find_element("id", "room-name")
    box.send_keys("Ada <b>L</b>")
    student.find_element("id", "room-submit").click()
    until(lambda: "Submitted as Ada <b>L</b>" in _text(student, "#room-submit-status"),
          timeout=20)
    until(lambda: "Ada <b>L</b>" in _text(teacher, "#room-board"), timeout=30)
    row = _text(teacher, "#room-board tbody tr")
    assert "smc" in row and "%" in row and " A" in row
    assert ("pass" in row) or ("not yet" in row)
    assert not teacher.find_elements("css selector", "#room-board b")  # text, not markup

    # the teacher goes back to the lead-lag, then loads the submission
    teacher.find_element("css selector", "#controller input[value=leadlag]").click()
    until(lambda: "controller=leadlag" in teacher.current_url, timeout=20)
    teacher.find_element("css selector", "#room-pick input[type=radio]").click()
    teacher.find_element("id", "room-load").click()
    until(lambda: "controller=smc" in teacher.current_url, timeout=20)
    assert "Loaded" in _text(teacher, "#room-status")
