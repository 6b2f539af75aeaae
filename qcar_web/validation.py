"""One place for parameter checks: every out-of-range value raises the same clear ValueError."""
from __future__ import annotations

import json
import math

import numpy as np


def _shown(value) -> str:
    """``value`` as a user reads it: numpy scalars as plain numbers (``0.5``, not
    ``np.float64(0.5)``), everything else as its repr."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value)


def check_range(name: str, value, low: float = -math.inf, high: float = math.inf,
                low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as a float or raise ``ValueError`` naming it, its value and the range.

    Non-numbers, NaN and infinities are refused too.  ``low_open``/``high_open`` make the
    bound exclusive (``(0, inf)`` for a mass, say).
    """
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number, got {_shown(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {_shown(value)}") from None
    lo_ok = x > low if low_open else x >= low
    hi_ok = x < high if high_open else x <= high
    if not (math.isfinite(x) and lo_ok and hi_ok):
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise ValueError(f"{name} = {_shown(value)} is outside the allowed range "
                         f"{lb}{low:g}, {high:g}{hb}")
    return x


def check_choice(name: str, value, choices) -> object:
    """Return ``value`` if it is one of ``choices``, else raise ``ValueError`` listing them."""
    if value not in tuple(choices):
        raise ValueError(f"{name} = {_shown(value)} is not one of {', '.join(map(repr, choices))}")
    return value


def check_json_object(name: str, text, max_bytes: int) -> dict:
    """The JSON object a user's file holds, or ``ValueError`` with one sentence saying why not.

    ``text``: the file as ``bytes`` (must be UTF-8) or ``str``; ``name`` opens the sentence
    (``"the design file"``).  Refused: anything larger than ``max_bytes`` (as UTF-8), not
    text, not UTF-8, not JSON (the parser's reason and line) or JSON that is no object.  The
    sentence has no final stop, so callers can wrap it (``f"Import failed: {exc}."``).
    """
    size_kb = f"{max_bytes / 1000:g} KB"
    if isinstance(text, (bytes, bytearray)):
        if len(text) > max_bytes:
            raise ValueError(f"{name} is larger than {size_kb}")
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{name} is not UTF-8 text") from None
    if not isinstance(text, str):
        raise ValueError(f"{name} is not text")
    if len(text) > max_bytes or len(text.encode("utf-8", "surrogatepass")) > max_bytes:
        raise ValueError(f"{name} is larger than {size_kb}")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name} is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise ValueError(f"{name} is not usable JSON (nested too deeply)") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{name} is not a JSON object")
    return doc
