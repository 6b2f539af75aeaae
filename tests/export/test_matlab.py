"""The exported .m script, run by GNU Octave with its control package (one octave process for
the four controllers): its margins and sampled controller are the library's, its attenuation
the library's to within what the zero-order-held road changes."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import analysis, export

OCTAVE = shutil.which("octave-cli")
pytestmark = pytest.mark.skipif(
    OCTAVE is None, reason="octave-cli is not installed (bin/setup --dev installs Debian's "
                           "octave and octave-control)")
#: Every registered kind at its defaults (the thesis's four first).
DESIGNS = {k: cls() for k, cls in qw.CONTROLLERS.items()}
#: |.m attenuation - library's|, points: the .m holds the road velocity over each sample
#: (c2d 'zoh'), the library interpolates it (measured: 1e-4 to 8e-4 points); the sliding mode
#: rides its current limit with a linearly unstable equivalent control, so a different road
#: hold moves its bounded orbit more (measured 0.09 points).
ATT_TOL = {"smc": 0.5}


@pytest.fixture(scope="module")
def octave_results(tmp_path_factory):
    """``{name: {RESULT name: values}}`` from one octave-cli run of every design's script."""
    folder = tmp_path_factory.mktemp("octave")
    driver = []
    for name, design in DESIGNS.items():
        (folder / f"qcar_{name}.m").write_text(export.matlab_script(design))
        driver += [f"printf('=== {name}\\n');", "clear all;", f"qcar_{name};"]
    (folder / "driver.m").write_text("\n".join(driver) + "\n")
    proc = subprocess.run([OCTAVE, "--no-gui", "--quiet", "--no-window-system", "driver.m"],
                          cwd=folder, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    out, current = {}, None
    for line in proc.stdout.splitlines():
        if line.startswith("=== "):
            current = out.setdefault(line[4:], {"_text": []})
        elif line.startswith("RESULT "):
            body = line[len("RESULT "):]
            if ":" in body.split(" ", 1)[0]:    # "pm_deg:<loop name> <value>"
                head, value = body.rsplit(" ", 1)
                current[head] = np.array([float(value)])
            else:                               # "<name> <values...>"
                head, *values = body.split()
                current[head] = np.array([float(v) for v in values])
        elif current is not None:
            current["_text"].append(line)
    assert set(out) == set(DESIGNS)
    return out


def test_leadlag_margins_and_tustin_coefficients(octave_results):
    got, ll = octave_results["leadlag"], DESIGNS["leadlag"]
    cz = ll.discrete(1e-3)
    num, den = np.asarray(cz.num[0][0], float), np.asarray(cz.den[0][0], float)
    np.testing.assert_allclose(got["numz"], num / den[0], rtol=1e-9)
    np.testing.assert_allclose(got["denz"], den / den[0], rtol=1e-9)
    m = analysis.margins(analysis.continuous_loop(qw.QuarterCar(), ll))
    assert got["pm_deg:L = CG"][0] == pytest.approx(m.phase_margin_deg, abs=1e-6)
    assert got["pm_rad_s:L = CG"][0] == pytest.approx(m.phase_margin_rad_s, rel=1e-6)


def test_lq_margins_and_sampled_controller(octave_results):
    got, lq = octave_results["lq"], DESIGNS["lq"]
    loop = lq.loop()
    np.testing.assert_allclose(got["ac"], loop.ac.ravel(), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(got["bc"], loop.bc.ravel(), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(got["bu"], loop.bu, rtol=1e-9, atol=1e-18)
    for model in "ab":
        m = analysis.margins(lq.loop_tf(qw.QuarterCar(), model=model))
        assert got[f"pm_deg:L model {model}"][0] == pytest.approx(m.phase_margin_deg, abs=1e-6)
        assert got[f"pm_rad_s:L model {model}"][0] == pytest.approx(m.phase_margin_rad_s,
                                                                    rel=1e-6)


def test_nonlinear_controllers_coefficients(octave_results):
    np.testing.assert_array_equal(octave_results["fuzzy"]["table"],
                                  DESIGNS["fuzzy"].loop().table_y_n)
    smc = DESIGNS["smc"].loop()
    np.testing.assert_allclose(octave_results["smc"]["dc"], smc.dc.ravel(), rtol=1e-15)
    assert octave_results["smc"]["switch_gain_N"][0] == pytest.approx(smc.switch_gain_n,
                                                                      rel=1e-15)
    assert any("no margins" in ln for ln in octave_results["fuzzy"]["_text"])


@pytest.mark.parametrize("name", list(DESIGNS))
def test_attenuation_is_the_librarys(name, octave_results):
    got = octave_results[name]
    for key, limit in (("attenuation_pct", False), ("attenuation_limited_pct", True)):
        if key not in got:
            continue                            # linear controllers: no limited run (lsim)
        res = qw.simulate(DESIGNS[name], ideal=True, limit_in_ideal=limit)
        if res.diverged:
            assert np.isnan(got[key][0])
            assert any("diverged" in ln for ln in got["_text"])
        else:
            assert abs(got[key][0] - res.attenuation_pct) <= ATT_TOL.get(name, 0.01)
    assert "attenuation_pct" in got
