"""The sampled plant and the kernel against independent references (SciPy, python-control)."""
import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from qcar_web import engine
from qcar_web.actuator import Actuator, drive, forward_park, inverse_park
from qcar_web.engine import discretize
from qcar_web.kinds import CONTROLLERS
from qcar_web.loopform import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    GUARD_SIGN,
    STAGE_LINEAR,
    STAGE_SWITCH,
    STAGE_TABLE,
    static_gain,
)
from qcar_web.plant import QuarterCar
from qcar_web.road import CamRoad
from qcar_web.sensors import Sensors
from qcar_web.simulation import closed_loop_poles, run, simulate


def _solve_ivp_open_loop(freq_hz, duration_s=8.0, plant=None, a_m=0.03):
    """Eqs. (2)-(3) in positions, integrated by SciPy; returns t and xs'."""
    plant = plant or QuarterCar()
    ms, mus, k, cw, kw = plant.ms, plant.mus, plant.k, plant.cw, plant.kw
    w = 2 * np.pi * freq_hz

    def rhs(t, y):
        xs, xus, vs, vus = y
        xr, vr = a_m * np.sin(w * t), a_m * w * np.cos(w * t)
        return [vs, vus, -k * (xs - xus) / ms,
                (k * (xs - xus) - kw * (xus - xr) - cw * (vus - vr)) / mus]

    t = np.arange(int(duration_s * 1000)) * 1e-3
    sol = solve_ivp(rhs, (0, t[-1]), [0, 0, 0, 0], t_eval=t, rtol=1e-10, atol=1e-12,
                    method="DOP853")
    return t, sol.y[2]


@pytest.mark.parametrize("freq_hz", [3.5, 4.0, 5.0])
def test_open_loop_matches_solve_ivp(freq_hz):
    t, vs_ref = _solve_ivp_open_loop(freq_hz)
    res = simulate(None, road=CamRoad(freq_hz=freq_hz), duration_s=8.0, ideal=True)
    steady = t > 4.0
    p2p_ref = np.ptp(vs_ref[steady])
    p2p = np.ptp(res.sprung_velocity[steady])
    assert p2p == pytest.approx(p2p_ref, rel=0.005)
    # and sample by sample, not only the envelope
    assert np.max(np.abs(res.sprung_velocity - vs_ref)) < 1e-3 * p2p_ref


def test_open_loop_p2p_in_thesis_range():
    """Section IV measured 0.88-1.0 m/s open loop at 3.5 Hz; eq. (3) road input gives ~1 m/s."""
    res = simulate(None, duration_s=8.0, ideal=True)
    assert 0.85 < np.ptp(res.sprung_velocity[4000:]) < 1.15


def test_eq4_as_printed_responds_several_fold_less():
    a = simulate(None, duration_s=6.0, ideal=True).sprung_velocity[3000:]
    b = simulate(None, plant=QuarterCar(road_input="eq4"), duration_s=6.0,
                 ideal=True).sprung_velocity[3000:]
    assert np.ptp(a) / np.ptp(b) > 3.0


