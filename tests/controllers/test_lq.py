"""LQ servo with integrator + Kalman filter (thesis III.B, eqs. 7-19; MODEL.md §4)."""
import math

import numpy as np
import pytest
import scipy.linalg as sla

from qcar_web.controllers.lq import (
    STATE_NAMES,
    TIRE_DEFLECTION_STATE,
    LQServo,
    augmented,
    pbh_uncontrollable,
)
from qcar_web.loopform import N_MEAS
from qcar_web.plant import QuarterCar

DT = 1e-3
EQ15 = np.array([0.0013, 147.58, -25.7212, 0.0, 272.5471])
EQ19 = np.array([46.9286, 41.9643, -1.6644, -28.9742])
EQ18 = np.array([[0.0005, 0.0004, 0, -0.0003], [0.0004, 0.0012, 0, -0.0008],
                 [0, 0, 0, 0], [-0.0003, -0.0008, 0, 0.0007]])
EQ14 = np.array([[1.1078, 0, 0, -1.1078, -1.1078], [0, 0, 0, -0.0003, 0],
                 [0, 0, 0, -0.0003, 0], [-1.1078, -0.0003, -0.0003, 1.1190, 1.1104],
                 [-1.1078, 0, 0, 1.1104, 1.1102]])


#: "Agrees to four significant digits" as a tolerance (not as equality after rounding, which
#: a last-bit difference between BLAS builds could flip at a rounding boundary).
SIG4_RTOL = 5e-4
#: Half a unit in the last printed place of eqs. (18), (19) (four decimals).
PRINTED_4DP_ATOL = 5e-5


def zoh(a, b, dt):
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = sla.expm(big * dt)
    return e[:n, :n], e[:n, n:]


def closed_loop(plant, lf):
    """Plant ZOH at lf.dt_s + LoopForm, perfect measurements m = [xs', xus', xs-xus, (xs)]."""
    ad, bd = zoh(plant.a, plant.b_force.reshape(4, 1), lf.dt_s)
    assert np.all(lf.dc[:, 3] == 0)  # xs is not a plant state; the LQ servo must not use it
    cm = np.zeros((N_MEAS, 4))
    cm[:3, :3] = np.eye(3)
    ku, kx = lf.dc[0] @ cm, lf.cc[0]
    top = np.hstack([ad + bd @ ku[None], bd @ kx[None]])
    bot = np.hstack([lf.bc @ cm + np.outer(lf.bu, ku), lf.ac + np.outer(lf.bu, kx)])
    return np.vstack([top, bot])


def simulate(plant, lf, t_end, xp0, xc0, road_amp=0.0, road_hz=3.5):
    """Kernel-order simulation; returns true tire deflection and its estimate per sample."""
    ad, bd = zoh(plant.a, np.column_stack([plant.b_force, plant.b_road]), DT)
    xp, xc = np.array(xp0, float), np.array(xc0, float)
    n = round(t_end / DT)
    true, est = np.empty(n), np.empty(n)
    for i in range(n):
        t = i * DT
        m = np.array([xp[0], xp[1], xp[2], 0.0])
        u = lf.cc[0] @ xc + lf.dc[0] @ m
        true[i], est[i] = xp[3], xc[TIRE_DEFLECTION_STATE]
        xr_dot = road_amp * 2 * np.pi * road_hz * np.cos(2 * np.pi * road_hz * t)
        xp = ad @ xp + bd @ np.array([u, xr_dot])
        xc = lf.ac @ xc + lf.bc @ m + lf.bu * u
    return true, est


# --- eq. (15), (14): the CARE ---------------------------------------------------------------
def test_eq15_gy_gr_to_four_significant_digits_gi_near_zero():
    g = LQServo().gains()
    np.testing.assert_allclose(g[[1, 2, 4]], EQ15[[1, 2, 4]], rtol=SIG4_RTOL)
    assert abs(g[0]) < 2e-3      # Gi: thesis 0.0013
    assert abs(g[3]) < 1e-3      # thesis prints 0


