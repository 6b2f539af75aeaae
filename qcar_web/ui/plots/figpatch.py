"""What of a figure moves from one slider change to the next: the signature of its shape and
the values that turn a figure of that shape into another one (pure; the Tune tab's figures
callback sends them as a Dash ``Patch``, :func:`qcar_web.ui.panels.callbacks.figure_answer`).

A figure dict (:mod:`.figures`) splits into its *moves* -- each trace's :data:`TRACE_KEYS`
(the arrays, hover texts), the layout's :data:`LAYOUT_KEYS` (titles, annotations, shapes,
meta) and each axis' :data:`AXIS_KEYS` -- and its *shape*: everything else (trace types,
styles, names, ``x0``/``dx``, axes, legend), with each move's key kept and its value blanked.
Two figures of the same shape differ only in their moves, in the same order, so assigning
the new figure's moves to the old one gives the new figure exactly, whatever the old moves
were; only the moves that differ need to travel (moves of equal hashes are taken as
equal: 48 bits of checksums, a false match about once in 10^14 comparisons).  The signature is
``"<shape hash>:<move hash>,<move hash>,..."`` (48-bit hashes): the browser's store holds the
one of the figure it shows and sends it back, the server compares (it keeps no state:
several workers serve one page).
"""
from __future__ import annotations

import zlib

import orjson

#: Trace keys whose values move between designs of the same shape.
TRACE_KEYS = ("x", "y", "text", "customdata", "hovertemplate")
#: Layout keys whose values move (replaced whole).
LAYOUT_KEYS = ("title", "annotations", "shapes", "meta")
#: Keys of each axis (``xaxis``, ``yaxis2``, ...) whose values move.
AXIS_KEYS = ("range",)
_BLANK = "<moves>"
_OPTS = orjson.OPT_SORT_KEYS | orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _axis(key) -> bool:
    return isinstance(key, str) and key.startswith(("xaxis", "yaxis"))


def _digest(obj) -> str:
    """48 bits of ``obj``'s JSON: CRC-32 and the low 16 bits of Adler-32 (a few
    microseconds, where a hashlib object costs ~8 us: a slider change hashes ~50 moves)."""
    data = orjson.dumps(obj, option=_OPTS)
    return f"{zlib.crc32(data):08x}{zlib.adler32(data) & 0xFFFF:04x}"


def _split(part: dict, keys, path: tuple, moves: list) -> dict:
    """``part`` with its ``keys`` blanked; each blanked value appended to ``moves`` under
    ``path + (key,)``."""
    shape = {}
    for k, v in part.items():
        if k in keys:
            moves.append(((*path, k), v))
            v = _BLANK
        shape[k] = v
    return shape


def split(fig) -> tuple[str | None, list[tuple[tuple, object]]]:
    """``(signature, moves)`` of figure dict ``fig``; ``moves``: ``[(path, value), ...]``
    with ``path`` a tuple of keys from the figure's root (``("data", 0, "y")``,
    ``("layout", "title")``, ``("layout", "xaxis", "range")``), in a fixed order.

    The signature is None for anything that is not a ``{"data": list, "layout": dict}``
    figure of JSON values (such a figure is always sent whole).
    """
    if not (isinstance(fig, dict) and isinstance(fig.get("data"), list)
            and isinstance(fig.get("layout"), dict)):
        return None, []
    moves: list[tuple[tuple, object]] = []
    traces = []
    for i, tr in enumerate(fig["data"]):
        if not isinstance(tr, dict):
            return None, []
        traces.append(_split(tr, TRACE_KEYS, ("data", i), moves))
    layout = {}
    for k, v in fig["layout"].items():
        if k in LAYOUT_KEYS:
            moves.append((("layout", k), v))
            v = _BLANK
        elif _axis(k) and isinstance(v, dict):
            v = _split(v, AXIS_KEYS, ("layout", k), moves)
        layout[k] = v
    rest = {k: v for k, v in fig.items() if k not in ("data", "layout")}
    try:
        shape_hash = _digest({"data": traces, "layout": layout, "rest": rest})
        move_hashes = [_digest([list(p), v]) for p, v in moves]
    except (TypeError, orjson.JSONEncodeError):
        return None, []
    return f"{shape_hash}:{','.join(move_hashes)}", moves


def digest(obj) -> str | None:
    """48 bits of ``obj``'s JSON (as the signatures' hashes), None for what JSON cannot
    hold: the signature of the inputs an answer was drawn for
    (:func:`qcar_web.ui.panels.callbacks.figure_answer`'s callback keeps it beside the figures')."""
    try:
        return _digest(obj)
    except (TypeError, orjson.JSONEncodeError):
        return None


def _parts(signature) -> tuple[str, list[str]] | None:
    """``(shape hash, move hashes)`` of a signature of :func:`split`, None for anything else."""
    if not isinstance(signature, str) or signature.count(":") != 1:
        return None
    shape, moves = signature.split(":")
    return (shape, moves.split(",") if moves else []) if shape else None


def decide(fig, sent) -> tuple[str, str | None, list]:
    """What to send for ``fig`` to a page whose graph shows a figure of signature ``sent``
    (whatever the page's store held: junk compares unequal).

    Returns ``(kind, signature of fig, moves to send)``: ``("same", sig, [])`` when nothing
    moved, ``("patch", sig, the moves that differ)`` when the shape is the same, else
    ``("full", sig, [])``.
    """
    sig, moves = split(fig)
    new, old = _parts(sig), _parts(sent)
    if new is None or old is None or old[0] != new[0] or len(old[1]) != len(new[1]):
        return "full", sig, []
    moved = [m for m, h, was in zip(moves, new[1], old[1], strict=True) if h != was]
    return ("patch" if moved else "same"), sig, moved


def apply(fig: dict, moves) -> dict:
    """A copy of ``fig`` with ``moves`` assigned (what the browser does with the Patch; for
    tests and inspection)."""
    import copy
    out = copy.deepcopy(fig)
    for path, value in moves:
        target = out
        for k in path[:-1]:
            target = target[k]
        target[path[-1]] = copy.deepcopy(value)
    return out
