"""The Export menu and the permalink's QR code in a real browser (dash_duo, Debian Chromium):
the menu downloads the C controller (zip) and the .m named for the design, with the design's
contents; the QR code appears when opened and follows the permalink."""
import io
import zipfile
from pathlib import Path
from urllib.parse import unquote

import pytest
from dash.testing.wait import until

from qcar_web import export
from qcar_web.params import DEFAULTS, controller_from_params, scenario_from_params
from qcar_web.ui.viewmodels import downloads
from tests.helpers import commit_number, param_selector
from tests.helpers import text_of as _text

pytestmark = pytest.mark.browser
READOUT = "#attenuation-value"


def _allow_downloads(duo):
    try:
        duo.driver.execute_cdp_cmd("Page.setDownloadBehavior", {
            "behavior": "allow", "downloadPath": duo.download_path})
    except Exception:  # older drivers: the prefs already allow downloads
        pass


def test_export_menu_downloads_the_c_controller_and_the_m_file(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    _allow_downloads(dash_duo)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=lq&lq-r=0.02")
    until(lambda: dash_duo.find_element("#panel-lq").is_displayed(), timeout=30)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    design = dict(DEFAULTS, **{"lq-r": 0.02})
    ctrl = controller_from_params("lq", design)
    assert not dash_duo.find_element("#export-c").is_displayed()   # inside the closed menu
    dash_duo.find_element("#export-menu summary").click()
    until(lambda: dash_duo.find_element("#export-c").is_displayed(), timeout=10)
    folder = Path(dash_duo.download_path)
    dash_duo.find_element("#export-c").click()
    zip_path = folder / downloads.file_name("c", "lq", design)
    until(lambda: zip_path.exists() and zip_path.stat().st_size > 0, timeout=30)
    until(lambda: zipfile.is_zipfile(zip_path), timeout=10)     # fully written
    with zipfile.ZipFile(io.BytesIO(zip_path.read_bytes())) as zf:
        files = {n: zf.read(n).decode() for n in zf.namelist()}
    assert files == export.c_source(ctrl)
    assert "r = 0.02" in files["qcar_controller.h"]
    dash_duo.find_element("#export-matlab").click()
    m_path = folder / downloads.file_name("matlab", "lq", design)
    until(lambda: m_path.exists() and m_path.stat().st_size > 0, timeout=30)
    until(lambda: m_path.read_text() == export.matlab_script(ctrl, scenario_from_params(design)),
          timeout=10)
    assert m_path.name.startswith("qcar_lq_") and m_path.suffix == ".m"
    assert dash_duo.find_element("#export-status").text == ""


def test_qr_code_shows_the_permalink_and_follows_it(dash_duo, dash_app):
    dash_duo.start_server(dash_app)
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    img = dash_duo.find_element("#qr-image")
    assert not img.is_displayed()
    dash_duo.find_element("#qr-toggle").click()

    def qr_text():
        src = img.get_attribute("src") or ""
        if not src.startswith("data:image/svg+xml"):
            return ""
        svg = unquote(src.split(",", 1)[1])
        return svg.split("<title>", 1)[1].split("</title>", 1)[0].replace("&amp;", "&")

    until(lambda: qr_text().startswith(dash_duo.server_url + "/?controller=leadlag"), timeout=20)
    assert img.get_attribute("alt") == "QR code of the permalink to this design"
    assert img.size["width"] >= 300                     # legible from a lecture room
    # change the design: the QR code follows the permalink
    commit_number(dash_duo, param_selector("ll-gain"), "9.5")
    until(lambda: "ll-gain=9.5" in qr_text(), timeout=20)
    link = dash_duo.find_element("#permalink").get_attribute("href")
    assert qr_text() == link
    dash_duo.find_element("#qr-toggle").click()         # hidden again
    until(lambda: not img.is_displayed(), timeout=10)


def test_qr_code_is_on_the_projector_view(dash_duo, dash_app):
    """Presentation mode keeps the QR code's button: the room has to scan the link."""
    dash_duo.start_server(dash_app)
    dash_duo.driver.get(dash_duo.server_url + "/?view=present")
    until(lambda: "%" in _text(dash_duo, READOUT), timeout=30)
    until(lambda: "present" in (dash_duo.find_element(".app").get_attribute("class") or ""),
          timeout=20)
    toggle = dash_duo.find_element("#qr-toggle")
    assert toggle.is_displayed()
    toggle.click()
    until(lambda: dash_duo.find_element("#qr-image").is_displayed(), timeout=20)
