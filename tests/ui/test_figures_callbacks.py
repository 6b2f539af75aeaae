"""Figure builders and the view functions behind the callbacks, called as plain functions."""
import json

import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.ui import ids
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import state
from qcar_web.ui.viewmodels import views as V
from tests.helpers import as_go, assert_finite_figure


def test_encode_copies_containers_and_turns_numpy_into_json_values():
    """Plain scalars pass as they are, numpy scalars become Python numbers (float64 too,
    a float subclass), 1-D arrays typed arrays, others lists; containers are fresh copies."""
    inner = {"a": [1, 2.5, "s", None, True], "b": (np.float64(0.5), np.int64(3))}
    obj = {"x": np.arange(3, dtype=np.float32), "m": np.ones((2, 2)), "k": inner,
           "f": np.float32(1.5), "flag": np.array([True, False]), "i": np.arange(2)}
    out = fg._encode(obj)
    assert out["k"] == {"a": [1, 2.5, "s", None, True], "b": [0.5, 3]}
    assert type(out["k"]["b"][0]) is float and type(out["k"]["b"][1]) is int
    assert type(out["f"]) is float and out["m"] == [[1.0, 1.0], [1.0, 1.0]]
    assert out["x"]["dtype"] == "f4" and out["flag"]["dtype"] == "u1"
    assert out["i"]["dtype"] == "i4"
    dec = fg.decode(out)
    assert np.array_equal(dec["x"], [0, 1, 2]) and np.array_equal(dec["i"], [0, 1])
    assert out["k"] is not inner and out["k"]["a"] is not inner["a"]
    json.dumps(out)                                    # nothing numpy is left
    swapped = fg._encode({"f": np.arange(2, dtype=">f4"), "i": np.arange(2, dtype=">i4")})
    assert swapped["f"] == [0.0, 1.0] and swapped["i"]["dtype"] == "i4"


def test_a_time_trace_given_its_rate_is_the_one_that_finds_it():
    t = np.arange(5000) * 1e-3
    y = np.sin(7.0 * t)
    for tt in (t, t ** 1.5):                       # fixed-rate, and not
        found = fg._tline(tt, y, "y", xaxis="x2")
        given = fg._tline(tt, y, "y", xaxis="x2", step_s=fg._fixed_rate(tt))
        assert json.dumps(fg._encode(found)) == json.dumps(fg._encode(given))
    assert "x0" in fg._tline(t, y, "y") and "x" in fg._tline(t ** 1.5, y, "y")


def _runs_minmax_numpy(runs):
    """The reference: numpy's row reductions (first occurrence; a NaN is both)."""
    i_min, i_max = runs.argmin(axis=1), runs.argmax(axis=1)
    rows = np.arange(runs.shape[0])
    lo, hi = runs[rows, i_min], runs[rows, i_max]
    out = np.empty(2 * runs.shape[0])
    out[0::2] = np.where(i_min <= i_max, lo, hi)
    out[1::2] = np.where(i_min <= i_max, hi, lo)
    return out


@pytest.mark.parametrize("kind", ["noise", "ties", "flat", "nan", "steps"])
def test_runs_minmax_is_numpy_s_row_argmin_argmax(kind):
    rng = np.random.default_rng(11)
    y = rng.normal(size=(400, 16))
    if kind == "ties":
        y = np.round(y, 1)
    elif kind == "flat":
        y = np.zeros((400, 16))
    elif kind == "nan":
        y[rng.integers(0, 400, 20), rng.integers(0, 16, 20)] = np.nan
    elif kind == "steps":
        y = np.repeat(rng.normal(size=(400, 4)), 4, axis=1)
    got, want = fg._runs_minmax(y), _runs_minmax_numpy(y)
    assert np.array_equal(got, want, equal_nan=True)


def test_downsample_keeps_peaks_and_bounds_size():
    t = np.linspace(0, 10, 100_000)
    y = np.sin(2 * np.pi * 3.5 * t)
    y[12_345] = 7.0
    x2, y2 = fg.downsample_minmax(t, y, 2000)
    assert y2.size <= 2000 and y2.max() == 7.0 and y2.min() == y.min()
    assert np.all(np.diff(x2) > 0)


