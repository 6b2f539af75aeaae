"""The permalink's QR code: a standalone SVG whose dark modules are the QR symbol of the text."""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from urllib.parse import unquote

import numpy as np
import pytest
import segno

from qcar_web.ui.plots.qr import BORDER_MODULES, MAX_QR_TEXT, link_qr_src, qr_svg, svg_data_uri

SVG_NS = "{http://www.w3.org/2000/svg}"
LINK = "http://127.0.0.1:8050/?controller=smc&smc-epsilon=0.006&road=cam"


def _modules(svg: str) -> np.ndarray:
    """The dark modules drawn by the SVG's stroked path, as a boolean matrix (with border)."""
    root = ET.fromstring(svg)
    w, h = (int(float(v)) for v in root.get("viewBox").split()[2:])
    dark = [p for p in root.iter(f"{SVG_NS}path") if p.get("stroke")]
    assert len(dark) == 1
    grid = np.zeros((h, w), dtype=bool)
    x = y = 0.0
    for cmd, a, b in re.findall(r"([MmHh])(-?[\d.]+)(?:\s(-?[\d.]+))?", dark[0].get("d")):
        if cmd == "M":
            x, y = float(a), float(b)
        elif cmd == "m":
            x, y = x + float(a), y + float(b)
        else:                                   # h: a run of dark modules on row y - 0.5
            n = float(a)
            grid[int(y - 0.5), int(x):int(x + n)] = True
            x += n
    return grid


def test_svg_is_the_qr_symbol_of_the_text():
    svg = qr_svg(LINK)
    root = ET.fromstring(svg)                   # a well-formed standalone SVG document
    assert root.tag == f"{SVG_NS}svg"
    assert root.get("width") is None and root.get("height") is None   # CSS sizes it
    assert root.find(f"{SVG_NS}title").text == LINK                   # its text, as alt/tooltip
    expected = np.array(segno.make(LINK, error="m", micro=False).matrix, dtype=bool)
    n = expected.shape[0]
    assert n >= 21 and (n - 17) % 4 == 0        # a regular QR code, version (n - 17) / 4
    drawn = _modules(svg)
    assert drawn.shape == (n + 2 * BORDER_MODULES,) * 2
    b = BORDER_MODULES
    assert not drawn[:b].any() and not drawn[-b:].any()               # the quiet zone is empty
    assert not drawn[:, :b].any() and not drawn[:, -b:].any()
    np.testing.assert_array_equal(drawn[b:-b, b:-b], expected)
    # finder pattern in the top-left corner: a 7x7 dark ring around a 3x3 dark core
    finder = drawn[b:b + 7, b:b + 7]
    assert finder[0].all() and finder[-1].all() and finder[:, 0].all() and finder[:, -1].all()
    assert finder[2:5, 2:5].all() and not finder[1, 1:6].any()


def test_different_links_differ_and_equal_links_agree():
    assert qr_svg(LINK) == qr_svg(LINK)
    assert qr_svg(LINK) != qr_svg(LINK + "&k=1")


def test_data_uri_round_trips():
    svg = qr_svg(LINK)
    uri = svg_data_uri(svg)
    assert uri.startswith("data:image/svg+xml;charset=utf-8,")
    assert not any(c in uri for c in ' <>"#&')  # nothing an src attribute or URL parser chokes on
    assert unquote(uri.split(",", 1)[1]) == svg


@pytest.mark.parametrize("bad", ["", None, 12, b"http://x", "x" * (MAX_QR_TEXT + 1)])
def test_refuses_what_cannot_be_a_readable_code(bad):
    with pytest.raises(ValueError, match="QR code"):
        qr_svg(bad)


def test_long_link_still_fits():
    text = "http://example.org/?" + "a" * (MAX_QR_TEXT - 20)
    assert len(text) == MAX_QR_TEXT
    assert _modules(qr_svg(text)).shape[0] <= 177 + 2 * BORDER_MODULES


def test_link_qr_encodes_the_absolute_permalink():
    page = "https://bed.example.org:8443/?controller=lq&tab=compare"
    src = link_qr_src(page, "/?controller=smc&smc-epsilon=0.006")
    svg = unquote(src.split(",", 1)[1])
    want = "https://bed.example.org:8443/?controller=smc&smc-epsilon=0.006"
    assert ET.fromstring(svg).find(f"{SVG_NS}title").text == want
    assert svg == qr_svg(want)


@pytest.mark.parametrize("page, link", [
    (None, "/?a=1"), ("http://h/", None), ("ftp://h/", "/x"), ("http://h/", "x"),
    ("http://h/", "//evil.example/x"), ("not a url", "/x"), ("http://h/", 5)])
def test_link_qr_refuses_what_is_not_a_page_and_a_path(page, link):
    with pytest.raises(ValueError):
        link_qr_src(page, link)
