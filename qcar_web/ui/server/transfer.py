"""What the page costs on the wire: compressed answers and long-lived caching of assets.

:func:`install` adds to the Flask server:

- compression (flask-compress: brotli or gzip, as the browser accepts) of HTML, JS, CSS, JSON
  and SVG answers, the callbacks' included; on unless ``QCAR_BEHIND_PROXY=1`` (the proxy
  compresses: ``deploy/nginx.conf``), ``QCAR_COMPRESS=0/1`` decides otherwise.  The
  component suites and fingerprinted assets are compressed once per process
  (:class:`AssetCache`: plotly.js alone is 4.8 MB), everything else on each answer;
- ``Cache-Control: public, max-age=31536000, immutable`` on fingerprinted assets: Dash's
  component suites (a version and a modification time in the file name) and the assets
  folder's files requested with their ``?m=<modification time>``; a reload then fetches only
  the page, its layout and the first callbacks' answers (and revalidates the two async
  chunks Dash names without a fingerprint: 304s); the favicon is kept a day.

The compressed copies live on the app instance (one per process), never at module level.
"""
from __future__ import annotations

import os
import threading

from .address import behind_proxy

#: One year, s: the longest cache lifetime browsers honour.
IMMUTABLE_MAX_AGE_S = 31536000
IMMUTABLE = f"public, max-age={IMMUTABLE_MAX_AGE_S}, immutable"
COMPRESS_MIMETYPES = ["text/html", "text/css", "text/plain", "text/javascript",
                      "application/javascript", "application/json", "image/svg+xml"]
#: Compressed fingerprinted assets kept per process, bytes.
ASSET_CACHE_BYTES = 48 * 1024 * 1024
SUITES_PREFIX = "/_dash-component-suites/"
FAVICON = "/_favicon.ico"
FAVICON_MAX_AGE_S = 86400
ASSETS_PREFIX = "/assets/"


def compress_wanted(environ=None) -> bool:
    """Whether the app compresses its answers itself (see the module docstring)."""
    environ = os.environ if environ is None else environ
    flag = str(environ.get("QCAR_COMPRESS", "")).strip().lower()
    if flag in ("0", "false", "no", "off"):
        return False
    if flag in ("1", "true", "yes", "on"):
        return True
    return not behind_proxy(environ)


def fingerprinted(path: str, args) -> bool:
    """Whether a request for ``path`` (with query ``args``) names one version of a file."""
    if path.startswith(SUITES_PREFIX):
        return ".v" in path.rsplit("/", 1)[-1]
    return path.startswith(ASSETS_PREFIX) and "m" in args


def fixed_for_the_process(path: str, args) -> bool:
    """Whether the answer to ``path`` cannot change while the process runs: the component
    suites (files of the installed packages, the async chunks such as plotly.min.js without
    a fingerprint included) and the fingerprinted assets."""
    return path.startswith(SUITES_PREFIX) or fingerprinted(path, args)


class AssetCache:
    """flask-compress's cache backend, keeping only the compressed bytes of answers
    :func:`fixed_for_the_process` (keys of :func:`cache_key` starting ``!`` are never
    stored), at most :data:`ASSET_CACHE_BYTES`."""

    def __init__(self, limit: int = ASSET_CACHE_BYTES):
        self.limit = limit
        self.data: dict[str, bytes] = {}
        self.size = 0
        self._lock = threading.Lock()

    def get(self, key):
        return self.data.get(key)

    def set(self, key, value):
        if key.split(";", 1)[-1].startswith("!") or key in self.data:
            return None
        with self._lock:
            if self.size + len(value) <= self.limit:
                self.data[key] = value
                self.size += len(value)
        return None


def cache_key(request) -> str:
    """The compressed-copy key of a request: its path and query when its answer is
    :func:`fixed_for_the_process`, else a key that is never stored."""
    if fixed_for_the_process(request.path, request.args):
        return request.full_path
    return "!"


def install(server, environ=None) -> bool:
    """Compression (when :func:`compress_wanted`) and the cache headers on ``server``;
    returns whether it compresses."""
    from flask import request

    compress = compress_wanted(environ)
    if compress:
        from flask_compress import Compress

        server.config.update(COMPRESS_MIMETYPES=COMPRESS_MIMETYPES,
                             COMPRESS_ALGORITHM=["br", "gzip"], COMPRESS_LEVEL=6,
                             COMPRESS_BR_LEVEL=5, COMPRESS_MIN_SIZE=500,
                             COMPRESS_CACHE_KEY=cache_key, COMPRESS_CACHE_BACKEND=AssetCache)
        server.extensions["qcar_compress"] = Compress(server)

    @server.after_request
    def _cache_headers(response):
        if response.status_code == 200 and fingerprinted(request.path, request.args):
            response.headers["Cache-Control"] = IMMUTABLE
        elif response.status_code == 200 and request.path == FAVICON:
            response.headers["Cache-Control"] = f"public, max-age={FAVICON_MAX_AGE_S}"
        return response

    return compress
