"""The Data tab's pure view: decoding an upload, the overlay on the simulated run, the lag."""
import base64
import re

import numpy as np
import pytest

from qcar_web.record import RecordError, parse_csv, to_csv
from qcar_web.ui import dataview, views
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


def test_data_callbacks_do_not_follow_the_design_off_screen():
    """Off the Data tab, a design change does not reach the overlay (nor send the record):
    the page copies the store to the Data tab's only while it is shown (a clientside
    callback, assets/state_sync.js ``onTab``: tests/ui/test_state_sync.py runs it)."""
    from qcar_web.ui import create_app, ids, views

    app = create_app()
    deps = app.server.test_client().get("/_dash-dependencies").get_json()
    dep = next(d for d in deps if d["output"] == f"{ids.DATA_DESIGN}.data")
    assert dep["clientside_function"] == {"namespace": "state_sync", "function_name": "onTab"}
    assert views.client_spec()["view_tabs"][ids.DATA_DESIGN] == ids.TAB_DATA
    assert np.isfinite(dataview.MAX_UPLOAD_BYTES)
