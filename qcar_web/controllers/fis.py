"""The Fuzzy Logic Toolbox's ``.fis`` text format for the one-input Mamdani controller.

:func:`to_fis` writes a :class:`~qcar_web.controllers.fuzzy.Fuzzy` as MATLAB's ``writefis``
does (``[System]``, ``[Input1]``, ``[Output1]``, ``[Rules]``), every number in Python's
shortest round-trip form, so ``read_fis(to_fis(f)).fuzzy == f`` exactly.  :func:`read_fis`
reads such a file, or one MATLAB wrote, for a system with one input, one output, ``trimf`` /
``trapmf`` sets and symmetric ranges ``[-d d]``; anything else is a ``ValueError`` naming the
line or the set.

What is computed: eq. (20) of the thesis, the sum of clipped areas, is Mamdani inference with
``ImpMethod='min'``, ``AggMethod='sum'`` and ``DefuzzMethod='centroid'`` (the centroid of the
*sum* of the clipped sets), so :func:`to_fis` writes ``AggMethod='sum'``.  A file with
``AggMethod='max'`` (MATLAB's default) still loads, with a note: the project computes eq. (20),
which differs from the max aggregate wherever two clipped output sets overlap.  The
implication must be ``min`` and the defuzzification ``centroid`` (eq. (20) is no other).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from .fuzzy import MAX_RULES, MAX_SETS, Fuzzy, FuzzyRule, FuzzySet

#: Longest .fis text read, characters.
MAX_FIS_CHARS = 20_000
#: Most lines read (blank and comment lines included).
MAX_FIS_LINES = 2_000
#: Longest number read, characters (a float's shortest text is at most 24; no index needs 6).
MAX_NUMBER_CHARS = 40
_MF_SHAPES = {"trimf": "tri", "trapmf": "trap"}
_SHAPE_MF = {v: k for k, v in _MF_SHAPES.items()}
_MF_LINE = re.compile(r"^MF(\d{1,6})\s*=\s*'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")
_RULE_LINE = re.compile(r"^(-?\d{1,6})\s*,\s*(-?\d{1,6})\s*\(\s*([^)]*)\)\s*:\s*(\d+)\s*$")


@dataclass(frozen=True)
class FisRead:
    """What :func:`read_fis` found: the system and sentences about what it did not keep."""

    fuzzy: Fuzzy
    notes: tuple = ()
    name: str = ""


def _num(x: float) -> str:
    """Shortest text that reads back as the same float (``1`` rather than ``1.0``)."""
    s = repr(float(x))
    return s[:-2] if s.endswith(".0") else s


def to_fis(fuzzy: Fuzzy, name: str = "qcar_fuzzy") -> str:
    """``fuzzy`` as ``.fis`` text (see the module docstring for the methods written)."""
    di, d = fuzzy.in_domain_m_s, fuzzy.out_domain_n
    lines = ["[System]", f"Name='{name}'", "Type='mamdani'", "Version=2.0", "NumInputs=1",
             "NumOutputs=1", f"NumRules={len(fuzzy.rules)}", "AndMethod='min'",
             "OrMethod='max'", "ImpMethod='min'", "AggMethod='sum'",
             "DefuzzMethod='centroid'", ""]
    for head, var, rng, sets in (("[Input1]", "error", di, fuzzy.inputs),
                                 ("[Output1]", "force", d, fuzzy.outputs)):
        lines += [head, f"Name='{var}'", f"Range=[{_num(-rng)} {_num(rng)}]",
                  f"NumMFs={len(sets)}"]
        lines += [f"MF{k + 1}='{s.name}':'{_SHAPE_MF[s.shape]}',"
                  f"[{' '.join(_num(p) for p in s.points)}]" for k, s in enumerate(sets)]
        lines.append("")
    ins = {n: k + 1 for k, n in enumerate(fuzzy.input_names)}
    outs = {n: k + 1 for k, n in enumerate(fuzzy.output_names)}
    lines.append("[Rules]")
    lines += [f"{ins[r.input]}, {outs[r.output]} ({_num(r.weight)}) : 1" for r in fuzzy.rules]
    return "\n".join(lines) + "\n"


def _sections(text: str) -> dict:
    """``{section: [(line number, line), ...]}`` of the file's non-blank, non-comment lines."""
    out, cur = {}, None
    for no, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        m = re.match(r"^\[(\w+)\]$", line)
        if m:
            cur = m.group(1)
            if cur in out:
                raise ValueError(f"line {no}: section [{cur}] appears twice")
            out[cur] = []
        elif cur is None:
            raise ValueError(f"line {no}: text before the first [section]")
        else:
            out[cur].append((no, line))
    return out


