"""LoopForm and its constructors: exact shapes, immutability, the views the kernel reads."""
import numpy as np
import pytest

import qcar_web as qw
from qcar_web import Fuzzy, LeadLag, LQServo, SlidingMode, drive, simulate
from qcar_web.loopform import (
    GUARD_DEADBAND,
    N_MEAS,
    N_OUT,
    STAGE_SWITCH,
    STAGE_TABLE,
    LoopForm,
    from_ss,
    static_gain,
)


def _arrays(nc):
    return dict(ac=np.eye(nc) * 0.5, bc=np.ones((nc, N_MEAS)), bu=np.zeros(nc),
                cc=np.ones((N_OUT, nc)), dc=np.zeros((N_OUT, N_MEAS)))


@pytest.mark.parametrize("nc", [0, 1, 3])
def test_exact_shapes_are_accepted_and_frozen(nc):
    lf = LoopForm(**_arrays(nc))
    assert lf.n_states == nc and lf.is_linear
    for name in ("ac", "bc", "bu", "cc", "dc", "table_y_n"):
        arr = getattr(lf, name)
        assert arr.dtype == np.float64 and arr.flags.c_contiguous and not arr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        lf.dc[0, 0] = 1.0


@pytest.mark.parametrize("name, bad, expected", [
    ("bc", np.ones((N_MEAS, 2)), r"LoopForm\.bc must have shape \(2, 4\), got \(4, 2\)"),
    ("cc", np.ones((N_OUT, 1)), r"LoopForm\.cc must have shape \(2, 2\), got \(2, 1\)"),
    ("bu", np.zeros((2, 1)), r"LoopForm\.bu must have shape \(2,\), got \(2, 1\)"),
    ("dc", np.zeros(N_OUT * N_MEAS), r"LoopForm\.dc must have shape \(2, 4\), got \(8,\)"),
    ("ac", np.zeros((2, 3)), r"LoopForm\.ac must be square \(nc, nc\), got shape \(2, 3\)"),
])
def test_wrong_shape_names_the_array_and_both_shapes(name, bad, expected):
    kw = _arrays(2)
    kw[name] = bad
    with pytest.raises(ValueError, match=expected):
        LoopForm(**kw)


def test_a_transposed_matrix_is_refused_not_reshaped():
    kw = _arrays(4)
    kw["bc"] = np.arange(16.0).reshape(4, 4)           # square: (nc, N_MEAS) == (4, 4) is fine
    LoopForm(**kw)
    kw = _arrays(3)
    kw["bc"] = np.ones((N_MEAS, 3))                    # the transpose of (3, 4)
    with pytest.raises(ValueError, match=r"got \(4, 3\)"):
        LoopForm(**kw)


@pytest.mark.parametrize("field, value, match", [
    ("stage", 7, "stage must be"), ("guard", -1, "guard must be"), ("dt_s", 0.0, "dt_s"),
])
def test_bad_scalars_are_refused(field, value, match):
    with pytest.raises(ValueError, match=match):
        LoopForm(**_arrays(1), **{field: value})


def test_non_finite_values_are_refused():
    kw = _arrays(1)
    kw["ac"] = np.array([[np.nan]])
    with pytest.raises(ValueError, match=r"LoopForm\.ac holds non-finite values"):
        LoopForm(**kw)


def test_table_stage_needs_a_positive_step():
    with pytest.raises(ValueError, match="table_dx must be > 0"):
        LoopForm(**_arrays(0), stage=STAGE_TABLE, table_dx=0.0, table_y_n=[0.0, 1.0])


