"""The readout's, scorecard's and pins' html as plain JSON
(:mod:`qcar_web.ui.viewmodels.htmljson`): the
same JSON the Dash components send."""
import json

from dash import html
from plotly.io.json import to_json_plotly

from qcar_web.params import DEFAULTS
from qcar_web.ui.panels import callbacks, design_panel
from qcar_web.ui.viewmodels import views
from qcar_web.ui.viewmodels.htmljson import el


def _components_json(component) -> object:
    return json.loads(to_json_plotly(component))


def test_el_is_the_json_of_the_html_component():
    assert el("Td", "pass", className="verdict") == _components_json(
        html.Td("pass", className="verdict"))
    assert el("Li") == _components_json(html.Li())
    assert el("Tr", [el("Td", "a")], id="score-x", **{"data-pass": "true"}) == \
        _components_json(html.Tr([html.Td("a")], id="score-x", **{"data-pass": "true"}))


def test_the_readout_and_scorecard_are_plain_json_with_their_ids_and_verdicts():
    out = views.evaluate("leadlag", dict(DEFAULTS))
    kids = callbacks.readout_children(out)
    text = json.dumps(kids)                      # plain JSON: no component objects left
    assert out["headline"] in text and "readout-value" in text
    table = design_panel.scorecard_table([{"name": "n", "bound_text": "<= 1", "text": "0.5",
                                           "passed": True, "pid": "req-x"}])
    row = table["props"]["children"][1]["props"]["children"][0]
    assert row["props"]["id"] == "score-req-x" and row["props"]["data-pass"] == "true"
    assert design_panel.pin_deltas([], [])[0]["props"]["className"] == "pins-empty"
