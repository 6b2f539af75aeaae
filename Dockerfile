# qcar-web: the dashboard served by gunicorn.  Build: docker build -t qcar-web .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    QCAR_STATE_DIR=/var/lib/qcar-web \
    PORT=8050 \
    WEB_CONCURRENCY=2 \
    GUNICORN_THREADS=1 \
    QCAR_DEBUG=0 \
    QCAR_CONTAINER=1

WORKDIR /app
# the state folders (cache, jobs, rooms) live in a private folder of the service user: the app
# refuses to start with one that is not its own with mode 0700
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin qcar \
 && install -d -m 0700 -o qcar -g qcar /var/lib/qcar-web

# the same lock as development
COPY requirements.lock ./
RUN pip install -r requirements.lock

COPY pyproject.toml README.md app.py gunicorn.conf.py ./
COPY qcar_web ./qcar_web
COPY assets ./assets
RUN pip install --no-deps . \
 # compile the numba kernels now, so the first request does not pay for it
 && python -c "from qcar_web.simulation import precompile; precompile()" \
 && chown -R qcar:qcar /app

USER qcar
EXPOSE 8050
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
  CMD python -c "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/' % os.environ.get('PORT', '8050'), timeout=4)" || exit 1
CMD ["gunicorn", "-c", "gunicorn.conf.py", "app:server"]
