"""HTTP hardening of the dashboard's Flask server: headers, limits, errors, secret key, debug.

:func:`install` (called once at the end of ``create_app``) adds to the Flask server:

- on **every** response (pages, assets, component suites, callback answers, errors): a
  Content-Security-Policy that admits only this origin's scripts plus the hashes of Dash's own
  inline scripts (no ``'unsafe-inline'`` or ``'unsafe-eval'`` for scripts; styles need
  ``'unsafe-inline'`` because plotly.js and the Dash components inject ``<style>`` elements),
  ``frame-ancestors 'none'`` with ``X-Frame-Options: DENY``, ``X-Content-Type-Options:
  nosniff``, ``Referrer-Policy``, ``Cross-Origin-Opener-Policy`` and a ``Permissions-Policy``;
- a request-body limit (:data:`MAX_BODY_BYTES`; :data:`UPDATE_BODY_BYTES` on the callbacks'
  route, which carries the Data tab's record upload; answered with a short 413);
- a cross-site request guard on every POST (the callbacks and the uploads they carry): the
  body must be ``application/json`` (415 otherwise: a page on another site can send
  ``text/plain``, form and multipart bodies without asking the browser first, never JSON),
  and when the browser says where the request comes from (``Origin``, ``Sec-Fetch-Site``)
  it must be this app's own origin, as the client sees it (behind a proxy, the
  ``X-Forwarded-Host``/``-Proto`` or ``Forwarded`` one), else 403;
- a structural check of ``/_dash-update-component`` bodies (nesting counted before the JSON
  is parsed, valid JSON, an object with the renderer's fields, no integer beyond the float
  range, pattern-matching trigger ids that are JSON objects, and the shape of the callback it
  names: :mod:`.callshape`) answered with a 400 and one sentence before Dash sees them;
- an error handler: any exception in a route answers a short JSON ``{"error", "status"}``
  with its 4xx/5xx status and never a traceback (the traceback goes to the server log);
- the secret key that signs Dash's background-callback handles, from ``QCAR_SECRET_KEY``
  (or the file named by ``QCAR_SECRET_KEY_FILE``), shared by all workers; when unset, a
  random per-process key is generated and a warning logged;
- debug forced off when ``QCAR_CONTAINER=1`` (the image).

No module-level mutable state: everything lives on the Flask app.
"""
from __future__ import annotations

import json
import logging
import os
import secrets

from werkzeug.exceptions import BadRequest, HTTPException

from ...validation import json_depth
from . import callshape
from .address import is_loopback_host

#: Largest accepted request body, bytes (a design upload is at most 64 kB, base64 ~86 kB).
MAX_BODY_BYTES = 2 * 1024 * 1024
#: ... on the callbacks' route, which carries the Data tab's record upload (at most
#: ``dataview.MAX_UPLOAD_BYTES``, 6 MB: base64 8 MB, plus the design): the JSON checks
#: below still apply to every body.
UPDATE_BODY_BYTES = 9 * 1024 * 1024
#: Deepest JSON nesting accepted in a callback request (the renderer sends depth <= ~6).
MAX_JSON_DEPTH = 64
#: Largest integer accepted in a callback request (beyond it ``float(x)`` overflows).
MAX_JSON_INT = 2 ** 1023
#: Longest pattern-matching id accepted in ``changedPropIds``, characters.
MAX_PATTERN_ID_LEN = 1000
#: Shortest secret key accepted without a warning, characters.
MIN_SECRET_LEN = 32
#: Dash's default inline renderer script (its CSP hash is used if the app cannot be found).
DEFAULT_RENDERER_SCRIPT = "var renderer = new DashRenderer();"
UPDATE_PATH_SUFFIX = "_dash-update-component"
#: ``HOST`` of ``python app.py`` when unset.
DEFAULT_HOST = "127.0.0.1"

log = logging.getLogger(__name__)


def env_flag(name: str, env=None) -> bool:
    """``True`` for ``1/true/yes/on`` (any case) in environment variable ``name``."""
    env = os.environ if env is None else env
    return str(env.get(name, "")).strip().lower() in ("1", "true", "yes", "on")


def in_container(env=None) -> bool:
    """Whether we run in the Docker image (``QCAR_CONTAINER=1``, set by the Dockerfile)."""
    return env_flag("QCAR_CONTAINER", env)


