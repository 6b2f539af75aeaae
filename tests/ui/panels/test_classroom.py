"""The classroom's pure pieces: the link's classroom keys, the limit bands, the log marks,
the palette, the toolbar's place."""
import re

from qcar_web.params import ALL_PARAMS, DEFAULTS
from qcar_web.ui.kinds import UI_KINDS
from qcar_web.ui.panels import layout
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import state, views


def test_classroom_keys_ride_along_the_design_link():
    search = "?controller=smc&smc-epsilon=0.012&view=present&lesson=2&room=AB12cd"
    controller, params, notices = state.from_query(search)
    assert controller == "smc" and params["smc-epsilon"] == 0.012
    assert notices == []                      # not "unknown link parameters"
    keep = state.classroom_query(search)
    assert keep == [("view", "present"), ("lesson", "2"), ("room", "AB12cd")]
    q = state.to_query(controller, params, keep=keep)
    assert q.endswith("&view=present&lesson=2&room=AB12cd")
    # a design change keeps them in the address
    r = views.sync_state({"type": "param", "name": "smc-epsilon"}, search, None, "smc",
                         {**params, "smc-epsilon": 0.02}, {})
    assert "view=present" in r["search"] and "room=AB12cd" in r["search"]


def test_classroom_query_drops_what_is_not_a_short_word():
    bad = "?view=<script>&room=" + "x" * 301 + "&lesson=1%202&step=3"
    assert state.classroom_query(bad) == [("step", "3")]
    assert state.classroom_query(None) == [] and state.classroom_query("?" + "a" * 5000) == []


def test_equal_limits_are_one_band_labelled_once():
    assert [b[2] for b in fg.limit_bands(4.0, 6.0)] == ["design limit", "amplifier limit"]
    assert [b[2] for b in fg.limit_bands(6.0, 6.0)] == ["design and amplifier limit"]
    t = [0.0, 0.001, 0.002]
    fig = fg.current_figure(t, [[0, 0, 0]] * 3, 6.0, 6.0)
    texts = [a["text"] for a in fig["layout"]["annotations"]]
    assert texts == ["design and amplifier limit ±6 A"]
    assert len(fig["layout"]["shapes"]) == 2          # +6 and -6, once each


def test_log_marks_stay_readable():
    for spec in ALL_PARAMS.values():
        if spec.log:
            marks = layout._log_marks(spec)
            assert 2 <= len(marks) <= 5, (spec.id, marks)
            assert all(len(text) <= 5 for text in marks.values()), (spec.id, marks)


def test_one_palette_everywhere():
    palette = {c.lower() for c in fg.OKABE_ITO.values()}
    used = {*fg.PHASE_COLORS, *fg.COLORWAY, *(ui.color for ui in UI_KINDS.values()), fg.ROAD_COLOR,
            fg.DESIGN_LIMIT_COLOR, fg.AMP_LIMIT_COLOR}
    assert {c.lower() for c in used} <= palette
    source = open(fg.__file__, encoding="utf-8").read()
    body = source[source.index("def _finite"):]
    # no saturated colour outside the palette in the builders (greys and tints allowed)
    for hexcode in re.findall(r'"#([0-9a-fA-F]{6}|[0-9a-fA-F]{3})"', body):
        h = hexcode if len(hexcode) == 6 else "".join(c * 2 for c in hexcode)
        r, g, b = (int(h[i:i + 2], 16) for i in (0, 2, 4))
        assert max(r, g, b) - min(r, g, b) <= 0x40 or min(r, g, b) >= 0xb0, hexcode


def test_figures_leave_the_toolbar_its_strip_and_use_large_type():
    from qcar_web.ui.viewmodels.views import evaluate
    out = evaluate("leadlag", dict(DEFAULTS))
    for name in ("response", "current", "loop"):
        lay = out[name]["layout"]
        assert lay["modebar"]["orientation"] == "v"
        assert lay["margin"]["r"] >= fg.TOOLBAR_STRIP_PX
        assert lay["title"]["font"]["size"] >= 22
        assert lay["font"]["size"] >= 16 and lay["xaxis"]["tickfont"]["size"] >= 16
