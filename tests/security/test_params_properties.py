"""Property tests (hypothesis): any JSON-like value through the parameter validation gives a
valid design and never raises; the URL and JSON-import parsers never raise but ValueError."""
import math
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qcar_web import params as P
from qcar_web.ui.viewmodels import state

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(), st.integers(min_value=-(10 ** 400), max_value=10 ** 400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, -0.0, 2.0 ** 1023]),
    st.text(max_size=80),
    st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999", "0x10", "1_0",
                     " 3.5 ", "cam", "smc", "on", "off", "deadband", "C", "\x00", "é"]),
    st.builds(lambda n: "9" * n, st.integers(60, 400)),
)
json_like = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=10), inner, max_size=4)),
    max_leaves=12)
ids = st.sampled_from(sorted(P.ALL_PARAMS))
designs = st.one_of(
    json_like,
    st.dictionaries(ids, json_like, max_size=len(P.ALL_PARAMS)),
    st.dictionaries(st.one_of(ids, st.text(max_size=12)), json_like, max_size=12),
)


def _valid(out: dict):
    assert set(out) == set(P.ALL_PARAMS)
    for pid, spec in P.ALL_PARAMS.items():
        v = out[pid]
        if spec.kind == "choice":
            assert isinstance(v, str) and v in spec.choices, (pid, v)
        elif spec.kind == "text":
            assert isinstance(v, str) and len(v) <= P.MAX_TEXT_LEN and P.TEXT_RE.match(v), pid
        else:
            assert isinstance(v, (int, float)) and not isinstance(v, bool), (pid, v)
            assert math.isfinite(v) and spec.min <= v <= spec.max, (pid, v)
            if spec.kind == "int":
                assert isinstance(v, int)
    dur = out["duration"]
    assert 0.1 * dur <= out["switch-off"] <= 0.9 * dur


@SETTINGS
@given(flat=designs)
def test_clean_params_always_gives_a_valid_design(flat):
    out, notices = P.clean_params(flat)
    _valid(out)
    assert isinstance(notices, list) and all(isinstance(n, str) for n in notices)
    assert all(len(n) < 400 for n in notices)          # no echo of big client values
    again, more = P.clean_params(out)                   # idempotent: a clean design is clean
    assert again == out and more == []
    key = P.params_key("smc", out)
    hash(key)                                           # memo keys are hashable scalars
    scen = P.scenario_from_params(out)                  # always buildable
    assert scen.duration_s == out["duration"]


@SETTINGS
@given(value=json_like)
def test_every_spec_cleans_any_value(value):
    for spec in P.ALL_PARAMS.values():
        v, note = spec.clean(value)
        assert note is None or (isinstance(note, str) and len(note) < 400)
        if spec.kind == "choice":
            assert v in spec.choices
        elif spec.kind == "text":
            assert isinstance(v, str) and P.TEXT_RE.match(v)
        else:
            assert math.isfinite(v) and spec.min <= v <= spec.max


@SETTINGS
@given(value=json_like)
def test_clean_controller_any_value(value):
    key, note = P.clean_controller(value)
    assert key in P.CONTROLLER_KEYS
    assert (note is None) == (isinstance(value, str) and value in P.CONTROLLER_KEYS)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(flat=st.dictionaries(ids, json_like, max_size=len(P.ALL_PARAMS)),
       key=st.sampled_from(P.CONTROLLER_KEYS))
def test_controllers_build_or_refuse_with_value_error(flat, key):
    out, _ = P.clean_params(flat)
    try:
        ctrl = P.controller_from_params(key, out)
    except ValueError as exc:
        # a combination in range one by one but invalid together: a message naming the
        # parameter at fault, not a crash
        fields = P.controller_kwargs(key, out)
        assert any(name in str(exc) for name in fields), (key, str(exc))
    else:
        assert isinstance(ctrl, P.CONTROLLERS[key])


def _bad_kwargs():
    """``(controller, field, kwargs)``: the defaults with ``field`` made NaN (its first entry
    for a tuple field)."""
    for key in P.CONTROLLER_KEYS:
        kw = P.controller_kwargs(key, P.DEFAULTS)
        for name, value in kw.items():
            bad = (math.nan, *value[1:]) if isinstance(value, tuple) else math.nan
            yield pytest.param(key, name, dict(kw, **{name: bad}), id=f"{key}-{name}")


@pytest.mark.parametrize("key, field, kwargs", _bad_kwargs())
def test_controller_refusal_names_the_parameter(key, field, kwargs):
    """What the property above requires of a refusal, shown for every field of every
    controller: the ``ValueError`` names the field."""
    with pytest.raises(ValueError, match=re.escape(field)):
        P.build_controller(key, kwargs)


@SETTINGS
@given(search=st.one_of(st.text(max_size=300), json_like,
                        st.lists(st.tuples(st.one_of(ids, st.text(max_size=8)),
                                           st.one_of(st.text(max_size=20),
                                                     st.floats().map(repr))),
                                 max_size=10).map(lambda kv: "?" + "&".join(
                                     f"{k}={v}" for k, v in kv))))
def test_from_query_never_raises(search):
    controller, out, notices = state.from_query(search)
    assert controller in P.CONTROLLER_KEYS
    _valid(out)
    assert isinstance(notices, list) and all(isinstance(n, str) for n in notices)


@SETTINGS
@given(doc=json_like, text=st.text(max_size=200))
def test_import_design_refuses_only_with_value_error(doc, text):
    import json

    for candidate in (text, json.dumps({"format": state.FORMAT, "version": 1,
                                        "controller": doc, "params": doc}, allow_nan=True),
                      json.dumps({"format": state.FORMAT, "params": {"duration": doc}},
                                 allow_nan=True)):
        try:
            controller, out, _ = state.import_design(candidate)
        except ValueError:
            continue
        assert controller in P.CONTROLLER_KEYS
        _valid(out)


@pytest.mark.parametrize("value", [10 ** 400, -(10 ** 400), [[[[[]]]]], "x" * 1_000_000],
                         ids=["huge-int", "huge-negative-int", "nested", "1MB-string"])
def test_hostile_scalars_regressions(value):
    out, notices = P.clean_params({"duration": value, "road": value, "smc-epsilon": value})
    _valid(out)
    assert notices and all(len(n) < 400 for n in notices)
