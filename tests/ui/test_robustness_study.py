"""The Studies tab's robustness study (pure part): Monte Carlo over the drawn beds, the share
meeting the requirements, the envelope for linear designs, progress and form refusals."""
import numpy as np

from qcar_web.ui.panels import studies_tab as T
from qcar_web.ui.viewmodels import studies as S
from qcar_web.ui.viewmodels import views
from tests.helpers import assert_finite_figure


def _store(controller="leadlag", **params):
    return {"controller": controller, "params": params}


def test_robustness_study_of_a_linear_design():
    seen = []
    view = S.execute("robustness", None, None, 60, _store(), progress=lambda d, t: seen.append(
        (d, t)), requirements=(4.5, 20.0))
    assert view["error"] is None, view
    text = " ".join(view["summary"])
    assert "60 beds" in text and "Meeting the requirements (stable, peak current <= 4.5 A, " \
                                 "attenuation >= 20 %)" in text
    assert "Worst case over the first 60 samples" in text and "phase margin" in text
    names = [tr.get("name") for tr in view["figure"]["data"]]
    assert "nominal bed" in names and "min-max over samples" in names
    assert sum(tr["type"] == "bar" for tr in view["figure"]["data"]) == 2
    assert_finite_figure(view["figure"])
    assert seen[-1] == (60, 60) and len(seen) >= 2
    # the share follows the requirements: none can draw less than 0.1 A, all meet -100 %
    # unless unstable
    strict = S.execute("robustness", None, None, 60, _store(), requirements=(0.1, 20.0))
    assert "0.1 A" in " ".join(strict["summary"]) and ": 0.0 % of the samples" in " ".join(
        strict["summary"])


def test_the_share_is_the_fraction_of_samples_meeting_it():
    _, params, _ = views.design_from_store(_store())
    r = S.run_study("robustness", 0.0, 0.0, 40, "leadlag", views.full_key(params))
    att, peak, ok = (np.array(r[k]) for k in ("attenuation_pct", "peak_current_a", "stable"))
    want = np.mean(ok & (peak <= 4.2) & (att >= 25.0))
    view = S.robustness_view(r, 4.2, 25.0)
    assert f"{100 * want:.1f} % of the samples" in view["summary"][2]


def test_nonlinear_design_has_no_envelope_and_bad_requirements_fall_back():
    view = S.execute("robustness", None, None, 20, _store("fuzzy"),
                     requirements=("abc", 1e9))
    assert view["error"] is None
    assert any("nonlinear" in s for s in view["summary"])
    assert any("Required current limit" in n for n in view["notices"])
    assert any("Required attenuation" in n for n in view["notices"])
    fig, _, _, _ = T.outputs(view)
    assert_finite_figure(fig)
    # the form: points bounded, the range row hidden, the requirements row shown
    st, _, _, n, notes = S.clean_study("robustness", None, None, 10 ** 9)
    assert n == st.max_points and notes
    assert S.form_values("robustness")[3] is True and T._robust("robustness")
    assert not T._robust("smc-eps") and not T._robust(["x"])
