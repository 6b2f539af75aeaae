"""Tests for the Mamdani fuzzy controller (thesis Section III.C, MODEL.md §4)."""
import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from qcar_web.controllers.fuzzy import DEFAULT_TABLE_POINTS, INPUT_NAMES, OUTPUT_NAMES, Fuzzy
from qcar_web.loopform import MEAS_SPRUNG_VEL, STAGE_TABLE
from qcar_web.plant import QuarterCar

F = Fuzzy()


def _out_mu(bp, y):
    """Independent trapezoid membership from its four vertices (np.interp)."""
    left, p1, p2, r = bp
    xs = [left - 1.0, left, p1, p2, r, r + 1.0]
    ys = [0.0, 0.0 if p1 > left else 1.0, 1.0, 1.0, 0.0 if r > p2 else 1.0, 0.0]
    mu = np.interp(y, xs, ys)
    return np.where((y >= left) & (y <= r), mu, 0.0)


def _numeric_force(ctrl, e, n=40001):
    """Eq. (20) by dense trapezoid integration of the clipped output sets."""
    h = ctrl.memberships(np.array([e]))[:, 0]
    bps = ctrl.output_breakpoints_n
    d = ctrl.out_domain_n
    y = np.union1d(np.linspace(-d, d, n), bps.ravel())
    num = den = 0.0
    for hi, bp in zip(h, bps, strict=True):
        clip = np.minimum(hi, _out_mu(bp, y))
        num += np.trapezoid(y * clip, y)
        den += np.trapezoid(clip, y)
    return num / den


# --- thesis numbers -------------------------------------------------------------------
def test_thesis_forces():
    assert F.force(-0.1) == pytest.approx(-4.04, abs=0.05)
    assert F.force(0.1) == pytest.approx(8.01, abs=0.05)


def test_only_nse_and_nme_fire_at_minus_0p1():
    inf = F.inference(-0.1)
    assert set(inf.fired) == {"NSE", "NME"}
    assert np.count_nonzero(inf.areas) == 2
    assert set(np.array(OUTPUT_NAMES)[inf.areas > 0]) == {"NSF", "NMF"}
    # Fig. 19: at +0.1 the mirror pair fires, PSF gets the widened (larger) area.
    inf_p = F.inference(0.1)
    assert set(inf_p.fired) == {"PSE", "PME"}
    i_nsf, i_psf = OUTPUT_NAMES.index("NSF"), OUTPUT_NAMES.index("PSF")
    assert inf_p.firing[INPUT_NAMES.index("PSE")] == pytest.approx(inf.firing[2])
    assert inf_p.areas[i_psf] > 1.5 * inf.areas[i_nsf]
    assert inf_p.centroids_n[i_psf] > 2.0 * abs(inf.centroids_n[i_nsf])


def test_inference_is_consistent_with_eq20():
    for e in (-0.63, -0.1, 0.0, 0.07, 0.25, 0.55):
        inf = F.inference(e)
        assert inf.force_n == pytest.approx(np.sum(inf.centroids_n * inf.areas) / np.sum(inf.areas))
        assert np.all((inf.firing >= 0) & (inf.firing <= 1))


def test_hump_from_widened_psf():
    e = np.linspace(0.1, 0.3, 201)
    excess = F.force(e) + F.force(-e)          # F(e) - mirror image (-F(-e))
    assert excess.min() > 1.0                   # a clear margin, N
    # The curve actually bulges: it falls somewhere inside (0.1, 0.4) (a local hump) ...
    e2 = np.linspace(0.1, 0.4, 301)
    assert np.any(np.diff(F.force(e2)) < -0.1 * (e2[1] - e2[0]))
    # ... and without the widening there is no excess at all.
    sym = Fuzzy.from_knobs(psf_widening=0.0)
    assert np.max(np.abs(sym.force(e) + sym.force(-e))) < 1e-12


