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


#: Deepest nesting of a user's JSON file (a design file nests 2 levels, a lesson 4).
MAX_JSON_DEPTH = 32
#: Longest number in a user's JSON file, characters (a float's shortest text is at most 24).
MAX_JSON_NUMBER_CHARS = 40
#: Bytes scanned at a time by :func:`json_depth` (its arrays are a few times this size).
_SCAN_CHUNK = 1 << 16
#: Each byte's step of the bracket depth: +1 for ``[`` and ``{``, -1 for ``]`` and ``}``.
_DEPTH_STEP = np.zeros(256, dtype=np.int8)
_DEPTH_STEP[list(b"[{")], _DEPTH_STEP[list(b"]}")] = 1, -1
_QUOTE, _BACKSLASH = ord('"'), ord("\\")


def json_depth(text: str | bytes) -> int:
    """The deepest bracket nesting of JSON ``text`` (a str, or UTF-8 bytes as a request
    carries them), counted without parsing it: so a parser is never handed a nesting it
    would recurse into.  Brackets inside strings are not counted (a string runs from an
    unescaped quote to the next; no byte of a multi-byte UTF-8 character is a quote or a
    backslash, so bytes are scanned as they are).  Exact for valid JSON; for any other text
    a lower bound that the parser then refuses.  The text is scanned in chunks of
    :data:`_SCAN_CHUNK` bytes carrying the depth, the string state and the backslash run
    across: beside the text's UTF-8 bytes (a str is encoded first) it holds arrays of a
    chunk's size only."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    view = np.frombuffer(data, dtype=np.uint8)
    depth = deepest = 0
    in_string, run = False, 0     # inside a string; backslashes just before the chunk
    for k in range(0, view.size, _SCAN_CHUNK):
        chunk = view[k:k + _SCAN_CHUNK]
        pos = np.arange(chunk.size, dtype=np.int32)
        # backslashes in a row before each byte (those of the previous chunk carried)
        slash = chunk == _BACKSLASH
        last_other = np.maximum.accumulate(np.where(slash, -1 - run, pos))
        ending_here = pos - last_other               # the run ending at each byte, inclusive
        before = np.empty_like(ending_here)
        before[0], before[1:] = run, ending_here[:-1]
        quote = (chunk == _QUOTE) & (before % 2 == 0)    # an unescaped quote
        quotes = np.cumsum(quote, dtype=np.int32) + in_string
        step = np.where(quotes % 2 == 0, _DEPTH_STEP[chunk], 0).astype(np.int32)
        level = np.cumsum(step, dtype=np.int32) + depth
        deepest = max(deepest, int(level.max()))
        depth, in_string = int(level[-1]), bool(quotes[-1] % 2)
        run = int(ending_here[-1])
    return deepest


def _number_parser(kind):
    def parse(text: str):
        if len(text) > MAX_JSON_NUMBER_CHARS:
            raise _NumberTooLong(text)
        return kind(text)
    return parse


class _NumberTooLong(ValueError):
    """A number longer than :data:`MAX_JSON_NUMBER_CHARS` (raised inside ``json.loads``)."""


def loads_bounded(name: str, text: str, max_depth: int = MAX_JSON_DEPTH):
    """``json.loads(text)`` after checking the nesting (at most ``max_depth``) and with every
    number at most :data:`MAX_JSON_NUMBER_CHARS` characters (checked before it is converted:
    no 5000-digit integer reaches ``int()``); ``ValueError`` with one sentence (no final stop)
    starting with ``name`` otherwise."""
    if json_depth(text) > max_depth:
        raise ValueError(f"{name} nests deeper than {max_depth} levels")
    try:
        return json.loads(text, parse_int=_number_parser(int),
                          parse_float=_number_parser(float))
    except _NumberTooLong:
        raise ValueError(f"{name} holds a number longer than {MAX_JSON_NUMBER_CHARS} "
                         "characters") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{name} is not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise ValueError(f"{name} is not usable JSON (nested too deeply)") from None


def check_json_object(name: str, text, max_bytes: int, max_depth: int = MAX_JSON_DEPTH) -> dict:
    """The JSON object a user's file holds, or ``ValueError`` with one sentence saying why not.

    ``text``: the file as ``bytes`` (must be UTF-8) or ``str``; ``name`` opens the sentence
    (``"the design file"``).  Refused, each before the structure is built: anything larger
    than ``max_bytes`` (as UTF-8), not text, not UTF-8, nesting deeper than ``max_depth``, a
    number longer than :data:`MAX_JSON_NUMBER_CHARS` characters; then anything that is not
    JSON (the parser's reason and line) or JSON that is no object.  The sentence has no final
    stop, so callers can wrap it (``f"Import failed: {exc}."``).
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
    doc = loads_bounded(name, text, max_depth)
    if not isinstance(doc, dict):
        raise ValueError(f"{name} is not a JSON object")
    return doc
