"""A measured run of the test bed, read from CSV: time plus any of the channels the model makes.

A :class:`Record` is a time vector ``t`` (s, uniform, increasing) and a dict of channels in
SI units, named as :class:`~qcar_web.simulation.Results` names them (:data:`CHANNELS`).  It is
what the bed's data logger wrote; :func:`simulated_channel` takes the same channel from a
simulated run, so the two can be laid over each other, aligned in time
(:func:`estimate_lag`) and compared (:func:`compare`), and :func:`qcar_web.calibration.fit`
fits the model to it.

The CSV: a header line naming the columns, then one row per sample; lines starting with ``#``
are comments anywhere.  A column is ``<channel>`` or ``<channel>_<unit>`` (``t_s``,
``sprung_velocity_mm_s``, ``ia_a``); a comment line ``# units: t=s, deflection=mm`` states
units too (and wins over a suffix).  A channel without a stated unit is taken in SI.  The
project's own export (``qcar_web.ui.viewmodels.views.traces_csv``: ``xs_dot_m_s``, ``force_n``,
...) is
understood through :data:`ALIASES`.  Columns the reader does not know are kept out and listed
in :attr:`Record.ignored`.  Every refusal is one :class:`RecordError` sentence naming the line
and the column.  No Dash in here.
"""
from __future__ import annotations

import io
import itertools
import math
import os
import re
from dataclasses import dataclass, field

import numpy as np

from .sensors import G_M_S2

#: Largest accepted file, bytes (20 MB).
MAX_BYTES = 20_000_000
#: Most data rows accepted.
MAX_ROWS = 1_000_000
#: Most lines read (blank and comment lines included), counted before the text is split.
MAX_LINES = 2 * MAX_ROWS
#: Most columns a header may name (a record has at most 9 channels; the rest are ignored).
MAX_COLUMNS = 64
#: Longest column name read, characters.
MAX_COLUMN_CHARS = 64
#: Shortest time step accepted, s (the bed samples at 1 kHz; 1 µs is far below any logger).
MIN_STEP_S = 1e-6
#: Largest magnitude of any value in SI units (time in s included): far beyond the bed's
#: range, and far enough from the float range that no sum or square of them overflows.
MAX_ABS_VALUE = 1e9
#: A time step may differ from the record's median step by this fraction.
UNIFORM_TOL = 0.01

#: The channels a record may hold, with their SI unit (the model's names).
CHANNELS: dict[str, str] = {
    "sprung_velocity": "m/s", "sprung_acceleration": "m/s^2", "deflection": "m", "force": "N",
    "ia": "A", "ib": "A", "ic": "A", "road_position": "m"}
#: Other column bases that mean a channel (the project's CSV export and the model's letters).
ALIASES: dict[str, str] = {
    "time": "t", "xs_dot": "sprung_velocity", "xs_ddot": "sprung_acceleration"}
#: Physical dimension of each channel (for the unit check).
_DIMENSION = {"t": "time", "sprung_velocity": "velocity", "sprung_acceleration": "acceleration",
              "deflection": "length", "force": "force", "ia": "current", "ib": "current",
              "ic": "current", "road_position": "length"}
#: Units by the spelling a suffix or a ``# units:`` entry may use: (dimension, factor to SI).
UNITS: dict[str, tuple[str, float]] = {
    "s": ("time", 1.0), "ms": ("time", 1e-3),
    "m_s": ("velocity", 1.0), "m/s": ("velocity", 1.0), "mm_s": ("velocity", 1e-3),
    "mm/s": ("velocity", 1e-3), "cm_s": ("velocity", 1e-2), "cm/s": ("velocity", 1e-2),
    "m_s2": ("acceleration", 1.0), "m/s2": ("acceleration", 1.0),
    "m/s^2": ("acceleration", 1.0), "mm_s2": ("acceleration", 1e-3),
    "mm/s2": ("acceleration", 1e-3), "mm/s^2": ("acceleration", 1e-3),
    "g": ("acceleration", G_M_S2),
    "m": ("length", 1.0), "mm": ("length", 1e-3), "cm": ("length", 1e-2),
    "n": ("force", 1.0), "kn": ("force", 1e3),
    "a": ("current", 1.0), "ma": ("current", 1e-3),
}
_UNIT_LIKE = re.compile(r"^[a-z]{1,3}(_[a-z0-9]{1,3})?$")
_SUFFIXES = sorted(UNITS, key=len, reverse=True)
_CHANNELS_LONGEST_FIRST = sorted(CHANNELS, key=len, reverse=True)
_UNITS_LINE = re.compile(r"^#\s*units\s*:(.*)$", re.IGNORECASE)
_SI = {"time": "s", "velocity": "m/s", "acceleration": "m/s^2", "length": "m", "force": "N",
       "current": "A"}