def _care_residual(k, a, b, q, r):
    """Relative residual of ``A'K + KA - K B R^-1 B'K + Q = 0``."""
    res = a.T @ k + k @ a - k @ b @ np.linalg.solve(r, b.T) @ k + q
    return np.abs(res).max() / max(1.0, np.abs(k).max(), np.abs(q).max())


def _is_stabilizing_care_solution(k, a, b, q, r, rtol=1e-8):
    """True iff ``k`` solves the CARE and ``A - B R^-1 B' K`` is Hurwitz (with margin)."""
    if k is None or k.shape != a.shape or not np.all(np.isfinite(k)):
        return False
    a_cl = a - b @ np.linalg.solve(r, b.T) @ k
    margin = rtol * max(1.0, np.linalg.norm(a_cl, 2))
    return _care_residual(k, a, b, q, r) < rtol and np.linalg.eigvals(a_cl).real.max() < -margin


def test_pbh_detects_uncontrollable_integrator_for_default_design():
    plant = QuarterCar()
    d = LQServo().design(plant)
    assert d.integrator_uncontrollable
    assert d.uncontrollable_modes.size == 1 and abs(d.uncontrollable_modes[0]) < 1e-9
    # z' = -xs' makes z + xs = z + (xs - xus) + (xus - xr) conserved: the left null direction
    # [1, 0, 0, 1, 1]/sqrt(3) of [A0, B0] (compared up to sign: a direction has none)
    w = np.real(d.uncontrollable_directions[0])
    expected = np.array([1, 0, 0, 1, 1]) / 3**0.5
    assert abs(w @ expected) == pytest.approx(1.0, abs=1e-8)
    a0, b0 = augmented(plant, 0.0)
    assert np.abs(expected @ a0).max() < 1e-12 and np.abs(expected @ b0).max() < 1e-12
    assert any("uncontrollable" in n for n in LQServo().design_notes(plant))
    # the leaky model the design uses passes PBH (controllable, if weakly)
    a, b = augmented(plant, LQServo().leak_rad_s)
    assert pbh_uncontrollable(a, b)[0].size == 0


def test_pure_integrator_model_has_no_stabilizing_care_solution():
    """Whatever the solver does on the pure-integrator model (raise, or return some matrix,
    depending on the BLAS/LAPACK underneath), nothing it returns is a stabilizing solution:
    ``w' (A0 - B0 G) = 0`` for every gain ``G``, so the mode at s = 0 stays put."""
    plant = QuarterCar()
    a0, b0 = augmented(plant, 0.0)
    q, r = np.diag(LQServo().q), np.array([[LQServo().r]])
    w = np.array([1, 0, 0, 1, 1]) / 3**0.5
    # any feedback at all, including the design's own gains, keeps an eigenvalue at 0
    rng = np.random.default_rng(10)
    for g in [LQServo().gains(plant), *rng.normal(0.0, 100.0, (5, 5))]:
        a_cl = a0 - b0 @ g.reshape(1, 5)
        assert np.abs(w @ a_cl).max() < 1e-12 * max(1.0, np.abs(g).max())
        assert np.min(np.abs(np.linalg.eigvals(a_cl))) < 1e-8 * max(1.0, np.linalg.norm(a_cl, 2))
    try:
        k = sla.solve_continuous_are(a0, b0, q, r)
    except (np.linalg.LinAlgError, ValueError):
        k = None   # this LAPACK says so outright; another may hand back a matrix instead
    assert not _is_stabilizing_care_solution(k, a0, b0, q, r)
    # a matrix a solver might return: the leak -> 0 limit solves the residual nearly, yet
    # leaves the closed-loop eigenvalue at 0, so it is refused
    assert not _is_stabilizing_care_solution(LQServo(leak_rad_s=0.0).care(plant), a0, b0, q, r)
    # the check itself accepts a real stabilizing solution: the leaky model's
    a, b = augmented(plant, LQServo().leak_rad_s)
    assert _is_stabilizing_care_solution(LQServo().care(plant), a, b, q, r)


