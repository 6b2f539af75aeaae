"""The fixed-point export: Q formats chosen from the ranges and stated in the header, C99 that
compiles warning-free, and in software in the loop a run close to the float controller's for
every kind; a range too small saturates (counted) instead of wrapping round."""
from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from qcar_web import LeadLag, QuarterCar
from qcar_web.export import fixedpoint as fp
from qcar_web.kinds import KINDS
from qcar_web.loop_in.sil import compare, run_sil

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc)")


@pytest.mark.parametrize("max_abs, f", [(1.0, 29), (0.25, 31), (100.0, 22), (0.0, 29),
                                        (1e-30, 29 + 0)])
def test_signal_formats_leave_the_headroom(max_abs, f):
    if max_abs == 1e-30:
        f = fp.MAX_FRAC
    assert fp.q_frac(max_abs) == f
    if max_abs > 1e-20:
        assert max_abs * fp.HEADROOM * 2 ** fp.q_frac(max_abs) <= 2 ** 31


@pytest.mark.parametrize("c", [1.0, -0.75, 3.3e-5, 1234.5, -2.0 ** 20])
def test_coefficients_keep_31_significant_bits(c):
    f = fp.coef_frac(c)
    q = round(c * 2 ** f)
    assert abs(q) < 2 ** 31 and abs(q) >= 2 ** 29
    assert abs(q / 2 ** f - c) <= abs(c) * 2 ** -29


def test_the_header_states_every_format():
    files = fp.c_source_fixed(LeadLag())
    h = files["qcar_controller.h"]
    assert "#define QCAR_NUMERIC 1" in h
    assert len(re.findall(r"meas\[\d\] = .* Q\.\d+", h)) == 4
    assert len(re.findall(r"xc\[\d\] .*: Q\.\d+", h)) == 3
    c = files["qcar_controller.c"]
    # every coefficient with its value and its Q format; no floating point in the arithmetic
    coefs = re.findall(r"#define QCAR_\w+ \(\(int32_t\)(-?\d+)\)  /\* (\S+) = -?\d+ / 2\^(\d+)", c)
    assert coefs
    for q, value, f in coefs:
        assert abs(int(q) / 2 ** int(f) - float(value)) <= abs(float(value)) * 2 ** -29
    # the state update's arithmetic is integer: its only double is the conversion in
    update = c.split("void qcar_update")[1].split("double qcar_step")[0]
    assert update.count("double") == 2  # the parameters meas and applied_n


@needs_cc
@pytest.mark.parametrize("key", list(KINDS))
def test_fixed_point_in_the_loop_is_close_to_float(key):
    ctrl = KINDS[key].cls()
    fl = run_sil(ctrl, duration_s=4.0)
    fx = run_sil(ctrl, numeric="fixed", duration_s=4.0)
    assert fx.stats.numeric == "fixed-point" and fx.stats.lost == 0
    c = compare(fx.results, fl.results)
    assert abs(c["loop_attenuation_pct"] - c["simulated_attenuation_pct"]) < 0.1
    assert abs(c["loop_peak_current_a"] - c["simulated_peak_current_a"]) < 0.01
    assert c["state_rel_diff"] < 1e-3


@needs_cc
def test_a_range_too_small_saturates_and_never_wraps():
    ctrl = LeadLag()
    loop = ctrl.loop(QuarterCar(), 1e-3)
    rng = fp.signal_ranges(ctrl, QuarterCar(), 1e-3, loop)
    tight = {**rng, "u": rng["u"] / 40.0}
    import qcar_web.loop_in.sil as sil

    real = sil.export_files

    def files(controller, plant, dt_s, numeric="float"):
        out = real(controller, plant, dt_s, "float")
        out.update(fp.c_source_fixed(controller, plant, dt_s, ranges=tight))
        return out

    sil.export_files = files
    try:
        lr = run_sil(ctrl, numeric="fixed", duration_s=2.0)
    finally:
        sil.export_files = real
    assert lr.stats.saturated > 0
    limit = 2 ** 31 / 2 ** fp.q_frac(tight["u"])
    u = lr.commands_n
    assert np.all(np.abs(u) <= limit)
    # the float controller on the same measurements and applied forces: where its command is
    # beyond the word, the fixed-point one sits at the limit with the same sign (no wrap)
    uf = loop.respond(lr.results.measurements, applied_n=lr.results.force_command)
    big = np.abs(uf) > 1.01 * limit
    assert big.any() and np.all(np.sign(u[big]) == np.sign(uf[big]))
    assert np.allclose(np.abs(u[big]), limit, rtol=1e-6)