class RecordError(ValueError):
    """A file that is not a readable record; the message is one sentence naming line and
    column."""


@dataclass(frozen=True, eq=False)
class Record:
    """A measured run: ``t`` (s, uniform) and ``channels`` (name -> array, SI units).

    ``units`` maps each channel (and ``t``) to the unit the file stated (``"SI"`` when none);
    ``ignored`` lists the file's columns that are no channel; ``source`` names the file.
    """

    t: np.ndarray
    channels: dict
    units: dict = field(default_factory=dict)
    ignored: tuple = ()
    source: str = ""

    @property
    def dt_s(self) -> float:
        """The sampling period, s (median step)."""
        return float(np.median(np.diff(self.t)))

    @property
    def names(self) -> tuple:
        """The channels present, in :data:`CHANNELS` order."""
        return tuple(c for c in CHANNELS if c in self.channels)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def shifted(self, lag_s: float) -> "Record":
        """The same record with its time moved by ``-lag_s`` (a lag from :func:`estimate_lag`
        applied: the record then lines up with the run it was compared with)."""
        return Record(self.t - float(lag_s), self.channels, self.units, self.ignored,
                      self.source)

    @classmethod
    def from_csv(cls, path_or_file, source: str | None = None) -> "Record":
        """Read a record from a path, a text or binary file object, or the file's bytes
        (CSV text itself: :func:`parse_csv`).

        Raises :class:`RecordError` (a ``ValueError``) with one sentence naming the line and
        column for: a file over :data:`MAX_BYTES`, with more than :data:`MAX_ROWS` rows or
        :data:`MAX_LINES` lines, no ``t`` column or no known channel, a unit it cannot read
        (or of the wrong kind), a field that is not a number, a missing or NaN value (the run
        of them is named), a time that does not increase, or a non-uniform time step (beyond
        :data:`UNIFORM_TOL`).
        """
        text, name = _read_text(path_or_file)
        return parse_csv(text, source if source is not None else name)


def _read_text(obj) -> tuple[str, str]:
    """``(text, source name)`` of a path, file object, str or bytes, refusing big files."""
    if isinstance(obj, (bytes, bytearray)):
        data, name = bytes(obj), "<bytes>"
    elif isinstance(obj, (str, os.PathLike)):
        size = os.path.getsize(obj)
        if size > MAX_BYTES:
            raise RecordError(f"line 1: the file is {size / 1e6:.1f} MB, over the "
                              f"{MAX_BYTES / 1e6:.0f} MB limit of a record.")
        with open(obj, "rb") as f:
            data, name = f.read(), os.fspath(obj)
    elif hasattr(obj, "read"):
        data = obj.read(MAX_BYTES + 1)
        name = getattr(obj, "name", "<file>")
    else:
        raise TypeError(f"path_or_file must be a path, a file object, str or bytes, "
                        f"got {type(obj).__name__}")
    if len(data) > MAX_BYTES:
        raise RecordError(f"line 1: the file is over the {MAX_BYTES / 1e6:.0f} MB limit of a "
                          f"record.")
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            line = data[:exc.start].count(b"\n") + 1
            raise RecordError(f"line {line}: the file is not UTF-8 text.") from None
    return data, str(name)


