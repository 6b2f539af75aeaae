"""Goals of lesson steps and room challenges: a small, safe predicate over a design's figures.

A goal is a line of text such as ``phase_margin_deg >= 55`` or
``attenuation_pct >= 35 and peak_current_a <= 4`` or ``controller == "fuzzy"``.  It is parsed
by :func:`parse_goal` (a tokenizer and a recursive-descent parser, never ``eval``) into a
:class:`Goal` and checked by :meth:`Goal.check` against the values of :func:`goal_values`.

Grammar (``or`` binds loosest)::

    goal  := or
    or    := and ("or" and)*
    and   := not ("and" not)*
    not   := "not" not | "(" or ")" | cmp
    cmp   := NAME OP literal | literal OP NAME
    OP    := ">=" | "<=" | ">" | "<" | "==" | "!="

A NAME is one of :data:`MEASURES` (the evaluation's figures, in SI-style units in the name),
``controller`` (compared with a quoted kind name by ``==``/``!=``), or a parameter id with
``_`` for ``-`` (``ll_gain``, ``smc_epsilon``).  Unknown names, a number compared with text,
bad syntax and goals over :data:`MAX_GOAL_CHARS` characters are refused with
:class:`GoalError`, one sentence naming the problem.  A measure the design does not have (no
phase margin for a nonlinear controller, no attenuation off the cam) makes its comparison
false, and :meth:`Goal.check` says why.  Pure: no Dash.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .kinds import CONTROLLERS
from .params import ALL_PARAMS

#: Longest goal text read, characters; most tokens and deepest nesting accepted.
MAX_GOAL_CHARS = 300
MAX_TOKENS = 80
MAX_DEPTH = 12

#: Goal name -> (key in the evaluation's ``measures``, words, unit, format).
MEASURES = {
    "phase_margin_deg": ("pm_deg", "phase margin", "deg", ".1f"),
    "gain_margin_db": ("gm_db", "gain margin", "dB", ".1f"),
    "sensitivity_peak_db": ("s_peak_db", "peak |S|", "dB", ".1f"),
    "attenuation_pct": ("att_pct", "attenuation", "%", ".1f"),
    "peak_current_a": ("current_peak_a", "peak phase current", "A", ".2f"),
    "travel_mm": ("travel_mm", "suspension travel p2p", "mm", ".1f"),
}
#: Why a measure can be missing, by its key in ``measures``.
_MISSING = {"pm_deg": "no linear loop", "gm_db": "no linear loop",
            "s_peak_db": "no linear loop", "att_pct": "not measured off the cam",
            "travel_mm": "not measured", "current_peak_a": "not measured"}
#: Parameter ids as goal names (``-`` written ``_``).
PARAM_NAMES = {pid.replace("-", "_"): pid for pid in ALL_PARAMS}
_OPS = (">=", "<=", "==", "!=", ">", "<")
_MIRROR = {">=": "<=", "<=": ">=", ">": "<", "<": ">", "==": "==", "!=": "!="}
_SHOW = {">=": "≥", "<=": "≤", ">": ">", "<": "<", "==": "=", "!=": "≠"}
_TOKEN = re.compile(r"\s*(?:(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d{1,3})?)"
                    r"|(?P<str>\"[a-z0-9_-]{0,20}\"|'[a-z0-9_-]{0,20}')"
                    r"|(?P<op>>=|<=|==|!=|>|<)|(?P<par>[()])|(?P<name>[A-Za-z_][A-Za-z0-9_]{0,40}))")


class GoalError(ValueError):
    """A goal that cannot be read; ``str(exc)`` is one sentence saying why."""


@dataclass(frozen=True)
class GoalCheck:
    """The outcome of a goal on one design: ``met``, and one phrase per comparison
    (``"phase margin 71.0 deg ≥ 55: yes"``) in the goal's order."""

    met: bool
    parts: tuple


