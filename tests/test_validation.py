"""The one place for parameter checks: ``check_range`` and ``check_choice``."""
import json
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
    ("[" * 200_000 + "]" * 200_000, "the file nests deeper than 32 levels"),
])
def test_json_object_refusals_are_one_sentence(text, says):
    limit = 10**6 if isinstance(text, str) and len(text) > 1000 else 100
    with pytest.raises(ValueError) as err:
        check_json_object("the file", text, limit)
    msg = str(err.value)
    assert says in msg
    assert msg.startswith("the file ") and "\n" not in msg and not msg.endswith(".")


# --- json_depth -------------------------------------------------------------------------------
_JSON_TEXTS = st.text(alphabet='[]{}"\\ab\u00e9\U0001f600,:', max_size=8)
_JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | _JSON_TEXTS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(_JSON_TEXTS, inner,
                                                                max_size=3),
    max_leaves=30)


def _nesting(value) -> int:
    if isinstance(value, list):
        return 1 + max(map(_nesting, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(_nesting, value.values()), default=0)
    return 0


@settings(max_examples=300)
@given(_JSON_VALUES, st.booleans(), st.sampled_from([1, 2, 3, 7, 1 << 16]))
def test_json_depth_is_the_nesting_of_any_json(value, ascii_only, chunk):
    """Brackets, quotes and backslashes inside strings, escapes and multi-byte characters,
    and every chunk boundary (chunks of 1 to 7 bytes cut through strings and escapes)."""
    import qcar_web.validation as V

    text = json.dumps(value, ensure_ascii=ascii_only)
    old = V._SCAN_CHUNK
    try:
        V._SCAN_CHUNK = chunk
        got = {V.json_depth(text), V.json_depth(text.encode()),
               V.json_depth(bytearray(text.encode()))}
    finally:
        V._SCAN_CHUNK = old
    assert got == {_nesting(value)}, (text, got)


def test_json_depth_of_a_request_sized_body_is_counted_in_chunks():
    from qcar_web.validation import json_depth

    assert json_depth(b"[" * 2_000_000) == 2_000_000
    assert json_depth(json.dumps(["[" * 1000, "\\" * 1001, '"{'] * 100)) == 1
    assert json_depth("") == 0 and json_depth(b"  1 ") == 0