def _split_unit(col: str) -> tuple[str, str | None]:
    """``(base, unit suffix or None)`` of a lower-case column name."""
    if col in _DIMENSION or col in ALIASES:
        return col, None
    for suf in _SUFFIXES:
        base = col[:-len(suf) - 1]
        if (col.endswith("_" + suf) and "/" not in suf and "^" not in suf
                and (base in _DIMENSION or base in ALIASES)):
            return base, suf
    # a channel's name with a suffix the reader does not know: the unit is refused later
    # (a unit-like tail only: ``force_command_n`` is another signal, not a unit)
    for base in _CHANNELS_LONGEST_FIRST:
        rest = col[len(base) + 1:]
        if col.startswith(base + "_") and _UNIT_LIKE.match(rest):
            return base, rest
    return col, None


def _units_line(text: str, lineno: int) -> dict:
    """The ``# units:`` comment's ``column=unit`` entries (lower-case column names)."""
    out = {}
    if text.count(",") >= MAX_COLUMNS:
        raise RecordError(f"line {lineno}: the units comment names more than {MAX_COLUMNS} "
                          f"columns, the limit of a record.")
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise RecordError(f"line {lineno}: the units comment's entry {item[:24]!r} is not "
                              f"column=unit.")
        col, unit = (s.strip() for s in item.split("=", 1))
        out[col.lower()] = unit
    return out


def _lines(text: str) -> list[str]:
    """The lines of ``text`` as universal newlines read them (``\\n``, ``\\r\\n``, ``\\r``), so
    line numbers are an editor's; their count is checked against :data:`MAX_LINES` before
    the text is split."""
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    count = text.count("\n") + (not text.endswith("\n"))
    if count > MAX_LINES:
        raise RecordError(f"line {MAX_LINES + 1}: more than {MAX_LINES} lines, the limit of a "
                          f"record.")
    lines = text.split("\n")
    if lines[-1] == "":
        lines.pop()
    return lines


def _skipped(s: str, no: int, stated: dict) -> bool:
    """Whether the stripped line ``s`` (number ``no``) is blank or a comment; a ``# units:``
    comment's units go into ``stated``."""
    if not s:
        return True
    if s.startswith("#"):
        m = _UNITS_LINE.match(s)
        if m:
            stated.update(_units_line(m.group(1), no))
        return True
    return False


def parse_csv(text: str, source: str = "") -> Record:
    """The :class:`Record` in CSV ``text`` (see :meth:`Record.from_csv`)."""
    if not isinstance(text, str):
        raise RecordError("line 1: the record is not text.")
    if len(text) > MAX_BYTES:
        raise RecordError(f"line 1: the file is over the {MAX_BYTES / 1e6:.0f} MB limit of a "
                          f"record.")
    lines = _lines(text)
    header, header_no, stated = None, 0, {}
    start = len(lines)
    for no, raw in enumerate(lines, start=1):      # comments and blank lines, then the header
        s = raw.strip()
        if _skipped(s, no, stated):
            continue
        if s.count(",") >= MAX_COLUMNS:           # counted before the line is split
            raise RecordError(f"line {no}: the header names more than {MAX_COLUMNS} "
                              f"columns, the limit of a record.")
        header, header_no = [c.strip().strip('"').lower() for c in s.split(",")], no
        long = next((c for c in header if len(c) > MAX_COLUMN_CHARS), None)
        if long is not None:
            raise RecordError(f"line {no}: column {long[:20]!r}... is longer than "
                              f"{MAX_COLUMN_CHARS} characters.")
        start = no
        break
    body = lines[start:]
    del lines
    if all(map(str.strip, body)) and not any("#" in s for s in body):
        # no blank or comment line after the header (the usual file): the rows as they are
        # (np.loadtxt strips the fields), numbered by position (a range, not a list)
        data_lines, data_no = body, range(start + 1, start + 1 + len(body))
    else:
        data_lines, data_no = [], []
        for no, raw in enumerate(body, start=start + 1):
            s = raw.strip()
            if _skipped(s, no, stated):
                continue
            data_lines.append(s)
            data_no.append(no)
    del body
    if len(data_lines) > MAX_ROWS:
        raise RecordError(f"line {data_no[MAX_ROWS]}: more than {MAX_ROWS} data rows, the "
                          f"limit of a record.")
    if header is None:
        raise RecordError("line 1: the file has no header line naming its columns.")
    use, units, ignored = _columns(header, header_no, stated)
    if not data_lines:
        raise RecordError(f"line {header_no + 1}: the file has no data rows.")
    table = _numbers(data_lines, data_no, header)
    cols = {name: table[:, j] * factor for name, (j, factor) in use.items()}
    t = cols.pop("t")
    _check_values(t, cols, use, header, data_no)
    _check_time(t, use["t"][0], header, data_no)
    for a in cols.values():
        a.setflags(write=False)
    t.setflags(write=False)
    return Record(t=t, channels=cols, units=units, ignored=tuple(ignored), source=source)


