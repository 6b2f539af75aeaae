"""The wide tables sit in a focusable, named region (it scrolls sideways on a phone; axe's
``scrollable-region-focusable``)."""
from qcar_web.ui.panels import callbacks, roomview
from qcar_web.ui.panels.tables import scroll_region


def _is_region(div) -> bool:
    return (div.className == "table-scroll" and div.tabIndex == "0" and div.role == "region"
            and bool(getattr(div, "aria-label")))


def test_scroll_region_is_focusable_and_named():
    div = scroll_region("x", "Some table")
    assert _is_region(div) and getattr(div, "aria-label") == "Some table"


def test_compare_data_and_room_tables_are_in_regions():
    row = {"controller": "lead-lag", "attenuation_pct": 60.0, "thesis_pct": 64.0, "peak_a": 5.2,
           "acc_rms": 0.1, "travel_mm": 37.0, "status": "ok"}
    cmp_ = callbacks.compare_table([row])
    assert _is_region(cmp_) and cmp_.children.className == "compare-table"
    dat = callbacks.data_table([{"channel": "v", "rms_error": 0.1, "rms_record": 1.0,
                                 "unit": "m/s", "relative": 0.1}])
    assert _is_region(dat) and dat.children.className == "compare-table"
    assert callbacks.data_table([]) is None
    board = roomview.board_table([{"name": "ann", "controller": "lqr", "attenuation_pct": 40.0,
                                   "peak_a": 3.0, "passed": True, "status": "ok"}],
                                 roomview.R.DEFAULT_CHALLENGE)
    assert _is_region(board[1]) and "room-table" in board[1].children.className
