"""Shared pytest setup: markers, the Hypothesis profile, headless Chromium for dash_duo,
the isolated app environment and a throwaway redis-server."""
import os

import pytest
from hypothesis import settings

os.environ.setdefault("SE_OFFLINE", "true")  # selenium must never download a driver

#: Hypothesis profiles.  "repro" (the default): the examples are derived from each test, so
#: every run on every machine tries the same ones; no deadline (a slow machine is no failure);
#: a failure prints the blob that replays it (``@reproduce_failure``).  "explore"
#: (``HYPOTHESIS_PROFILE=explore``): fresh random examples on each run, to hunt for new cases.
settings.register_profile("repro", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", derandomize=False, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repro"))


def pytest_configure(config):
    config.addinivalue_line("markers", "browser: real-browser test (dash_duo, Debian Chromium)")
    config.addinivalue_line("markers", "redis: needs Debian's redis-server (started by the test)")
    config.addinivalue_line("markers", "celery: starts a real celery worker subprocess")
    config.addinivalue_line("markers",
                            "gunicorn: starts a real gunicorn server (slow-ish; default run)")


def pytest_setup_options():
    """ChromeOptions for dash_duo: the system Chromium, headless, no network side traffic."""
    from selenium.webdriver.chrome.options import Options

    options = Options()
    options.binary_location = os.environ.get("CHROMIUM_BINARY", "/usr/bin/chromium")
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--no-first-run", "--window-size=1600,1200"):
        options.add_argument(arg)
    return options


@pytest.fixture
def dash_app():
    """A fresh dashboard app."""
    from qcar_web.ui import create_app

    return create_app()


@pytest.fixture
def redis_server(tmp_path):
    """A fresh ``redis-server`` on a free port for one test (killed at the end)."""
    from tests.servers import RedisServer

    server = RedisServer(tmp_path)
    yield server
    server.stop()


@pytest.fixture(scope="module")
def isolated_env(tmp_path_factory):
    """Cache, job and rooms folders of this module's own, and no Redis: a fresh host's app."""
    tmp = tmp_path_factory.mktemp("env")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("QCAR_CACHE_DIR", str(tmp / "cache"))
        mp.setenv("QCAR_JOBS_DIR", str(tmp / "jobs"))
        mp.setenv("QCAR_ROOMS_DIR", str(tmp / "rooms"))
        mp.delenv("REDIS_URL", raising=False)
        yield tmp