def _columns(header, header_no, stated):
    """``({name: (column index, factor to SI)}, {name: unit}, ignored columns)``."""
    use, units, ignored = {}, {}, []
    for j, col in enumerate(header):
        base, suffix = _split_unit(col)
        name = ALIASES.get(base, base)
        if name not in _DIMENSION:
            ignored.append(col)
            continue
        if name in use:
            raise RecordError(f"line {header_no}, column {col!r}: a second column for "
                              f"{name!r} (the first is {header[use[name][0]]!r}).")
        unit = stated.get(col, stated.get(name, suffix))
        factor = 1.0
        if unit is not None:
            spec = UNITS.get(unit.strip().lower())
            if spec is None:
                raise RecordError(f"line {header_no}, column {col!r}: unit {unit[:12]!r} is not "
                                  f"one the reader knows ({', '.join(sorted(UNITS))}).")
            if spec[0] != _DIMENSION[name]:
                raise RecordError(f"line {header_no}, column {col!r}: unit {unit[:12]!r} is a "
                                  f"{spec[0]}, but {name} is a {_DIMENSION[name]} (SI "
                                  f"{_SI[_DIMENSION[name]]}).")
            factor = spec[1]
        use[name] = (j, factor)
        units[name] = unit if unit is not None else "SI"
    if "t" not in use:
        raise RecordError(f"line {header_no}: no time column 't' (s) among "
                          f"{', '.join(map(repr, header[:8]))}.")
    if len(use) < 2:
        raise RecordError(f"line {header_no}: no known channel column besides 't' (known: "
                          f"{', '.join(CHANNELS)}).")
    return use, units, ignored


def _numbers(data_lines, data_no, header) -> np.ndarray:
    """The data rows as a float array; a bad row is found and named on failure."""
    # each row's commas counted before anything splits it (np.loadtxt tokenizes a whole row
    # before it compares the count: a row of a million commas would cost tens of MB)
    if max(map(str.count, data_lines, itertools.repeat(",")), default=0) < len(header):
        try:
            table = np.loadtxt(data_lines, delimiter=",", ndmin=2, dtype=float)
            if table.shape[1] == len(header):
                return table
        except ValueError:
            pass
    for s, no in zip(data_lines, data_no, strict=True):
        if s.count(",") != len(header) - 1:       # counted before the row is split
            raise RecordError(f"line {no}: {s.count(',') + 1} fields, but the header names "
                              f"{len(header)} columns.")
        fields = s.split(",")
        for j, v in enumerate(fields):
            v = v.strip()
            if v == "":
                continue
            try:
                float(v)
            except ValueError:
                raise RecordError(f"line {no}, column {header[j]!r}: {v[:20]!r} is not a "
                                  f"number.") from None
    # only empty fields left: read them as NaN and let the NaN check name the run
    return np.array([[float(v) if v.strip() else math.nan for v in s.split(",")]
                     for s in data_lines])