def test_care_solution_vs_eq14():
    plant = QuarterCar()
    s = LQServo()
    k = s.care(plant)
    a, b = augmented(plant, s.leak_rad_s)
    q = np.diag(s.q)
    res = -k @ a - a.T @ k - q + k @ b @ b.T @ k / s.r
    assert np.abs(res).max() < 1e-8 * np.abs(k).max()
    np.testing.assert_allclose((b.T @ k)[0] / s.r, s.gains(plant), rtol=1e-12)
    # eq. (14) is not a CARE solution of eq. (10) and does not give eq. (15) ...
    a0, b0 = augmented(plant, 0.0)
    res14 = -EQ14 @ a0 - a0.T @ EQ14 - q + EQ14 @ b0 @ b0.T @ EQ14 / s.r
    assert np.abs(res14).max() > 100
    assert np.abs((b0.T @ EQ14)[0] / s.r - EQ15).max() > 100
    # ... its dominant rank-one part is the uncontrollable direction (z sign flipped)
    w = LQServo().design(plant).uncontrollable_directions[0]
    np.testing.assert_allclose(np.abs(EQ14[0] / EQ14[0, 0]), np.abs(w / w[0]), atol=1e-12)


def test_leak_only_regularizes():
    g1 = LQServo(leak_rad_s=1e-4).gains()
    g2 = LQServo(leak_rad_s=0.1).gains()
    np.testing.assert_allclose(g1[1:], g2[1:], rtol=1e-6, atol=1e-6)
    d = LQServo(leak_rad_s=0.1).design()
    assert np.min(np.abs(d.state_feedback_poles + 0.1)) < 1e-6  # the mode sits at -leak


def test_zero_leak_does_not_crash_and_reports_marginal_loop():
    s = LQServo(leak_rad_s=0.0)
    g = s.gains()
    np.testing.assert_allclose(g[[1, 4]], EQ15[[1, 4]], rtol=SIG4_RTOL)
    assert any("marginally stable" in n for n in s.design_notes())
    bad = s.unstable_poles()["sampled_loop"]
    assert bad.size == 1 and abs(bad[0] - 1) < 1e-9


def test_model_a_vs_b_gains():
    ga = LQServo(integrator=False).gains()
    gb = LQServo().gains()
    assert ga[0] == 0.0 and gb[0] != 0.0
    np.testing.assert_allclose(ga[[1, 2, 4]], gb[[1, 2, 4]], rtol=1e-5)
    assert LQServo(integrator=False).care().shape == (4, 4)
    assert LQServo().care().shape == (5, 5)
    # a heavier integrator weight must change the model-b gains, not model a's
    gb2 = LQServo(q=(100.0, 170, 0.01, 0.01, 0.01)).gains()
    ga2 = LQServo(q=(100.0, 170, 0.01, 0.01, 0.01), integrator=False).gains()
    np.testing.assert_allclose(ga2, ga, rtol=1e-12)
    assert abs(gb2[0]) > 10 * abs(gb[0])


# --- eqs. (18), (19): the Kalman filter ----------------------------------------------------
def test_eq19_kalman_gain_and_eq18_p():
    d = LQServo().design()
    assert d.kalman_gain.shape == (4,) and d.kalman_p.shape == (4, 4)
    np.testing.assert_allclose(d.kalman_gain, EQ19, rtol=0, atol=PRINTED_4DP_ATOL)
    np.testing.assert_allclose(d.kalman_p, EQ18, rtol=0, atol=PRINTED_4DP_ATOL)
    np.testing.assert_allclose(d.kalman_p, d.kalman_p.T, rtol=0, atol=1e-15)
    assert np.all(d.observer_poles.real < 0)


def test_zero_process_noise_gives_zero_gain():
    d = LQServo(xi=0.0).design()
    assert np.abs(d.kalman_gain).max() < 1e-9 and np.abs(d.kalman_p).max() < 1e-12


