"""Background-callback manager of the dashboard (the studies run through it).

- default: ``dash.DiskcacheManager`` over a ``diskcache.Cache`` in ``QCAR_JOBS_DIR``
  (default ``jobs`` in the private state root of :mod:`.statedirs`; diskcache pickles, so the
  folder must be this user's with mode 0700 or the app refuses to start): each job runs in a
  child process of the web worker;
- ``REDIS_URL`` set: ``dash.CeleryManager`` over a Celery app whose broker and result
  backend are that Redis; jobs run in Celery workers started with
  ``celery -A app:celery_app worker`` (``app.celery_app`` is :func:`celery_app_of` the app);
  the same workers run the chunks of a large Monte Carlo study
  (:func:`qcar_web.batch.monte_carlo_celery`, task ``qcar_web.monte_carlo_chunk``).

Either way every Run gets a result key of its own (:class:`OneKeyPerRun`): Dash derives the
key from the callback's arguments, so two pages pressing Run on the same study at once (a
class on the default study) shared one key, and the first page to read the result deleted it:
the other page's study ended with nothing shown.
"""
from __future__ import annotations

import logging
import os
import secrets

import dash

from .cache import per_user_dir

log = logging.getLogger("qcar_web.background")

#: A finished job's result is dropped after this long, s (Celery result backend).
RESULT_EXPIRES_S = 3600
#: A job may run this long, s, before Celery stops it (a study is bounded far below that).
TASK_TIME_LIMIT_S = 600


def default_jobs_dir() -> str:
    """``QCAR_JOBS_DIR`` or ``<state root>/jobs``."""
    return per_user_dir("QCAR_JOBS_DIR", "jobs")


def make_celery(redis_url: str):
    """A Celery app with ``redis_url`` as broker and result backend (JSON, short timeouts)."""
    from celery import Celery

    app = Celery("qcar_web", broker=redis_url, backend=redis_url)
    app.conf.update(
        task_serializer="json", result_serializer="json", accept_content=["json"],
        result_expires=RESULT_EXPIRES_S, task_time_limit=TASK_TIME_LIMIT_S,
        worker_prefetch_multiplier=1, task_acks_late=False,
        broker_connection_retry_on_startup=True, broker_connection_timeout=2.0,
        redis_socket_connect_timeout=2.0, redis_socket_timeout=5.0,
        result_backend_transport_options={"retry_policy": {"timeout": 2.0}},
        worker_hijack_root_logger=False)
    # the chunks of a large Monte Carlo study (qcar_web.batch.monte_carlo_celery)
    from ...batch import CELERY_TASK, monte_carlo_chunk

    app.task(name=CELERY_TASK)(monte_carlo_chunk)
    return app


class OneKeyPerRun:
    """A background manager whose result keys are random, one per Run (the module doc)."""

    def build_cache_key(self, fn, args, cache_args_to_ignore, triggered):
        return secrets.token_hex(32)


class CeleryManager(OneKeyPerRun, dash.CeleryManager):
    """``dash.CeleryManager`` with one result key per Run."""


class DiskcacheManager(OneKeyPerRun, dash.DiskcacheManager):
    """``dash.DiskcacheManager`` with one result key per Run."""


def make_manager(environ=None):
    """The background-callback manager the environment asks for (see the module doc).

    Returns None, with a warning, when the embedded manager's extras (``diskcache``,
    ``multiprocess``, ``psutil``) are missing: the studies then run inline.
    """
    environ = os.environ if environ is None else environ
    url = environ.get("REDIS_URL", "").strip()
    if url:
        return CeleryManager(make_celery(url), expire=RESULT_EXPIRES_S)
    try:
        import diskcache

        from .statedirs import private_dir

        directory = private_dir(environ.get("QCAR_JOBS_DIR") or default_jobs_dir(),
                                "QCAR_JOBS_DIR")
        return DiskcacheManager(diskcache.Cache(directory), expire=RESULT_EXPIRES_S)
    except ImportError as exc:
        log.warning("background studies run inline (no background manager: %s)", exc)
        return None


#: Key of the app's background manager in ``server.extensions``.
EXTENSION = "qcar_background"


def install(server, manager) -> None:
    """Record ``manager`` (or None) as the background manager of the Flask ``server``."""
    server.extensions[EXTENSION] = manager


def manager_of(app):
    """The background manager ``app`` was built with (:func:`install`), or None."""
    return app.server.extensions.get(EXTENSION)


def celery_app_of(app):
    """The Celery app behind ``app``'s background manager, or None (no ``REDIS_URL``)."""
    manager = manager_of(app)
    return manager.handle if isinstance(manager, dash.CeleryManager) else None
