"""Tests of the frequency-domain loop analysis (MODEL.md §4 figures)."""
import math
import warnings

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

import qcar_web as qw
from qcar_web import analysis as an
from qcar_web.controllers.leadlag import LeadLag
from qcar_web.plant import QuarterCar

DT = 1e-3


def _poly(tf, x):
    return np.polyval(tf.num[0][0], x) / np.polyval(tf.den[0][0], x)


def _l_cont(w):
    """Independent L(jw) = C(jw) G(jw) from the two factors."""
    return _poly(LeadLag().tf(), 1j * w) * _poly(QuarterCar().g(), 1j * w)


def _l_disc(w, dt=DT):
    """Independent sampled L: Tustin C(z) times the plant's ZOH state space (scipy)."""
    p = QuarterCar()
    ad, bd, cd, _, _ = cont2discrete((p.a, p.b_force.reshape(4, 1), p.c_velocity,
                                      np.zeros((1, 1))), dt, "zoh")
    out = []
    for wi in np.atleast_1d(w):
        z = np.exp(1j * wi * dt)
        g = (cd @ np.linalg.solve(z * np.eye(4) - ad, bd))[0, 0]
        out.append(_poly(LeadLag().discrete(dt), z) * g)
    return np.array(out)


@pytest.fixture(scope="module")
def loops():
    p, c = QuarterCar(), LeadLag()
    return an.continuous_loop(p, c), an.discrete_loop(p, c, DT)


@pytest.fixture(scope="module")
def marg(loops):
    return an.margins(loops[0]), an.margins(loops[1])


# --- the figures of MODEL.md §4 ----------------------------------------------------------
def test_continuous_margins(marg):
    m = marg[0]
    assert m.stable
    assert len(m.gain_crossovers_rad_s) == 2
    assert m.gain_crossovers_rad_s == pytest.approx([10.8, 80.8], abs=0.1)
    assert m.phase_margin_rad_s == pytest.approx(80.8, abs=0.1)
    assert m.phase_margin_deg == pytest.approx(71.0, abs=0.5)
    assert m.phase_margins_deg[1] == m.phase_margin_deg
    assert m.phase_crossovers_rad_s == () and m.gain_margin_db is None   # unbounded


def test_discrete_margins(marg):
    m = marg[1]
    assert m.stable
    assert m.omega_max_rad_s == pytest.approx(math.pi / DT)
    assert m.gain_crossovers_rad_s == pytest.approx([10.8, 80.8], abs=0.1)
    assert m.phase_margin_deg == pytest.approx(69.0, abs=0.7)
    assert m.gain_margin_db == pytest.approx(52.0, abs=0.7)
    assert 2000 < m.gain_margin_rad_s <= math.pi / DT


def test_loop_gain_at_road_frequency(loops):
    assert an.loop_gain_at(loops[0], 22.0) == pytest.approx(6.4, abs=0.1)
    assert an.loop_gain_at(loops[1], 22.0) == pytest.approx(6.4, abs=0.1)
    assert an.loop_gain_at(loops[0], 22.0) == pytest.approx(20 * np.log10(abs(_l_cont(22.0))))


def test_crossovers_check_out_on_independent_evaluation(marg):
    mc, md = marg
    assert np.allclose(np.abs(_l_cont(np.array(mc.gain_crossovers_rad_s))), 1.0, atol=1e-7)
    assert np.allclose(np.abs(_l_disc(md.gain_crossovers_rad_s)), 1.0, atol=1e-7)
    ph = np.degrees(np.angle(_l_disc(md.phase_crossovers_rad_s)))
    assert np.allclose(np.abs(ph), 180.0, atol=1e-4)
    gm = -20 * np.log10(np.abs(_l_disc(md.gain_margin_rad_s)))
    assert gm[0] == pytest.approx(md.gain_margin_db, abs=1e-6)
    pm = 180 + np.degrees(np.angle(_l_disc(md.phase_margin_rad_s)))
    assert pm[0] == pytest.approx(md.phase_margin_deg, abs=1e-6)


