"""Entry point of the tuning dashboard: ``python app.py`` or ``gunicorn app:server``.

Serves on ``HOST`` (default 127.0.0.1) and ``PORT`` (default 8050); Dash debug mode only
when ``QCAR_DEBUG=1`` with a loopback ``HOST``, and never in the container
(``QCAR_CONTAINER=1``: refused).  A state folder that is not private
(:mod:`qcar_web.ui.server.statedirs`)
stops the start with one sentence.
"""
import os
import sys

# one OpenBLAS thread: the app's matrices are tiny, and threads only spin (gunicorn.conf.py:
# an LQ weight change 72.6 -> 15.7 ms in this process)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from qcar_web.ui import create_app, warm_up
from qcar_web.ui.server import background, security
from qcar_web.ui.server.statedirs import StateDirError

try:
    app = create_app()
except StateDirError as exc:        # a state folder another user could write: one sentence
    sys.exit(f"app.py: {exc}")
server = app.server
if os.environ.get("QCAR_WARMUP", "1") != "0":
    warm_up()   # in gunicorn's master (preload_app): forked workers start warm
#: Celery app of the background studies when REDIS_URL is set (``celery -A app:celery_app worker``).
celery_app = background.celery_app_of(app)

if __name__ == "__main__":
    try:
        options = security.run_options()
    except RuntimeError as exc:
        sys.exit(f"app.py: {exc}")
    app.run(host=os.environ.get("HOST", security.DEFAULT_HOST),
            port=int(os.environ.get("PORT", "8050")), **options)
