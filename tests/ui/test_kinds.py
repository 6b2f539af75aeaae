"""The dashboard side of every registered kind (qcar_web.ui.kinds): each hook exercised.

Iterates the registry: a new kind appears in the Tune tab's figures, the loop views, the
pins, the compare table, the studies, the room board, the notes and the Export menu.
"""
import re

import pytest

from qcar_web.kinds import KINDS
from qcar_web.params import CONTROLLER_PARAMS, DEFAULTS
from qcar_web.ui.kinds import UI_KINDS
from qcar_web.ui.plots.loopviews import LOOP_VIEWS
from qcar_web.ui.server import rooms
from qcar_web.ui.viewmodels import designtools as dt
from qcar_web.ui.viewmodels import downloads, notes, studies, views
from tests.helpers import assert_finite_figure

KEYS = list(KINDS)


def test_every_kind_has_a_dashboard_side_and_its_own_colour():
    assert list(UI_KINDS) == KEYS
    colours = [ui.color for ui in UI_KINDS.values()]
    assert len(set(colours)) == len(colours)
    assert all(re.fullmatch(r"#[0-9A-Fa-f]{6}", c) for c in colours)
    for key, ui in UI_KINDS.items():
        assert ui.kind is KINDS[key] and ui.noun


@pytest.mark.parametrize("key", KEYS)
def test_the_tune_tab_draws_every_kind(key):
    out = views.evaluate(key, dict(DEFAULTS))
    assert out["attenuation_pct"] is not None and out["headline"].endswith("%")
    for name in ("loop", "response", "current"):
        assert_finite_figure(out[name])
    assert out["detail_shown"] and out["detail"] is not None
    assert_finite_figure(out["detail"])
    assert not [w for w in out["warnings"] if "cannot" in w or "unstable" in w]
    detail = views.detail(key, dict(DEFAULTS))
    assert detail is not None
    if KINDS[key].is_linear():
        assert out["measures"]["loop_stable"] and out["measures"]["pm_deg"] > 0


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("view", [v for v in LOOP_VIEWS if v != "bode"])
def test_every_loop_view_and_pin_ghost_of_every_kind(key, view):
    dkey = views.design_key(key, DEFAULTS)
    out = dt.loop_view(view, dkey)
    assert set(out) >= {"figure", "handles", "clicks"}
    title = str(out["figure"]["layout"].get("title", ""))
    assert "No " + view not in title
    ghost = dt.pin_ghost(view, key, dict(DEFAULTS))
    assert isinstance(ghost, list)
    assert bool(ghost) == KINDS[key].is_linear()


def test_the_skyhook_root_locus_click_sets_its_damping():
    dkey = views.design_key("skyhook", DEFAULTS)
    out = dt.loop_view("rlocus", dkey)
    curve = next(i for i, w in out["clicks"].items() if w == "sky-c")
    tr = out["figure"]["data"][curve]
    from qcar_web.ui.plots import figures as fg
    gains = fg.decode({"data": [tr], "layout": {}})["data"][0]["customdata"]
    g = float(gains[len(gains) // 2])
    click = {"points": [{"curveNumber": curve, "x": 1.0, "y": 0.0, "customdata": g}]}
    assert dt.click_to_params(click, out["clicks"], "skyhook", DEFAULTS) == \
        {"sky-c": pytest.approx(g, rel=1e-4)}


def test_compare_has_a_row_per_kind():
    rows, runs = views.compare(dict(DEFAULTS))
    assert [r["key"] for r in rows] == KEYS and len(runs) == len(KEYS)
    assert all(r["status"] == "ok" for r in rows)


@pytest.mark.parametrize("key", KEYS)
def test_room_score_notes_and_exports_of_every_kind(key):
    sc = rooms.score(key, dict(DEFAULTS), rooms.DEFAULT_CHALLENGE)
    assert sc["attenuation_pct"] is not None and sc["peak_a"] > 0
    got = notes.control_notes(key, dict(DEFAULTS))
    assert set(got) == {s.id for s in CONTROLLER_PARAMS[key]} | {"current-limit"}
    for kind in downloads.KINDS:
        f = downloads.export_download(kind, key, dict(DEFAULTS))
        assert f["content"] and key in f["filename"]


@pytest.mark.parametrize("key", KEYS)
def test_the_autotune_study_moves_only_the_kinds_own_parameters(key):
    assert studies.AUTOTUNE_PARAMS[key] == KINDS[key].autotune_params
    assert set(studies.AUTOTUNE_FULL_PARAMS[key]) <= set(KINDS[key].param_ids)


def test_the_frequency_study_covers_every_kind():
    r = studies.run_study("road-freq", 3.0, 4.0, 2, "leadlag", views.full_key(DEFAULTS))
    assert [s["key"] for s in r["series"]] == KEYS
    assert all(s["color"] == UI_KINDS[s["key"]].color for s in r["series"])