# --- Fig. 12: loop transfer functions ------------------------------------------------------
def test_loop_tfs_crossover_and_return_difference():
    s, plant = LQServo(), QuarterCar()
    w = np.logspace(-3, 4, 4000)
    mags = {}
    for model in ("a", "b"):
        lt = s.loop_tf(plant, model)
        resp = np.asarray(lt(1j * w)).ravel()
        mags[model] = np.abs(resp)
        # LQ return-difference inequality |1 + L(jw)| >= 1 (infinite GM, >= 60 deg PM)
        assert np.min(np.abs(1 + resp)) >= 1 - 1e-6
        cross = w[np.nonzero(np.diff(np.sign(np.abs(resp) - 1)))[0]]
        assert cross.size == 2, cross
        assert 8 < cross[0] < 15 and 60 < cross[1] < 120, cross   # bandwidth ~[10, 80] rad/s
        assert abs(complex(lt(22j))) > 1.5  # loop gain high at the 3.5 Hz operating point
    # the models differ only at low frequency (|Gi| tiny)
    hi = w > 1
    np.testing.assert_allclose(mags["a"][hi], mags["b"][hi], rtol=1e-3)


# --- the sampled controller ----------------------------------------------------------------
@pytest.mark.parametrize("integrator", [True, False])
def test_sampled_closed_loop_stable(integrator):
    plant = QuarterCar()
    lf = LQServo(integrator=integrator).loop(plant, dt_s=DT)
    assert lf.n_states == 5 and lf.state_names == STATE_NAMES
    assert STATE_NAMES[TIRE_DEFLECTION_STATE] == "tire_defl_hat"
    poles = np.linalg.eigvals(closed_loop(plant, lf))
    assert np.max(np.abs(poles)) < 1.0
    np.testing.assert_allclose(np.sort_complex(poles),
                               np.sort_complex(LQServo(integrator=integrator)
                                               .sampled_closed_loop_poles(plant, DT)), atol=1e-9)
    assert all(v.size == 0 for v in LQServo(integrator=integrator).unstable_poles(plant).values())


@pytest.mark.parametrize("dt, rtol", [(1e-5, 0.01), (1e-3, 0.25)])
def test_sampled_loop_poles_approach_separation_poles(dt, rtol):
    """Sampled poles -> eig(A - BG) U eig(Ap - HC) (separation) as dt -> 0.

    At 1 kHz the two close real state-feedback poles (-53.6, -34.9 rad/s) are sensitive and
    move by up to ~20 % (to about -64 and -31 rad/s); the rest stay within a few %.
    """
    plant = QuarterCar()
    s = LQServo()
    d = s.design(plant)
    z = np.linalg.eigvals(closed_loop(plant, s.loop(plant, dt)))
    s_poles = np.log(z.astype(complex)) / dt
    expected = np.concatenate([d.state_feedback_poles, d.observer_poles])
    for p in expected:
        assert np.min(np.abs(s_poles - p)) < rtol * abs(p) + 1e-6, p


def test_kalman_estimate_converges_without_road():
    plant, s = QuarterCar(), LQServo()
    lf = s.loop(plant, DT)
    true, est = simulate(plant, lf, 3.0, xp0=[0.1, -0.05, 0.01, 0.005], xc0=np.zeros(5))
    err = np.abs(est - true)
    assert err[0] == pytest.approx(0.005)
    assert err[int(2.0 / DT):].max() < 1e-4 * 0.005
    assert err[int(2.0 / DT):].max() < 1e-2 * err[int(1.0 / DT):int(1.1 / DT)].max()


def test_kalman_estimate_under_3p5hz_road():
    """The filter forgets a wrong initial estimate; the rest is the road it cannot see."""
    plant, s = QuarterCar(), LQServo()
    lf = s.loop(plant, DT)
    xc_wrong = np.zeros(5)
    xc_wrong[TIRE_DEFLECTION_STATE] = 0.02
    true, est = simulate(plant, lf, 6.0, np.zeros(4), np.zeros(5), road_amp=0.03)
    true2, est2 = simulate(plant, lf, 6.0, np.zeros(4), xc_wrong, road_amp=0.03)
    late = slice(int(3.0 / DT), None)
    # converges onto the same trajectory whatever the initial estimate
    assert np.abs(est2 - est)[late].max() < 1e-4 * 0.02
    assert np.abs(true2 - true)[late].max() < 1e-4 * 0.02
    # steady estimation error = the road through the error dynamics (sI - (A - H C))^-1 Bd
    h = s.design(plant).kalman_gain
    ae = plant.a - np.outer(h, [1, 0, 0, 0])
    w = 2 * np.pi * 3.5
    e_amp = abs(np.linalg.solve(1j * w * np.eye(4) - ae, plant.b_road)[3]) * 0.03 * w
    err = (est - true)[late]
    assert 0.5 * (err.max() - err.min()) == pytest.approx(e_amp, rel=0.03)
    assert np.all(np.isfinite(true)) and np.abs(true).max() < 0.2