def _check_values(t, cols, use, header, data_no) -> None:
    """Refuse missing/NaN/infinite values, naming the first run of them, then values beyond
    :data:`MAX_ABS_VALUE`."""
    for name, a in (("t", t), *cols.items()):
        bad = ~np.isfinite(a)
        if bad.any():
            i0 = int(np.argmax(bad))
            if np.isinf(a[i0]):             # a number too large for a float
                raise RecordError(f"line {data_no[i0]}, column {header[use[name][0]]!r}: "
                                  f"a value is beyond the {MAX_ABS_VALUE:g} (SI) a record's "
                                  f"values may reach.")
            good_after = np.flatnonzero(~bad[i0:])
            i1 = i0 + (int(good_after[0]) if good_after.size else bad.size - i0) - 1
            col = header[use[name][0]]
            span = (f"a run of {i1 - i0 + 1} from line {data_no[i0]} to line {data_no[i1]}"
                    if i1 > i0 else "a single sample")
            raise RecordError(f"line {data_no[i0]}, column {col!r}: missing or NaN values "
                              f"({span}).")
    for name, a in (("t", t), *cols.items()):
        big = np.abs(a) > MAX_ABS_VALUE
        if big.any():
            i = int(np.argmax(big))
            raise RecordError(f"line {data_no[i]}, column {header[use[name][0]]!r}: "
                              f"{a[i]:.6g} is beyond the {MAX_ABS_VALUE:g} (SI) a record's "
                              f"values may reach.")


def _check_time(t, j, header, data_no) -> None:
    """Refuse a time that does not increase or whose step is not uniform."""
    col = header[j]
    if t.size < 2:
        raise RecordError(f"line {data_no[0]}, column {col!r}: a record needs at least two "
                          f"samples.")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        i = int(np.argmax(dt <= 0.0)) + 1
        raise RecordError(f"line {data_no[i]}, column {col!r}: time goes from "
                          f"{t[i - 1]:.6g} s to {t[i]:.6g} s; it must increase.")
    med = float(np.median(dt))
    if med < MIN_STEP_S:
        raise RecordError(f"line {data_no[1]}, column {col!r}: time step {med:.6g} s is "
                          f"below the {MIN_STEP_S:g} s a record may have.")
    off = np.abs(dt - med) > UNIFORM_TOL * med
    if off.any():
        i = int(np.argmax(off)) + 1
        raise RecordError(f"line {data_no[i]}, column {col!r}: time step {dt[i - 1]:.6g} s "
                          f"differs from the record's {med:.6g} s by more than "
                          f"{100 * UNIFORM_TOL:g} %; a record must be uniformly sampled.")


# --- the record beside a simulated run ------------------------------------------------------
def simulated_channel(res, name: str) -> np.ndarray:
    """Channel ``name`` of :class:`~qcar_web.simulation.Results` ``res`` (SI units)."""
    if name in ("ia", "ib", "ic"):
        return res.phase_currents[:, "abc".index(name[1])]
    if name not in CHANNELS:
        raise ValueError(f"unknown channel {name!r}; known: {', '.join(CHANNELS)}")
    return np.asarray(getattr(res, name))


