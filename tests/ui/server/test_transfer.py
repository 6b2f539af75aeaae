"""What the page costs on the wire (qcar_web.ui.server.transfer): answers compressed for a browser
that accepts it, the same bytes once decoded; fingerprinted assets cached for a year,
compressed once per process; no compression behind the proxy (it compresses)."""
import gzip
import re

import brotli
import pytest

from qcar_web.ui.server import transfer


@pytest.fixture(scope="module")
def client(isolated_env):
    from qcar_web.ui import create_app

    return create_app(background_callback_manager=None).server.test_client()


def _scripts(client):
    return re.findall(r'src="([^"]+)"', client.get("/").get_data(as_text=True))


def test_the_page_and_its_scripts_are_compressed_and_decode_to_the_same(client):
    page = client.get("/", headers={"Accept-Encoding": "gzip"})
    assert page.headers["Content-Encoding"] == "gzip"
    assert gzip.decompress(page.data).startswith(b"<!DOCTYPE html>")
    for path in ["/_dash-layout", "/_dash-dependencies", *_scripts(client)[:4]]:
        plain = client.get(path).data
        gz = client.get(path, headers={"Accept-Encoding": "gzip, deflate"})
        br = client.get(path, headers={"Accept-Encoding": "gzip, deflate, br"})
        assert gz.headers["Content-Encoding"] == "gzip" and gzip.decompress(gz.data) == plain
        assert br.headers["Content-Encoding"] == "br" and brotli.decompress(br.data) == plain
        assert len(gz.data) < len(plain) / 2
        assert "Accept-Encoding" in gz.headers["Vary"]


def test_fingerprinted_assets_are_cached_for_a_year(client):
    scripts = _scripts(client)
    suites = [s for s in scripts if s.startswith("/_dash-component-suites/")]
    assets = [s for s in scripts if s.startswith("/assets/")]
    assert suites and assets
    for path in suites + assets:
        r = client.get(path)
        assert r.status_code == 200
        assert r.headers["Cache-Control"] == transfer.IMMUTABLE, path
    assert client.get("/_favicon.ico").headers["Cache-Control"] == "public, max-age=86400"
    # the page, its layout and an asset without its fingerprint are revalidated
    for path in ["/", "/_dash-layout", assets[0].split("?")[0]]:
        assert "immutable" not in client.get(path).headers.get("Cache-Control", "")


def test_the_compressed_assets_are_kept_once_per_process(client):
    path = next(s for s in _scripts(client) if "dash_renderer" in s)
    a = client.get(path, headers={"Accept-Encoding": "gzip"}).data
    b = client.get(path, headers={"Accept-Encoding": "gzip"}).data
    assert a == b
    cache = client.application.extensions["qcar_compress"].cache
    assert any(path in k for k in cache.data) and cache.size <= transfer.ASSET_CACHE_BYTES
    assert not any("_dash-layout" in k for k in cache.data)   # answers are never kept
    # nor an asset without its fingerprint (it may change on disk)
    assert not transfer.fixed_for_the_process("/assets/style.css", {})
    # the async chunks have no fingerprint but come from the installed packages
    chunk = "/_dash-component-suites/plotly/package_data/plotly.min.js"
    client.get(chunk, headers={"Accept-Encoding": "gzip"})
    assert f"gzip;{chunk}?" in cache.data


@pytest.mark.parametrize("env, want", [({}, True), ({"QCAR_BEHIND_PROXY": "1"}, False),
                                       ({"QCAR_BEHIND_PROXY": "1", "QCAR_COMPRESS": "1"}, True),
                                       ({"QCAR_COMPRESS": "0"}, False)])
def test_compression_follows_the_environment(env, want):
    assert transfer.compress_wanted(env) is want