@pytest.mark.parametrize("n", [10_000, 10_001, 12_345, 120_000, 1_600, 999])
def test_minmax_columns_keeps_every_peak_in_its_column(n):
    rng = np.random.default_rng(n)
    y = np.sin(np.linspace(0, 70, n)) + 0.1 * rng.standard_normal(n)
    y[n // 3] = 9.0
    vals, per = fg.minmax_columns(y, 800)
    if n <= 1600:
        assert per == 1 and np.array_equal(vals, y)
        return
    assert vals.size <= 1600 and vals.max() == 9.0 and vals.min() == y.min()
    w = round(2 * per)
    for k in range(0, vals.size, 2):            # each pair is its run's min and max, in order
        run = y[(k // 2) * w:(k // 2 + 1) * w]
        assert {vals[k], vals[k + 1]} == {run.min(), run.max()}
        assert (vals[k] == run.max()) == (np.argmax(run) < np.argmin(run))


def test_time_traces_carry_no_x_array_and_stand_where_their_samples_are():
    t = np.arange(10_000) * 1e-3
    v = np.sin(2 * np.pi * 3.5 * t)
    tr = fg.decode(fg.response_figure(t, v, t < 5.0))["data"][0]
    w = -(-t.size // fg.COLUMNS)                    # samples per column
    assert "x" not in tr and tr["x0"] == 0.0 and tr["dx"] == pytest.approx(w / 2 * 1e-3)
    y = tr["y"].astype(float)
    assert y.size == 2 * -(-t.size // w) <= 2 * fg.COLUMNS
    assert np.max(y) == pytest.approx(v.max(), abs=1e-6)
    # value k stands within one column (w samples) of a sample holding it
    for k in (0, 1, 401, y.size - 1):
        near = np.abs(t - (tr["x0"] + k * tr["dx"])) <= w * 1e-3
        assert np.min(np.abs(v[near] - y[k])) < 1e-6


@pytest.mark.parametrize("log_x", [False, True])
def test_simplify_within_stays_within_its_tolerance(log_x):
    x = np.logspace(-1, 4, 500)
    y = 20 * np.log10(np.abs(1 / (1 - (x / 60) ** 2 + 0.05j * x / 60)))
    xs, ys = fg.simplify_within(x, y, 0.02, log_x=log_x)
    u, us = (np.log10(x), np.log10(xs)) if log_x else (x, xs)
    assert xs.size < x.size / 2 and xs[0] == x[0] and xs[-1] == x[-1]
    assert np.max(np.abs(np.interp(u, us, ys) - y)) <= 0.02
    assert ys.max() == y.max()                      # the resonance peak is a vertex


def test_builders_refuse_non_finite_data():
    t = np.linspace(0, 1, 100)
    v = np.sin(t)
    v[3] = np.nan
    for fig in (fg.response_figure(t, v, t < 0.5),
                fg.current_figure(t, np.column_stack([v, v, v])),
                fg.bode_figure([("L", t + 1, v, v)])):
        assert as_go(fig).data == () and "finite" in as_go(fig).layout.annotations[0].text


@pytest.mark.parametrize("key", P.CONTROLLER_KEYS)
def test_evaluate_defaults(key):
    out = V.evaluate(key, P.DEFAULTS, ["force", "dac"])
    assert out["headline"].endswith(" %") and out["attenuation_pct"] is not None
    assert any("thesis" in line for line in out["lines"])
    for name in ("loop", "response", "current"):
        assert len(out[name]["data"]) > 0
        assert_finite_figure(out[name])
    if key in ("lq", "fuzzy", "smc"):
        assert out["detail"] is not None and len(out["detail"]["data"]) > 0
    if key == "leadlag":
        assert any("phase margin" in line for line in out["lines"])


def test_evaluate_changes_with_a_parameter():
    a = V.evaluate("smc", P.DEFAULTS)["attenuation_pct"]
    b = V.evaluate("smc", dict(P.DEFAULTS, **{"smc-epsilon": 0.012}))["attenuation_pct"]
    assert a != b


def test_evaluate_infeasible_design_gives_a_sentence_and_empty_plots(monkeypatch):
    def refuse(key, flat):
        raise ValueError("CARE: no stabilizing solution")
    monkeypatch.setattr(V, "controller_from_params", refuse)
    out = V.evaluate("lq", P.DEFAULTS)
    assert out["headline"] == "—" and "cannot be built" in out["warnings"][0]
    for name in ("loop", "response", "current"):
        assert out[name]["data"] == [] and out[name]["layout"]["annotations"]


def test_evaluate_unstable_loop_is_reported():
    # the ideal mode has no current limit, so nothing holds the unstable loop: the run diverges
    out = V.evaluate("leadlag", dict(P.DEFAULTS, **{"ll-gain": 1000.0, "ll-p1": 0.1,
                                                     "ll-p2": 0.1, "ll-p3": 0.1, "mode": "ideal"}))
    assert len(out["warnings"]) == 1, out["warnings"]
    assert out["warnings"][0].startswith("The loop is unstable: the run diverged at t = ")
    assert out["attenuation_pct"] is None and out["headline"] == "—"
    assert out["loop"]["data"]                      # the loop analysis is still drawn
    for name in ("response", "current"):
        assert out[name]["data"] == [] and "unstable" in json.dumps(out[name]["layout"])
        assert_finite_figure(out[name])


def test_evaluate_garbage_inputs_never_raise():
    out = V.evaluate("nonsense", {"ll-gain": "NaN", "duration": 1e308}, ["evil", 3])
    assert out["notices"] and out["headline"]


def test_sync_state_paths():
    r = V.sync_state(None, "?controller=lq&lq-r=0.02", None, "leadlag", {}, {})
    assert r["controller"] == "lq" and r["store"]["params"]["lq-r"] == 0.02
    assert r["sliders"]["lq-r"] == pytest.approx(np.log10(0.02))
    vals = dict(P.DEFAULTS)
    r = V.sync_state(ids.log_slider_id("lq-r"), "?controller=lq", None, "lq", vals,
                      {"lq-r": -1.0})
    assert r["values"] == {"lq-r": 0.1} and "lq-r" not in r["sliders"]
    assert "lq-r=0.1" in r["search"]
    r = V.sync_state(ids.param_id("smc-epsilon"), "", None, "smc",
                      dict(vals, **{"smc-epsilon": 9.0}), {})
    assert r["values"]["smc-epsilon"] == 0.02 and r["notices"]
    r = V.sync_state(ids.RESET, "?controller=smc&smc-epsilon=0.01", None, "smc", vals, {})
    assert r["store"]["params"] == P.DEFAULTS and r["controller"] == "smc"
    r = V.sync_state(ids.UPLOAD, "", "data:x;base64,!!!", "smc", vals, {})
    assert r["notices"][0].startswith("Import failed")


def test_compare_and_csv():
    rows, runs = V.compare(P.DEFAULTS)
    n = len(P.CONTROLLER_KEYS)
    assert [r["key"] for r in rows] == list(P.CONTROLLER_KEYS) and len(runs) == n
    assert all(r["attenuation_pct"] is not None for r in rows)
    fig = fg.compare_figure(runs)
    assert len(as_go(fig).data) == n
    csv = V.traces_csv("lq", P.DEFAULTS)
    lines = csv.splitlines()
    assert lines[0].startswith("t_s,") and len(lines) == 10_003


def test_sync_state_survives_integers_beyond_float_range():
    out = V.sync_state(ids.param_id("ll-gain"), "", None, "leadlag", {"ll-gain": 10 ** 400}, {})
    assert out["values"]["ll-gain"] == P.DEFAULTS["ll-gain"]
    assert any("not a number" in n for n in out["notices"])


def test_csv_carries_road_measurements_dac_and_design():
    import io
    import json

    from qcar_web.simulation import simulate

    params = dict(P.DEFAULTS, **{"ll-gain": 6.0})
    text = V.traces_csv("leadlag", params)
    lines = text.splitlines()
    assert lines[0] == ",".join(V.CSV_COLUMNS)
    design = json.loads(lines[2].removeprefix("# design: "))
    assert design["controller"] == "leadlag" and design["params"] == params
    assert state.import_design(lines[2].removeprefix("# design: "))[1] == params
    named = np.genfromtxt(io.StringIO(text), delimiter=",", names=True, comments="#")
    plain = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, comments="#")
    assert named.shape == (10_000,) and plain.shape == (10_000, len(V.CSV_COLUMNS))
    res = simulate(P.controller_from_params("leadlag", params),
                   **P.scenario_from_params(params).kwargs())
    for col, ref in (("road_position_m", res.road_position), ("road_velocity_m_s",
                                                              res.road_velocity),
                     ("measured_xs_dot_m_s", res.measurements[:, 0]),
                     ("measured_xus_dot_m_s", res.measurements[:, 1]),
                     ("measured_deflection_m", res.measurements[:, 2]),
                     ("measured_xs_m", res.measurements[:, 3]),
                     ("dac_a_v", res.dac_voltages[:, 0]), ("dac_c_v", res.dac_voltages[:, 2])):
        assert np.allclose(named[col], ref, rtol=1e-6, atol=1e-9 * max(1, np.abs(ref).max())), col
    # on the bed the measurement differs from the truth (sensor chain), the road moves
    assert not np.allclose(named["measured_xs_dot_m_s"], named["xs_dot_m_s"])
    assert np.ptp(named["road_position_m"]) == pytest.approx(0.06, rel=1e-3)


def test_compare_follows_the_road_and_shows_the_thesis_only_on_its_cam():
    rows, _ = V.compare(dict(P.DEFAULTS, road="bump"))
    assert all(r["thesis_pct"] is None for r in rows)
    # a reduction against the passive run (the sliding mode rings after the bump: negative)
    assert all(np.isfinite(r["attenuation_pct"]) and r["attenuation_pct"] <= 100 for r in rows)
    view = V.compare_view(V.full_key(dict(P.DEFAULTS, road="bump")))
    assert view["measure"].startswith("RMS") and "bump" in view["caption"]
    cam = V.compare_view(V.full_key(P.DEFAULTS))
    assert cam["measure"] == "model attenuation" and "cam 3.5 Hz, 30 mm" in cam["caption"]
    assert [r["thesis_pct"] for r in cam["rows"]] == [76, 70, 78, 55, None]   # + skyhook
    rows, _ = V.compare(dict(P.DEFAULTS, **{"road-freq": 5.0}))
    assert all(r["thesis_pct"] is None for r in rows)


def test_long_titles_wrap_and_make_room():
    """Issue 27: a half-width graph cut its long title; it wraps at TITLE_CHARS (a
    subtitle at SUBTITLE_CHARS) and the top margin grows a line's height per line."""
    from qcar_web.ui.plots import figures as fg

    text = "Plant G(s); the fuzzy controller is nonlinear: no loop transfer function"
    wrapped = fg.wrap_title(text + "<br><sup>" + "a b c d e f g h i j k l m n o p q r s t u v"
                            + "</sup>")
    lines = wrapped.split("<br>")
    assert all(len(x) <= fg.TITLE_CHARS for x in lines if not x.startswith("<sup>"))
    assert all(x.startswith("<sup>") and x.endswith("</sup>") for x in lines[-2:])
    assert " ".join(x.removeprefix("<sup>").removesuffix("</sup>") for x in lines) \
        .startswith(text)
    short = fg._figure([], "Short title")["layout"]
    long = fg._figure([], text)["layout"]
    n = long["title"]["text"].count("<br>")
    assert n >= 1 and long["margin"]["t"] == short["margin"]["t"] + n * fg.TITLE_LINE_PX
