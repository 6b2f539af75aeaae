"""The fuzzy system as one short, URL-safe text: the design's ``fz-sets`` parameter.

Sets are written in *fractions of their domain* (``in_domain_m_s`` for the input sets,
``out_domain_n`` for the output sets), so the domain sliders keep scaling an edited design as
they scale the knobs' sets.  Only the characters a URL leaves alone (letters, digits, ``_ . - ~``)
are used::

    NLE_-1_-1_-1_-0.5~NME_-0.9375_-0.5_-0.0625~...~~NLF_-1_-1_-1_-0.233~...~~NLE_NLF~...

Three sections split by ``~~``: input sets, output sets, rules; items split by ``~``.  A set
is ``name_p1_p2_p3`` (a triangle) or ``name_p1_p2_p3_p4`` (a trapezoid); a rule is
``input_output`` or ``input_output_weight``.  Numbers carry 6 significant digits.  The empty
text means "no edited design" (the knobs' sets are in force).
"""
from __future__ import annotations

from ..paramspec import MAX_TEXT_LEN
from ..paramspec import TEXT_RE as ALLOWED
from .fuzzy import Fuzzy, FuzzyRule, FuzzySet

_SHAPE_OF_LEN = {3: "tri", 4: "trap"}


def _n(x: float) -> str:
    s = f"{x:.6g}"
    return "0" if s == "-0" else s


def encode(fuzzy: Fuzzy) -> str:
    """``fuzzy`` as design text (breakpoints over their domains, 6 significant digits)."""
    def sets(items, dom):
        return "~".join("_".join([s.name, *(_n(p / dom) for p in s.points)]) for s in items)
    rules = "~".join(f"{r.input}_{r.output}" + ("" if r.weight == 1.0 else f"_{_n(r.weight)}")
                     for r in fuzzy.rules)
    return "~~".join([sets(fuzzy.inputs, fuzzy.in_domain_m_s),
                      sets(fuzzy.outputs, fuzzy.out_domain_n), rules])


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{what}: {text[:12]!r} is not a number") from None


def decode(text: str, in_domain_m_s: float, out_domain_n: float) -> Fuzzy:
    """The :class:`Fuzzy` a design text describes at these domains; ``ValueError`` names the
    item that is wrong (and :class:`Fuzzy` names a bad set or rule)."""
    if not isinstance(text, str) or len(text) > MAX_TEXT_LEN or not ALLOWED.match(text):
        raise ValueError("the fuzzy design text is too long or has characters other than "
                         "letters, digits and _ . - ~")
    parts = text.split("~~")
    if len(parts) != 3:
        raise ValueError("the fuzzy design text needs three parts (input sets ~~ output sets "
                         f"~~ rules), got {len(parts)}")

    def sets(part, kind, dom):
        out = []
        for k, item in enumerate(part.split("~")):
            f = item.split("_")
            if len(f) - 1 not in _SHAPE_OF_LEN:
                raise ValueError(f"{kind} set {k + 1} ({f[0][:12]}): needs a name and 3 or 4 "
                                 "breakpoints")
            pts = tuple(_number(v, f"{kind} set {f[0][:12]}") * dom for v in f[1:])
            out.append(FuzzySet(f[0], _SHAPE_OF_LEN[len(pts)], pts))
        return tuple(out)
    inputs = sets(parts[0], "input", in_domain_m_s)
    outputs = sets(parts[1], "output", out_domain_n)
    rules = []
    for k, item in enumerate(parts[2].split("~")):
        f = item.split("_")
        if len(f) not in (2, 3):
            raise ValueError(f"rule {k + 1}: {item[:30]!r} is not input_output[_weight]")
        w = _number(f[2], f"rule {k + 1} weight") if len(f) == 3 else 1.0
        rules.append(FuzzyRule(f[0], f[1], w))
    return Fuzzy(in_domain_m_s=in_domain_m_s, out_domain_n=out_domain_n, inputs=inputs,
                 outputs=outputs, rules=tuple(rules))


def check(text: str) -> None:
    """``ValueError`` (naming the item, set or rule) unless ``text`` is a valid design at any
    domains: validity does not depend on them, the breakpoints being fractions of them."""
    decode(text, 1.0, 1.0)
