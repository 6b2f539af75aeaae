"""The keyboard shortcuts dialog lists only keys that work (qcar_web/ui/viewmodels/shortcuts.py)."""
from pathlib import Path

from qcar_web.ui.viewmodels import shortcuts

ASSETS = Path(__file__).resolve().parents[3] / "assets"


def test_every_listed_key_is_handled_by_the_script_it_names():
    for s in shortcuts.SHORTCUTS:
        if s.script is None:
            assert not s.handled, s
            continue
        src = (ASSETS / s.script).read_text(encoding="utf-8")
        for key in s.handled:
            # a string literal, a property read (ev.shiftKey) or an object key ({Home: ...})
            assert any(f in src for f in (f'"{key}"', f".{key}", f"{key}:")), (
                s.keys, s.script, key)


def test_the_dialog_has_a_row_per_shortcut_a_title_and_a_close_button():
    d = shortcuts.dialog().to_plotly_json()
    assert d["props"]["aria-labelledby"] == d["props"]["children"][0].id
    table = d["props"]["children"][1]
    rows = table.children[1].children
    assert len(rows) == len(shortcuts.SHORTCUTS)
    assert [r.children[0].children.children for r in rows] == [
        s.keys for s in shortcuts.SHORTCUTS]
    assert d["props"]["children"][2].children == "Close"
