"""The public address (qcar_web.ui.server.address): QCAR_PUBLIC_URL is the base of the join link
and both QR codes, else the page's own address; a loopback page with no public URL gets a
sentence and the machine's LAN addresses instead of a QR code; ProxyFix only with
QCAR_BEHIND_PROXY=1, one hop."""
import pytest
from flask import Flask, jsonify, request

from qcar_web.ui.panels import roomview
from qcar_web.ui.server import address
from qcar_web.ui.server.dashreq import discover
from tests.helpers import post_update


@pytest.mark.parametrize("raw, want", [
    ("http://10.0.0.5:8050", "http://10.0.0.5:8050"),
    ("http://10.0.0.5:8050/", "http://10.0.0.5:8050"),
    ("https://class.example.org/some/path", "https://class.example.org"),
    (" http://[fd00::5]:8050 ", "http://[fd00::5]:8050"),
    ("ftp://x", None), ("10.0.0.5:8050", None), ("http://", None), ("http://h:99999", None),
    ("", None)])
def test_the_public_url_is_checked(raw, want):
    assert address.public_url({"QCAR_PUBLIC_URL": raw}) == want


def test_the_base_is_the_public_url_else_the_page():
    env = {"QCAR_PUBLIC_URL": "http://10.0.0.5:8050"}
    assert address.base_of("http://127.0.0.1:8050/?a=1", env) == "http://10.0.0.5:8050"
    assert address.base_of("http://class.local:8080/x", {}) == "http://class.local:8080"
    assert address.base_of(None, {}) is None
    assert address.absolute("http://h:1", "/?room=AB") == "http://h:1/?room=AB"


@pytest.mark.parametrize("host, loop", [("127.0.0.1", True), ("127.1.2.3", True),
                                        ("localhost", True), ("::1", True), ("[::1]", True),
                                        ("0.0.0.0", False), ("10.0.0.5", False),
                                        ("class.example.org", False), ("", False)])
def test_loopback_hosts(host, loop):
    assert address.is_loopback_host(host) is loop


def test_a_loopback_page_says_so_and_offers_the_lan_addresses():
    note = address.unreachable_note("http://127.0.0.1:8050", {}, ["10.0.0.5", "192.168.1.9"])
    assert "127.0.0.1" in note and "HOST=0.0.0.0" in note
    assert "http://10.0.0.5:8050/" in note and "http://192.168.1.9:8050/" in note
    assert address.unreachable_note("http://10.0.0.5:8050", {}, []) is None
    assert address.unreachable_note("http://127.0.0.1:8050",
                                    {"QCAR_PUBLIC_URL": "http://10.0.0.5:8050"}) is None
    assert "no network address" in address.unreachable_note("http://localhost:1", {}, [])
    assert all(not a.startswith("127.") for a in address.lan_addresses())


def _texts(component) -> str:
    import json

    return json.dumps(component.to_plotly_json() if hasattr(component, "to_plotly_json")
                      else component, default=lambda c: c.to_plotly_json())


def test_the_room_panel_follows_the_address(monkeypatch):
    monkeypatch.setattr(address, "lan_addresses", lambda: ["10.9.8.7"])
    on_loop = _texts(roomview.room_info("ABCDEFGH", "teacher", "http://127.0.0.1:8050/", {}))
    assert "room-address-note" in on_loop and "room-qr" not in on_loop
    assert "http://10.9.8.7:8050/" in on_loop
    public = _texts(roomview.room_info("ABCDEFGH", "teacher", "http://127.0.0.1:8050/",
                                       {"QCAR_PUBLIC_URL": "http://10.0.0.5:8050"}))
    assert "room-qr" in public and "room-address-note" not in public
    assert "http://10.0.0.5:8050/?room=ABCDEFGH" in public
    student = _texts(roomview.room_info("ABCDEFGH", "student", "http://10.0.0.5:8050/", {}))
    assert "http://10.0.0.5:8050/?room=ABCDEFGH" in student and "room-qr" not in student


def _echo_app(environ):
    app = Flask("t")

    @app.get("/")
    def _echo():
        return jsonify(addr=request.remote_addr, host=request.host, url=request.host_url)
    assert address.install(app, environ) is (environ.get("QCAR_BEHIND_PROXY") == "1")
    return app.test_client()


FORWARDED = {"X-Forwarded-For": "6.6.6.6, 10.0.0.77", "X-Forwarded-Proto": "https",
             "X-Forwarded-Host": "class.example.org", "X-Forwarded-Port": "443"}


def test_one_proxy_hop_is_trusted_only_behind_a_proxy():
    got = _echo_app({}).get("/", headers=FORWARDED).get_json()
    assert got["addr"] == "127.0.0.1" and got["host"] == "localhost"   # headers ignored
    got = _echo_app({"QCAR_BEHIND_PROXY": "1"}).get("/", headers=FORWARDED).get_json()
    # one hop: the address the proxy saw (the last one), never what the client wrote
    assert got["addr"] == "10.0.0.77"
    assert got["url"] == "https://class.example.org/"


def test_the_permalink_qr_uses_the_public_url(isolated_env, monkeypatch):
    from urllib.parse import unquote

    monkeypatch.setenv("QCAR_PUBLIC_URL", "http://10.0.0.5:8050")
    from qcar_web.ui import create_app

    client = create_app(background_callback_manager=None).server.test_client()
    cb = next(c for c in discover(client) if "qr-image.src" in c.output)
    out = post_update(client, cb.body({"qr-toggle.n_clicks": 1, "qr-link.data": 1,
                                       "permalink.href": "/?controller=smc",
                                       "url.href": "http://127.0.0.1:8050/"},
                                      changed="qr-toggle.n_clicks"))
    assert "http://10.0.0.5:8050/?controller=smc" in unquote(out["qr-image"]["src"])