@dataclass(frozen=True)
class Goal:
    """A parsed goal: its ``source`` text and its tree (tuples: ``("or", a, b)``,
    ``("and", a, b)``, ``("not", a)``, ``("cmp", name, op, literal)``)."""

    source: str
    tree: tuple

    def names(self) -> tuple:
        """The names the goal reads, in order of first use."""
        out = []

        def walk(node):
            if node[0] == "cmp":
                if node[1] not in out:
                    out.append(node[1])
            else:
                for sub in node[1:]:
                    walk(sub)
        walk(self.tree)
        return tuple(out)

    def check(self, values: dict) -> GoalCheck:
        """Whether the goal holds for ``values`` (from :func:`goal_values`)."""
        parts: list[str] = []
        met = _eval(self.tree, values, parts)
        return GoalCheck(bool(met), tuple(parts))


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos = [], 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if m is None:
            raise GoalError(f"the goal cannot be read at {text[pos:pos + 12].strip()!r} "
                            f"(names, numbers, quoted names, comparisons, and/or/not, "
                            f"brackets).")
        kind = m.lastgroup
        value = m.group(kind)
        if kind == "name" and value in ("and", "or", "not"):
            kind = value
        out.append((kind, value))
        if len(out) > MAX_TOKENS:
            raise GoalError(f"the goal has more than {MAX_TOKENS} parts.")
        pos = m.end()
    return out


class _Parser:
    def __init__(self, tokens):
        self.toks, self.i = tokens, 0

    def peek(self):
        return self.toks[self.i] if self.i < len(self.toks) else (None, None)

    def take(self):
        tok = self.peek()
        self.i += 1
        return tok

    def or_(self, depth):
        node = self.and_(depth)
        while self.peek()[0] == "or":
            self.take()
            node = ("or", node, self.and_(depth))
        return node

    def and_(self, depth):
        node = self.not_(depth)
        while self.peek()[0] == "and":
            self.take()
            node = ("and", node, self.not_(depth))
        return node

    def not_(self, depth):
        if depth > MAX_DEPTH:
            raise GoalError(f"the goal nests deeper than {MAX_DEPTH} levels.")
        kind, _ = self.peek()
        if kind == "not":
            self.take()
            return ("not", self.not_(depth + 1))
        if kind == "par" and self.peek()[1] == "(":
            self.take()
            node = self.or_(depth + 1)
            if self.take() != ("par", ")"):
                raise GoalError("a bracket of the goal is not closed.")
            return node
        return self.cmp()

    def cmp(self):
        left, op, right = self.take(), self.take(), self.take()
        if op[0] != "op":
            raise GoalError(_expected(left, op))
        if left[0] == "name" and right[0] in ("num", "str"):
            name, lit, sense = left[1], right, op[1]
        elif right[0] == "name" and left[0] in ("num", "str"):
            name, lit, sense = right[1], left, _MIRROR[op[1]]
        else:
            raise GoalError(f"a comparison of the goal needs a name on one side and a number "
                            f"or quoted name on the other, near {_show(left)} {op[1]} "
                            f"{_show(right)}.")
        return ("cmp", name, sense, _literal(name, sense, lit))


def _show(tok) -> str:
    return "the end" if tok[0] is None else repr(tok[1])


def _expected(left, op) -> str:
    if left[0] is None:
        return "the goal is empty or ends too soon."
    return f"after {_show(left)} the goal needs a comparison (>=, <=, >, <, ==, !=), " \
           f"not {_show(op)}."


