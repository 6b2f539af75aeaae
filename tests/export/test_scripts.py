"""The exported scripts: the standalone one runs in a clean interpreter without qcar_web and
prints the library's margins and attenuations; the notebook script prints the same."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import qcar_web as qw
from qcar_web import analysis, export
from qcar_web.kinds import KINDS
from qcar_web.params import DEFAULTS, scenario_from_params
from tests.helpers import ROOT

#: Runs the script in an isolated interpreter (-I: no PYTHONPATH, no user site) in which any
#: import of qcar_web fails, even through the venv's editable install.
CLEAN = ("import runpy, sys; sys.modules['qcar_web'] = None; sys.argv = sys.argv[1:]; "
         "runpy.run_path(sys.argv[0], run_name='__main__')")
SCEN = scenario_from_params({**DEFAULTS, "road-freq": 4.0, "current-limit": 5.0,
                             "duration": 6.0, "switch-off": 3.0})
CASES = {**{k: (cls(), None) for k, cls in qw.CONTROLLERS.items()},   # every kind
         "leadlag-prewarp-scen": (qw.LeadLag(gain=9.0, prewarp_hz=3.5), SCEN),
         "lq-model-a-scen": (qw.LQServo(integrator=False, noise_input="plant"), SCEN)}
#: Agreement of the attenuations, points.  The sliding mode's sampled equivalent control is
#: linearly unstable at 1 kHz (docs/REPRODUCTION.md): only the design limit holds the loop,
#: which then amplifies rounding differences (the kernel's and numpy's, ~1e-16) within ~100
#: samples, so its attenuation agrees only to the shape of a bounded chaotic orbit.
ATT_TOL = {"smc": 0.5}


def _library(ctrl, scen):
    """The library's figures for what the script computes."""
    scen = scen if scen is not None else export.scripts._default_scenario()
    run = dict(road=scen.road, duration_s=scen.duration_s, switch_off_s=scen.switch_off_s,
               actuator=scen.actuator, ideal=True)
    out = {}
    for key, limit in (("attenuation_pct", False), ("attenuation_limited_pct", True)):
        res = qw.simulate(ctrl, limit_in_ideal=limit, **run)
        out[key] = None if res.diverged else res.attenuation_pct
    plant = qw.QuarterCar()
    # the kind's loops, each built here independently of the kind's own hook
    if ctrl.key == "leadlag":
        out["margins"] = {"L = CG": analysis.margins(analysis.continuous_loop(plant, ctrl))}
    elif ctrl.key in ("lq", "skyhook"):
        names = {"lq": {"a": "L model a", "b": "L model b"}, "skyhook": {"": "L = K G"}}
        out["margins"] = {n: analysis.margins(ctrl.loop_tf(plant, **({"model": m} if m else {})))
                          for m, n in names[ctrl.key].items()}
    else:
        out["margins"] = {}
    assert set(out["margins"]) == {n for n, _ in KINDS[ctrl.key].loops(ctrl, plant)}
    return out


@pytest.fixture(scope="module")
def script_runs(tmp_path_factory):
    """Every case's standalone script run at once (in parallel): ``{name: (stdout, png)}``."""
    procs = {}
    for name, (ctrl, scen) in CASES.items():
        folder = tmp_path_factory.mktemp(f"py-{name}")
        path = folder / "design.py"
        path.write_text(export.python_script(ctrl, scen))
        png = folder / "bode.png"
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MPLBACKEND")}
        procs[name] = (subprocess.Popen(
            [sys.executable, "-I", "-c", CLEAN, str(path), str(png)], cwd=folder, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), png)
    out = {}
    for name, (proc, png) in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, stderr
        out[name] = (stdout, png)
    return out


def _results(stdout: str) -> dict:
    line = [ln for ln in stdout.splitlines() if ln.startswith("RESULTS = ")]
    assert len(line) == 1
    return json.loads(line[0][len("RESULTS = "):])


