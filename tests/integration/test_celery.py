"""End to end through Celery: Debian's redis-server, a real ``celery -A app:celery_app worker``
subprocess, and the dashboard (created under ``REDIS_URL``) running a sweep from the browser."""
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dash.testing.wait import until

from tests.helpers import set_number, text_of

pytestmark = [pytest.mark.redis, pytest.mark.celery, pytest.mark.browser]
ROOT = Path(__file__).resolve().parents[2]
CELERY = str(Path(sys.executable).with_name("celery"))


@pytest.fixture
def celery_env(redis_server, tmp_path, monkeypatch):
    """REDIS_URL and private cache dirs for this process and the worker."""
    env = {"REDIS_URL": redis_server.url, "QCAR_CACHE_DIR": str(tmp_path / "cache"),
           "QCAR_JOBS_DIR": str(tmp_path / "jobs"), "QCAR_SECRET_KEY": "test-" + "k" * 40}
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    return env


@contextlib.contextmanager
def running_worker(env: dict, log_path: Path, pool: str = "solo"):
    """``celery -A app:celery_app worker --pool=POOL --concurrency=1`` on ``env``'s Redis
    until the block ends; yields ``(process, celery client, log path)``.  ``prefork``: the
    task runs in a child process, so a cancel (revoke with terminate) stops it mid-run."""
    log = open(log_path, "w")
    proc = subprocess.Popen(
        [CELERY, "-A", "app:celery_app", "worker", f"--pool={pool}", "--concurrency=1",
         "--without-gossip", "--without-mingle", "--without-heartbeat", "--loglevel=INFO",
         "-n", f"qcar-test-{os.getpid()}-{pool}@127.0.0.1"],
        cwd=ROOT, env={**os.environ, **env}, stdout=log, stderr=subprocess.STDOUT,
        start_new_session=True)
    from qcar_web.ui.server.background import make_celery

    client = make_celery(env["REDIS_URL"])
    deadline = time.monotonic() + 90.0
    try:
        while not client.control.ping(timeout=0.5):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("the celery worker did not start:\n"
                                   + log_path.read_text()[-3000:])
        yield proc, client, log_path
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
        log.close()
        client.close()


@pytest.fixture
def celery_worker(celery_env, tmp_path):
    """``celery -A app:celery_app worker --pool=solo`` on the test's Redis; stopped at the end."""
    with running_worker(celery_env, tmp_path / "worker.log") as w:
        yield w


def _traces(duo):
    return duo.driver.execute_script(
        "const g = document.getElementById('study-graph').querySelector('.js-plotly-plot');"
        "return g && g.data ? g.data.length : 0;")


def test_sweep_runs_in_the_celery_worker(dash_duo, celery_worker, celery_env, redis_server):
    proc, client, log_path = celery_worker
    import dash

    from qcar_web.ui import create_app
    from qcar_web.ui.server import background

    app = create_app()
    manager = background.manager_of(app)
    assert isinstance(manager, dash.CeleryManager)
    dash_duo.start_server(app)
    dash_duo.driver.get(dash_duo.server_url + "/?controller=smc")
    until(lambda: "%" in text_of(dash_duo, "#attenuation-value"), timeout=30)
    dash_duo.find_element("#tabs").find_elements("css selector", "[role=tab], .tab")[2].click()
    until(lambda: dash_duo.find_element("#study-run").is_displayed(), timeout=10)
    set_number(dash_duo, "#study-points", "40")
    dash_duo.find_element("#study-run").click()
    until(lambda: "40 runs, 40 valid" in text_of(dash_duo, "#study-summary"), timeout=120)
    # the two curves, the current design and the best point (as in tests/e2e/test_studies.py)
    until(lambda: _traces(dash_duo) == 4, timeout=10)
    assert not dash_duo.find_element("#study-run").get_attribute("disabled")
    log = log_path.read_text()
    assert "background_callback_" in log and "succeeded" in log, log[-2000:]
    # the worker memoized the study in the same Redis
    assert redis_server.client.keys("qcar:study:*")

    # a job that raises inside the worker: its error is stored, the worker stays free
    # one task per background callback (the study, the SIL run, the HIL run)
    names = [n for n in manager.handle.tasks
             if n.startswith("background_callback_")]
    background_callbacks = [c for c in app.callback_map.values() if c.get("background")]
    assert names and len(names) == len(set(names)) == len(background_callbacks), names
    result_key = "qcar-test-broken-job"
    client.send_task(names[0],
                     args=[result_key, result_key + "-progress", ["too", "few"], {}])
    until(lambda: redis_server.client.get(result_key) is not None, timeout=60)
    stored = json.loads(redis_server.client.get(result_key))
    assert "background_callback_error" in stored
    # ... and the next study still runs
    set_number(dash_duo, "#study-points", "5")
    dash_duo.find_element("#study-run").click()
    until(lambda: "5 runs, 5 valid" in text_of(dash_duo, "#study-summary"), timeout=120)
    assert proc.poll() is None
