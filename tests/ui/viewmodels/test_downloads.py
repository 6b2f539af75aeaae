"""The Export menu's files: named for the design, holding what qcar_web.export makes of it,
served by one callback (through the app, as the renderer asks) that says why it cannot."""
from __future__ import annotations

import base64
import io
import re
import zipfile

import pytest

from qcar_web import export
from qcar_web.params import DEFAULTS, controller_from_params, scenario_from_params
from qcar_web.ui import ids
from qcar_web.ui.server.dashreq import discover
from qcar_web.ui.viewmodels import downloads, state
from tests.helpers import dash_test_client, post_update

LINK_PARAMS = {**DEFAULTS, "ll-gain": 9.5, "road-freq": 4.0}


@pytest.mark.parametrize("controller", ["leadlag", "lq", "fuzzy", "smc"])
def test_every_file_is_named_for_the_design_and_holds_its_export(controller):
    ctrl = controller_from_params(controller, LINK_PARAMS)
    scen = scenario_from_params(LINK_PARAMS)
    h = state.design_hash(controller, LINK_PARAMS)
    got = {kind: downloads.export_download(kind, controller, LINK_PARAMS)
           for kind in downloads.KINDS}
    assert got["python"]["filename"] == f"qcar-{controller}-{h}.py"
    assert got["notebook"]["filename"] == f"qcar-{controller}-{h}-notebook.py"
    assert got["matlab"]["filename"] == f"qcar_{controller}_{h}.m"
    assert re.fullmatch(r"[A-Za-z]\w*\.m", got["matlab"]["filename"])  # runnable by name
    assert got["c"]["filename"] == f"qcar-{controller}-{h}-c.zip"
    assert got["python"]["content"] == export.python_script(ctrl, scen)
    assert got["notebook"]["content"] == export.notebook_script(ctrl, scen)
    assert got["matlab"]["content"] == export.matlab_script(ctrl, scen)
    assert got["c"]["base64"] is True and got["c"]["type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(base64.b64decode(got["c"]["content"]))) as zf:
        assert {n: zf.read(n).decode() for n in zf.namelist()} == export.c_source(ctrl)
    # another design, other names; the same design, the same bytes
    other = downloads.export_download("c", controller, {**LINK_PARAMS, "duration": 8.0})
    assert other["filename"] != got["c"]["filename"]
    assert downloads.export_download("c", controller, LINK_PARAMS) == got["c"]


def test_the_scripts_carry_the_design_and_the_scenario():
    text = downloads.export_download("python", "leadlag", LINK_PARAMS)["content"]
    assert "GAIN_N_S_PER_M = 9.5" in text and "CAM_FREQ_HZ = 4.0" in text


def test_refusals_are_sentences():
    with pytest.raises(ValueError, match="unknown export"):
        downloads.export_download("exe", "leadlag", DEFAULTS)
    with pytest.raises(ValueError, match="unknown export"):
        downloads.file_name("exe", "leadlag", DEFAULTS)
    # junk is cleaned like everywhere else: it still exports the cleaned design
    out = downloads.export_download("matlab", "nope", {"ll-gain": "abc"})
    assert out["filename"].startswith("qcar_leadlag_")


@pytest.fixture(scope="module")
def client(isolated_env):
    return dash_test_client()


def _export_cb(client):
    return next(cb for cb in discover(client) if ids.DOWNLOAD_EXPORT in cb.output)


@pytest.mark.parametrize("button, kind", [(b, k) for b, (k, _, _) in downloads.EXPORTS.items()])
def test_the_callback_downloads_the_clicked_file(client, button, kind):
    store = {"controller": "smc", "params": {**DEFAULTS, "smc-w1": 250.0}}
    body = _export_cb(client).body({f"{button}.n_clicks": 1, "design-store.data": store},
                                   changed=f"{button}.n_clicks")
    out = post_update(client, body)
    assert out[ids.DOWNLOAD_EXPORT]["data"] == downloads.export_download(kind, "smc",
                                                                         store["params"])
    assert out[ids.EXPORT_STATUS]["children"] == ""


def test_the_callback_says_why_a_design_cannot_be_exported(client, monkeypatch):
    def refuse(*_a, **_k):
        raise ValueError("the Riccati equation has no stabilizing solution")

    monkeypatch.setattr(export, "c_source", refuse)
    body = _export_cb(client).body({f"{ids.EXPORT_C}.n_clicks": 1,
                                    "design-store.data": {"controller": "lq", "params": {}}},
                                   changed=f"{ids.EXPORT_C}.n_clicks")
    out = post_update(client, body)
    assert ids.DOWNLOAD_EXPORT not in out
    assert out[ids.EXPORT_STATUS]["children"] == (
        "No C controller (.zip) for this design: the Riccati equation has no stabilizing "
        "solution")