@pytest.mark.parametrize("name", list(CASES))
def test_standalone_script_gives_the_librarys_figures(name, script_runs):
    ctrl, scen = CASES[name]
    stdout, png = script_runs[name]
    got, lib = _results(stdout), _library(ctrl, scen)
    for key in ("attenuation_pct", "attenuation_limited_pct"):
        if lib[key] is None:
            assert got[key] is None and "the loop diverged" in stdout
        else:
            tol = ATT_TOL.get(ctrl.key, 1e-6)
            assert got[key] == pytest.approx(lib[key], abs=tol)
            if tol < 1e-3:
                assert f": {lib[key]:.1f} %\n" in stdout         # printed as NN.N %
    assert set(got["margins"]) == set(lib["margins"])
    for loop_name, m in lib["margins"].items():
        g = got["margins"][loop_name]
        assert g["phase_margin_deg"] == pytest.approx(m.phase_margin_deg, abs=1e-6)
        assert g["phase_margin_rad_s"] == pytest.approx(m.phase_margin_rad_s, rel=1e-6)
        assert (g["gain_margin_db"] is None) == (m.gain_margin_db is None)
        if m.gain_margin_db is not None:
            assert g["gain_margin_db"] == pytest.approx(m.gain_margin_db, abs=1e-6)
        assert f"{loop_name}: phase margin {m.phase_margin_deg:.1f} deg" in stdout
    if ctrl.key == "lq":
        np.testing.assert_allclose(got["gains"], ctrl.gains(), rtol=1e-6)
        np.testing.assert_allclose(got["kalman_gain"], ctrl.kalman_gain(), rtol=1e-6)
    if ctrl.key == "leadlag":
        cz = ctrl.discrete(1e-3)
        num, den = np.asarray(cz.num[0][0], float), np.asarray(cz.den[0][0], float)
        np.testing.assert_allclose(got["controller_z_num"], num / den[0], rtol=1e-9)
        np.testing.assert_allclose(got["controller_z_den"], den / den[0], rtol=1e-9)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_standalone_script_imports_no_qcar_web():
    for ctrl, scen in CASES.values():
        text = export.python_script(ctrl, scen)
        assert "qcar_web" not in text.replace("qcar_web.export", "")
        compile(text, "design.py", "exec")


#: The names a script's "Needs" line uses for the modules it imports.
DIST_NAMES = {"control": "python-control", "numpy": "numpy", "scipy": "scipy",
              "matplotlib": "matplotlib", "qcar_web": "qcar_web"}
STDLIB = {"json", "math", "sys"}


def _imported(text) -> set[str]:
    import ast
    mods = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods.add(node.module.split(".")[0])
    return mods - STDLIB


@pytest.mark.parametrize("maker", ["python_script", "notebook_script"])
def test_the_needs_line_names_every_import(maker):
    """What a script says it needs is every package it imports (matplotlib included)."""
    for ctrl, scen in CASES.values():
        text = getattr(export, maker)(ctrl, scen)
        needs = next(line for line in text.splitlines() if "Needs " in line)
        for mod in _imported(text):
            assert DIST_NAMES[mod] in needs, (maker, mod, needs)


@pytest.mark.parametrize("name", ["leadlag", "lq-model-a-scen"])
def test_notebook_script_prints_what_the_standalone_one_prints(name, script_runs, tmp_path):
    ctrl, scen = CASES[name]
    text = export.notebook_script(ctrl, scen)
    line = next(ln for ln in text.splitlines() if ln.startswith("ctrl = "))
    assert eval(line[len("ctrl = "):], {"qw": qw}) == ctrl       # the design, rebuilt
    path = tmp_path / "notebook.py"
    path.write_text(text)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    standalone = script_runs[name][0]
    wanted = [ln for ln in standalone.splitlines() if ": phase margin" in ln
              or ln.startswith("Ideal mode with")]
    wanted += [ln.split(" (cam")[0] + ln.split(")", 1)[1] for ln in standalone.splitlines()
               if ln.startswith("Ideal-mode attenuation")]
    assert len(wanted) >= 2
    for ln in wanted:
        assert ln in proc.stdout.splitlines(), (ln, proc.stdout)


@pytest.mark.parametrize("design", [qw.Fuzzy(), qw.LQServo(), qw.SlidingMode(guard="sign")])
def test_notebook_script_rebuilds_the_design(design):
    """The notebook's set-up cell (imports and ``ctrl = ...``) rebuilds an equal design, also
    where its repr names nested classes (the fuzzy sets and rules)."""
    text = export.notebook_script(design)
    setup = text.split("# %% Stability margins", 1)[0]
    scope = {}
    exec(compile(setup, "notebook.py", "exec"), scope)
    assert scope["ctrl"] == design
    assert scope["cam"] == qw.CamRoad()


def test_a_road_that_is_not_a_cam_is_measured_on_the_thesis_cam():
    scen = scenario_from_params({**DEFAULTS, "road": "bump"})
    for text in (export.python_script(qw.LeadLag(), scen),
                 export.notebook_script(qw.LeadLag(), scen),
                 export.matlab_script(qw.LeadLag(), scen)):
        assert "is not a cam; the attenuation is measured on the thesis's cam" in text
    assert "CAM_FREQ_HZ = 3.5\n" in export.python_script(qw.LeadLag(), scen)


def test_scripts_refuse_a_foreign_controller():
    with pytest.raises(ValueError, match="no script export"):
        export.python_script(object())