def test_gain_margin_is_where_the_sampled_loop_goes_unstable(marg):
    gm = marg[1].gain_margin_db
    cd = LeadLag().discrete(DT)
    for factor_db, stable in ((gm - 0.3, True), (gm + 0.3, False)):
        ld = an.discrete_loop(QuarterCar(), cd * 10 ** (factor_db / 20), DT)
        assert an.closed_loop_stable(ld) is stable
    # continuous: unbounded, a 1e4 times larger gain is still stable
    assert an.closed_loop_stable(an.continuous_loop(QuarterCar(), LeadLag(gain=12e4)))


# --- against python-control's general routine ------------------------------------------------
def _on_negative_real_axis(v, rtol=1e-6):
    """L(jw) is a genuine phase crossover: nonzero and on the negative real axis."""
    v = np.asarray(v, complex)
    return (np.abs(v) > 0) & (v.real < 0) & (np.abs(v.imag) <= rtol * np.abs(v))


def test_control_continuous_spurious_phase_crossover_at_dc(loops, marg):
    """python-control may report a phase crossover at w = 0, where L is exactly 0 (the zero
    of G at s = 0), and a negative phase margin at the lower crossover of this stable loop.
    Ours: no phase crossover at all, and the angular distance of L(j wc) from -1."""
    _, pm, _, wpc, wgc, _ = control.stability_margins(loops[0], returnall=True)
    assert _l_cont(np.array([0.0]))[0] == 0.0           # L(j0) = 0 exactly: not on -180
    assert marg[0].phase_crossovers_rad_s == ()
    # whatever control reports as phase crossovers, none is a real one (L never reaches -180)
    wpc = np.atleast_1d(np.asarray(wpc, float))
    assert not np.any(_on_negative_real_axis(_l_cont(wpc)))
    i = int(np.argmin(wgc))
    assert pm[i] < 0                                     # control: about -137.5 deg
    # ours: the angular distance of L(j wc) from -1, checked on the unit circle
    w_lo, pm_lo = marg[0].gain_crossovers_rad_s[0], marg[0].phase_margins_deg[0]
    v = _l_cont(np.array([w_lo]))[0]
    assert abs(v / abs(v) + 1.0) == pytest.approx(2 * math.sin(math.radians(pm_lo) / 2))
    assert pm_lo == pytest.approx(-pm[i], abs=0.05) and pm_lo > 90


