"""The sliding mode's eps study as one view (Figs. 20-22): responses and figures against eps."""
import numpy as np

from qcar_web import params as P
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import studies as S
from qcar_web.ui.viewmodels import views


def test_eps_view_overlays_responses_and_plots_the_figures():
    res = S.run_study("smc-eps-view", 0.002, 0.009, 8, "smc", views.full_key(P.DEFAULTS))
    rows = res["rows"]
    assert [round(r["eps"], 6) for r in rows] == [round(0.001 * i, 6) for i in range(2, 10)]
    for r in rows:
        assert r["valid"] and len(r["t"]) == len(r["v"]) <= S.EPS_RESPONSE_POINTS + 2
        for k in ("fraction_on_surface", "fraction_at_limit", "hf_force_fraction"):
            assert 0.0 <= r[k] <= 1.0
    view = S.study_view(res)
    assert view["error"] is None
    assert any("Figs. 20-22's trend" in x for x in view["summary"])
    data = fg.decode(view["figure"])["data"]
    names = [d["name"] for d in data]
    assert names[:8] == [f"eps {0.001 * i:g}" for i in range(2, 10)]
    assert names[8:] == ["attenuation (%)", "on the surface (%)", "at the current cap (%)",
                         "force power > 50 Hz (%)", "switching rate (1/s, right)"]
    att = np.asarray(data[8]["y"], float)
    assert np.allclose(att, [r["attenuation_pct"] for r in rows], atol=1e-4)


def test_eps_view_lists_a_refused_eps():
    res = S.run_study("smc-eps-view", 0.002, 0.009, 2, "smc", views.full_key(P.DEFAULTS))
    res["rows"][0] = {"eps": 0.002, "valid": False, "reason": "the run diverged"}
    view = S.study_view(res)
    assert view["invalid"] == ["eps = 0.002: the run diverged"]