def test_from_ss_places_inputs_and_gains():
    lf = from_ss(a=[[0.5]], b=[[1.0, 2.0]], c=[[3.0]], d=[[4.0, 5.0]], inputs=[0, 2],
                 input_gains=[-1.0, 10.0])
    np.testing.assert_array_equal(lf.bc, [[-1.0, 0.0, 20.0, 0.0]])
    np.testing.assert_array_equal(lf.dc, [[-4.0, 0.0, 50.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(lf.cc, [[3.0], [0.0]])


@pytest.mark.parametrize("kw, match", [
    (dict(b=[[1.0], [2.0]]), r"^b must have shape \(1, 2\), got \(2, 1\)"),   # transposed b
    (dict(c=[3.0]), r"^c must have shape \(1, 1\), got \(1,\)"),
    (dict(d=[[4.0]]), r"^d must have shape \(1, 2\), got \(1, 1\)"),
    (dict(input_gains=[1.0]), r"^input_gains must have shape \(2,\), got \(1,\)"),
    (dict(inputs=[0, 9]), r"^inputs must be measurement indices 0\.\.3"),
])
def test_from_ss_refuses_wrong_shapes_with_both_shapes(kw, match):
    args = dict(a=[[0.5]], b=[[1.0, 2.0]], c=[[3.0]], d=[[4.0, 5.0]], inputs=[0, 2])
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        from_ss(**args)


def test_static_gain_wants_one_gain_per_measurement():
    assert static_gain([1, 2, 3, 4]).dc[0].tolist() == [1, 2, 3, 4]
    with pytest.raises(ValueError, match=r"^gains must have shape \(4,\), got \(3,\)"):
        static_gain([1, 2, 3])


def test_kernel_views_match_the_fields():
    lf = qw.LQServo().loop()
    ac, bc, bu, cc, dc, ty = lf.kernel_arrays()
    assert ac is lf.ac and bc is lf.bc and bu is lf.bu and cc is lf.cc and dc is lf.dc
    assert ty is lf.table_y_n
    stage = qw.SlidingMode(eps=0.003).loop().kernel_stage()
    assert stage[:2] == (STAGE_SWITCH, GUARD_DEADBAND)
    assert all(isinstance(v, float) for v in stage[2:]) and stage[5] == 0.003


# --- LoopForm.respond: the controller stage alone --------------------------------------------
RESPOND_DESIGNS = [LeadLag(), LQServo(), Fuzzy(), SlidingMode(),
                   SlidingMode(guard="boundary"), SlidingMode(guard="sign")]


@pytest.mark.parametrize("design", RESPOND_DESIGNS, ids=lambda d: f"{d.key}-"
                         f"{getattr(d, 'guard', '')}")
def test_respond_reproduces_the_kernels_command_on_a_bed_run(design):
    """Fed a bed-mode run's own measurements and the force the kernel fed back, respond's
    command, put through the design limit (actuator.drive, the kernel's vectorized
    reference), is the kernel's command at every sample the controller was on."""
    res = simulate(design, duration_s=2.0, ideal=False)
    assert not res.diverged
    u = res.loop.respond(res.measurements, applied_n=res.force_command)
    on = res.controller_on
    assert on.sum() == 1000 and np.all(np.isfinite(u))
    limited = drive(u, res.measurements[:, 2], res.actuator)[0]
    scale = np.max(np.abs(res.force_command[on]))
    assert scale > 1.0                       # the controller did act
    np.testing.assert_allclose(limited[on], res.force_command[on], rtol=1e-12,
                               atol=1e-12 * scale)


def test_respond_without_applied_feeds_back_its_own_command():
    loop = LQServo().loop()
    rng = np.random.default_rng(1)
    meas = rng.normal(scale=(0.05, 0.05, 0.005, 0.005), size=(300, N_MEAS))
    u = loop.respond(meas)
    np.testing.assert_array_equal(u, loop.respond(meas, applied_n=u))
    # the feedback matters for the Kalman filter: another applied force, another command
    assert not np.allclose(u, loop.respond(meas, applied_n=np.zeros(300)))
    # a static controller is its gains: v0 = dc[0] @ m
    smc = SlidingMode(guard="sign").loop()
    v = meas @ smc.dc.T
    np.testing.assert_allclose(smc.respond(meas),
                               v[:, 0] - smc.switch_gain_n * np.sign(v[:, 1]), rtol=1e-12)


@pytest.mark.parametrize("meas, applied, match", [
    (np.zeros((5, 3)), None, "shape"), (np.zeros(4), None, "shape"),
    (np.full((2, 4), np.nan), None, "non-finite"), (np.zeros((5, 4)), np.zeros(4), "applied_n"),
    (np.zeros((2, 4)), [np.inf, 0.0], "non-finite")])
def test_respond_refuses_bad_input(meas, applied, match):
    with pytest.raises(ValueError, match=match):
        LeadLag().loop().respond(meas, applied_n=applied)
