"""The LQ servo's detail view: Kalman estimates of all four plant states and the estimator's
poles."""
import numpy as np
import pytest

from qcar_web import params as P
from qcar_web.controllers import LQServo
from qcar_web.controllers.lq import ESTIMATE_STATES, STATE_NAMES
from qcar_web.ui.plots import figures as fg
from qcar_web.ui.viewmodels import views


def test_estimate_states_are_the_plant_states_in_order():
    assert [STATE_NAMES[i] for i in ESTIMATE_STATES] == ["xs'_hat", "xus'_hat", "defl_hat",
                                                        "tire_defl_hat"]


def test_four_panels_with_their_rms_error_share():
    t = np.arange(0.0, 1.0, 1e-3)
    truth = np.stack([np.sin(2 * np.pi * (k + 1) * t) for k in range(4)], axis=1)
    est = truth * np.array([1.1, 1.0, 0.5, 3.0])
    fig = fg.estimates_figure(t, est, truth, [-1 + 2j, -1 - 2j, -3.0, -4.0])
    texts = [a["text"] for a in fig["layout"]["annotations"]]
    assert texts == ["xs': RMS error 10 % of the truth's", "xus': RMS error 0 % of the truth's",
                     "xs - xus: RMS error 50 % of the truth's",
                     "xus - xr: RMS error 200 % of the truth's"]
    title = fig["layout"]["title"]["text"]          # wrapped: lines, a subtitle in <sup>
    flat = title.replace("</sup><br><sup>", " ").replace("<br>", " ")
    assert "-1±2j, -3, -4 rad/s" in flat
    assert len(fig["data"]) == 8
    bad = fg.estimates_figure(t, est[:, :3], truth[:, :3], [])
    assert "No finite estimate" in str(bad["layout"])


@pytest.mark.parametrize("noise", ["eq16", "plant"])
def test_lq_detail_shows_every_estimate_and_the_observer_poles(noise):
    params = dict(P.DEFAULTS, **{"lq-noise": noise})
    out = views.evaluate("lq", params)
    fig = out["detail"]
    poles = LQServo(noise_input=noise).design().observer_poles
    assert f"{poles[np.argmax(poles.imag)].real:.3g}" in fig["layout"]["title"]["text"]
    shares = [float(a["text"].split("RMS error ")[1].split(" %")[0])
              for a in fig["layout"]["annotations"]]
    assert len(shares) == 4 and all(np.isfinite(shares))
    # the filter sees xs' (it is measured) far better than the tire deflection (never measured)
    assert shares[0] < shares[3]