def test_asymmetry_confined_to_pse_support():
    """PSE spans (0, 0.4) m/s; outside it the widened PSF cannot fire: F is odd there."""
    e = np.concatenate([np.linspace(0.4, 1.2, 161), [0.0]])
    assert np.allclose(F.force(e), -F.force(-e), atol=1e-12)


def test_monotone_outside_hump_and_odd_when_symmetric():
    e = np.linspace(-1.0, 1.0, 4001)
    f = F.force(e)
    outside = (e[1:] <= 0.1) | (e[:-1] >= 0.4)
    assert np.all(np.diff(f)[outside] >= -1e-12)
    sym = Fuzzy.from_knobs(psf_widening=0.0)
    fs = sym.force(e)
    assert np.all(np.diff(fs) >= -1e-12)
    assert np.allclose(fs, -fs[::-1], atol=1e-12)
    assert F.force(0.0) == pytest.approx(0.0, abs=1e-12)


# --- exactness against numerical integration ------------------------------------------
def test_defuzzifier_matches_dense_trapezoid():
    errs = np.linspace(-0.9, 0.9, 73)
    exact = F.force(errs)
    num = np.array([_numeric_force(F, e) for e in errs])
    assert np.max(np.abs(exact - num)) < 2e-4


def test_clipped_areas_match_quad():
    for e in (-0.3, -0.1, 0.05, 0.1, 0.2):
        inf = F.inference(e)
        for i, bp in enumerate(F.output_breakpoints_n):
            h = inf.firing[i]
            if h == 0:
                assert inf.areas[i] == 0
                continue
            pts = list(bp)
            a, _ = quad(lambda y, h=h, bp=bp: min(h, _out_mu(bp, y)), bp[0], bp[3], points=pts)
            m, _ = quad(lambda y, h=h, bp=bp: y * min(h, _out_mu(bp, y)), bp[0], bp[3],
                        points=pts)
            assert inf.areas[i] == pytest.approx(a, rel=1e-9)
            assert inf.centroids_n[i] == pytest.approx(m / a, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(c=st.floats(0.15, 0.5), wm=st.floats(0.05, 0.3), ws=st.floats(0.03, 0.1),
       widen=st.floats(0.0, 0.4), e=st.floats(-1.0, 1.0))
def test_random_designs_match_numeric(c, wm, ws, widen, e):
    ctrl = Fuzzy.from_knobs(out_centers=(-1, -c, -0.1, 0, 0.1, c, 1),
                            out_half_widths=(1 - c, min(wm, 1 - c), ws, ws, ws, min(wm, 1 - c),
                                             1 - c),
                            psf_widening=min(widen, 0.8 - ws))
    f = ctrl.force(e)
    assert np.isfinite(f) and abs(f) <= ctrl.out_domain_n
    assert f == pytest.approx(_numeric_force(ctrl, e), abs=5e-4)


# --- defined everywhere -----------------------------------------------------------------
def test_force_defined_far_outside_domain():
    e = np.array([-1e9, -50.0, -0.8, 0.8, 50.0, 1e9, -np.inf, np.inf])
    f = F.force(e)
    assert np.all(np.isfinite(f))
    assert f[0] == f[1] == pytest.approx(F.force(-0.8))
    assert f[4] == f[5] == pytest.approx(F.force(0.8))
    assert np.isscalar(F.force(0.3)) and F.force(np.zeros((2, 3))).shape == (2, 3)


def test_sets_that_leave_a_gap_are_refused_naming_the_sets():
    # Narrow sets would leave gaps: NSE ends at -0.12 m/s, ESE starts at -0.04 m/s.  The old
    # convention (the force's limit at the gap's edge) is gone: such a system is invalid.
    with pytest.raises(ValueError, match=r"not covered between e = -0\.12 and -0\.04 m/s "
                                         r"\(after NSE, before ESE\)"):
        Fuzzy.from_knobs(in_half_widths=(0.5, 0.2, 0.1, 0.05, 0.1, 0.2, 0.5))


# --- sets and table -----------------------------------------------------------------------
def test_input_output_sets_for_plots():
    x, mu, names = F.input_sets(n=321)
    assert names == INPUT_NAMES and mu.shape == (7, 321) and x[0] == -0.8 and x[-1] == 0.8
    assert np.all((mu >= 0) & (mu <= 1))
    assert mu[3, np.argmin(np.abs(x))] == 1.0            # ESE peaks at 0
    assert mu[0, 0] == 1.0 and mu[6, -1] == 1.0          # end shoulders
    y, mo, onames = F.output_sets(n=601)
    assert onames == OUTPUT_NAMES and mo.shape == (7, 601)
    for i, bp in enumerate(F.output_breakpoints_n):
        assert np.allclose(mo[i], _out_mu(bp, y))
    # PSF is wider to the right than NSF is to the left (the asymmetry).
    psf, nsf = F.output_breakpoints_n[4], F.output_breakpoints_n[2]
    assert psf[3] - psf[2] > 3 * (nsf[1] - nsf[0])
    assert np.trapezoid(mo[4], y) > 2 * np.trapezoid(mo[2], y)


def test_table_error_bound():
    err = F.table_max_error_n(DEFAULT_TABLE_POINTS)
    assert err < 0.01
    assert F.table_max_error_n(101) > err              # coarser is worse (and measured)
    x0, dx, y = F.table()
    assert x0 == -0.8 and y.size == DEFAULT_TABLE_POINTS
    assert x0 + dx * (y.size - 1) == pytest.approx(0.8)


def test_loop_form():
    lf = F.loop(QuarterCar(), dt_s=1e-3)
    assert lf.stage == STAGE_TABLE and lf.n_states == 0
    assert lf.dc.shape == (2, 4) and lf.dc[0, MEAS_SPRUNG_VEL] == -1.0
    assert np.count_nonzero(lf.dc) == 1
    rng = np.random.default_rng(0)
    for _ in range(20):
        m = rng.normal(0.0, 0.4, 4)
        v0 = lf.dc[0] @ m
        assert v0 == -m[MEAS_SPRUNG_VEL]
        grid = lf.table_x0 + lf.table_dx * np.arange(lf.table_y_n.size)
        u = np.interp(v0, grid, lf.table_y_n)
        assert u == pytest.approx(F.force(-m[MEAS_SPRUNG_VEL]), abs=0.01)


# --- validation -----------------------------------------------------------------------------
@pytest.mark.parametrize("kw, word", [
    ({"in_domain_m_s": 0.0}, "in_domain_m_s"),
    ({"out_domain_n": -30.0}, "out_domain_n"),
    ({"in_half_widths": (0.5, 0.4, 0.25, 0.0, 0.25, 0.4, 0.5)}, "in_half_widths[3]"),
    ({"out_half_widths": (0.7, 0.1, -0.1, 0.1, 0.1, 0.1, 0.7)}, "out_half_widths[2]"),
    ({"in_centers": (-1, -0.5, -0.25, 0, -0.3, 0.5, 1)}, "strictly increasing"),
    ({"out_centers": (-1, -0.2, -0.1, 0, 0.1, 0.1, 1)}, "strictly increasing"),
    ({"in_centers": (-1, 0, 1)}, "7 entries"),
    ({"psf_widening": -0.1}, "psf_widening"),
    ({"psf_widening": 0.9}, "PSF"),
    ({"out_centers": (-1.2, -0.2, -0.1, 0, 0.1, 0.2, 1)}, "out_centers[0]"),
    ({"in_domain_m_s": float("nan")}, "in_domain_m_s"),
])
def test_bad_parameters_raise(kw, word):
    with pytest.raises(ValueError, match=re.escape(word)):
        Fuzzy.from_knobs(**kw)


def test_key_label_and_frozen():
    assert Fuzzy.key == "fuzzy" and "Mamdani" in Fuzzy.label
    with pytest.raises(dataclasses.FrozenInstanceError, match="rules"):
        F.rules = ()  # type: ignore[misc]
