"""The kind registry's contract (qcar_web.kinds): every registered kind, every hook.

Iterates the registry, so a kind added there is held to all of it at once: its parameters
build its controller and reach it, it runs, its loops have margins, its exports are written.
"""
import math

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import analysis, export
from qcar_web.kinds import CONTROLLERS, KINDS, THESIS_ATTENUATION_PCT, kind_of, registry
from qcar_web.params import DEFAULTS, controller_from_params
from qcar_web.plant import QuarterCar

KEYS = list(KINDS)


def test_the_registry_is_consistent():
    assert KEYS[:4] == ["leadlag", "lq", "fuzzy", "smc"]       # the thesis's order first
    assert "skyhook" in KEYS
    assert CONTROLLERS == {k: kind.cls for k, kind in KINDS.items()} == qw.CONTROLLERS
    assert set(THESIS_ATTENUATION_PCT) == {"leadlag", "lq", "fuzzy", "smc"}
    with pytest.raises(ValueError, match="twice"):
        registry(KINDS["lq"], KINDS["lq"])
    with pytest.raises(ValueError, match="not a registered"):
        kind_of(object())


@pytest.mark.parametrize("key", KEYS)
def test_a_kind_names_its_class_and_owns_its_parameters(key):
    kind = KINDS[key]
    assert kind.key == key == kind.cls.key and kind.label == kind.cls.label
    assert isinstance(kind.base, kind.cls)
    assert kind.param_ids and all(pid.split("-")[0] for pid in kind.param_ids)
    assert set(kind.autotune_params) <= set(kind.param_ids)
    assert set(kind.autotune_full_params) <= set(kind.param_ids)
    assert (kind.thesis_attenuation_pct is None) == (kind.thesis_p2p_m_s is None)
    for spec in kind.params:
        value, note = spec.clean(spec.default)
        assert note is None and value == spec.default


@pytest.mark.parametrize("key", KEYS)
def test_every_field_parameter_reaches_the_controller(key):
    kind = KINDS[key]
    ctrl = controller_from_params(key, DEFAULTS)
    assert isinstance(ctrl, kind.cls) and kind_of(ctrl) is kind
    kind.check(ctrl)                                    # the defaults can be designed
    for spec in kind.params:
        if spec.field is None or spec.kind not in ("float", "int"):
            continue
        other = spec.max if spec.default != spec.max else spec.min
        moved = controller_from_params(key, {**DEFAULTS, spec.id: other})
        assert moved != ctrl, f"{spec.id} does not reach the {key} controller"


@pytest.mark.parametrize("key", KEYS)
def test_a_kind_runs_on_the_bed_and_in_ideal_mode(key):
    ctrl = controller_from_params(key, DEFAULTS)
    for ideal in (False, True):
        res = qw.simulate(ctrl, duration_s=2.0, switch_off_s=1.0, ideal=ideal,
                          limit_in_ideal=KINDS[key].limit_in_ideal)
        assert not res.diverged and np.all(np.isfinite(res.phase_currents))
        # the three phases sum to zero (on the bed to within the D/A's quantization)
        np.testing.assert_allclose(res.phase_currents.sum(axis=1), 0.0,
                                   atol=1e-9 if ideal else 1e-3)


@pytest.mark.parametrize("key", KEYS)
def test_a_linear_kind_has_loops_with_margins_and_runs_one(key):
    kind, plant = KINDS[key], QuarterCar()
    ctrl = controller_from_params(key, DEFAULTS)
    loops = kind.loops(ctrl, plant)
    assert kind.is_linear() == bool(loops)
    if not loops:
        with pytest.raises(ValueError, match="nonlinear"):
            kind.loop_of_design(ctrl, plant)
        return
    name, loop = kind.loop_of_design(ctrl, plant)
    assert name in dict(loops)
    m = analysis.margins(loop)
    assert m.stable                                    # the thesis's designs and the defaults
    assert m.phase_margin_deg is None or 0 < m.phase_margin_deg <= 180


@pytest.mark.parametrize("key", KEYS)
def test_every_export_of_a_kind_is_written(key):
    ctrl = controller_from_params(key, DEFAULTS)
    script = export.python_script(ctrl)
    compile(script, f"{key}.py", "exec")
    assert "def output_stage(v):" in script and "@@" not in script
    notebook = export.notebook_script(ctrl)
    compile(notebook, f"{key}-notebook.py", "exec")
    m = export.matlab_script(ctrl)
    assert "linear_ctrl = " in m and "loops = " in m
    files = export.c_source(ctrl)
    assert set(files) == {"qcar_controller.h", "qcar_controller.c"}
    units = KINDS[key].c_state_units
    assert not units or len(units) == ctrl.loop().n_states


def test_the_skyhook_law_is_the_classic_one():
    sky = qw.CONTROLLERS["skyhook"](c_sky_n_s_per_m=300.0, c_ground_n_s_per_m=50.0)
    loop = sky.loop()
    m = np.array([0.2, -0.1, 0.003, 0.01])             # xs', xus', xs - xus, xs
    assert loop.respond(m[None, :])[0] == pytest.approx(-300.0 * 0.2 + 50.0 * -0.1)
    # its loop broken at the plant input: L = K (sI - A)^-1 B, K = [c_sky, -c_ground, 0, 0]
    plant = QuarterCar()
    w = 22.0
    h = complex(np.asarray(sky.loop_tf(plant)(1j * w)).squeeze())
    x = np.linalg.solve(1j * w * np.eye(4) - plant.a, plant.b_force)
    assert h == pytest.approx(300.0 * x[0] - 50.0 * x[1])
    with pytest.raises(ValueError, match="c_sky"):
        qw.CONTROLLERS["skyhook"](c_sky_n_s_per_m=0.0)
    # more sky damping, less sprung-mass motion at the cam (ideal mode, no limit)
    atts = [qw.simulate(qw.CONTROLLERS["skyhook"](c), ideal=True).attenuation_pct
            for c in (50.0, 200.0, 800.0)]
    assert atts == sorted(atts) and atts[0] > 0 and math.isfinite(atts[-1])