def debug_requested(env=None) -> bool:
    """Debug for ``python app.py``: only with ``QCAR_DEBUG=1`` and never in the container.

    Raises ``RuntimeError`` when debug is asked for inside the container (refused loudly
    rather than silently ignored, so the misconfiguration is seen).
    """
    wanted = env_flag("QCAR_DEBUG", env)
    if wanted and in_container(env):
        raise RuntimeError("QCAR_DEBUG=1 is refused: debug mode is impossible in the container "
                           "(QCAR_CONTAINER=1).")
    if wanted:
        host = (os.environ if env is None else env).get("HOST", DEFAULT_HOST)
        if not is_loopback_host(host):
            raise RuntimeError(f"QCAR_DEBUG=1 is refused with HOST={str(host)[:60]}: the "
                               "Werkzeug debugger runs any code sent to it, so debug serves "
                               "only on a loopback address (HOST=127.0.0.1, ::1 or localhost).")
    return wanted


def run_options(env=None) -> dict:
    """Keyword arguments for ``Dash.run`` with every dev tool pinned to the debug decision.

    Pinning them explicitly keeps ``DASH_DEBUG``/``DASH_UI``/``DASH_SERVE_DEV_BUNDLES``-style
    environment variables from switching dev tools (tracebacks in the page, eval'ing dev
    bundles) on behind our back.
    """
    debug = debug_requested(env)
    return dict(debug=debug, dev_tools_ui=debug, dev_tools_props_check=debug,
                dev_tools_serve_dev_bundles=debug, dev_tools_hot_reload=debug,
                dev_tools_silence_routes_logging=not debug, dev_tools_prune_errors=True)


def secret_key_from_env(env=None) -> tuple[str | None, str]:
    """``(key or None, where it came from)`` from ``QCAR_SECRET_KEY`` / ``QCAR_SECRET_KEY_FILE``."""
    env = os.environ if env is None else env
    key = env.get("QCAR_SECRET_KEY", "")
    if key:
        return key, "QCAR_SECRET_KEY"
    path = env.get("QCAR_SECRET_KEY_FILE", "")
    if path:
        try:
            with open(path, encoding="utf-8") as fh:
                key = fh.read().strip()
        except OSError as exc:
            log.error("QCAR_SECRET_KEY_FILE %s cannot be read (%s)", path, exc.strerror)
            return None, ""
        if key:
            return key, "QCAR_SECRET_KEY_FILE"
    return None, ""


def configure_secret_key(server, env=None) -> str:
    """Set ``server.secret_key``; returns ``"env"``, ``"file"`` or ``"generated"``."""
    key, source = secret_key_from_env(env)
    if key:
        if len(key) < MIN_SECRET_LEN:
            log.warning("%s is only %d characters; use at least %d random characters "
                        "(e.g. python -c 'import secrets; print(secrets.token_hex(32))').",
                        source, len(key), MIN_SECRET_LEN)
        server.secret_key = key
        return "file" if source.endswith("_FILE") else "env"
    server.secret_key = secrets.token_hex(32)
    log.warning("QCAR_SECRET_KEY is not set: generated a random secret key for this process. "
                "Workers forked from one preloaded gunicorn master share it, but background "
                "handles will not survive a restart and will not verify across hosts or "
                "separately started workers; set QCAR_SECRET_KEY for those deployments.")
    return "generated"


def _dash_app(server):
    """The ``dash.Dash`` instance served by ``server`` (via its layout route), or None."""
    for rule in server.url_map.iter_rules():
        if rule.rule.endswith("_dash-layout"):
            owner = getattr(server.view_functions.get(rule.endpoint), "__self__", None)
            if owner is not None and hasattr(owner, "csp_hashes"):
                return owner
    return None


def _script_hashes(server) -> list[str]:
    import base64
    import hashlib

    app = _dash_app(server)
    if app is not None:
        try:
            return list(app.csp_hashes())
        except Exception:
            log.exception("could not compute Dash's CSP hashes; using the default renderer's")
    digest = hashlib.sha256(DEFAULT_RENDERER_SCRIPT.encode("utf-8")).digest()
    return [f"'sha256-{base64.b64encode(digest).decode('ascii')}'"]


def content_security_policy(script_hashes=()) -> str:
    """The CSP header value: same-origin everything, Dash's inline scripts by hash."""
    directives = {
        "default-src": ["'self'"],
        "script-src": ["'self'", *script_hashes],
        "style-src": ["'self'", "'unsafe-inline'"],  # plotly.js and dcc inject <style>
        "img-src": ["'self'", "data:", "blob:"],
        "font-src": ["'self'", "data:"],
        "connect-src": ["'self'"],
        "worker-src": ["'self'", "blob:"],
        "object-src": ["'none'"],
        "base-uri": ["'self'"],
        "form-action": ["'self'"],
        "frame-ancestors": ["'none'"],
    }
    return "; ".join(f"{k} {' '.join(v)}" for k, v in directives.items())


