"""What a tunable parameter is (:class:`ParamSpec`) and how a client's value is read.

The lowest floor of the parameter registry: the controller kinds (:mod:`qcar_web.kinds`)
declare their parameters with it and :mod:`qcar_web.params` gathers them.  No Dash here.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

#: Longest design text accepted, characters (a fuzzy design's 15 + 15 sets and 40 rules fit).
MAX_TEXT_LEN = 1500
#: The characters a URL leaves alone: what a ``"text"`` parameter may hold.
TEXT_RE = re.compile(r"^[A-Za-z0-9_.~-]*$")
#: Longest string accepted for a choice value or a URL value (characters).
MAX_STRING_LEN = 64


@dataclass(frozen=True)
class ParamSpec:
    """One tunable parameter.

    ``id`` is the parameter's one name in the dashboard: its component id, its URL query
    name and its key in a flat design dict.  ``field`` is the controller attribute it sets
    (``"eps"``; ``"q[1]"`` for an item of a tuple attribute, the syntax of
    :func:`qcar_web.sweeps.with_param`), None for scenario and display-only parameters and
    for the fuzzy knobs that shape several sets at once (the set widths, the PSF widening:
    arguments of :meth:`~qcar_web.controllers.Fuzzy.from_knobs`).

    ``kind``: ``"float"`` (clamped to ``[min, max]``), ``"int"`` (rounded too), ``"choice"``
    (one of ``choices``; ``default`` is then a string; ``field_values``, when given, is the
    attribute's value for each choice) or ``"text"`` (a short URL-safe string, at most
    :data:`MAX_TEXT_LEN` characters of letters, digits and ``_.-~``: the fuzzy design's sets and
    rules, :mod:`qcar_web.controllers.fuzzytext`; its syntax and sense are checked when the
    controller is built).  ``log``: the slider moves in log10 (for ranges
    spanning decades).  ``step``: slider/entry resolution (linear scale only).
    """

    id: str
    label: str
    unit: str
    min: float
    max: float
    default: object
    step: float | None = None
    log: bool = False
    tooltip: str = ""
    kind: str = "float"
    choices: tuple = ()
    choice_labels: tuple = ()
    field: str | None = None
    field_values: tuple = ()
    #: For a ``"text"`` parameter: raises ``ValueError`` when a value makes no valid design.
    check: object = None

    def clean(self, value) -> tuple[object, str | None]:
        """``(valid value, notice or None)`` for anything a client may send."""
        if self.kind == "text":
            if not (isinstance(value, str) and len(value) <= MAX_TEXT_LEN
                    and TEXT_RE.match(value)):
                return self.default, (f"{self.label}: {shown(value)} is not a design text "
                                      f"(letters, digits and _ . - ~, at most {MAX_TEXT_LEN}); "
                                      f"using {self.default!r}.")
            if value and self.check is not None:
                try:
                    self.check(value)
                except ValueError as exc:
                    return self.default, f"{self.label}: {str(exc)[:200]}; not used."
            return value, None
        if self.kind == "choice":
            if isinstance(value, str) and len(value) <= MAX_STRING_LEN and value in self.choices:
                return value, None
            text = shown(value)
            return self.default, (f"{self.label}: {text} is not one of "
                                  f"{', '.join(self.choices)}; using {self.default}.")
        x = parse_number(value)
        if x is None:
            text = shown(value)
            return self.default, f"{self.label}: {text} is not a number; using {self.default:g}."
        clamped = min(max(x, self.min), self.max)
        if self.kind == "int":
            clamped = round(clamped)
        if clamped != x:
            return clamped, (f"{self.label}: {x:g} {self.unit} is outside [{self.min:g}, "
                             f"{self.max:g}]; clamped to {clamped:g}.").replace("  ", " ")
        return clamped, None

    def field_value(self, value):
        """The controller attribute's value for the cleaned parameter ``value``."""
        if self.field_values:
            return self.field_values[self.choices.index(value)]
        return value


def parse_number(value) -> float | None:
    """A finite float from a number or numeric string, else None (bool is not a number).

    The one parser of client numbers (parameters, study forms): strings longer than
    :data:`MAX_STRING_LEN`, containers and ints beyond the float range are not numbers.
    """
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, str):
        if len(value) > MAX_STRING_LEN:
            return None
        try:
            value = float(value)
        except ValueError:
            return None
    if not isinstance(value, (int, float)):
        return None
    try:
        x = float(value)  # an int beyond the float range (JSON allows 400-digit ints) overflows
    except OverflowError:
        return None
    return x if math.isfinite(x) else None


def shown(value) -> str:
    """A short, safe rendering of any client value for a notice (no full repr of big or deep
    structures: a 1 MB string or a 900-deep list must not cost a copy or a RecursionError)."""
    if isinstance(value, str):
        return repr(value[:30]) + ("..." if len(value) > 30 else "")
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(value) if abs(value) < 10 ** 30 else "a huge integer"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return f"an object of {len(value)} key(s)"
    return f"a {type(value).__name__}"


def float_spec(id, label, unit, lo, hi, default, step=None, log=False, tooltip="", field=None):
    return ParamSpec(id, label, unit, lo, hi, default, step, log, tooltip, field=field)


def choice_spec(id, label, choices, default, labels=(), tooltip="", field=None, field_values=()):
    return ParamSpec(id, label, "", 0, 0, default, None, False, tooltip, "choice",
                     tuple(choices), tuple(labels) or tuple(choices), field,
                     tuple(field_values))
