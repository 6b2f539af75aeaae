"""A link as a QR code (SVG), for a classroom projector: pure, no Dash import.

:func:`qr_svg` draws the code with segno; :func:`svg_data_uri` wraps an SVG for an
``html.Img(src=...)``.  The SVG has a ``viewBox`` and no fixed width/height, so the page's
CSS sizes it (crisp at any size on a projector).
"""
from __future__ import annotations

import io
from urllib.parse import quote, urljoin, urlsplit

import segno

#: Longest text encoded, characters: a version-40 code at error level M holds 2331 bytes;
#: anything near that is unreadable across a lecture hall anyway.
MAX_QR_TEXT = 2000
#: Error correction level: M restores ~15 % of the modules (a smudged screen, a glare spot);
#: segno raises it further when the version chosen has room to spare.
ERROR_LEVEL = "m"
#: Quiet zone around the code, modules (the QR standard asks for 4).
BORDER_MODULES = 4


def qr_svg(text: str) -> str:
    """The QR code of ``text`` as a standalone SVG document (a string).

    Dark modules black on a white background with the standard 4-module quiet zone, a
    ``viewBox`` and no width/height (scales to whatever box holds it), the encoded text as
    the SVG's ``<title>``.  ``ValueError`` if ``text`` is not a non-empty string of at most
    :data:`MAX_QR_TEXT` characters.
    """
    if not isinstance(text, str) or not text:
        raise ValueError("the QR code needs a non-empty text")
    if len(text) > MAX_QR_TEXT:
        raise ValueError(f"the text is too long for a readable QR code ({len(text)} characters, "
                         f"at most {MAX_QR_TEXT})")
    code = segno.make(text, error=ERROR_LEVEL, micro=False)
    out = io.BytesIO()
    code.save(out, kind="svg", border=BORDER_MODULES, omitsize=True, xmldecl=False, svgns=True,
              nl=False, light="#fff", dark="#000", title=text, svgclass="qr", lineclass=None)
    return out.getvalue().decode("utf-8")


def svg_data_uri(svg: str) -> str:
    """``data:image/svg+xml`` URI of an SVG document (percent-encoded UTF-8, no base64)."""
    return "data:image/svg+xml;charset=utf-8," + quote(svg, safe="/:=,;'")


def link_qr_src(page_href, link) -> str:
    """``data:`` URI of the QR code of ``link`` made absolute against ``page_href``.

    ``page_href`` is the page's own address (``dcc.Location.href``: the scheme and host the
    students' phones must reach), ``link`` the permalink (``/?controller=...``, relative).
    ``ValueError`` unless ``page_href`` is an http(s) URL and ``link`` a path on that host.
    """
    if not isinstance(page_href, str) or not isinstance(link, str) or not link.startswith("/") \
            or link.startswith("//"):
        raise ValueError("the QR code needs the page's address and a permalink path")
    page = urlsplit(page_href)
    if page.scheme not in ("http", "https") or not page.netloc:
        raise ValueError("the page's address is not an http(s) URL")
    return svg_data_uri(qr_svg(urljoin(f"{page.scheme}://{page.netloc}/", link)))
