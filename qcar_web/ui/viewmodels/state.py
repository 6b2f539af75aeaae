"""The design as URL query and as JSON: ``/?controller=smc&smc-epsilon=0.006``.

A design is ``(controller key, flat params dict)``.  The query holds the controller and only
the parameters that differ from the thesis's defaults (short links); parsing fills in the
rest and validates everything through :func:`qcar_web.params.clean_params`.
"""
from __future__ import annotations

import base64
import binascii
import hashlib
import json
import math
import re
from urllib.parse import parse_qsl, urlencode

from ... import assumptions
from ...params import (
    ALL_PARAMS,
    DEFAULT_CONTROLLER,
    DEFAULTS,
    READING_KEY,
    READING_PARAMS,
    clean_controller,
    clean_params,
)
from ...validation import check_json_object

#: Longest query string parsed, characters (longer ones are refused).
MAX_QUERY_LEN = 4000
#: Largest design file accepted for import, bytes.
MAX_UPLOAD_BYTES = 64_000
FORMAT = "qcar-web-design"
VERSION = 1
#: The URL parameter naming the selected tab, its values, and the one left out of links.
TAB_PARAM = "tab"
#: The link parameter carrying pinned designs (read by :mod:`.designtools`).
PINS_PARAM = "pins"
TABS = ("tune", "compare", "studies", "data", "inloop")
DEFAULT_TAB = "tune"
#: Query keys of the classroom (:mod:`.classroom`: presentation view, lesson and step, room)
#: that are no design parameters: the design's link carries them through as they are.
CLASSROOM_KEYS = ("view", "lesson", "step", "room", "show")
#: What a classroom key's value may be (a whole match; the browser's copy uses it too).
CLASSROOM_VALUE_PATTERN = "[A-Za-z0-9_.-]{1,300}"
_CLASSROOM_VALUE = re.compile(CLASSROOM_VALUE_PATTERN)
#: What ``show`` may name besides parameter ids and controller kinds: the sidebar's sections.
SHOW_SECTIONS = ("requirements", "tools")
#: Hex digits of the design hash in download file names.
HASH_DIGITS = 8


def _fmt(value) -> str:
    """Shortest text that parses back to the same value."""
    return repr(float(value)) if isinstance(value, float) else str(value)