def test_control_discrete_poly_crossings_are_checked_against_l(loops, marg):
    """control.stability_margins(method='poly') on the 1 kHz loop (as a transfer function)
    can report phase and gain crossovers that L does not have (how many depends on the
    polynomial root finder and the BLAS under it); ours are exactly where L is."""
    ld_tf = control.ss2tf(loops[1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, _, _, wpc, wgc, _ = control.stability_margins(ld_tf, returnall=True, method="poly")
    ours_pc = np.array(marg[1].phase_crossovers_rad_s)
    ours_gc = np.array(marg[1].gain_crossovers_rad_s)
    assert ours_pc.size >= 1 and ours_gc.size == 2
    assert np.all(_on_negative_real_axis(_l_disc(ours_pc), rtol=1e-6))
    np.testing.assert_allclose(np.abs(_l_disc(ours_gc)), 1.0, atol=1e-7)
    # every answer of control's that is not one of ours is no crossing of L
    extra_pc = [w for w in np.atleast_1d(wpc) if np.min(np.abs(ours_pc - w)) > 1.0]
    extra_gc = [w for w in np.atleast_1d(wgc) if np.min(np.abs(ours_gc - w)) > 1.0]
    if extra_pc:
        ph = np.degrees(np.angle(_l_disc(extra_pc)))
        assert np.all(np.abs(np.abs(ph) - 180.0) > 10.0)  # none is on the negative real axis
    if extra_gc:
        assert np.all(np.abs(np.abs(_l_disc(extra_gc)) - 1.0) > 0.05)  # none has |L| = 1


# --- building blocks ---------------------------------------------------------------------------
def test_discrete_loop_inputs_agree(loops):
    w = np.logspace(-1, 3.4, 50)
    ref = an.freq_resp(loops[1], w)
    assert np.allclose(ref, _l_disc(w), rtol=1e-7)
    c = LeadLag()
    for plant, ctrl in ((QuarterCar().g(), c), (QuarterCar(), c.discrete(DT)),
                        (QuarterCar(), c.tf())):
        assert np.allclose(an.freq_resp(an.discrete_loop(plant, ctrl, DT), w), ref, rtol=1e-6)


def test_discrete_loop_keeps_the_zero_at_dc(loops):
    w = np.array([1e-4, 1e-3])
    mag = np.abs(an.freq_resp(loops[1], w))
    assert mag[1] / mag[0] == pytest.approx(10.0, rel=1e-3)   # |L| ~ w near DC


def test_discrete_loop_rejects_mismatched_rates():
    with pytest.raises(ValueError, match=r"sampled at 0\.002 s"):
        an.discrete_loop(QuarterCar(), LeadLag().discrete(2e-3), DT)
    with pytest.raises(ValueError, match="dt_s"):
        an.discrete_loop(QuarterCar(), LeadLag(), 0.0)


def test_bode_and_grids():
    w = an.default_omega()
    assert w[0] == pytest.approx(0.1) and w[-1] == pytest.approx(1e4)
    wd = an.default_omega(DT)
    assert wd[-1] == pytest.approx(math.pi / DT)
    integ = control.tf([1.0], [1.0, 0.0])
    mag, ph = an.bode(integ, np.array([1.0, 10.0, 100.0]))
    assert np.allclose(mag, [0.0, -20.0, -40.0]) and np.allclose(ph, -90.0)
    # discrete evaluation is at z = exp(j w dt)
    cd = LeadLag().discrete(DT)
    mag, ph = an.bode(cd, wd)
    h = _poly(cd, np.exp(1j * wd * DT))
    assert np.allclose(mag, 20 * np.log10(np.abs(h)))
    assert np.allclose(np.exp(1j * np.radians(ph)), h / np.abs(h))


def test_bode_phase_unwrapped(loops):
    w = an.default_omega(DT, n=3000)
    _, ph = an.bode(loops[1], w)
    assert -180 < ph[0] <= 180
    assert np.max(np.abs(np.diff(ph))) < 20.0       # no 360-degree jumps
    assert ph[-1] < -180.0                          # the ZOH lag carries it past -180


def test_sensitivity(loops):
    w = np.array([0.01, 22.0, 80.0])
    s = an.sensitivity(loops[0], w)
    assert np.allclose(s, -20 * np.log10(np.abs(1 + _l_cont(w))))
    assert abs(s[0]) < 0.1 and s[1] < -6.0       # no effect at DC, attenuation at the road
    assert isinstance(an.sensitivity(loops[0], 22.0), float)


def test_closed_loop_poles(loops):
    lc = loops[0]
    ref = np.roots(np.polyadd(lc.den[0][0], lc.num[0][0]))
    assert np.allclose(np.sort_complex(an.closed_loop_poles(lc)), np.sort_complex(ref))
    assert an.closed_loop_stable(lc) and an.closed_loop_stable(loops[1])
    assert np.all(np.abs(an.closed_loop_poles(loops[1])) < 1)
    # positive feedback of the same loop is unstable
    assert not an.closed_loop_stable(-lc)


def test_margins_of_transfer_function_form_of_sampled_loop(loops, marg):
    """The TF form of the 1 kHz loop evaluates less precisely; the crossovers survive."""
    m = an.margins(control.ss2tf(loops[1]))
    assert len(m.gain_crossovers_rad_s) == 2
    assert m.phase_margin_deg == pytest.approx(marg[1].phase_margin_deg, abs=0.01)
    assert m.gain_margin_db == pytest.approx(marg[1].gain_margin_db, abs=0.01)


def test_no_crossing_reported_at_an_undamped_pole():
    """L = 3(s+2)/(s(s^2+1)): Im L and Re L jump through infinity at 1 rad/s, which brackets
    a sign change of the phase there; it is no crossing and must not be reported."""
    loop = control.tf([3.0, 6.0], [1.0, 0.0, 1.0, 0.0])
    m = an.margins(loop)
    assert all(abs(w - 1.0) > 1e-3 for w in m.phase_crossovers_rad_s + m.gain_crossovers_rad_s)
    v = an.freq_resp(loop, np.array(m.gain_crossovers_rad_s))
    assert m.gain_crossovers_rad_s and np.allclose(np.abs(v), 1.0, atol=1e-9)
    v = an.freq_resp(loop, np.array(m.phase_crossovers_rad_s))
    assert np.all(v.real < 0) and np.allclose(v.imag, 0.0, atol=1e-9)


# --- the current limit's ceiling ---------------------------------------------------------------
def _harmonic_p2p(force_n, road, plant):
    """Steady p2p of xs' under the cam and a periodic force sampled on one period, by harmonics
    (FFT of the force, G(j n w) per harmonic): independent of the ceiling's own matrices."""
    n = force_n.size
    w0 = 2 * np.pi * road.freq_hz
    t = np.arange(n) / (n * road.freq_hz)
    sys_f = control.ss(plant.a, plant.b_force.reshape(4, 1), plant.c_velocity, 0)
    sys_r = control.ss(plant.a, plant.b_road.reshape(4, 1), plant.c_velocity, 0)
    g = np.array([complex(sys_f(1j * w0 * m)) for m in range(n // 2 + 1)])
    g[0] = 0.0
    v_f = np.fft.irfft(g * np.fft.rfft(force_n), n=n)
    v_off = np.real(complex(sys_r(1j * w0)) * road.amplitude_m * w0 * np.exp(1j * w0 * t))
    return np.ptp(v_off + v_f), np.ptp(v_off)


def test_ceiling_waveform_checked_by_an_independent_integration():
    """The best force, applied to eqs. (2)-(3) integrated by SciPy, gives the ceiling."""
    from scipy.integrate import solve_ivp
    c = an.ceiling(n_points=128)
    p, road = QuarterCar(), qw.CamRoad()
    w, amp, period = 2 * np.pi * road.freq_hz, road.amplitude_m, 1 / road.freq_hz
    n = c.force_n.size
    assert np.all(np.abs(c.force_n) <= c.force_bound_n * (1 + 1e-9))

    def rhs(t, y, with_force):
        xs, xus, vs, vus = y
        f = c.force_n[int((t % period) / period * n) % n] if with_force else 0.0
        xr, vr = amp * np.sin(w * t), amp * w * np.cos(w * t)
        return [vs, vus, (-p.k * (xs - xus) + f) / p.ms,
                (p.k * (xs - xus) - f - p.kw * (xus - xr) - p.cw * (vus - vr)) / p.mus]

    te = np.linspace(30 * period, 36 * period, 6001)
    p2p = [np.ptp(solve_ivp(rhs, (0, te[-1]), [0, 0, 0, 0], t_eval=te, args=(wf,),
                            max_step=period / n / 2, rtol=1e-9, atol=1e-12).y[2])
           for wf in (True, False)]
    assert 100 * (1 - p2p[0] / p2p[1]) == pytest.approx(c.attenuation_pct, abs=0.05)


def test_ceiling_converges_in_its_steps():
    assert an.ceiling(n_points=128).attenuation_pct == pytest.approx(
        an.ceiling(n_points=1024).attenuation_pct, abs=0.1)


def test_ceiling_bounds_sinusoids_square_waves_and_random_forces():
    road, plant = qw.CamRoad(), QuarterCar()
    c = an.ceiling()
    f_max = c.force_bound_n
    n = 512
    t = np.arange(n) / n
    best = {}
    phases = np.linspace(0, 1, 64, endpoint=False)
    for name, shape in (("sine", lambda ph: np.sin(2 * np.pi * (t + ph))),
                        ("square", lambda ph: np.sign(np.sin(2 * np.pi * (t + ph))))):
        atts = [100 * (1 - np.divide(*_harmonic_p2p(f_max * shape(ph), road, plant)))
                for ph in phases]
        best[name] = max(atts)
    rng = np.random.default_rng(0)
    for _ in range(300):           # random bounded waveforms: a few harmonics, clipped
        k = rng.integers(1, 8)
        coef = rng.normal(size=(k, 2)) / np.arange(1, k + 1)[:, None]
        f = sum(a * np.sin(2 * np.pi * (m + 1) * t) + b * np.cos(2 * np.pi * (m + 1) * t)
                for m, (a, b) in enumerate(coef))
        f = np.clip(f * rng.uniform(0.5, 3.0) * f_max / np.max(np.abs(f)), -f_max, f_max)
        att = 100 * (1 - np.divide(*_harmonic_p2p(f, road, plant)))
        assert att <= c.attenuation_pct + 0.05
    assert best["sine"] == pytest.approx(c.sinusoid_pct, abs=0.1)   # |G| F / |V_off|
    assert best["sine"] < best["square"] <= c.attenuation_pct + 0.05


@pytest.mark.parametrize("ideal", [False, True], ids=["bed", "ideal-with-limit"])
def test_no_controller_passes_the_ceiling(ideal):
    ceiling = an.attenuation_ceiling(qw.CamRoad())
    designs = [qw.LeadLag(), qw.LeadLag(gain=60.0), qw.LQServo(), qw.LQServo(r=5e-5),
               qw.Fuzzy(), qw.SlidingMode(), qw.SlidingMode(guard="boundary")]
    for ctrl in designs:
        res = qw.simulate(ctrl, road=qw.CamRoad(), duration_s=10.0, ideal=ideal,
                          limit_in_ideal=True)
        if res.diverged:
            continue
        assert res.attenuation_pct <= ceiling + 0.5, type(ctrl).__name__


def test_ceiling_follows_the_current_limit_and_refuses_other_roads():
    low = an.attenuation_ceiling(qw.CamRoad(), actuator=qw.Actuator(design_limit_a=2.0))
    mid = an.attenuation_ceiling(qw.CamRoad())
    assert low < mid < 100.0
    big = qw.Actuator(design_limit_a=100.0)
    assert an.attenuation_ceiling(qw.CamRoad(), actuator=big, hardware=False) \
        == pytest.approx(100.0, abs=0.5)
    assert mid < an.attenuation_ceiling(qw.CamRoad(), actuator=big) < 100.0   # D/A caps
    assert an.force_bound_n(qw.Actuator()) == pytest.approx(4.0 / (np.sqrt(3) * 0.1383))
    with pytest.raises(ValueError, match="periodic cam road only"):
        an.attenuation_ceiling(qw.BumpRoad())
    with pytest.raises(ValueError, match="non-zero amplitude"):
        an.attenuation_ceiling(qw.CamRoad(amplitude_m=0.0))


def test_bed_force_bound_counts_the_d_a_caps():
    """With 6 A allowed the D/A (10 V into 0.457-0.523 A/V) clips first: the bound drops."""
    act = qw.Actuator(c_inv_a_per_n=0.10135, design_limit_a=6.0)
    free = an.force_bound_n(act, hardware=False)
    bed = an.force_bound_n(act)
    assert free == pytest.approx(6.0 / (np.sqrt(3) * 0.10135))
    assert bed < free
    # brute force over angle and command: no clipped current set gives more than the bound
    theta = np.random.default_rng(1).uniform(0, 2 * np.pi, 2000)
    for th in theta:
        *_, force = qw.drive(np.array([1e3, -1e3]), th / act.gamma_rad_per_m, act)
        assert np.all(np.abs(force) <= bed * (1 + 1e-6))
    ceiling = an.attenuation_ceiling(qw.CamRoad(), actuator=act)
    for ctrl in (qw.LeadLag(), qw.SlidingMode()):
        res = qw.simulate(ctrl, road=qw.CamRoad(), actuator=act)
        assert res.attenuation_pct <= ceiling + 0.5


# --- the arrays behind the Bode view: Response -------------------------------------------
def _lq_loops():
    lq = qw.LQServo()
    return [lq.loop_tf(QuarterCar(), model=m) for m in ("a", "b")]


def test_response_matches_python_control_frequency_response(loops):
    """Polynomial (transfer function), modal (continuous state space) and solved (discrete
    state space) evaluation all match python-control's own frequency response."""
    w = np.logspace(-2, math.log10(0.99 * math.pi / DT), 700)
    for sys in (*loops, *_lq_loops(), QuarterCar().g(), LeadLag().discrete(DT)):
        r = an.response(sys)
        ref = control.frequency_response(sys, w)
        h = np.asarray(ref.magnitude) * np.exp(1j * np.asarray(ref.phase))
        assert np.allclose(r(w), np.squeeze(h), rtol=1e-9, atol=0.0)
        assert r.modal == (isinstance(sys, control.StateSpace) and not sys.dt)
        assert all(r.at(x) == pytest.approx(complex(r(x)), rel=1e-15) for x in w[::97])


def test_one_point_is_the_array_path_s_very_number():
    """``Response.at`` (the crossing search's scalar) gives the array path's numbers to the
    last bit for a transfer function and a modal state space alike."""
    w = np.concatenate([np.logspace(-3, 6, 900), [1.0, 18.75, 60.29, 123.456]])
    for sys in (*_lq_loops(), LeadLag().tf() * QuarterCar().g()):
        r = an.response(sys)
        assert r.modal or r.is_tf
        assert all(r.at(float(x)) == complex(r(float(x))) for x in w)


def test_trim_leading_is_numpy_s_trim_zeros():
    for a in ([0.0, 0.0, 1.5, 0.0, 2.0, 0.0], [3.0, 0.0], [0.0, 0.0], [], [-0.0, 1.0]):
        a = np.asarray(a, float)
        assert np.array_equal(an._trim_leading(a), np.trim_zeros(a, "f"))


def test_response_poles_zeros_and_closed_loop_match_python_control(loops):
    for sys in (*loops, *_lq_loops()):
        r = an.response(sys)
        for mine, theirs in ((r.poles(), sys.poles()), (r.zeros(), sys.zeros()),
                             (r.closed_loop_poles(), control.feedback(sys, 1).poles())):
            theirs = np.asarray(theirs)
            theirs = theirs[np.isfinite(theirs)]
            assert mine.size == theirs.size
            for p in theirs:         # each of python-control's roots is one of ours
                assert np.min(np.abs(mine - p)) <= 1e-6 * max(1.0, abs(p))


def test_lq_margins_check_out_on_python_control(loops):
    """The LQ loops' crossovers (modal evaluation) satisfy their definitions when python-control
    evaluates the loop there, and python-control's dense sweep finds no other gain crossing."""
    for sys in _lq_loops():
        m = an.margins(sys)
        assert m.stable and m.gain_crossovers_rad_s
        for wc, ph in zip(m.gain_crossovers_rad_s, m.phase_at_gain_crossovers_deg, strict=True):
            h = complex(np.squeeze(control.evalfr(sys, 1j * wc)))
            assert abs(abs(h) - 1.0) < 1e-9 and math.degrees(np.angle(h)) == pytest.approx(ph)
        w = np.logspace(-3, 6, 20000)
        mag = np.abs(np.squeeze(control.frequency_response(sys, w).magnitude))
        assert np.count_nonzero(np.diff(np.sign(mag - 1.0))) == len(m.gain_crossovers_rad_s)
