"""The CSV reader of measured runs: what it accepts, every refusal (one sentence naming line and
column), the lag estimate and the comparison with a simulated run."""
import io

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import assumptions
from qcar_web import record as R
from qcar_web.record import Record, RecordError


def _csv(header, rows, comments=()):
    lines = [header, *comments, *(",".join(f"{v:.9g}" if isinstance(v, float) else str(v)
                                            for v in r) for r in rows)]
    return "\n".join(lines) + "\n"


def _rows(n=50, dt=1e-3):
    t = np.arange(n) * dt
    return [(float(ti), float(np.sin(20 * ti)), float(0.01 * np.cos(20 * ti))) for ti in t]


def test_si_suffixes_and_units_comment():
    rec = R.parse_csv(_csv("t_s,sprung_velocity_m_s,deflection_m", _rows()))
    assert rec.names == ("sprung_velocity", "deflection")
    assert rec.dt_s == pytest.approx(1e-3)
    # mm and mm/s by suffix, a units comment overriding nothing else
    rec2 = R.parse_csv(_csv("t,sprung_velocity_mm_s,deflection", [
        (t, 1000 * v, 1000 * d) for t, v, d in _rows()], ["# units: deflection=mm"]))
    np.testing.assert_allclose(rec2["sprung_velocity"], rec["sprung_velocity"], rtol=1e-8)
    np.testing.assert_allclose(rec2["deflection"], rec["deflection"], rtol=1e-8)
    assert rec2.units["deflection"] == "mm"
    # acceleration in g, unknown columns kept out and listed
    rec3 = R.parse_csv(_csv("t_ms,sprung_acceleration_g,temperature", [(1.0 * k, 1.0, 20.0)
                                                                       for k in range(10)]))
    np.testing.assert_allclose(rec3["sprung_acceleration"], 9.80665)
    np.testing.assert_allclose(rec3.t[1], 1e-3)
    assert rec3.ignored == ("temperature",)


def test_from_path_file_and_bytes(tmp_path):
    text = _csv("t_s,force_n", [(k * 1e-3, float(k)) for k in range(20)])
    p = tmp_path / "rec.csv"
    p.write_text(text)
    for src in (p, str(p), io.StringIO(text), io.BytesIO(text.encode()), text.encode()):
        rec = Record.from_csv(src)
        assert rec.names == ("force",) and rec.t.size == 20


def test_the_projects_export_loads_as_a_record():
    from qcar_web.ui.viewmodels.views import traces_csv

    text = traces_csv("leadlag", {"duration": 2.0, "switch-off": 1.0})
    rec = Record.from_csv(io.StringIO(text))
    assert set(rec.names) == {"sprung_velocity", "deflection", "force", "ia", "ib", "ic",
                              "road_position"}
    assert rec.t.size == 2000 and rec.dt_s == pytest.approx(1e-3)
    assert "measured_xs_dot_m_s" in rec.ignored
    # the record is the run it came from: compared with the same simulation, no error
    res = qw.simulate(qw.LeadLag(), road=qw.CamRoad(3.5, 0.03), duration_s=2.0,
                      switch_off_s=1.0,
                      actuator=assumptions.get(assumptions.DEFAULT).actuator(4.0))
    errs = {e.name: e for e in R.compare(rec, res)}
    assert errs["sprung_velocity"].relative < 1e-5
    assert errs["ia"].relative < 1e-5


@pytest.mark.parametrize("text, where", [
    ("t,x\n0,1\n", "line 1: no known channel"),
    ("s,sprung_velocity\n0,1\n", "line 1: no time column 't'"),
    ("t,sprung_velocity_in_s\n0,1\n", "line 1, column 'sprung_velocity_in_s': unit"),
    ("t,deflection\n# units: deflection=furlong\n0,1\n1,2\n",
     "line 1, column 'deflection': unit 'furlong' is not one"),
    ("t,deflection_m_s\n0,1\n", "line 1, column 'deflection_m_s': unit 'm_s' is a velocity"),
    ("t,force\n0,1\n0.001,2\n0.002,abc\n", "line 4, column 'force': 'abc' is not a number"),
    ("t,force\n0,1\n0.001,2,3\n", "line 3: 3 fields"),
    ("t,force\n0,1\n0.002,2\n0.001,3\n", "line 4, column 't': time goes from 0.002 s to 0.001"),
    ("t,force\n0,1\n0.001,2\n0.002,3\n0.004,3\n0.005,3\n",
     "line 5, column 't': time step 0.002 s differs"),
    ("t,force\n0,1\n0.001,\n0.002,nan\n0.003,nan\n0.004,1\n",
     "line 3, column 'force': missing or NaN values (a run of 3 from line 3 to line 5)"),
    ("t,force\n", "line 2: the file has no data rows"),
    ("# only a comment\n", "line 1: the file has no header"),
])
def test_refusals_name_line_and_column(text, where):
    with pytest.raises(RecordError) as exc:
        R.parse_csv(text)
    msg = str(exc.value)
    assert msg.startswith(where), msg
    assert msg.count(". ") == 0 and msg.endswith("."), msg   # one sentence


