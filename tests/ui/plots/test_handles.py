"""Draggable handle shapes and reading Plotly's relayoutData back (qcar_web.ui.plots.handles)."""
import math

import plotly.graph_objects as go
import pytest

from qcar_web.ui.plots.handles import SYMBOLS, handle_shape, moved_handles, shape_centre


def test_handle_shape_is_a_valid_pixel_sized_plotly_shape():
    for symbol in SYMBOLS:
        s = handle_shape("ll-z2", 51.31, -3.0, xref="x2", yref="y2", symbol=symbol)
        assert s["name"] == "ll-z2" and s["xref"] == "x2" and s["yref"] == "y2"
        assert (s["xanchor"], s["yanchor"]) == (51.31, -3.0)
        assert s["xsizemode"] == s["ysizemode"] == "pixel"
        go.Figure(layout={"shapes": [s]})          # plotly's validator accepts every key
    with pytest.raises(ValueError, match="symbol"):
        handle_shape("ll-z2", 1.0, 0.0, symbol="star")


def test_pixel_handle_move_reports_the_new_anchor():
    shapes = [handle_shape("ll-z1", 10.0, 0.0), {"type": "rect", "x0": 0, "x1": 1, "y0": 0,
                                                 "y1": 1},
              handle_shape("ll-p1", 100.0, 0.0)]
    moved = moved_handles({"shapes[2].xanchor": 250.0, "shapes[2].yanchor": 0.5}, shapes)
    assert moved == {"ll-p1": (250.0, 0.5)}
    # only x moved: y is the shape's old anchor
    assert moved_handles({"shapes[0].xanchor": 3.0}, shapes) == {"ll-z1": (3.0, 0.0)}


def test_data_sized_shapes_are_centred_geometrically_on_log_axes():
    old = [{"type": "circle", "name": "ll-z3", "xref": "x", "yref": "y",
            "x0": 1.0, "x1": 100.0, "y0": -1.0, "y1": 1.0}]
    relayout = {"shapes[0].x0": 10.0, "shapes[0].x1": 1000.0}
    assert moved_handles(relayout, old) == {"ll-z3": (505.0, 0.0)}
    (x, y), = moved_handles(relayout, old, log_axes={"x"}).values()
    assert math.isclose(x, 100.0) and y == 0.0     # the pixel midpoint of 10..1000 on log x
    # a resize that changes one corner only keeps the other from the old shape
    (x, _), = moved_handles({"shapes[0].x1": 10000.0}, old, log_axes={"x"}).values()
    assert math.isclose(x, 100.0)


def test_whole_shapes_list_reports_only_the_moved_named_shapes():
    old = [handle_shape("ll-z1", 5.0, 0.0), handle_shape("ll-z2", 50.0, 0.0),
           {"type": "line", "x0": 0, "x1": 1, "y0": 0, "y1": 1}]
    new = [dict(old[0]), {**old[1], "xanchor": 70.0}, dict(old[2])]
    assert moved_handles({"shapes": new}, old) == {"ll-z2": (70.0, 0.0)}


def test_whole_shape_object_and_path_shapes():
    old = [{"type": "path", "name": "g", "path": "M1,2 L3,6 Z"}]
    assert shape_centre(old[0]) == (2.0, 4.0)
    assert moved_handles({"shapes[0].path": "M11,2 L13,6 Z"}, old) == {"g": (12.0, 4.0)}
    assert moved_handles({"shapes[0]": {"path": "M0,0 L2,2 Z"}}, old) == {"g": (1.0, 1.0)}


@pytest.mark.parametrize("relayout", [
    None, [], "shapes[0].xanchor", {"xaxis.range[0]": 1.0, "autosize": True},
    {"shapes[0].xanchor": "nan"}, {"shapes[0].xanchor": float("inf")},
    {"shapes[0].xanchor": True}, {"shapes[9].xanchor": 1.0}, {"shapes[1].xanchor": 2.0},
    {"shapes": "junk"}, {"shapes": [None, 3]}, {"shapes[0]": 5},
    {"shapes[0].x0": -1.0, "shapes[0].x1": 1.0},
])
def test_junk_and_unrelated_relayouts_move_nothing(relayout):
    old = [handle_shape("ll-z1", 5.0, 0.0), {"type": "rect", "x0": 0, "x1": 1, "y0": 0, "y1": 1}]
    # a data-sized log shape whose new corners straddle zero has no log centre
    old[0] = old[0] if "shapes[0].x0" not in (relayout or {}) else {
        "type": "circle", "name": "a", "x0": 1.0, "x1": 2.0, "y0": 0.0, "y1": 1.0}
    assert moved_handles(relayout, old, log_axes={"x"}) == {}
    assert moved_handles({"shapes[0].xanchor": 1.0}, "junk") == {}