def _literal(name: str, op: str, lit):
    kind, text = lit
    if name == "controller":
        if kind != "str" or op not in ("==", "!="):
            raise GoalError('controller is compared with == or != and a quoted kind name, '
                            'e.g. controller == "fuzzy".')
        value = text[1:-1]
        if value not in CONTROLLERS:
            raise GoalError(f"{value!r} is not a controller kind ({', '.join(CONTROLLERS)}).")
        return value
    if name in MEASURES or (name in PARAM_NAMES and ALL_PARAMS[PARAM_NAMES[name]].kind
                            in ("float", "int")):
        if kind != "num":
            raise GoalError(f"{name} is a number: compare it with a number, not {text}.")
        value = float(text)
        if not math.isfinite(value):
            raise GoalError(f"{text} is not a finite number.")
        return value
    if name in PARAM_NAMES:
        spec = ALL_PARAMS[PARAM_NAMES[name]]
        if kind != "str" or op not in ("==", "!=") or text[1:-1] not in spec.choices:
            raise GoalError(f"{name} is one of {', '.join(map(str, spec.choices))}: compare "
                            f"it with == or != and a quoted choice.")
        return text[1:-1]
    known = ", ".join(MEASURES)
    raise GoalError(f"{name!r} is not a name a goal can read (the measures {known}; "
                    f"controller; or a parameter id with _ for -, e.g. ll_gain).")


def parse_goal(text) -> Goal:
    """A :class:`Goal` from its text; :class:`GoalError` with one sentence if unreadable."""
    if not isinstance(text, str) or not text.strip():
        raise GoalError("the goal is empty: write a comparison such as "
                        "phase_margin_deg >= 55.")
    if len(text) > MAX_GOAL_CHARS:
        raise GoalError(f"the goal is longer than {MAX_GOAL_CHARS} characters.")
    parser = _Parser(_tokens(text))
    tree = parser.or_(0)
    if parser.i != len(parser.toks):
        raise GoalError(f"the goal goes on after its end, at {_show(parser.peek())}.")
    return Goal(text.strip(), tree)


def goal_values(measures, controller: str, params) -> dict:
    """The values a goal reads for one design: its ``measures`` (the evaluation's, see
    :mod:`qcar_web.requirements`; missing ones are None), ``controller`` and its cleaned
    ``params`` under their goal names."""
    measures = measures if isinstance(measures, dict) else {}
    out = {"controller": controller}
    for name, (key, *_rest) in MEASURES.items():
        v = measures.get(key)
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)
        out[name] = float(v) if ok else None
    for name, pid in PARAM_NAMES.items():
        if pid in params:
            out[name] = params[pid]
    return out


def _words(name: str) -> tuple[str, str, str]:
    if name in MEASURES:
        _key, words, unit, fmt = MEASURES[name]
        return words, unit, fmt
    if name == "controller":
        return "controller", "", "s"
    spec = ALL_PARAMS[PARAM_NAMES[name]]
    return spec.label, spec.unit, "g"


def _compare(value, op: str, lit) -> bool:
    return {">=": value >= lit, "<=": value <= lit, ">": value > lit, "<": value < lit,
            "==": value == lit, "!=": value != lit}[op]


def _eval(node, values: dict, parts: list) -> bool:
    tag = node[0]
    if tag == "or":
        a = _eval(node[1], values, parts)
        return _eval(node[2], values, parts) or a
    if tag == "and":
        a = _eval(node[1], values, parts)
        return _eval(node[2], values, parts) and a
    if tag == "not":
        return not _eval(node[1], values, parts)
    _, name, op, lit = node
    words, unit, fmt = _words(name)
    value = values.get(name)
    bound = lit if isinstance(lit, str) else f"{lit:g}"
    if value is None:
        key = MEASURES[name][0] if name in MEASURES else ""
        parts.append(f"{words} {_SHOW[op]} {bound} {unit}: n/a "
                     f"({_MISSING.get(key, 'not available')})".replace("  ", " "))
        return False
    ok = _compare(value, op, lit)
    if isinstance(value, float):
        shown = "infinite" if math.isinf(value) else f"{value:{fmt}}"
    else:
        shown = str(value)
    parts.append(f"{words} {shown}{' ' + unit if unit else ''} {_SHOW[op]} {bound}: "
                 f"{'yes' if ok else 'no'}")
    return ok