def security_headers(script_hashes=()) -> dict:
    """Every header :func:`install` sets on every response."""
    return {
        "Content-Security-Policy": content_security_policy(script_hashes),
        "X-Content-Type-Options": "nosniff",
        "X-Frame-Options": "DENY",
        "Referrer-Policy": "same-origin",
        "Cross-Origin-Opener-Policy": "same-origin",
        "Permissions-Policy": "camera=(), microphone=(), geolocation=(), payment=(), usb=()",
    }


def _json_problem(doc, limit: int) -> str | None:
    """Why ``doc`` is unsafe to hand on (nesting deeper than ``limit``, an integer beyond the
    float range), else None.  Iterative: no recursion on hostile input."""
    stack = [(doc, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, int) and not isinstance(node, bool):
            if abs(node) > MAX_JSON_INT:
                return "a number is beyond the floating-point range"
        elif isinstance(node, (list, dict)):
            if depth > limit:
                return f"the body nests deeper than {limit} levels"
            children = node.values() if isinstance(node, dict) else node
            stack.extend((c, depth + 1) for c in children
                         if isinstance(c, (list, dict, int)))
    return None


def _bad_update_body(body) -> str | None:
    """Why a ``/_dash-update-component`` body is not what the renderer sends (None if fine)."""
    if not isinstance(body, dict):
        return "the body is not a JSON object"
    if not isinstance(body.get("output"), str):
        return "'output' is missing or not a string"
    if not isinstance(body.get("outputs"), (list, dict)):
        return "'outputs' is missing or not a list/object"
    for field in ("inputs", "state"):
        if field in body and not isinstance(body[field], list):
            return f"'{field}' is not a list"
    for field in ("inputs", "state"):
        for item in body.get(field, []):
            entries = item if isinstance(item, list) else [item]
            if not all(isinstance(e, dict) and "id" in e and isinstance(e.get("property"), str)
                       for e in entries):
                return f"an entry of '{field}' is not an {{id, property, value}} object"
    changed = body.get("changedPropIds", [])
    if not isinstance(changed, list) or not all(isinstance(x, str) for x in changed):
        return "'changedPropIds' is not a list of strings"
    if not all(_pattern_id_ok(x.rpartition(".")[0]) for x in changed):
        return "a 'changedPropIds' entry names a malformed pattern-matching id"
    return _json_problem(body, MAX_JSON_DEPTH)


def _pattern_id_ok(cid: str) -> bool:
    """Whether a component id of ``changedPropIds`` is a plain id or a JSON object (Dash
    parses an id starting with ``{`` as JSON, and would fail on anything else)."""
    if not cid.startswith("{"):
        return True
    if len(cid) > MAX_PATTERN_ID_LEN:
        return False
    try:
        return isinstance(json.loads(cid), dict)
    except (ValueError, RecursionError):
        return False


def _first(value: str | None) -> str:
    """The first of a comma-separated header's values (what the nearest proxy added)."""
    return (value or "").split(",", 1)[0].strip()


def own_origins(request) -> set[str]:
    """The origins (``scheme://host[:port]``, lower case) this request's page may have: the
    one it was sent to, and behind a proxy the forwarded one (``X-Forwarded-Proto`` /
    ``X-Forwarded-Host``, or RFC 7239 ``Forwarded: proto=..;host=..``).  A page on another
    site cannot set those headers on a request without the browser asking first (and this
    app answers no such question), so they cannot make a foreign origin look like its own."""
    out = {f"{request.scheme}://{request.host}".lower()}
    proto = _first(request.headers.get("X-Forwarded-Proto")) or request.scheme
    host = _first(request.headers.get("X-Forwarded-Host"))
    if host:
        out.add(f"{proto}://{host}".lower())
    fwd = {}
    for part in _first(request.headers.get("Forwarded")).split(";"):
        k, _, v = part.partition("=")
        fwd[k.strip().lower()] = v.strip().strip('"')
    if fwd.get("host"):
        out.add(f"{fwd.get('proto') or request.scheme}://{fwd['host']}".lower())
    # a default port may be written or left out
    for o in list(out):
        for scheme, port in (("http", ":80"), ("https", ":443")):
            if o.startswith(scheme + "://"):
                out.add(o[:-len(port)] if o.endswith(port) else o + port)
    return out


def cross_site_problem(request) -> tuple[int, str] | None:
    """``(status, sentence)`` when a POST may come from a page on another site, else None
    (see the module docstring)."""
    if request.mimetype != "application/json":
        return 415, ("Refused: this server accepts only application/json request bodies "
                     "(a page on another site can send forms and plain text).")
    origin = request.headers.get("Origin")
    if origin is not None and origin.strip().lower() not in own_origins(request):
        return 403, "Refused: the request comes from a page on another site."
    site = request.headers.get("Sec-Fetch-Site")
    if site is not None and site.strip().lower() not in ("same-origin", "none"):
        return 403, "Refused: the request comes from a page on another site."
    return None


def _error(status: int, message: str, headers=None):
    from flask import Response

    body = json.dumps({"error": message, "status": status})
    return Response(body, status=status, mimetype="application/json", headers=headers)


def _update_body_problem(request, shape_of, known_callbacks: bool):
    """The answer refusing a callback request's body (size, depth, JSON, shape), or None when
    it may go on to Dash.  ``shape_of(output)``: the callback's expected shape (None when
    unknown); ``known_callbacks``: whether the app's callbacks are known (an unknown output
    is then refused)."""
    request.max_content_length = UPDATE_BODY_BYTES   # before the body is read (Flask 3.1)
    raw = request.get_data(cache=True)
    if len(raw) > UPDATE_BODY_BYTES:
        return _error(413, f"Request body larger than {UPDATE_BODY_BYTES // (1024 * 1024)} "
                           f"MB.")
    if json_depth(raw) > MAX_JSON_DEPTH:          # the bytes, not a decoded copy
        return _error(400, f"Bad request: the body nests deeper than {MAX_JSON_DEPTH} "
                           "levels.")
    try:
        body = request.get_json(silent=False)  # cached for Dash's dispatch
    except RecursionError:
        return _error(400, "Bad request: the JSON nests too deeply.")
    reason = _bad_update_body(body)
    if reason:
        return _error(400, f"Bad request: {reason}.")
    shape = shape_of(body["output"])
    if shape is None and known_callbacks:
        return _error(404, "No such callback.")
    reason = callshape.body_problem(body, shape) if shape is not None else None
    if reason:
        return _error(400, f"Bad request: {reason}.")
    return None


def _error_answer(exc, request, logger):
    """The JSON answer for ``exc`` raised while serving ``request``: the HTTP error's own
    status with a sentence, 404 for a bad resource or an unknown callback, 400 for input
    nested too deeply, else a logged 500 that says nothing of the inside."""
    from dash.exceptions import DependencyException, InvalidResourceError

    if isinstance(exc, HTTPException):
        if exc.code is None or exc.code < 400:
            return exc
        extra = {}
        allow = exc.get_response().headers.get("Allow") if exc.code == 405 else None
        if allow:
            extra["Allow"] = allow
        message = exc.name
        if exc.code == 413:
            cap = request.max_content_length or MAX_BODY_BYTES
            message = f"Request body larger than {cap // (1024 * 1024)} MB."
        elif isinstance(exc, BadRequest) and exc.code == 400:
            message = "Bad request: the body is not valid JSON or not well-formed."
        return _error(exc.code, message, extra)
    if isinstance(exc, (DependencyException, InvalidResourceError)):
        return _error(404, "Not found.")  # a bad component-suite path: no log noise
    if isinstance(exc, RecursionError):
        return _error(400, "Bad request: the input nests too deeply.")
    if isinstance(exc, KeyError) and "Callback function not found" in str(exc):
        return _error(404, "No such callback.")
    logger.exception("unhandled exception on %s %s", request.method, request.path)
    return _error(500, "Internal error: the request could not be processed.")


def install(server) -> None:
    """Harden the Flask ``server`` (see the module docstring); call once, after the callbacks."""
    from dash.exceptions import InvalidResourceError
    from flask import request

    server.config["MAX_CONTENT_LENGTH"] = MAX_BODY_BYTES
    if in_container():
        server.debug = False
    configure_secret_key(server)
    headers = security_headers(_script_hashes(server))
    dash_app = _dash_app(server)
    # built at the first request (Dash adds some callbacks, e.g. a background callback's
    # cancel, as it serves its first request), again for an output not seen yet
    server.extensions["qcar_callback_shapes"] = {}

    def shape_of(output: str):
        shapes = server.extensions["qcar_callback_shapes"]
        if output not in shapes and dash_app is not None:
            shapes = callshape.shapes_of(dash_app.callback_map)
            server.extensions["qcar_callback_shapes"] = shapes
        return shapes.get(output)

    @server.before_request
    def _check_post():
        if request.method != "POST":
            return None
        refused = cross_site_problem(request)
        if refused:
            return _error(*refused)
        if not request.path.endswith(UPDATE_PATH_SUFFIX):
            return None
        return _update_body_problem(request, shape_of, dash_app is not None)

    @server.errorhandler(InvalidResourceError)  # replaces Dash's, which echoes the path as HTML
    @server.errorhandler(Exception)
    def _handle_any(exc):
        return _error_answer(exc, request, server.logger)

    @server.after_request
    def _add_headers(response):
        for name, value in headers.items():
            response.headers[name] = value
        return response
