"""The design as URL query and as JSON: ``/?controller=smc&smc-epsilon=0.006``.

A design is ``(controller key, flat params dict)``.  The query holds the controller and only
the parameters that differ from the thesis's defaults (short links); parsing fills in the
rest and validates everything through :func:`qcar_web.params.clean_params`.
"""
from __future__ import annotations

import base64
import binascii
import json
import math
from urllib.parse import parse_qsl, urlencode

from ..params import ALL_PARAMS, DEFAULTS, clean_controller, clean_params

#: Longest query string parsed, characters (longer ones are refused).
MAX_QUERY_LEN = 4000
#: Largest design file accepted for import, bytes.
MAX_UPLOAD_BYTES = 64_000
FORMAT = "qcar-web-design"
VERSION = 1


def _fmt(value) -> str:
    """Shortest text that parses back to the same value."""
    return repr(float(value)) if isinstance(value, float) else str(value)


def _equal(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return a == b


def to_query(controller: str, params: dict) -> str:
    """``?controller=...&<id>=<value>...`` with only the non-default parameters."""
    items = [("controller", controller)]
    items += [(pid, _fmt(params[pid])) for pid in ALL_PARAMS
              if pid in params and not _equal(params[pid], DEFAULTS[pid])]
    return "?" + urlencode(items)


def from_query(search) -> tuple[str, dict, list[str]]:
    """Parse a query string into ``(controller, cleaned params, notices)``; never raises."""
    notices = []
    if not isinstance(search, str):
        search = ""
    if len(search) > MAX_QUERY_LEN:
        notices.append(f"The link is too long ({len(search)} characters); using defaults.")
        search = ""
    pairs = dict(parse_qsl(search.lstrip("?"), keep_blank_values=False))
    controller, note = clean_controller(pairs.pop("controller", "leadlag"))
    notices += [note] if note else []
    unknown = sorted(k for k in pairs if k not in ALL_PARAMS)
    if unknown:
        notices.append("Ignored unknown link parameter(s): "
                       + ", ".join(u[:30] for u in unknown[:5]))
    params, more = clean_params({k: v for k, v in pairs.items() if k in ALL_PARAMS})
    return controller, params, notices + more


def export_design(controller: str, params: dict) -> str:
    """The design as a JSON document (every parameter, cleaned)."""
    controller, _ = clean_controller(controller)
    params, _ = clean_params(params)
    return json.dumps({"format": FORMAT, "version": VERSION, "controller": controller,
                       "params": params}, indent=2)


def import_design(text) -> tuple[str, dict, list[str]]:
    """Parse a design JSON (from :func:`export_design`); ``ValueError`` if it is not one."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    if not isinstance(text, str) or len(text) > MAX_UPLOAD_BYTES:
        raise ValueError("the design file is not text or is too large")
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise ValueError("the design file is not valid JSON") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(
            doc.get("params"), dict):
        raise ValueError(f"the file is not a {FORMAT} JSON document")
    controller, note = clean_controller(doc.get("controller"))
    params, notices = clean_params(doc["params"])
    return controller, params, ([note] if note else []) + notices


def decode_upload(contents) -> str:
    """Text of a ``dcc.Upload`` data URL (``data:<type>;base64,<data>``); ``ValueError`` if bad."""
    if not isinstance(contents, str) or "," not in contents:
        raise ValueError("no file content received")
    if len(contents) > MAX_UPLOAD_BYTES * 4 // 3 + 200:
        raise ValueError("the design file is too large")
    _header, data = contents.split(",", 1)
    try:
        raw = base64.b64decode(data, validate=False)
    except (binascii.Error, ValueError):
        raise ValueError("the file could not be decoded") from None
    return raw.decode("utf-8", errors="replace")


def to_slider(param_id: str, value) -> float:
    """Position of a log-scale parameter's slider: log10 of the value."""
    spec = ALL_PARAMS[param_id]
    return math.log10(min(max(float(value), spec.min), spec.max))


def from_slider(param_id: str, position) -> float:
    """Value of a log-scale parameter at slider ``position`` (log10), 4 significant digits."""
    spec = ALL_PARAMS[param_id]
    try:
        x = 10.0 ** float(position)
    except (TypeError, ValueError, OverflowError):
        return spec.default
    if not math.isfinite(x):
        return spec.default
    x = float(f"{x:.4g}")
    return min(max(x, spec.min), spec.max)