def estimate_lag(reference, signal, dt_s: float, max_lag_s: float | None = None) -> float:
    """The delay of ``signal`` behind ``reference``, s, by cross-correlation.

    Both are sampled at ``dt_s`` from the same start; the result ``L`` makes
    ``signal(t) ~ reference(t - L)`` (positive: the signal lags).  The peak of the
    correlation of the mean-removed signals is refined to a fraction of a sample by a parabola
    through its neighbours.  ``max_lag_s`` bounds the search (default: half the shorter
    signal).  Raises ``ValueError`` for fewer than 4 samples or a constant signal.
    """
    a = np.asarray(reference, dtype=float)
    b = np.asarray(signal, dtype=float)
    n = min(a.size, b.size)
    if n < 4:
        raise ValueError("estimate_lag needs at least 4 samples of each signal")
    a = a[:n] - a[:n].mean()
    b = b[:n] - b[:n].mean()
    if not (np.any(a) and np.any(b)):
        raise ValueError("estimate_lag needs signals that are not constant")
    nfft = 1 << math.ceil(math.log2(2 * n))
    xc = np.fft.irfft(np.fft.rfft(b, nfft) * np.conj(np.fft.rfft(a, nfft)), nfft)
    max_k = n // 2 if max_lag_s is None else min(n - 1, round(max_lag_s / dt_s))
    lags = np.concatenate([np.arange(0, max_k + 1), np.arange(-max_k, 0)])
    vals = np.concatenate([xc[:max_k + 1], xc[nfft - max_k:]])
    i = int(np.argmax(vals))
    k = float(lags[i])
    if 0 < i < vals.size - 1 and lags[i - 1] == lags[i] - 1 and lags[i + 1] == lags[i] + 1:
        y0, y1, y2 = vals[i - 1], vals[i], vals[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            k += 0.5 * (y0 - y2) / den
    return k * dt_s


@dataclass(frozen=True)
class ChannelError:
    """One channel of a record against a simulated run: RMS error (SI) and relative to the
    record's RMS."""

    name: str
    rms_error: float
    rms_record: float

    @property
    def relative(self) -> float:
        return self.rms_error / self.rms_record if self.rms_record > 0 else math.inf


def on_record_time(record: Record, res, name: str) -> np.ndarray:
    """The simulated channel ``name`` at the record's times (linear interpolation; NaN where
    the record lies outside the run)."""
    y = simulated_channel(res, name)
    return np.interp(record.t, res.t, y, left=np.nan, right=np.nan)


def compare(record: Record, res) -> list[ChannelError]:
    """RMS error of every record channel against the run ``res`` over their common time."""
    out = []
    for name in record.names:
        sim = on_record_time(record, res, name)
        ok = np.isfinite(sim)
        if not ok.any():
            continue
        e = sim[ok] - record[name][ok]
        out.append(ChannelError(name, float(np.sqrt(np.mean(e * e))),
                                float(np.sqrt(np.mean(record[name][ok] ** 2)))))
    return out


def to_csv(record: Record) -> str:
    """The record as CSV in SI with suffixed names (what :meth:`Record.from_csv` reads back)."""
    suffix = {"time": "s", "velocity": "m_s", "acceleration": "m_s2", "length": "m",
              "force": "n", "current": "a"}
    names = record.names
    cols = np.column_stack([record.t, *(record[n] for n in names)])
    buf = io.StringIO()
    buf.write(",".join(["t_s", *(f"{n}_{suffix[_DIMENSION[n]]}" for n in names)]) + "\n")
    np.savetxt(buf, cols, delimiter=",", fmt="%.9g")
    return buf.getvalue()


#: Columns of the project's traces CSV (:func:`traces_text`), SI units in the names.
TRACE_COLUMNS = ("t_s", "road_position_m", "road_velocity_m_s",
                 "xs_dot_m_s", "xus_dot_m_s", "deflection_m", "tire_deflection_m",
                 "measured_xs_dot_m_s", "measured_xus_dot_m_s", "measured_deflection_m",
                 "measured_xs_m", "force_command_n", "force_n", "ia_a", "ib_a", "ic_a",
                 "dac_a_v", "dac_b_v", "dac_c_v", "controller_on")


def traces_text(res, comments=()) -> str:
    """A run (:class:`~qcar_web.simulation.Results`) as the dashboard's traces CSV.

    Line 1 names the columns (:data:`TRACE_COLUMNS`), line 2 is a comment with the units and
    meaning, then one ``# `` line per entry of ``comments`` (what produced the run), then one
    row per sample.  This module's reader, pandas and numpy read it back.
    """
    cols = np.column_stack([res.t, res.road_position, res.road_velocity, res.sprung_velocity,
                            res.unsprung_velocity, res.deflection, res.tire_deflection,
                            res.measurements[:, :4], res.force_command, res.force,
                            res.phase_currents, res.dac_voltages,
                            res.controller_on.astype(float)])
    buf = io.StringIO()
    buf.write(",".join(TRACE_COLUMNS) + "\n")
    buf.write("# SI units (m, m/s, N, A, V, s); measured_* = what the controller saw through "
              "the sensors and the A/D; dac_* = the D/A output voltages (ideal mode: the "
              "command in volts, no D/A); controller_on = 1 while the controller acts\n")
    for line in comments:
        buf.write(f"# {line}\n")
    np.savetxt(buf, cols, delimiter=",", fmt="%.7g")
    return buf.getvalue()