def test_too_many_rows_and_too_big(tmp_path, monkeypatch):
    monkeypatch.setattr(R, "MAX_ROWS", 100)
    text = _csv("t,force", [(k * 1e-3, 1.0) for k in range(101)])
    with pytest.raises(RecordError, match=r"^line 102: more than 100 data rows"):
        R.parse_csv(text)
    monkeypatch.setattr(R, "MAX_BYTES", 1000)
    p = tmp_path / "big.csv"
    p.write_text("t,force\n" + "0.001,1.0\n" * 200)
    with pytest.raises(RecordError, match=r"^line 1: the file is .* MB, over the"):
        Record.from_csv(p)
    with pytest.raises(RecordError, match=r"over the"):
        Record.from_csv(io.BytesIO(p.read_bytes()))


def test_lines_bounded_before_the_text_is_split(monkeypatch):
    monkeypatch.setattr(R, "MAX_LINES", 50)
    with pytest.raises(RecordError, match=r"^line 51: more than 50 lines, the limit"):
        R.parse_csv("\n" * 51)
    with pytest.raises(RecordError, match=r"^line 51: more than 50 lines"):
        R.parse_csv("t,force\n" + "# note\n" * 50)
    # a CRLF file counts its lines once: 50 lines of it are read
    rec = R.parse_csv("t,force\r\n" + "".join(f"{k * 1e-3:.3f},1\r\n" for k in range(49)))
    assert rec.t.size == 49


@pytest.mark.parametrize("newline", ["\n", "\r\n", "\r"])
def test_line_numbers_are_an_editors_whatever_the_newline(newline):
    text = newline.join(["# a comment", "t,force", "", "0,1", "# units: force=kN",
                         "0.001,2", "0.002,x", ""])
    with pytest.raises(RecordError, match=r"^line 7, column 'force': 'x' is not a number"):
        R.parse_csv(text)
    rec = R.parse_csv(text.replace("0.002,x", "0.002,3"))
    np.testing.assert_allclose(rec["force"], [1e3, 2e3, 3e3])
    # a form feed or a line separator is not a line break (as in a text editor)
    with pytest.raises(RecordError, match=r"^line 2, column 'force': '1\\x0c2' is not a"):
        R.parse_csv("t,force\n0,1\x0c2\n")


@pytest.mark.parametrize("row", ["," * 200_000, "0" + ",1" * 200_000, "0;1"])
def test_a_long_data_row_is_named_before_it_is_split(row):
    # the first row sets no count: the header does, and a row is counted before splitting
    for text in (f"t,force\n0,1\n{row}\n0.002,3\n", f"t,force\n{row}\n0.001,1\n",
                 f"t,force\n# c\n0,1\n{row}\n"):
        with pytest.raises(RecordError) as exc:
            R.parse_csv(text)
        no = text.splitlines().index(row) + 1
        assert str(exc.value).startswith(f"line {no}: {row.count(',') + 1} fields, but the "
                                         f"header names 2 columns."), str(exc.value)


def test_lag_estimate_recovers_a_shift():
    rng = np.random.default_rng(3)
    dt = 1e-3
    t = np.arange(4000) * dt
    ref = (np.sin(2 * np.pi * 3.5 * t) + 0.5 * np.sin(2 * np.pi * 11 * t)
           + 0.05 * rng.standard_normal(t.size))
    for lag in (0.0, 0.0137, -0.021):
        sig = np.interp(t - lag, t, ref)
        assert R.estimate_lag(ref, sig, dt, max_lag_s=0.1) == pytest.approx(lag, abs=0.3 * dt)
    # a broadband signal: exact to a sample over a wide search
    noise = rng.standard_normal(t.size)
    assert R.estimate_lag(noise, np.roll(noise, 250), dt) == pytest.approx(0.25, abs=dt)
    with pytest.raises(ValueError, match="not constant"):
        R.estimate_lag(np.ones(10), np.arange(10.0), dt)


def test_round_trip_and_shift():
    rec = R.parse_csv(_csv("t_s,sprung_velocity_m_s,deflection_m", _rows()))
    back = R.parse_csv(R.to_csv(rec))
    np.testing.assert_allclose(back["deflection"], rec["deflection"])
    assert rec.shifted(0.01).t[0] == pytest.approx(-0.01)
