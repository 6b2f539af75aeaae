"""The closed-form 1 kHz loop against the kernel it describes, and its poles."""
import control
import numpy as np
import pytest

import qcar_web as qw
from qcar_web.engine import discretize
from qcar_web.linearloop import closed_loop, closed_loop_poles, measurement_map
from qcar_web.loopform import MEAS_SPRUNG_POS, N_MEAS, static_gain


def test_measurement_map_picks_the_measured_states():
    cm = measurement_map()
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert (cm @ x).tolist() == [1.0, 2.0, 3.0, 5.0]      # xs', xus', xs - xus, xs


@pytest.mark.parametrize("ctrl", [qw.LeadLag(), qw.LQServo(), qw.LQServo(integrator=False)],
                         ids=["leadlag", "lq", "lq-model-a"])
def test_closed_loop_reproduces_the_kernel_in_ideal_mode(ctrl):
    plant = qw.QuarterCar()
    loop = ctrl.loop(plant, 1e-3)
    cl = closed_loop(loop, discretize(plant, 1e-3))
    road = qw.CamRoad(freq_hz=3.5)
    res = qw.run(loop, road, plant, 2.0, True, schedule=((0.0, True),))
    n = res.t.size
    _, rdot = road.profile(np.arange(n + 1) * 1e-3)
    sys = control.ss(cl.a, cl.b, cl.c, np.zeros((1, 2)), 1e-3)
    u = np.vstack([rdot[:-1], rdot[1:]])
    ref = np.ravel(control.forced_response(sys, T=res.t, U=u).outputs)
    scale = np.max(np.abs(ref))
    np.testing.assert_allclose(res.sprung_velocity, ref, rtol=0, atol=1e-9 * scale)


def test_poles_of_the_lq_loop_are_its_sampled_closed_loop_poles():
    s = qw.LQServo()
    p = closed_loop_poles(s.loop(), discretize(qw.QuarterCar()))
    assert p.size == 4 + 5 and np.all(np.abs(p) < 1.0)
    np.testing.assert_allclose(np.sort_complex(p), np.sort_complex(s.sampled_closed_loop_poles()),
                               atol=1e-12)


def test_the_position_state_is_kept_only_when_the_controller_reads_it():
    d = discretize(qw.QuarterCar())
    assert closed_loop(static_gain([-100.0, 0, 0, 0]), d).n_plant == 4
    gains = np.zeros(N_MEAS)
    gains[MEAS_SPRUNG_POS] = -10.0
    cl = closed_loop(static_gain(gains), d)
    assert cl.n_plant == 5 and cl.a.shape == (5, 5)
    # open loop: the poles are the sampled plant's, exp(s dt)
    p_open = closed_loop_poles(static_gain(np.zeros(N_MEAS)), d)
    s_plant = np.linalg.eigvals(qw.QuarterCar().a)
    np.testing.assert_allclose(np.sort_complex(p_open), np.sort_complex(np.exp(s_plant * 1e-3)),
                               atol=1e-12)