def _equal(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return a == b


def classroom_query(search) -> list[tuple[str, str]]:
    """The :data:`CLASSROOM_KEYS` of a query string, in that order, each value a word of at
    most 300 letters, digits, ``-``, ``_`` and ``.`` (anything else is dropped); never
    raises."""
    if not isinstance(search, str) or len(search) > MAX_QUERY_LEN:
        return []
    pairs = dict(parse_qsl(search.lstrip("?"), keep_blank_values=False))
    return [(k, pairs[k]) for k in CLASSROOM_KEYS
            if k in pairs and _CLASSROOM_VALUE.fullmatch(pairs[k])]


def to_query(controller: str, params: dict, tab: str | None = None,
             keep: list[tuple[str, str]] = ()) -> str:
    """``?controller=...&<id>=<value>...[&tab=...]`` with only the non-default parameters
    (and the tab only when it is one of :data:`TABS` other than :data:`DEFAULT_TAB`);
    ``keep``: the :func:`classroom_query` pairs to carry along at the end."""
    items = [("controller", controller)]
    items += [(pid, _fmt(params[pid])) for pid in ALL_PARAMS
              if pid in params and not _equal(params[pid], DEFAULTS[pid])]
    items = _named_reading(items, params)
    if tab in TABS and tab != DEFAULT_TAB:
        items.append((TAB_PARAM, tab))
    return "?" + urlencode(items + list(keep))


def _named_reading(items: list, params: dict) -> list:
    """``items`` with a named reading's two choices (:data:`READING_PARAMS`) written as
    ``assumptions=NAME`` where the first of them stood (the default reading writes nothing)."""
    if not all(p in params for p in READING_PARAMS):
        return items
    pair = tuple(params[p] for p in READING_PARAMS)
    name = next((n for n, v in assumptions.NAMED.items() if v == pair), None)
    if name is None or name == assumptions.DEFAULT:
        return items
    at = next(i for i, (k, _) in enumerate(items) if k in READING_PARAMS)
    rest = [kv for kv in items if kv[0] not in READING_PARAMS]
    return [*rest[:at], (READING_KEY, name), *rest[at:]]


def tab_from_query(search) -> tuple[str, list[str]]:
    """The tab a query string selects: ``(tab, notices)``; never raises.

    No ``tab`` parameter (or an unreadable query) gives :data:`DEFAULT_TAB` silently; a
    value that is not a tab gives it with a notice.
    """
    if not isinstance(search, str) or len(search) > MAX_QUERY_LEN:
        return DEFAULT_TAB, []
    value = dict(parse_qsl(search.lstrip("?"), keep_blank_values=True)).get(TAB_PARAM)
    if value is None or value in TABS:
        return value or DEFAULT_TAB, []
    shown = value[:30].encode("ascii", "replace").decode()
    return DEFAULT_TAB, [f"Link parameter tab={shown!r} is not a tab ({', '.join(TABS)}); "
                         f"showing the {DEFAULT_TAB.capitalize()} tab."]


def design_hash(controller: str, params: dict) -> str:
    """Short hex hash of the cleaned design (:data:`HASH_DIGITS` digits of SHA-256 of its
    canonical JSON): equal for equal designs, different for different ones in practice."""
    controller, _ = clean_controller(controller)
    params, _ = clean_params(params)
    text = json.dumps({"controller": controller, "params": params}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_DIGITS]


def download_name(controller: str, params: dict, ext: str) -> str:
    """File name of an export of the design: ``qcar-<controller>-<hash>.<ext>``."""
    controller, _ = clean_controller(controller)
    return f"qcar-{controller}-{design_hash(controller, params)}.{ext}"


def from_query(search) -> tuple[str, dict, list[str]]:
    """Parse a query string into ``(controller, cleaned params, notices)``; never raises."""
    notices = []
    if not isinstance(search, str):
        search = ""
    if len(search) > MAX_QUERY_LEN:
        notices.append(f"The link is too long ({len(search)} characters); using defaults.")
        search = ""
    pairs = dict(parse_qsl(search.lstrip("?"), keep_blank_values=False))
    controller, note = clean_controller(pairs.pop("controller", DEFAULT_CONTROLLER))
    notices += [note] if note else []
    pairs.pop(TAB_PARAM, None)          # the tab is read by tab_from_query
    for key in CLASSROOM_KEYS:          # read by the classroom
        pairs.pop(key, None)
    pairs.pop(PINS_PARAM, None)         # the pins, by designtools.pins_from_query
    known = {*ALL_PARAMS, READING_KEY}
    unknown = sorted(k for k in pairs if k not in known)
    if unknown:
        notices.append("Ignored unknown link parameter(s): "
                       + ", ".join(u[:30] for u in unknown[:5]))
    params, more = clean_params({k: v for k, v in pairs.items() if k in known})
    return controller, params, notices + more


def export_design(controller: str, params: dict) -> str:
    """The design as a JSON document (every parameter, cleaned)."""
    controller, _ = clean_controller(controller)
    params, _ = clean_params(params)
    return json.dumps({"format": FORMAT, "version": VERSION, "controller": controller,
                       "params": params}, indent=2)


def import_design(text, base: tuple | None = None) -> tuple[str, dict, list[str]]:
    """Parse a design JSON (from :func:`export_design`); ``ValueError`` if it is not one.

    ``base``: ``(controller, params)`` the file is merged onto (the current design); a
    parameter or the controller the file leaves out keeps its value there.  Without
    ``base``, onto the thesis's defaults.  The notices start with what the file set.
    """
    doc = check_json_object("the design file", text, MAX_UPLOAD_BYTES)
    if doc.get("format") != FORMAT or not isinstance(doc.get("params"), dict):
        raise ValueError(f"the file is not a {FORMAT} JSON document")
    base_ctrl, base_params = base if base is not None else (None, DEFAULTS)
    base_ctrl, _ = clean_controller(base_ctrl if base_ctrl is not None else DEFAULT_CONTROLLER)
    base_params, _ = clean_params(base_params)
    notes = []
    if "controller" in doc:
        controller, note = clean_controller(doc.get("controller"))
        notes += [note] if note else []
    else:
        controller = base_ctrl
    given = {k: v for k, v in doc["params"].items()
             if isinstance(k, str) and (k in ALL_PARAMS or k == READING_KEY)}
    unknown = sorted(str(k)[:30] for k in doc["params"] if k not in given)
    params, notices = clean_params({**base_params, **given})
    if READING_KEY in given:            # a named reading sets its two choices
        given.update({p: params[p] for p in READING_PARAMS if p not in given})
        del given[READING_KEY]
    set_ = [f"{k} = {_fmt(params[k])}" for k in ALL_PARAMS if k in given]
    ctrl = f"the controller ({controller}) and " if "controller" in doc else ""
    if len(set_) == len(ALL_PARAMS):
        summary = f"The file set {ctrl}every parameter ({len(set_)})."
    else:
        summary = (f"The file set {ctrl}{len(set_)} parameter{'s' if len(set_) != 1 else ''}"
                   + (f": {', '.join(set_[:12])}" + (", ..." if len(set_) > 12 else "")
                      if set_ else "") + "; everything else kept its current value.")
    if unknown:
        notes.append("Ignored unknown parameter(s) in the file: " + ", ".join(unknown[:5]))
    return controller, params, [summary, *notes, *notices]


def too_large(max_bytes: int = MAX_UPLOAD_BYTES) -> str:
    """The refusal of an upload over ``max_bytes`` (no final stop): it names the cap."""
    return f"the file is larger than {max_bytes / 1000:g} KB"


def decode_upload(contents, max_bytes: int = MAX_UPLOAD_BYTES) -> bytes:
    """The bytes of a ``dcc.Upload`` data URL (``data:<type>;base64,<data>``) of at most
    ``max_bytes``, refused by its length before it is decoded; ``ValueError`` if bad.  The
    reader decodes them (:func:`import_design` refuses what is not UTF-8)."""
    if not isinstance(contents, str) or "," not in contents:
        raise ValueError("no file content received")
    if len(contents) > max_bytes * 4 // 3 + 200:
        raise ValueError(too_large(max_bytes))
    _header, data = contents.split(",", 1)
    try:
        raw = base64.b64decode(data, validate=False)
    except (binascii.Error, ValueError):
        raise ValueError("the file could not be decoded") from None
    return raw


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


def shown_controls(search) -> tuple | None:
    """What the narrowed view of the link ``search`` keeps (``show=ll-gain.road-freq`` in
    the link: the parameter ids, controller kinds and :data:`SHOW_SECTIONS` it names, known
    ones only, in order), or None when the link does not narrow the page."""
    from ...kinds import CONTROLLERS

    value = dict(classroom_query(search)).get("show")
    if value is None:
        return None
    known = {*ALL_PARAMS, *CONTROLLERS, *SHOW_SECTIONS}
    return tuple(dict.fromkeys(w for w in value.split(".") if w in known))
