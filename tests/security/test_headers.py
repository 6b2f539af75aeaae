"""Security headers on every response, request limits, the error handler, secret key, debug.

Through the Flask test client; one real-browser test checks the page renders under the CSP
with a console free of CSP errors (and that the CSP really blocks an injected inline script).
"""
import base64
import hashlib
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from qcar_web.ui import create_app
from qcar_web.ui.server import security
from qcar_web.ui.server.dashreq import UPDATE, discover

ROOT = Path(__file__).resolve().parents[2]
REQUIRED = {"X-Content-Type-Options": "nosniff", "X-Frame-Options": "DENY",
            "Referrer-Policy": "same-origin"}


@pytest.fixture(scope="module")
def app(isolated_env):
    return create_app()


@pytest.fixture(scope="module")
def client(app):
    return app.server.test_client()


def _csp(resp) -> dict:
    raw = resp.headers.get("Content-Security-Policy", "")
    out = {}
    for part in raw.split(";"):
        words = part.split()
        if words:
            out[words[0]] = words[1:]
    return out


def check_headers(resp, where=""):
    for name, value in REQUIRED.items():
        assert resp.headers.get(name) == value, (where, name, resp.headers.get(name))
    csp = _csp(resp)
    assert csp.get("frame-ancestors") == ["'none'"], where
    assert csp.get("default-src") == ["'self'"], where
    assert "'unsafe-eval'" not in csp.get("script-src", []), where
    assert "'unsafe-inline'" not in csp.get("script-src", []), where
    assert csp.get("object-src") == ["'none'"], where
    return csp


def _page_resources(html: str) -> list[str]:
    srcs = re.findall(r'<script[^>]+src="([^"]+)"', html)
    hrefs = re.findall(r'<link[^>]+href="([^"]+)"', html)
    return srcs + hrefs


def _inline_scripts(html: str) -> list[str]:
    out = []
    for attrs, body in re.findall(r"<script([^>]*)>(.*?)</script>", html, re.S):
        if "src=" in attrs or "application/json" in attrs or not body.strip():
            continue
        if "alert(" in body and "Internet Explorer" in body:
            continue  # inside the <!--[if IE]> comment: never executed
        out.append(body)
    return out


def test_headers_on_pages_assets_and_api(client):
    index = client.get("/")
    assert index.status_code == 200
    csp = check_headers(index, "/")
    html = index.get_data(as_text=True)
    resources = _page_resources(html)
    assert len(resources) >= 8, resources   # the renderer, react, dcc, html, css, favicon...
    assets = [f"/assets/{p.name}" for p in (ROOT / "assets").iterdir() if p.is_file()]
    urls = ["/", "/?controller=smc&smc-epsilon=0.006", "/some/deep/path", "/_dash-layout",
            "/_dash-dependencies", "/_favicon.ico", *assets, *resources,
            "/_dash-component-suites/dash/dcc/async-graph.js"]
    for url in urls:
        resp = client.get(url)
        assert resp.status_code == 200, url
        check_headers(resp, url)
    # every inline script of the page is admitted by its hash, nothing else inline
    for body in _inline_scripts(html):
        digest = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
        assert f"'sha256-{digest}'" in csp["script-src"], body


