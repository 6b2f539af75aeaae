"""The shipped deployment (deploy/, docker-compose.yml): nginx accepts deploy/nginx.conf
(Debian's nginx, when installed), and the compose file has the topology of
docs/deployment.md: a buffering proxy in front, the app not published, a rooms Redis that
keeps its data and a cache Redis that evicts."""
import re
import shutil
import subprocess

import pytest

from tests.helpers import ROOT

NGINX = shutil.which("nginx") or shutil.which("/usr/sbin/nginx")


@pytest.mark.skipif(NGINX is None, reason="nginx is not installed (Debian package nginx-light)")
def test_nginx_accepts_the_shipped_configuration():
    out = subprocess.run([NGINX, "-t", "-c", str(ROOT / "deploy" / "nginx.conf")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "test is successful" in out.stderr


@pytest.mark.skipif(NGINX is None, reason="nginx is not installed (Debian package nginx-light)")
def test_the_proxy_image_checks_its_configuration_without_the_stack():
    """The compose upstream names the `web` service (every replica of `--scale web=N`), which
    resolves only in the running stack: the image build checks the configuration through
    deploy/check-nginx.sh (upstream names pointed at loopback), never a bare `nginx -t`."""
    upstream = (ROOT / "deploy" / "qcar-upstream.compose.conf").read_text()
    assert re.search(r"^\s*server web:8050\b", upstream, re.M)
    docker = (ROOT / "deploy" / "proxy.Dockerfile").read_text()
    assert "qcar-check-nginx /etc/nginx/nginx.conf /etc/nginx/qcar-upstream.conf" in docker
    assert not re.search(r"^RUN nginx -t", docker, re.M)
    out = subprocess.run(["sh", str(ROOT / "deploy" / "check-nginx.sh"),
                          str(ROOT / "deploy" / "nginx.conf"),
                          str(ROOT / "deploy" / "qcar-upstream.compose.conf")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "test is successful" in out.stderr, out.stderr


def test_the_nginx_configuration_buffers_compresses_and_forwards():
    conf = (ROOT / "deploy" / "nginx.conf").read_text()
    for directive in ("proxy_request_buffering on", "proxy_buffering on",
                      "client_body_timeout", "client_header_timeout", "gzip on",
                      "application/javascript", "application/json", "text/css",
                      "X-Forwarded-For", "X-Forwarded-Proto", "X-Forwarded-Host",
                      "proxy_cache "):
        assert directive in conf, directive


def _service(text: str, name: str) -> str:
    m = re.search(rf"^  {name}:\n((?:    .*\n|\n)+)", text, re.M)
    assert m, name
    return m.group(1)


def test_compose_has_the_school_topology():
    text = (ROOT / "docker-compose.yml").read_text()
    for name in ("proxy", "web", "worker", "rooms", "cache"):
        _service(text, name)
    assert "ports:" in _service(text, "proxy")
    assert "ports:" not in _service(text, "web")          # reached through the proxy only
    rooms, cache = _service(text, "rooms"), _service(text, "cache")
    assert '"noeviction"' in rooms and '"--appendonly", "yes"' in rooms
    assert "volumes:" in rooms
    assert '"allkeys-lru"' in cache and '"--appendonly", "no"' in cache
    assert 'QCAR_BEHIND_PROXY: "1"' in text and "QCAR_ROOMS_REDIS_URL" in text
    assert "deploy/qcar-upstream.compose.conf" in (ROOT / "deploy" /
                                                   "proxy.Dockerfile").read_text()


@pytest.mark.skipif(NGINX is None, reason="nginx is not installed (Debian package nginx-light)")
def test_the_class_drill_runs_the_shipped_configuration(tmp_path):
    """The drill's nginx is deploy/nginx.conf with only its port, upstreams and folders moved."""
    from qcar_web.tools.classdrill import nginx_conf

    conf = nginx_conf(tmp_path, 18080, [18081, 18082])
    text, shipped = conf.read_text(), (ROOT / "deploy" / "nginx.conf").read_text()
    assert "listen 127.0.0.1:18080;" in text and "server 127.0.0.1:18082" in \
        (tmp_path / "qcar-upstream.conf").read_text()
    for line in ("proxy_request_buffering on;", "client_body_timeout 10s;", "gzip on;"):
        assert line in text and line in shipped
    out = subprocess.run([NGINX, "-t", "-c", str(conf), "-p", str(tmp_path), "-g",
                          f"pid {tmp_path / 'nginx.pid'};"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