def test_plant_noise_input_estimates_eq3_road_better():
    """With the eq. (3) road, a filter whose noise enters like the road tracks far better."""
    plant = QuarterCar()
    late = slice(int(3.0 / DT), None)
    errs = {}
    for ni in ("eq16", "plant"):
        true, est = simulate(plant, LQServo(noise_input=ni).loop(plant, DT), 5.0, np.zeros(4),
                             np.zeros(5), road_amp=0.03)
        errs[ni] = np.ptp((est - true)[late]) / np.ptp(true[late])
    assert errs["eq16"] > 3.0          # eq. (16) filter: error several times the truth
    assert errs["plant"] < errs["eq16"] / 5
    assert LQServo(noise_input="plant").unstable_poles(plant)["sampled_loop"].size == 0


# --- validation ----------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, word", [
    ({"r": 0.0}, "r "), ({"r": -1.0}, "r "), ({"r": math.nan}, "r "),
    ({"q": (0.01, -170, 0.01, 0.01, 0.01)}, "semi-definite"),
    ({"q": (0.01, math.inf, 0.01, 0.01, 0.01)}, "q[1]"),
    ({"q": (1.0, 2.0)}, "5"),
    ({"theta": 0.0}, "theta"), ({"theta": -1e-5}, "theta"),
    ({"xi": -0.01}, "xi"), ({"xi": math.inf}, "xi"),
    ({"leak_rad_s": -0.1}, "leak"), ({"integrator": "yes"}, "integrator"),
    ({"noise_input": "road"}, "noise_input"),
])
def test_invalid_parameters_raise(kwargs, word):
    with pytest.raises(ValueError, match=word.replace("[", r"\[").replace("]", r"\]")):
        LQServo(**kwargs)


def test_bad_model_and_dt():
    with pytest.raises(ValueError, match="model"):
        LQServo().loop_tf(QuarterCar(), "c")
    with pytest.raises(ValueError, match="dt_s"):
        LQServo().loop(QuarterCar(), dt_s=0.0)


def test_the_plant_only_parts_of_a_design_are_shared_across_weight_changes():
    """The PBH test on eq. (10) and the Kalman filter depend on the plant and the noise model,
    not on Q and R: two designs differing in their weights share them (read-only), and they
    are what the FARE and PBH give computed afresh."""
    from qcar_web.controllers import lq

    plant = QuarterCar()
    a, b = LQServo(q=(1.0, 2e3, 1e3, 1.0, 1e2)), LQServo(r=0.05)
    assert lq._kalman(plant, a.xi, a.theta, a.noise_input) is lq._kalman(
        plant, b.xi, b.theta, b.noise_input)
    h, p, poles = lq._kalman(plant, a.xi, a.theta, a.noise_input)
    assert not (h.flags.writeable or p.flags.writeable or poles.flags.writeable)
    for servo in (a, b):
        d = servo.design(plant)
        assert np.array_equal(d.kalman_gain, h) and np.array_equal(d.kalman_p, p)
        assert d.kalman_gain.flags.writeable is False
    c = plant.c_velocity
    fresh = sla.solve_continuous_are(plant.a.T, c.T, a.xi * np.outer([0, 0, 0, -1],
                                                                      [0, 0, 0, -1]),
                                     np.array([[a.theta]]))
    assert np.allclose(p, fresh, rtol=1e-9, atol=1e-15)
    other = LQServo(theta=1e-7).design(plant).kalman_gain     # another noise model
    assert not np.allclose(other, h)
    vals, dirs, unc = lq._integrator_pbh(plant)
    ref_vals, ref_dirs = pbh_uncontrollable(*augmented(plant, 0.0))
    assert unc and np.array_equal(vals, ref_vals) and np.array_equal(dirs, ref_dirs)
    assert not vals.flags.writeable
