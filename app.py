"""Entry point of the tuning dashboard: ``python app.py`` or ``gunicorn app:server``.

Serves on ``HOST`` (default 127.0.0.1) and ``PORT`` (default 8050); Dash debug mode only
when ``QCAR_DEBUG=1``.
"""
import os

from qcar_web.ui import create_app

app = create_app()
server = app.server

if __name__ == "__main__":
    app.run(host=os.environ.get("HOST", "127.0.0.1"), port=int(os.environ.get("PORT", "8050")),
            debug=os.environ.get("QCAR_DEBUG") == "1")
