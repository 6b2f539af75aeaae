"""The one place for parameter checks: ``check_range`` and ``check_choice``."""
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qcar_web.validation import check_choice, check_json_object, check_range


# --- check_range ------------------------------------------------------------------------------
def test_accepts_and_returns_a_float():
    assert check_range("x", 3, 0.0, 10.0) == 3.0 and isinstance(check_range("x", 3, 0, 10), float)
    assert check_range("x", np.float32(0.5), 0.0, 1.0) == 0.5
    assert check_range("x", np.int64(7)) == 7.0
    assert check_range("x", -1e300) == -1e300          # default range: every finite number


def test_error_names_the_parameter_its_value_and_the_range():
    with pytest.raises(ValueError) as exc:
        check_range("gain (N s/m)", 2.5e6, 0.0, 1e6, low_open=True)
    assert str(exc.value) == "gain (N s/m) = 2500000.0 is outside the allowed range (0, 1e+06]"
    with pytest.raises(ValueError, match=re.escape("k = -3 is outside the allowed range [0, 10)")):
        check_range("k", -3, 0.0, 10.0, high_open=True)


@pytest.mark.parametrize("low_open, high_open, accepted", [
    (False, False, (0.0, 1.0)), (True, False, (1.0,)), (False, True, (0.0,)), (True, True, ()),
])
def test_bounds_open_or_closed(low_open, high_open, accepted):
    for x in (0.0, 1.0):
        if x in accepted:
            assert check_range("x", x, 0.0, 1.0, low_open, high_open) == x
        else:
            with pytest.raises(ValueError, match=r"^x = "):
                check_range("x", x, 0.0, 1.0, low_open, high_open)
    assert check_range("x", 0.5, 0.0, 1.0, low_open, high_open) == 0.5


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.nan, np.float64("inf")])
def test_non_finite_values_are_refused_even_with_infinite_bounds(value):
    with pytest.raises(ValueError, match=rf"^w1 = {re.escape(repr(float(value)))} is outside"):
        check_range("w1", value)                   # (-inf, inf) closed: inf still refused
    with pytest.raises(ValueError, match=r"^w1 = "):
        check_range("w1", value, 0.0, math.inf)


@pytest.mark.parametrize("value", [True, False, np.bool_(True)])
def test_booleans_are_not_numbers(value):
    shown = re.escape(repr(bool(value)))
    with pytest.raises(ValueError, match=rf"^flag must be a number, got {shown}"):
        check_range("flag", value, 0.0, 1.0)


@pytest.mark.parametrize("value", [None, "abc", "", [1.0], (1.0, 2.0), {"a": 1}, object(), 1j])
def test_non_numbers_are_refused_with_the_name(value):
    with pytest.raises(ValueError, match=r"^r must be a number, got "):
        check_range("r", value, 0.0, 1.0)


@settings(max_examples=200, deadline=None)
@given(x=st.floats(allow_nan=True, allow_infinity=True),
       lo=st.floats(-1e6, 1e6), width=st.floats(0.0, 1e6))
def test_accepted_exactly_when_finite_and_in_range(x, lo, width):
    hi = lo + width
    if math.isfinite(x) and lo <= x <= hi:
        assert check_range("p", x, lo, hi) == x
    else:
        with pytest.raises(ValueError, match=r"^p = .* is outside the allowed range \["):
            check_range("p", x, lo, hi)


# --- check_choice -----------------------------------------------------------------------------
def test_choice_returns_the_value_or_lists_the_choices():
    assert check_choice("guard", "sign", ("deadband", "boundary", "sign")) == "sign"
    assert check_choice("mode", 2, [1, 2, 3]) == 2
    with pytest.raises(ValueError) as exc:
        check_choice("guard", "saturate", ("deadband", "boundary", "sign"))
    assert str(exc.value) == "guard = 'saturate' is not one of 'deadband', 'boundary', 'sign'"


def test_choice_accepts_any_iterable_of_choices():
    assert check_choice("road_class", "C", "ABC") == "C"
    assert check_choice("kind", "iso", (k for k in ("cam", "iso"))) == "iso"
    with pytest.raises(ValueError, match=r"^kind = None is not one of 'cam', 'iso'$"):
        check_choice("kind", None, ["cam", "iso"])


def test_numpy_scalars_are_shown_as_plain_numbers():
    with pytest.raises(ValueError, match=r"^limit_a = 0\.0 is outside"):
        check_range("limit_a", np.float64(0.0), 0.0, 10.0, low_open=True)


@pytest.mark.parametrize("text", ['{"a": 1}', b'{"a": 1}', bytearray(b'{"a": 1}')])
def test_json_object_from_text_or_utf8_bytes(text):
    assert check_json_object("the file", text, 100) == {"a": 1}


@pytest.mark.parametrize(("text", "says"), [
    ("x" * 101, "the file is larger than 0.1 KB"),
    (b" " * 101, "the file is larger than 0.1 KB"),
    ('{"k": "' + "\u00e9" * 46 + '"}', "the file is larger than 0.1 KB"),  # 55 chars, 101 B
    (b"\xff{}", "the file is not UTF-8 text"),
    (42, "the file is not text"),
    (None, "the file is not text"),
    ("{", "the file is not valid JSON (Expecting property name enclosed in double quotes "
          "at line 1)"),
    ("\n\n[1,", "at line 3"),
    ("[]", "the file is not a JSON object"),
    ('"text"', "the file is not a JSON object"),
    ("[" * 200_000 + "]" * 200_000, "the file is not"),
])
def test_json_object_refusals_are_one_sentence(text, says):
    limit = 10**6 if isinstance(text, str) and len(text) > 1000 else 100
    with pytest.raises(ValueError) as err:
        check_json_object("the file", text, limit)
    msg = str(err.value)
    assert says in msg
    assert msg.startswith("the file ") and "\n" not in msg and not msg.endswith(".")
