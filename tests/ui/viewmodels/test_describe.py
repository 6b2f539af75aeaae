"""The loop and the readout in words (qcar_web/ui/viewmodels/describe.py, issue 27)."""
import math
import re

import pytest

from qcar_web.kinds import KINDS
from qcar_web.params import clean_params
from qcar_web.ui.kinds import UI_KINDS
from qcar_web.ui.viewmodels import describe, views

LINEAR = {"pm_deg": 45.04, "gm_db": 12.31, "s_peak_db": 3.0, "loop_stable": True,
          "pm_rad_s": 31.24, "gm_rad_s": 210.0, "crossovers_rad_s": (31.24,),
          "cl_poles": ((-4.213, 31.04), (-12.5, 0.0)), "linear": True,
          "current_peak_a": 3.912}


def _out(measures, headline="63.7 %", **kw):
    return {"measures": measures, "headline": headline,
            "headline_label": "model attenuation", "warnings": [], **kw}


def test_a_linear_loop_in_words():
    text = describe.loop_description(_out(LINEAR), "lead-lag")
    assert text == ("The lead-lag loop: gain crossover at 31.2 rad/s; phase margin 45.0 degrees "
                    "at 31.2 rad/s; gain margin 12.3 dB at 210 rad/s; closed loop stable; "
                    "slowest closed-loop poles -4.21 ± 31j, -12.5 rad/s. Model attenuation "
                    "63.7 %; peak phase current 3.91 A.")


def test_no_crossover_infinite_margin_and_an_unstable_loop():
    m = dict(LINEAR, pm_deg=math.inf, pm_rad_s=None, gm_db=math.inf, gm_rad_s=None,
             crossovers_rad_s=(), loop_stable=False, cl_poles=())
    text = describe.loop_description(_out(m), "skyhook")
    assert "no gain crossover" in text and "no phase margin to measure" in text
    assert "gain margin infinite" in text and "closed loop unstable" in text
    assert "poles -" not in text


def test_a_nonlinear_controller_and_a_failed_design():
    text = describe.loop_description(_out({"linear": False, "current_peak_a": 3.5}), "fuzzy")
    assert text.startswith("The fuzzy controller is nonlinear: loop margins")
    assert "do not apply" in text and text.endswith("Model attenuation 63.7 %; peak phase "
                                                    "current 3.50 A.")
    failed = describe.loop_description(
        {"headline": "—", "warnings": ["This design cannot be built or run: no."]}, "LQ")
    assert failed == "This design cannot be built or run: no. Model attenuation —."
    assert describe.loop_description(None, "LQ").startswith("No loop analysis")


@pytest.mark.parametrize("key", list(KINDS))
def test_the_description_says_the_readouts_numbers(key):
    """Built from the evaluation the readout shows: the headline and peak current as the
    readout has them; a linear loop's phase margin as one of its margin lines."""
    p, _ = clean_params({"controller": key})
    out = views.evaluate(key, p)
    text = describe.loop_description(out, UI_KINDS[key].noun)
    assert out["headline"] in text
    assert f"peak phase current {out['measures']['current_peak_a']:.2f} A" in text
    assert any(f"peak phase current {out['measures']['current_peak_a']:.2f} A" in line
               for line in out["lines"])
    if UI_KINDS[key].kind.is_linear():
        pm = re.search(r"phase margin (\S+) degrees at (\S+) rad/s", text)
        assert pm and any(f"phase margin {pm[1]} deg at {pm[2]} rad/s" in line
                          for line in out["lines"]), (text, out["lines"])
        assert "closed-loop poles -" in text
    else:
        assert "do not apply" in text