def test_headers_on_callback_answers_and_errors(client):
    for cb in discover(client):
        if cb.background:
            continue
        cb = cb.instance()         # a board's row buttons: as once the page has drawn one
        resp = client.post(UPDATE, json=cb.body())
        assert resp.status_code in (200, 204), (cb.name, resp.status_code)
        check_headers(resp, cb.name)
    for method, url, kw, code in (
            ("get", "/assets/nope.css", {}, 404),
            ("get", "/_dash-component-suites/<script>x</script>/a.js", {}, 404),
            ("get", "/_dash-component-suites/dash/nope.js", {}, 404),
            ("put", UPDATE, {"data": "{}"}, 405),
            ("post", UPDATE, {"data": "not json", "content_type": "application/json"}, 400),
            ("post", UPDATE, {"json": [1, 2]}, 400),
            ("post", UPDATE, {"json": {"output": "nope.children", "outputs": {
                "id": "nope", "property": "children"}, "inputs": [], "changedPropIds": []}}, 404),
            ("post", UPDATE, {"data": "[" * 50_000 + "]" * 50_000,
                              "content_type": "application/json"}, 400),
            ("post", UPDATE, {"data": "x" * (security.UPDATE_BODY_BYTES + 1),
                              "content_type": "application/json"}, 413)):
        resp = getattr(client, method)(url, **kw)
        assert resp.status_code == code, (method, url, resp.status_code, resp.data[:200])
        check_headers(resp, url)
        body = resp.get_data(as_text=True)
        assert len(body) < 300 and "Traceback" not in body and "<script" not in body, body
        assert resp.get_json()["status"] == code


def test_oversized_body_is_a_clean_413(client):
    cb = next(c for c in discover(client) if c.output.startswith("..controller.value"))
    body = cb.body({"url.search": "?" + "x" * (10 * 1024 * 1024)})
    resp = client.post(UPDATE, json=body)
    assert resp.status_code == 413
    assert resp.get_json() == {"error": "Request body larger than 9 MB.", "status": 413}