def _keys(section: str, lines) -> dict:
    kv = {}
    for no, line in lines:
        if line.startswith("MF") and _MF_LINE.match(line):
            continue
        if re.match(r"MF\d", line):
            raise ValueError(f"line {no}: {line[:30]!r} is not a set MFk='name':'trimf',"
                             f"[points] with k of at most 6 digits")
        if "=" not in line:
            raise ValueError(f"line {no} of [{section}]: expected Key=value, got {line[:40]!r}")
        k, v = line.split("=", 1)
        kv[k.strip()] = (no, v.strip())
    return kv


def _string(kv: dict, key: str, section: str, default=None) -> str:
    if key not in kv:
        if default is not None:
            return default
        raise ValueError(f"[{section}] has no {key}=")
    no, v = kv[key]
    if not (len(v) >= 2 and v[0] == v[-1] == "'"):
        raise ValueError(f"line {no}: {key} must be a quoted string, got {v[:40]!r}")
    return v[1:-1]


def _numbers(text: str, what: str, most: int = 8) -> tuple:
    """At most ``most`` finite numbers of a ``[...]`` list (bounded before they are read)."""
    parts = text.replace(",", " ").split(None, most)
    if len(parts) > most:
        raise ValueError(f"{what}: more than {most} numbers")
    if any(len(p) > MAX_NUMBER_CHARS for p in parts):
        raise ValueError(f"{what}: a number is longer than {MAX_NUMBER_CHARS} characters")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{what}: {text[:60]!r} is not a list of numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what}: {text[:60]!r} holds a number that is not finite")
    return values


def _int(kv: dict, key: str, section: str, most: int) -> int:
    """The whole number ``key=`` of a section, from 0 to ``most`` (checked before anything is
    built from it)."""
    if key not in kv:
        raise ValueError(f"[{section}] has no {key}=")
    no, v = kv[key]
    if len(v) > MAX_NUMBER_CHARS:
        raise ValueError(f"line {no}: {key} is longer than {MAX_NUMBER_CHARS} characters")
    try:
        x = float(v)
    except ValueError:
        raise ValueError(f"line {no}: {key}={v[:20]} is not a number") from None
    if not (math.isfinite(x) and x == int(x) and 0 <= x <= most):
        raise ValueError(f"line {no}: {key}={v[:20]} is not a whole number from 0 to {most}")
    return int(x)


def _variable(sections: dict, section: str, unit: str) -> tuple[float, tuple]:
    if section not in sections:
        raise ValueError(f"the file has no [{section}] section")
    lines = sections[section]
    kv = _keys(section, lines)
    if "Range" not in kv:
        raise ValueError(f"[{section}] has no Range=")
    no, rng = kv["Range"]
    lo_hi = _numbers(rng.strip("[]"), f"line {no}: Range")
    if len(lo_hi) != 2 or not lo_hi[0] < lo_hi[1]:
        raise ValueError(f"line {no}: Range must be [low high] with low < high")
    lo, hi = lo_hi
    if lo != -hi:
        raise ValueError(f"line {no}: Range [{lo:g} {hi:g}] {unit} must be symmetric about 0 "
                         "([-d d]): the controller's error and force domains are")
    n = _int(kv, "NumMFs", section, MAX_SETS)
    sets = {}
    for no, line in lines:
        m = _MF_LINE.match(line)
        if not m:
            continue
        k, name, mf, params = int(m.group(1)), m.group(2), m.group(3), m.group(4)
        if not 1 <= k <= MAX_SETS:
            raise ValueError(f"line {no}: MF{k} is beyond the {MAX_SETS} sets a variable "
                             "may hold")
        if k in sets:
            raise ValueError(f"line {no}: MF{k} is defined twice")
        if mf not in _MF_SHAPES:
            raise ValueError(f"line {no}: set {name[:12]!r} is a {mf[:12]}; only trimf and "
                             "trapmf sets are read")
        sets[k] = FuzzySet(name, _MF_SHAPES[mf], _numbers(params, f"line {no}: set {name[:12]}"))
    if sorted(sets) != list(range(1, n + 1)):
        raise ValueError(f"[{section}] says NumMFs={n} but defines MF "
                         f"{', '.join(map(str, sorted(sets))) or 'none'}")
    return hi, tuple(sets[k] for k in range(1, n + 1))


