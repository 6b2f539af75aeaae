"""Where the students' phones reach the app: the public address of links and QR codes.

- :func:`public_url`: ``QCAR_PUBLIC_URL`` (e.g. ``http://10.0.0.5:8050``), checked: the base
  of every join link, permalink QR and room QR when set;
- :func:`base_of`: that, or else the origin of the page as the browser sees it (behind the
  proxy the forwarded host: the browser's own address bar);
- :func:`unreachable_note`: on a loopback page with no public URL, the sentence the room
  panel shows instead of a QR code no phone can open, with the machine's LAN addresses
  (:func:`lan_addresses`);
- :func:`install`: werkzeug's ``ProxyFix`` trusting exactly one proxy hop
  (``X-Forwarded-For/-Proto/-Host/-Port``) when ``QCAR_BEHIND_PROXY=1``, never otherwise
  (a client could otherwise choose its own address and host).

Pure apart from :func:`install` and :func:`lan_addresses` (which asks the OS); no Dash.
"""
from __future__ import annotations

import ipaddress
import logging
import os
import socket
from urllib.parse import urlsplit

PUBLIC_URL_ENV = "QCAR_PUBLIC_URL"
BEHIND_PROXY_ENV = "QCAR_BEHIND_PROXY"
#: LAN addresses offered at most.
MAX_LAN_ADDRESSES = 4

log = logging.getLogger(__name__)


def _origin(url) -> str | None:
    """``scheme://host[:port]`` of an http(s) URL, else None."""
    if not isinstance(url, str):
        return None
    try:
        parts = urlsplit(url.strip())
        parts.port                                     # noqa: B018 - raises on a bad port
    except ValueError:
        return None
    if parts.scheme not in ("http", "https") or not parts.hostname:
        return None
    return f"{parts.scheme}://{parts.netloc}"


def public_url(environ=None) -> str | None:
    """``QCAR_PUBLIC_URL``'s origin (no path, no trailing slash), or None when unset; a value
    that is not an http(s) URL is ignored with a warning."""
    environ = os.environ if environ is None else environ
    raw = (environ.get(PUBLIC_URL_ENV) or "").strip()
    if not raw:
        return None
    origin = _origin(raw)
    if origin is None:
        log.warning("%s=%r is not an http(s) URL such as http://10.0.0.5:8050; ignored",
                    PUBLIC_URL_ENV, raw[:80])
    return origin


def base_of(page_href, environ=None) -> str | None:
    """The base of the page's links and QR codes: ``QCAR_PUBLIC_URL``, else the origin of
    ``page_href`` (the page's own address), else None."""
    return public_url(environ) or _origin(page_href)


def absolute(base: str, path: str) -> str:
    """``path`` (``/?room=...``) on ``base``."""
    return base.rstrip("/") + "/" + path.lstrip("/")


def is_loopback_host(host) -> bool:
    """Whether ``host`` (a host name or IP literal, IPv6 in brackets or not) is loopback:
    ``localhost`` (and ``*.localhost``) or an address in 127.0.0.0/8 or ``::1``."""
    text = str(host or "").strip().strip("[]").lower()
    if text == "localhost" or text.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(text).is_loopback
    except ValueError:
        return False


def lan_addresses() -> list[str]:
    """This machine's IPv4 addresses other phones on the network may reach (private or
    global, not loopback or link-local), the default route's first."""
    found: list[str] = []
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))           # TEST-NET: no packet is sent by a connect
            found.append(s.getsockname()[0])
    except OSError:
        pass
    try:
        infos = socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)
    except OSError:
        infos = []
    found += [info[4][0] for info in infos]
    out = []
    for a in found:
        ip = ipaddress.ip_address(a)
        if not (ip.is_loopback or ip.is_link_local or ip.is_unspecified) and a not in out:
            out.append(a)
    return out[:MAX_LAN_ADDRESSES]


def unreachable_note(base, environ=None, addresses=None) -> str | None:
    """The sentence for a page served on a loopback address with no ``QCAR_PUBLIC_URL``
    (its links reach only this computer), else None.  ``addresses``: the LAN addresses to
    offer (default :func:`lan_addresses`)."""
    if public_url(environ) or not base:
        return None
    parts = urlsplit(base)
    if not is_loopback_host(parts.hostname):
        return None
    port = parts.port or (443 if parts.scheme == "https" else 80)
    addresses = lan_addresses() if addresses is None else addresses
    where = (" This machine's network address" + ("es are " if len(addresses) > 1 else " is ")
             + ", ".join(f"{parts.scheme}://{a}:{port}/" for a in addresses) + ".") \
        if addresses else " This machine has no network address other phones could reach."
    return (f"This page is served on {parts.hostname}, which only this computer can open, "
            f"so no phone can follow the join link or a QR code of it. Restart with "
            f"HOST=0.0.0.0 (and QCAR_PUBLIC_URL set to the address the class reaches) and "
            f"open the page at that address.{where}")


def behind_proxy(environ=None) -> bool:
    environ = os.environ if environ is None else environ
    return str(environ.get(BEHIND_PROXY_ENV, "")).strip().lower() in ("1", "true", "yes", "on")


def install(server, environ=None) -> bool:
    """Trust one proxy hop (``ProxyFix``) on the Flask ``server`` when ``QCAR_BEHIND_PROXY=1``;
    returns whether it did."""
    if not behind_proxy(environ):
        return False
    from werkzeug.middleware.proxy_fix import ProxyFix

    server.wsgi_app = ProxyFix(server.wsgi_app, x_for=1, x_proto=1, x_host=1, x_port=1,
                               x_prefix=0)
    return True