def test_unexpected_exception_is_short_json_without_traceback(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("QCAR_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setenv("QCAR_JOBS_DIR", str(tmp_path / "j"))
    app = create_app()

    @app.server.route("/boom")
    def _boom():
        raise RuntimeError("secret internals /etc/passwd")

    with caplog.at_level(logging.ERROR):
        resp = app.server.test_client().get("/boom")
    assert resp.status_code == 500
    text = resp.get_data(as_text=True)
    assert "Traceback" not in text and "secret internals" not in text and len(text) < 200
    check_headers(resp, "/boom")
    # ... while the server log has it in full: one ERROR record naming the request, with the
    # RuntimeError itself as exc_info (so the traceback is logged, not sent)
    logged = [r for r in caplog.records if r.levelno == logging.ERROR and r.exc_info]
    assert len(logged) == 1, [r.getMessage() for r in caplog.records]
    assert logged[0].getMessage() == "unhandled exception on GET /boom"
    exc_type, exc, _ = logged[0].exc_info
    assert exc_type is RuntimeError and str(exc) == "secret internals /etc/passwd"


def test_debug_refused_in_container_and_off_by_default():
    assert security.debug_requested({}) is False
    assert security.debug_requested({"QCAR_DEBUG": "0"}) is False
    assert security.debug_requested({"QCAR_DEBUG": "1"}) is True
    with pytest.raises(RuntimeError, match="refused"):
        security.debug_requested({"QCAR_DEBUG": "1", "QCAR_CONTAINER": "1"})
    opts = security.run_options({"DASH_DEBUG": "true", "DASH_UI": "true"})
    assert opts["debug"] is False and opts["dev_tools_ui"] is False
    assert opts["dev_tools_serve_dev_bundles"] is False
    docker = (ROOT / "Dockerfile").read_text()
    assert re.search(r"QCAR_CONTAINER=1", docker) and re.search(r"QCAR_DEBUG=0", docker)


def test_app_py_refuses_debug_in_container(tmp_path):
    # PORT is a number no machine can bind: should app.py get past the refusal, it fails at
    # once (without "refused") instead of serving on a real port
    env = dict(os.environ, QCAR_CONTAINER="1", QCAR_DEBUG="1", QCAR_CACHE_DIR=str(tmp_path),
               QCAR_JOBS_DIR=str(tmp_path / "j"), PORT="70000")
    env.pop("REDIS_URL", None)
    proc = subprocess.run([sys.executable, "app.py"], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300)   # hang guard only
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "app.py: QCAR_DEBUG=1 is refused" in proc.stderr, proc.stderr[-2000:]


def test_container_forces_flask_debug_off(tmp_path, monkeypatch):
    monkeypatch.setenv("QCAR_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("QCAR_JOBS_DIR", str(tmp_path / "j"))
    monkeypatch.setenv("FLASK_DEBUG", "1")
    monkeypatch.setenv("QCAR_CONTAINER", "1")
    assert create_app().server.debug is False


def test_secret_key_from_env_shared_or_generated(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("QCAR_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("QCAR_JOBS_DIR", str(tmp_path / "j"))
    monkeypatch.setenv("QCAR_SECRET_KEY", "k" * 40)
    a, b = create_app(), create_app()
    assert a.server.secret_key == b.server.secret_key == "k" * 40
    assert a._get_signing_secret() == b"k" * 40        # what signs the background handles
    keyfile = tmp_path / "key"
    keyfile.write_text("f" * 48 + "\n")
    monkeypatch.delenv("QCAR_SECRET_KEY")
    monkeypatch.setenv("QCAR_SECRET_KEY_FILE", str(keyfile))
    assert create_app().server.secret_key == "f" * 48
    monkeypatch.delenv("QCAR_SECRET_KEY_FILE")
    with caplog.at_level(logging.WARNING, logger="qcar_web.ui.server.security"):
        c, d = create_app(), create_app()
    assert c.server.secret_key and d.server.secret_key
    assert c.server.secret_key != d.server.secret_key and len(c.server.secret_key) >= 32
    assert any("QCAR_SECRET_KEY is not set" in r.getMessage() for r in caplog.records)
    # the key is never baked into the image or the repository's config
    for name in ("Dockerfile", "gunicorn.conf.py", "app.py", ".ci/run"):
        assert not re.search(r"QCAR_SECRET_KEY\s*=\s*\S", (ROOT / name).read_text()), name


def test_csp_hash_fallback_matches_dash_default(app):
    assert security._script_hashes(app.server) == list(app.csp_hashes())
    digest = base64.b64encode(hashlib.sha256(
        security.DEFAULT_RENDERER_SCRIPT.encode()).digest()).decode()
    assert f"'sha256-{digest}'" in app.csp_hashes()


@pytest.mark.browser
def test_page_renders_under_csp_without_console_errors(dash_duo, dash_app):
    from dash.testing.wait import until

    dash_duo.start_server(dash_app)
    until(lambda: "%" in (dash_duo.find_element("#attenuation").text or ""), timeout=30)
    until(lambda: dash_duo.driver.execute_script(
        "return document.querySelectorAll('.js-plotly-plot .main-svg').length") >= 3, timeout=30)
    # plotly's hover/modebar code paths and a second controller's figures
    dash_duo.find_element("#controller input[value='smc']").click()
    until(lambda: "controller=smc" in dash_duo.driver.current_url, timeout=20)
    graph = dash_duo.find_element("#response-graph .main-svg")
    dash_duo.driver.execute_script(
        "arguments[0].dispatchEvent(new MouseEvent('mousemove', {bubbles: true}))", graph)
    until(lambda: "%" in (dash_duo.find_element("#attenuation").text or ""), timeout=30)
    logs = dash_duo.get_logs()
    severe = [e for e in logs if e.get("level") == "SEVERE"]
    csp_errors = [e for e in logs if "Content Security Policy" in e.get("message", "")]
    assert severe == [] and csp_errors == [], logs
    # the policy is live: an injected inline script is refused, and that shows in the console
    ran = dash_duo.driver.execute_script(
        "window.__injected = false; const s = document.createElement('script');"
        "s.textContent = 'window.__injected = true;'; document.body.appendChild(s);"
        "return window.__injected;")
    assert ran is False
    until(lambda: any("Content Security Policy" in e.get("message", "")
                      for e in dash_duo.get_logs()), timeout=10)