def _text(text) -> str:
    """The file's text, refused when empty or over the bounds (before any parsing)."""
    if isinstance(text, bytes):
        text = text.decode("utf-8", errors="replace")
    if not isinstance(text, str) or not text.strip():
        raise ValueError("the .fis file is empty")
    if len(text) > MAX_FIS_CHARS:
        raise ValueError(f"the .fis file is longer than {MAX_FIS_CHARS} characters")
    if text.count("\n") >= MAX_FIS_LINES:
        raise ValueError(f"the .fis file has more than {MAX_FIS_LINES} lines")
    return text


def _system_notes(kv: dict) -> list[str]:
    """Check the [System] keys against eq. (20)'s Mamdani system with one input and one
    output: the notes to show (what the file says that qcar-web computes otherwise)."""
    kind = _string(kv, "Type", "System").lower()
    if kind != "mamdani":
        raise ValueError(f"Type='{kind[:20]}': only Mamdani systems are read")
    for key, want in (("NumInputs", 1), ("NumOutputs", 1)):
        got = _int(kv, key, "System", 1_000)
        if got != want:
            raise ValueError(f"{key}={got}: the controller has one input "
                             "(e = -xs') and one output (the force)")
    imp = _string(kv, "ImpMethod", "System", "min")
    if imp != "min":
        raise ValueError(f"ImpMethod='{imp[:20]}': eq. (20) clips the output sets (min)")
    dfz = _string(kv, "DefuzzMethod", "System", "centroid")
    if dfz != "centroid":
        raise ValueError(f"DefuzzMethod='{dfz[:20]}': eq. (20) is a centroid")
    agg = _string(kv, "AggMethod", "System", "max")
    if agg == "max":
        return ["The file aggregates with max (AggMethod='max'); qcar-web computes the "
                "thesis's eq. (20), the centroid of the sum of the clipped sets "
                "(AggMethod='sum'): where two clipped output sets overlap the forces "
                "differ."]
    if agg != "sum":
        raise ValueError(f"AggMethod='{agg[:20]}': only 'sum' (eq. (20)) or 'max' are read")
    return []


def _rules(secs: dict, inputs: tuple, outputs: tuple) -> list[FuzzyRule]:
    """The [Rules] section, each rule checked against the sets it names."""
    if "Rules" not in secs:
        raise ValueError("the file has no [Rules] section")
    if len(secs["Rules"]) > MAX_RULES:
        raise ValueError(f"the [Rules] section has more than {MAX_RULES} rules, the most a "
                         "system may hold")
    rules = []
    for no, line in secs["Rules"]:
        m = _RULE_LINE.match(line)
        if not m:
            raise ValueError(f"line {no}: rule {line[:40]!r} is not 'in, out (weight) : 1'")
        i, o = int(m.group(1)), int(m.group(2))
        if i <= 0 or o <= 0:
            raise ValueError(f"line {no}: rule {line[:40]!r}: NOT (negative) and "
                             "don't-care (0) terms are not read")
        if i > len(inputs) or o > len(outputs):
            raise ValueError(f"line {no}: rule {line[:40]!r} names set {max(i, o)}, which "
                             "does not exist")
        w = _numbers(m.group(3), f"line {no}: rule weight")
        if len(w) != 1:
            raise ValueError(f"line {no}: rule weight {m.group(3)[:20]!r} is not one number")
        rules.append(FuzzyRule(inputs[i - 1].name, outputs[o - 1].name, w[0]))
    return rules


def read_fis(text) -> FisRead:
    """Parse ``.fis`` text into a :class:`FisRead`; ``ValueError`` names what is wrong
    (the file's line, or the set or rule, through :class:`Fuzzy`'s own checks)."""
    secs = _sections(_text(text))
    if "System" not in secs:
        raise ValueError("the file has no [System] section: not a .fis file")
    kv = _keys("System", secs["System"])
    notes = _system_notes(kv)
    di, inputs = _variable(secs, "Input1", "m/s")
    d, outputs = _variable(secs, "Output1", "N")
    rules = _rules(secs, inputs, outputs)
    n = _int(kv, "NumRules", "System", MAX_RULES) if "NumRules" in kv else len(rules)
    if n != len(rules):
        raise ValueError(f"NumRules={n} but the [Rules] section has {len(rules)}")
    fuzzy = Fuzzy(in_domain_m_s=di, out_domain_n=d, inputs=inputs, outputs=outputs,
                  rules=tuple(rules))
    return FisRead(fuzzy, tuple(notes), _string(kv, "Name", "System", ""))