def test_discretization_exact_against_python_control():
    p = QuarterCar()
    d = discretize(p, 1e-3)
    sysd = control.c2d(control.ss(p.a, p.b_force.reshape(4, 1), np.eye(4), 0), 1e-3, "zoh")
    np.testing.assert_allclose(d.phi[:4, :4], sysd.A, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(d.gam_f[:4], sysd.B[:, 0], rtol=1e-10, atol=1e-14)


def test_linear_loop_matches_forced_response():
    """A static velocity feedback u = -K xs' in the kernel equals python-control's simulation
    of the same sampled closed loop (ideal mode, ZOH force, exact road hold)."""
    kgain = 20.0
    p = QuarterCar()
    loop = static_gain([-kgain, 0, 0, 0])
    res = run(loop, CamRoad(), p, duration_s=3.0, ideal=True, schedule=((0.0, True),))
    d = discretize(p, 1e-3)
    a = d.phi[:4, :4] + np.outer(d.gam_f[:4], [-kgain, 0, 0, 0])
    # road through FOH: inputs r_k and r_{k+1}
    b = np.column_stack([d.gam_r0[:4] - d.gam_r1[:4], d.gam_r1[:4]])
    sys = control.ss(a, b, np.eye(4), np.zeros((4, 2)), 1e-3)
    t = res.t
    _, rdot = CamRoad().profile(np.arange(t.size + 1) * 1e-3)
    out = control.forced_response(sys, T=t, U=np.vstack([rdot[:-1], rdot[1:]]))
    np.testing.assert_allclose(res.state[:, :4], out.outputs.T, atol=1e-10)
    assert np.all(np.abs(closed_loop_poles(loop, d)) < 1)


def test_kernel_actuator_matches_reference_drive():
    from qcar_web.controllers.smc import SlidingMode  # saturates hard: every limit active
    res = simulate(SlidingMode(), duration_s=2.0, switch_off_s=1.5)
    act = Actuator()
    _, v, i, _ = drive(res.force_command, res.measurements[:, 2], act, limits=True)
    # the kernel (numba, fastmath) and the numpy reference round to the D/A step on different
    # code paths: a value on a half step may land one step apart; nothing more, and rarely
    step_v = act.dac_lsb_v
    step_a = step_v * np.asarray(act.amp_gains_a_per_v)
    assert np.all(np.abs(res.dac_voltages - v) <= step_v * (1 + 1e-9))
    assert np.all(np.abs(res.phase_currents - i) <= step_a * (1 + 1e-9))
    exact = np.all(np.abs(res.phase_currents - i) <= 1e-12, axis=1)
    assert np.mean(exact) > 0.999
    np.testing.assert_allclose(res.force, forward_park(res.phase_currents, res.deflection),
                               atol=1e-9)
    assert np.max(np.abs(res.phase_currents)) <= 4.0 + 1e-3


def test_unstable_static_loop_is_flagged_and_stops_finite():
    loop = static_gain([+400.0, 0, 0, 0])   # positive velocity feedback
    res = run(loop, CamRoad(), QuarterCar(), duration_s=10.0, ideal=True,
              schedule=((0.0, True),))
    assert res.unstable and res.unstable_poles.size > 0
    assert res.diverged and res.t.size < 10000
    assert np.all(np.isfinite(res.state))


# --- the kernel's stages, each on its own ------------------------------------------------------
@pytest.mark.parametrize("guard, eps, s, expected", [
    (GUARD_DEADBAND, 0.004, 0.01, 2.0 - 5.0), (GUARD_DEADBAND, 0.004, -0.01, 2.0 + 5.0),
    (GUARD_DEADBAND, 0.004, 0.004, 0.0), (GUARD_DEADBAND, 0.004, -0.002, 0.0),   # no control
    (GUARD_BOUNDARY, 0.004, 0.002, 2.0 - 5.0 * 0.5), (GUARD_BOUNDARY, 0.004, -0.1, 2.0 + 5.0),
    (GUARD_BOUNDARY, 0.0, 0.001, 2.0 - 5.0), (GUARD_BOUNDARY, 0.0, 0.0, 2.0),
    (GUARD_SIGN, 0.004, 0.001, 2.0 - 5.0), (GUARD_SIGN, 0.004, 0.0, 2.0),
])
def test_switching_stage_laws(guard, eps, s, expected):
    """Thesis guard: no force at all inside |s| <= eps; boundary layer sat(s/eps); pure sign."""
    u = engine._output_stage(2.0, s, STAGE_SWITCH, guard, 0.0, 1.0, np.zeros(1), 5.0, eps)
    assert u == pytest.approx(expected, abs=1e-12)


def test_table_stage_interpolates_and_holds_its_ends():
    y = np.array([-3.0, 0.0, 1.0, 4.0])
    x0, dx = -1.5, 1.0
    for e in (-5.0, -1.5, -1.0, 0.25, 1.5, 9.0):
        u = engine._output_stage(e, 0.0, STAGE_TABLE, 0, x0, 1.0 / dx, y, 0.0, 0.0)
        assert u == pytest.approx(np.interp(e, x0 + dx * np.arange(4), y), abs=1e-12)


def test_linear_stage_passes_the_first_pre_output():
    u = engine._output_stage(3.5, -7.0, STAGE_LINEAR, 0, 0.0, 1.0, np.zeros(1), 9.0, 1.0)
    assert u == 3.5


def test_plant_step_is_the_sampled_plant():
    d = discretize(QuarterCar())
    phi, gam, _, _ = engine.plant_kernel_arrays(d)
    rng = np.random.default_rng(1)
    x = rng.normal(size=5)
    f, fs, r0, dr = 3.0, -1.0, 0.2, 0.05
    expected = d.phi @ x + d.gam_f * f + d.gam_s * fs + d.gam_r0 * r0 + d.gam_r1 * dr
    # the kernel's split: the free step, then the force's share
    xs, ok = engine._force_step(engine._free_step(tuple(x), fs, r0, dr, phi, gam), f, gam)
    assert ok
    np.testing.assert_allclose(xs, expected, rtol=1e-12, atol=1e-15)
    for bad in (np.full(5, 2.0 * engine.DIVERGENCE_BOUND), np.full(5, np.nan)):
        assert not engine._force_step(tuple(bad), 0.0, gam)[1]


def test_actuate_ideal_follows_inverse_park_and_the_design_limit():
    act = Actuator()
    ap, kc = act.kernel_params(), engine._constants(Sensors().kernel_params(1e-3),
                                                    act.kernel_params())
    cur, volt = np.zeros((1, 3)), np.zeros((1, 3))
    for force, z in ((5.0, 0.01), (80.0, -0.02)):
        u_lim, f = engine._actuate(force, engine._commutation(z, ap), z, z, ap, kc, True, False,
                                   0, cur, volt)
        i_ref = inverse_park(force, z, act)
        scale = min(1.0, act.design_limit_a / np.max(np.abs(i_ref)))
        assert u_lim == pytest.approx(force * scale, rel=1e-12) and f == u_lim
        np.testing.assert_allclose(cur[0], i_ref * scale, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(volt[0], cur[0] / np.asarray(act.amp_gains_a_per_v),
                                   rtol=1e-12)
        assert abs(cur[0].sum()) < 1e-12 * max(1.0, np.abs(cur[0]).max())   # balanced phases


def test_commutation_table_is_the_commutation_of_every_lvdt_code():
    act, sens = Actuator(), Sensors()
    ap, sp = act.kernel_params(), sens.kernel_params(1e-3)
    table = engine.commutation_table(ap, sp)
    half = 2 ** (sens.adc_bits - 1)
    assert table.shape == (2 * half + 1, engine.N_CT) and not table.flags.writeable
    assert engine.commutation_table(ap, sp) is table                    # memoized
    kc = engine._constants(sp, ap)
    for code in (-half, -1234, -1, 0, 1, 777, half):
        row = engine._commutation(code * kc[engine._K_LVDT_STEP_M], ap)
        # the same function of the same position (fastmath may round its two inlined
        # copies apart in the last bit on another compiler or CPU)
        np.testing.assert_allclose(table[code + half], row, rtol=1e-14, atol=1e-15)
    # u_max is the command whose peak phase current is the design limit
    for code in (-900, 5, 3000):
        z = code * kc[engine._K_LVDT_STEP_M]
        u_max = table[code + half, engine.CT_U_MAX]
        assert np.max(np.abs(inverse_park(u_max, z, act))) == pytest.approx(act.design_limit_a,
                                                                            rel=1e-12)
    # a converter finer than the table's limit gets none: commutation per sample
    fine = Sensors(adc_bits=18).kernel_params(1e-3)
    assert engine.commutation_table(ap, fine).shape == (0, engine.N_CT)


@pytest.mark.parametrize("sensors", [Sensors(), Sensors(adc_bits=12), Sensors(lvdt_range_m=0.02)])
def test_a_run_is_the_same_with_the_commutation_table_or_without(sensors, monkeypatch):
    """The table holds the per-sample computation's own values: every converter code is
    the same and everything else agrees to rounding (on this machine, to the last bit)."""
    import qcar_web.simulation as sim
    calls = []
    real = engine.run_kernel
    monkeypatch.setattr(sim, "run_kernel", lambda *a: calls.append(a) or real(*a))
    for key in ("leadlag", "smc"):
        calls.clear()
        simulate(CONTROLLERS[key](), duration_s=2.0, sensors=sensors, seed=5,
                 asymmetry_n_s_per_m=40.0)
        plant, ctrl, stage, ap, sp, run_, ideal, limit, out = calls[0]
        assert run_[6].shape[0] > 0
        again = engine.new_outputs(out[0].shape[0], ctrl[0].shape[0])
        done = real(plant, ctrl, stage, ap, sp, (*run_[:6], engine.NO_COMMUTATION_TABLE), ideal,
                    limit, again)
        assert done == (out[0].shape[0], engine.STATUS_OK)
        assert np.array_equal(out[4], again[4])               # the D/A codes, every phase
        for a, b in zip(out, again, strict=True):
            scale = max(1.0, np.abs(a).max(initial=0.0))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale)


def test_sensor_noise_is_seeded_bounded_and_of_its_rms():
    a = engine.sensor_noise(3, 20_000, 0.02, 2e-5)
    assert a.shape == (20_000, engine.N_NOISE) and not a.flags.writeable
    assert np.array_equal(a, engine.sensor_noise(3, 20_000, 0.02, 2e-5))
    assert not np.array_equal(a, engine.sensor_noise(4, 20_000, 0.02, 2e-5))
    sigma = np.array([0.02, 0.02, 2e-5])
    rms = np.sqrt(np.mean(a ** 2, axis=0))
    assert np.allclose(rms, sigma, rtol=0.03)
    assert np.all(np.abs(a) <= np.sqrt(12.0) * sigma)        # Irwin-Hall of 4: +-2 sqrt 3
    # the two accelerometers' noises are independent draws
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.03


def test_sensor_noise_of_a_longer_run_starts_with_the_shorter_one():
    # one stream, drawn sample by sample: a run's noise does not depend on its length
    short, long_ = engine.sensor_noise(1, 500, 0.02, 2e-5), engine.sensor_noise(1, 900, 0.02, 2e-5)
    assert np.array_equal(short, long_[:500])


def test_zero_sigma_gives_zero_noise_in_its_column_only():
    a = engine.sensor_noise(2, 1000, 0.0, 2e-5)
    assert np.all(a[:, :2] == 0.0) and np.any(a[:, 2] != 0.0)
