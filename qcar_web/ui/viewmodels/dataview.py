"""The Data tab's view (pure, no Dash): an uploaded record beside the simulated run of the
current design, aligned in time, with the RMS error of every channel.

:func:`decode_upload` turns ``dcc.Upload`` contents into a :class:`~qcar_web.record.Record`
(one sentence on any problem); :func:`overlay_view` simulates the design's scenario, estimates
the record's lag behind it (:func:`qcar_web.record.estimate_lag` on the first channel both
have, searched over +-:data:`MAX_LAG_S`), shifts the record by it when asked, and returns the
figure, the error rows and a caption.
"""
from __future__ import annotations

import base64
import binascii

import numpy as np

from ...params import clean_controller, clean_params, controller_from_params, scenario_from_params
from ...record import (
    CHANNELS,
    MAX_BYTES,
    Record,
    RecordError,
    compare,
    estimate_lag,
    on_record_time,
    parse_csv,
    simulated_channel,
)
from ...simulation import simulate
from ..plots import figures as fg

#: Largest file the dashboard accepts, bytes: the dashboard's own traces CSV of the longest run
#: (30 s, about 5 MB; 10 s, the default, is about 1.7 MB) with room to spare.  Base64 grows
#: it by a third and the callbacks' request body limit (``security.UPDATE_BODY_BYTES``) holds
#: that; the browser checks the size first (``assets/datatab.js``: a larger file is never
#: sent) and :func:`too_large` says why.  The library reads up to 20 MB.
MAX_UPLOAD_BYTES = 6_000_000
#: The lag search range, s.
MAX_LAG_S = 1.0
#: Channel labels on the figure.
LABELS = {"sprung_velocity": "xs'", "sprung_acceleration": "xs''", "deflection": "xs - xus",
          "force": "force", "ia": "ia", "ib": "ib", "ic": "ic", "road_position": "xr"}


def too_large(size_bytes: float) -> str:
    """The sentence for a file over :data:`MAX_UPLOAD_BYTES`: the limit, and the library
    call that reads a bigger one."""
    return (f"The file ({size_bytes / 1e6:.2f} MB) is over the dashboard's "
            f"{MAX_UPLOAD_BYTES / 1e6:.0f} MB limit for an upload: trim it, or read it in Python "
            f"with qcar_web.Record.from_csv(path) (up to {MAX_BYTES / 1e6:.0f} MB) and "
            f"compare it with qcar_web.record.compare(record, qcar_web.simulate(...)).")


def read_upload(data) -> Record:
    """The record of the Data tab's upload store (:data:`ids.DATA_RECORD`: ``{"contents",
    "filename"}``, or ``{"too_large_bytes"}`` when the browser kept a file over the cap).

    Raises :class:`~qcar_web.record.RecordError` with one sentence on any problem."""
    data = data if isinstance(data, dict) else {}
    big = data.get("too_large_bytes")
    if isinstance(big, (int, float)) and not isinstance(big, bool):
        raise RecordError(too_large(float(big)))
    return decode_upload(data.get("contents"), data.get("filename"))


def decode_upload(contents, filename=None) -> Record:
    """The record in ``dcc.Upload`` ``contents`` (``data:<type>;base64,<data>``).

    Raises :class:`~qcar_web.record.RecordError` with one sentence for anything that is not
    a readable record of at most :data:`MAX_UPLOAD_BYTES`.
    """
    if not isinstance(contents, str) or "," not in contents[:200]:
        raise RecordError("The upload is not a file's contents.")
    head, _, body = contents.partition(",")
    if ";base64" not in head:
        raise RecordError("The upload is not base64-encoded.")
    if len(body) > (MAX_UPLOAD_BYTES * 4) // 3 + 8:
        raise RecordError(too_large(len(body) * 3 / 4))
    try:
        data = base64.b64decode(body, validate=True)
    except (binascii.Error, ValueError):
        raise RecordError("The upload's base64 data is corrupt.") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise RecordError("The file is not UTF-8 text (a CSV record is expected).") from None
    name = filename if isinstance(filename, str) and len(filename) < 200 else "upload"
    return parse_csv(text, name)


def _lag(record: Record, res) -> tuple[float | None, str | None]:
    """The record's lag behind the run on its first shared channel, s (None if none)."""
    for name in record.names:
        sim = on_record_time(record, res, name)
        ok = np.isfinite(sim)
        if ok.sum() < 8 or not np.any(np.diff(record[name][ok])):
            continue
        try:
            lag = estimate_lag(sim[ok], record[name][ok], record.dt_s, MAX_LAG_S)
        except ValueError:
            continue
        return lag, name
    return None, None


def overlay_view(record: Record, controller, params, align: bool = True) -> dict:
    """``{"figure", "rows", "caption"}``: the record over the design's simulated run.

    ``rows``: ``[{"channel", "unit", "rms_error", "rms_record", "relative"}]``; the caption
    names the scenario's run, the lag found and whether it was applied.
    """
    key, _ = clean_controller(controller)
    params, _ = clean_params(params)
    scen = scenario_from_params(params)
    res = simulate(controller_from_params(key, params), **scen.kwargs())
    lag, lag_channel = _lag(record, res)
    rec = record.shifted(lag) if align and lag is not None else record
    errors = compare(rec, res)
    panels, rows = [], []
    for e in errors:
        unit = CHANNELS[e.name]
        panels.append(dict(label=LABELS[e.name], unit=unit, t_sim=res.t,
                           y_sim=simulated_channel(res, e.name), t_rec=rec.t, y_rec=rec[e.name],
                           rms=e.rms_error))
        rows.append(dict(channel=e.name, unit=unit, rms_error=e.rms_error,
                         rms_record=e.rms_record, relative=e.relative))
    if lag is None:
        lag_text = "no lag estimate (no channel overlaps the run)"
    else:
        lag_text = (f"lag of the record behind the run {1e3 * lag:+.1f} ms (cross-correlation "
                    f"of {LABELS[lag_channel]}), "
                    + ("applied" if align else "not applied"))
    t0, t1 = float(rec.t[0]), float(rec.t[-1])
    if not errors:
        caption = (f"The record ({t0:.3g} to {t1:.3g} s) does not overlap the simulated "
                   f"{res.t[-1] + res.dt_s:.3g} s run; nothing to compare.")
    else:
        caption = (f"{record.source or 'record'}: {record.t.size} samples at "
                   f"{1.0 / record.dt_s:.4g} Hz, channels {', '.join(record.names)}; compared "
                   f"with the current design's simulated {res.t[-1] + res.dt_s:.3g} s run of "
                   f"the same scenario; {lag_text}.")
    if record.ignored:
        caption += f" Not read: {', '.join(record.ignored[:8])}."
    return {"figure": fg.record_figure(panels), "rows": rows, "caption": caption}
