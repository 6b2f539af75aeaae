"""Number literals and template filling for the code the exports write (Python, MATLAB).

Shared by :mod:`qcar_web.export` and the controller kinds (:mod:`qcar_web.kinds`), each of
which writes its own controller block.  Literals round-trip a double exactly.
"""
from __future__ import annotations


def py_num(x) -> str:
    """Python literal of a number (exact round-trip)."""
    return repr(float(x))


def py_tuple(xs) -> str:
    """Python tuple literal of numbers."""
    return "(" + ", ".join(py_num(x) for x in xs) + ("," if len(xs) == 1 else "") + ")"


def fill(text: str, values: dict) -> str:
    """``text`` with each ``@@NAME@@`` replaced by ``values[NAME]``; every one must be."""
    for k, v in values.items():
        text = text.replace(f"@@{k}@@", v)
    if "@@" in text:
        raise AssertionError("unfilled placeholder in the script template")
    return text


def m_num(x) -> str:
    """A MATLAB literal of a number (17 significant digits round-trip a double)."""
    return f"{float(x):.17g}"


def m_vec(xs) -> str:
    """A MATLAB row vector literal."""
    return "[" + " ".join(m_num(x) for x in xs) + "]"


def m_mat(a) -> str:
    """A MATLAB matrix literal."""
    return "[" + "; ".join(" ".join(m_num(x) for x in row) for row in a) + "]"
