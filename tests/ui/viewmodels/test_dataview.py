"""The Data tab's pure view: decoding an upload, the overlay on the simulated run, the lag."""
import base64
import re

import numpy as np
import pytest

from qcar_web.record import RecordError, parse_csv, to_csv
from qcar_web.ui.viewmodels import dataview, views
from tests.helpers import assert_finite_figure

PARAMS = {"duration": 2.0, "switch-off": 1.0}


def _upload(text: str) -> str:
    return "data:text/csv;base64," + base64.b64encode(text.encode()).decode()


def test_the_export_overlays_with_no_error():
    text = views.traces_csv("leadlag", PARAMS)
    rec = dataview.decode_upload(_upload(text), "run.csv")
    view = dataview.overlay_view(rec, "leadlag", PARAMS)
    assert {r["channel"] for r in view["rows"]} >= {"sprung_velocity", "force", "ia"}
    assert all(r["relative"] < 1e-5 for r in view["rows"])
    assert "lag of the record behind the run +0.0 ms" in view["caption"]
    names = {tr["name"] for tr in view["figure"]["data"]}
    assert names == {"simulated", "measured"}
    assert_finite_figure(view["figure"])


def test_a_delayed_record_is_realigned():
    rec = parse_csv(views.traces_csv("leadlag", PARAMS))
    late = rec.shifted(-0.025)          # the logger started 25 ms late
    keep = {"sprung_velocity": late["sprung_velocity"], "deflection": late["deflection"]}
    late = type(rec)(t=late.t, channels=keep)
    text = to_csv(late)
    aligned = dataview.overlay_view(parse_csv(text), "leadlag", PARAMS, align=True)
    raw = dataview.overlay_view(parse_csv(text), "leadlag", PARAMS, align=False)
    lag_ms = float(re.search(r"behind the run ([-+0-9.]+) ms", aligned["caption"]).group(1))
    assert lag_ms == pytest.approx(25.0, abs=1.0) and "applied" in aligned["caption"]
    err = {r["channel"]: r["rms_error"] for r in aligned["rows"]}
    err_raw = {r["channel"]: r["rms_error"] for r in raw["rows"]}
    assert err["sprung_velocity"] < 0.1 * err_raw["sprung_velocity"]


@pytest.mark.parametrize("contents, msg", [
    (None, "not a file's contents"),
    ("data:text/csv,abc", "not base64"),
    ("data:text/csv;base64,@@@", "corrupt"),
    (_upload("t,x\n0,1\n"), "no known channel"),
    ("data:text/csv;base64," + base64.b64encode(b"\xff\xfe" * 10).decode(), "not UTF-8"),
    ("data:text/csv;base64," + "A" * (dataview.MAX_UPLOAD_BYTES * 2), "over the dashboard's"),
])
def test_bad_uploads_get_one_sentence(contents, msg):
    with pytest.raises(RecordError, match=msg):
        dataview.decode_upload(contents)


def test_the_default_export_fits_and_a_kept_back_file_is_said():
    """Issue 27: the app's own default export (10 s, ~1.7 MB) and the longest (30 s) load."""
    from qcar_web.params import MAX_DASHBOARD_DURATION_S
    from qcar_web.ui.server import security

    longest = views.traces_csv("lq", {"duration": MAX_DASHBOARD_DURATION_S,
                                      "switch-off": MAX_DASHBOARD_DURATION_S / 2})
    assert len(longest.encode()) < dataview.MAX_UPLOAD_BYTES
    assert (dataview.MAX_UPLOAD_BYTES * 4) // 3 + 100_000 < security.UPDATE_BODY_BYTES
    rec = dataview.read_upload({"contents": _upload(views.traces_csv("leadlag", PARAMS)),
                                "filename": "x.csv"})
    assert rec.source == "x.csv"
    with pytest.raises(RecordError, match=r"over the dashboard's 6 MB limit.*Record.from_csv"):
        dataview.read_upload({"too_large_bytes": 7_000_000, "filename": "big.csv"})
    with pytest.raises(RecordError, match="not a file's contents"):
        dataview.read_upload("junk")


def test_the_record_figure_has_one_axis_and_one_label_per_channel():
    from qcar_web.ui.plots import figures as fg
    rec = parse_csv(views.traces_csv("leadlag", PARAMS))
    view = dataview.overlay_view(rec, "leadlag", PARAMS)
    lay = view["figure"]["layout"]
    n = len(view["rows"])
    assert len([k for k in lay if re.fullmatch(r"yaxis\d*", k)]) == n
    assert len(lay["annotations"]) == n and lay["height"] == (fg.RECORD_FRAME_PX
                                                              + n * fg.RECORD_PANEL_PX)
    assert all("RMS error" in a["text"] for a in lay["annotations"])


def test_data_callbacks_do_not_follow_the_design_off_screen():
    """Off the Data tab, a design change does not reach the overlay (nor send the record):
    the page copies the store to the Data tab's only while it is shown (a clientside
    callback, assets/state_sync.js ``onTab``: tests/ui/panels/test_state_sync.py runs it)."""
    from qcar_web.ui import create_app, ids
    from qcar_web.ui.viewmodels import views

    app = create_app()
    deps = app.server.test_client().get("/_dash-dependencies").get_json()
    dep = next(d for d in deps if d["output"] == f"{ids.DATA_DESIGN}.data")
    assert dep["clientside_function"] == {"namespace": "state_sync", "function_name": "onTab"}
    assert views.client_spec()["view_tabs"][ids.DATA_DESIGN] == ids.TAB_DATA
    assert np.isfinite(dataview.MAX_UPLOAD_BYTES)
