import numpy as np
import pytest

from qcar_web.plant import QuarterCar, g_coefficients

EQ5_NUM = [0.435, 9.547, 29.79, 0.0]
EQ5_DEN = [1.0, 21.95, 1398.0, 1.452e4, 4.531e4]


def test_g_matches_eq5():
    num, den = g_coefficients()
    np.testing.assert_allclose(num, EQ5_NUM, rtol=2e-3, atol=1e-12)
    np.testing.assert_allclose(den, EQ5_DEN, rtol=2e-3)


def test_g_coefficients_are_g_s_own_and_fresh_per_call():
    plant = QuarterCar(ms=2.5)
    tf = plant.g()
    num, den = g_coefficients(plant)
    assert np.array_equal(num, np.asarray(tf.num[0][0], float))
    assert np.array_equal(den, np.asarray(tf.den[0][0], float))
    num[0] = 99.0                          # the caller's to change: the memo is untouched
    assert g_coefficients(plant)[0][0] == tf.num[0][0][0]
    assert not np.array_equal(g_coefficients()[1], den)   # another plant, other numbers


def test_g_zero_at_origin_is_exact():
    num, _ = g_coefficients()
    assert num[-1] == 0.0
    assert abs(QuarterCar().g()(0.0)) == 0.0


def test_g_equals_state_space_frequency_response():
    p = QuarterCar()
    for w in (1.0, 22.0, 300.0):
        s = 1j * w
        direct = (p.c_velocity @ np.linalg.solve(s * np.eye(4) - p.a, p.b_force))[0]
        assert abs(p.g()(s) - direct) < 1e-9 * abs(direct)


def test_road_input_eq3_keeps_tire_damper_term():
    assert QuarterCar().b_road[1] == pytest.approx(50.0 / 2.278)
    assert QuarterCar(road_input="eq4").b_road[1] == 0.0
    # with the soft tire most of the road forcing comes through cw: several-fold at 22 rad/s
    g3 = abs(QuarterCar().g_road()(22j))
    g4 = abs(QuarterCar(road_input="eq4").g_road()(22j))
    assert g3 / g4 > 3.0


@pytest.mark.parametrize("kw, value", [("ms", 0.0), ("ms", -1.0), ("k", float("nan")),
                                       ("cw", -5.0), ("kw", float("inf")), ("road_input", "eq5")])
def test_bad_parameters_raise(kw, value):
    with pytest.raises(ValueError, match=kw):
        QuarterCar(**{kw: value})
