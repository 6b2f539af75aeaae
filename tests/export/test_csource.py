"""The exported C controller: compiled with the system C compiler, driven with a bed run's
measurements, it gives LoopForm.respond's force command (hence the kernel's) for every
controller; the lead-lag also gives scipy's dlsim of eq. (6) discretized by Tustin."""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from scipy import signal

from qcar_web import CONTROLLERS, Fuzzy, LeadLag, LQServo, SlidingMode, drive, export, simulate
from qcar_web.export.csource import HEADER, SOURCE

CC = shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no system C compiler (cc) on this machine")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
#: Agreement required between the C controller and LoopForm.respond, relative.
RTOL = 1e-9
DESIGNS = {"leadlag": LeadLag(), "lq": LQServo(), "fuzzy": Fuzzy(), "smc": SlidingMode(),
           "smc-boundary": SlidingMode(guard="boundary"), "smc-sign": SlidingMode(guard="sign"),
           # every other registered kind at its defaults (the registry's contract)
           **{k: cls() for k, cls in CONTROLLERS.items() if k not in ("leadlag", "lq", "fuzzy",
                                                                     "smc")}}
DRIVER = r"""
#include <stdio.h>
#include <string.h>
#include "qcar_controller.h"

/* Reads "m0 m1 m2 m3 applied" lines; prints the force command of each sample.  Argument
 * "applied": qcar_output + qcar_update with the given applied force, else qcar_step. */
int main(int argc, char **argv)
{
    const int applied = argc > 1 && strcmp(argv[1], "applied") == 0;
    qcar_state s;
    double m[QCAR_N_MEAS], a;
    qcar_init(&s);
    while (scanf("%lf %lf %lf %lf %lf", &m[0], &m[1], &m[2], &m[3], &a) == 5) {
        double u;
        if (applied) {
            u = qcar_output(&s, m);
            qcar_update(&s, m, a);
        } else {
            u = qcar_step(&s, m);
        }
        printf("%.17g\n", u);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def bed_runs():
    """A 2 s bed-mode run per design (controller on for the first second)."""
    return {name: simulate(d, duration_s=2.0, ideal=False) for name, d in DESIGNS.items()}


@pytest.fixture(scope="module")
def binaries(tmp_path_factory):
    """Each design's C controller compiled with the driver: ``{name: path}``."""
    out = {}
    for name, design in DESIGNS.items():
        folder = tmp_path_factory.mktemp(f"c-{name}")
        for fname, text in export.c_source(design).items():
            (folder / fname).write_text(text)
        (folder / "driver.c").write_text(DRIVER)
        exe = folder / "driver"
        proc = subprocess.run([CC, *CFLAGS, "-o", str(exe), str(folder / "driver.c"),
                               str(folder / SOURCE), "-lm"], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, proc.stderr
        out[name] = exe
    return out


def _run_c(exe, meas, applied=None) -> np.ndarray:
    a = np.zeros(len(meas)) if applied is None else applied
    text = "\n".join(" ".join(repr(float(v)) for v in (*row, ai)) for row, ai in zip(meas, a,
                                                                                   strict=True))
    proc = subprocess.run([str(exe), *(["applied"] if applied is not None else [])],
                          input=text + "\n", capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    return np.array([float(x) for x in proc.stdout.split()])


def _close(c, py):
    assert c.shape == py.shape
    np.testing.assert_allclose(c, py, rtol=RTOL, atol=RTOL * np.max(np.abs(py)))


@pytest.mark.parametrize("name", list(DESIGNS))
def test_c_controller_gives_respond_and_the_kernels_command(name, binaries, bed_runs):
    res = bed_runs[name]
    meas = res.measurements
    # qcar_step: the command fed back as applied, as respond(applied_n=None)
    _close(_run_c(binaries[name], meas), res.loop.respond(meas))
    # qcar_output + qcar_update with the force the bed's kernel fed back: the kernel's command
    u_c = _run_c(binaries[name], meas, applied=res.force_command)
    _close(u_c, res.loop.respond(meas, applied_n=res.force_command))
    on = res.controller_on
    limited = drive(u_c, meas[:, 2], res.actuator)[0]
    _close(limited[on], res.force_command[on])


def test_c_leadlag_is_tustin_of_eq6(binaries, bed_runs):
    """Eq. (6) as printed, Tustin at 1 kHz by scipy, simulated by dlsim on e = -xs'."""
    num = 12.0 * np.poly([-2147.0, -51.31, -5.107])
    den = np.poly([-100.54, -100.02, -1.005])
    numd, dend, _ = signal.cont2discrete((num, den), 1e-3, method="bilinear")
    meas = bed_runs["leadlag"].measurements
    _, y = signal.dlsim((numd.ravel(), dend, 1e-3), -meas[:, 0])
    _close(_run_c(binaries["leadlag"], meas), y.ravel())


@pytest.mark.parametrize("name", list(DESIGNS))
def test_c_is_self_contained_and_every_coefficient_is_named(name):
    files = export.c_source(DESIGNS[name])
    assert set(files) == {HEADER, SOURCE}
    src = files[SOURCE]
    includes = re.findall(r"#include\s+(\S+)", "\n".join(files.values()))
    assert sorted(includes) == sorted(["<math.h>", f'"{HEADER}"'])
    assert not re.search(r"\b(malloc|calloc|realloc|free|printf|static\s+double\s+\w+\s*;)\b",
                         src)
    for line in src.splitlines():
        if line.startswith("#define QCAR_"):
            assert re.search(r"/\* .*(N|m|s|1|length)\S* \*/$", line), line  # a unit
    code = re.sub(r"/\*.*?\*/", "", src, flags=re.S)
    code = "\n".join(ln for ln in code.splitlines() if not ln.startswith("#define"))
    code = re.sub(r"QCAR_TABLE_FORCE_N\[QCAR_TABLE_POINTS\] = \{.*?\};", "", code, flags=re.S)
    literals = set(re.findall(r"(?<![\w.])\d+\.\d*(?:e[-+]?\d+)?|(?<![\w.])\d+e[-+]?\d+", code))
    assert literals <= {"0.0", "1.0"}, literals     # no bare coefficient in the code
    assert files[HEADER].count("qcar_state") >= 4
    assert "void qcar_init(qcar_state *s);" in files[HEADER]
    assert "double qcar_step(qcar_state *s, const double meas[QCAR_N_MEAS]);" in files[HEADER]


def test_fuzzy_c_holds_the_loopforms_table():
    loop = Fuzzy().loop()
    src = export.c_source(Fuzzy())[SOURCE]
    body = src.split("QCAR_TABLE_FORCE_N[QCAR_TABLE_POINTS] = {", 1)[1].split("};", 1)[0]
    values = np.array([float(v) for v in body.replace("\n", " ").split(",")])
    np.testing.assert_array_equal(values, loop.table_y_n)   # every value round-trips exactly
