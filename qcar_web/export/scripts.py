"""A design as Python: a standalone script (numpy, scipy, python-control, matplotlib) and a
notebook script (qcar_web, matplotlib).

:func:`python_script` writes a script that rebuilds the plant (eq. 4) and the controller with
nothing of qcar_web: the lead-lag from its zeros, poles and gain (Tustin by python-control),
the LQ servo by solving its two Riccati equations with SciPy, the fuzzy map as its lookup
table, the sliding mode from its gains.  It prints the stability margins (linear controllers)
and the ideal-mode attenuation on the cam ("NN.N %"), with and without the design current
limit, simulating the sampled loop exactly as the library's ideal mode does (exact ZOH plant,
first-order hold on the road velocity), and saves the Bode diagram as a PNG with matplotlib's
non-interactive Agg backend, so it runs headless.  Its last line is ``RESULTS = {...}`` (JSON,
full precision), which the tests compare with the library's own figures.

:func:`notebook_script` is the same study with the qcar_web API, for a student to carry on.
"""
from __future__ import annotations

import json
from dataclasses import fields, is_dataclass

from ..actuator import Actuator
from ..codegen import fill as _fill
from ..codegen import py_num
from ..kinds import KINDS, kind_of
from ..params import Scenario
from ..plant import QuarterCar
from ..road import CamRoad

#: Where the script saves its Bode diagram when given no path.
BODE_FILE = "qcar-bode.png"


def _default_scenario() -> Scenario:
    """The thesis's cam (3.5 Hz, 30 mm), 10 s with the controller off at 5 s."""
    return Scenario(road=CamRoad(), duration_s=10.0, switch_off_s=5.0, ideal=True,
                    limit_in_ideal=False, actuator=Actuator())


def _cam_of(scenario: Scenario) -> tuple[CamRoad, str]:
    """The cam the attenuation is measured on, and a sentence when it is not the scenario's."""
    if isinstance(scenario.road, CamRoad):
        return scenario.road, ""
    return CamRoad(), (f"the scenario's road ({scenario.road.label}) is not a cam; the "
                       "attenuation is measured on the thesis's cam")


def _key(controller) -> str:
    """The controller's kind key; ``ValueError`` for anything not a registered kind."""
    try:
        return kind_of(controller).key
    except ValueError as exc:
        raise ValueError(f"no script export: {exc}") from None


_HEAD = '''#!/usr/bin/env python3
"""@@LABEL@@ on the quarter-car active-suspension test bed, exported by qcar-web.

Design: @@DESIGN@@

Needs numpy, scipy, python-control and matplotlib (python-control installs it).  Builds
the plant (thesis eq. 4) and the controller, prints the stability margins (linear
controllers) and the ideal-mode attenuation on the cam (perfect measurement, sampled at
1 kHz), with and without the design current limit, and saves the Bode diagram to
@@BODE@@ (or the path given as the first argument) with matplotlib's Agg backend.
"""
import json
import math
import sys

import control
import matplotlib
import numpy as np
import scipy.linalg as sla

matplotlib.use("Agg")              # headless: draw into a file, never open a window
import matplotlib.pyplot as plt  # noqa: E402

# --- plant: Table 1 and eq. (4), state [xs', xus', xs - xus, xus - xr] -----------------------
MS_KG = @@MS@@
MUS_KG = @@MUS@@
K_N_PER_M = @@K@@
CW_N_S_PER_M = @@CW@@
KW_N_PER_M = @@KW@@
ROAD_INPUT = @@ROAD_INPUT@@            # "eq3": the road also acts through the tire damper
DT_S = @@DT@@                         # control period (the bed's DS1104 runs 1 kHz)
A = np.array([[0.0, 0.0, -K_N_PER_M / MS_KG, 0.0],
              [0.0, -CW_N_S_PER_M / MUS_KG, K_N_PER_M / MUS_KG, -KW_N_PER_M / MUS_KG],
              [1.0, -1.0, 0.0, 0.0],
              [0.0, 1.0, 0.0, 0.0]])
B_FORCE = np.array([1.0 / MS_KG, -1.0 / MUS_KG, 0.0, 0.0])
B_ROAD = np.array([0.0, CW_N_S_PER_M / MUS_KG if ROAD_INPUT == "eq3" else 0.0, 0.0, -1.0])
C_VEL = np.array([[1.0, 0.0, 0.0, 0.0]])
G = control.ss(A, B_FORCE.reshape(4, 1), C_VEL, 0.0)          # G(s) = xs'/F, eq. (5)

# --- actuator: the design current limit of eq. (1)'s phase currents --------------------------
C_INV_A_PER_N = @@CINV@@
PITCH_M = @@PITCH@@
OFFSET_M = @@OFFSET@@
DESIGN_LIMIT_A = @@LIMIT@@

# --- the run: the cam, controller on from 0 s, off at SWITCH_OFF_S ---------------------------
CAM_FREQ_HZ = @@FREQ@@
CAM_AMPLITUDE_M = @@AMP@@
DURATION_S = @@DURATION@@
SWITCH_OFF_S = @@SWITCH_OFF@@
'''

_TAIL = '''

# --- the sampled loop in ideal mode ----------------------------------------------------------
def sampled_plant():
    """Exact sampling of the 5-state plant [eq. (4) states, xs]: ZOH on the force, first-order
    hold on the road velocity."""
    a = np.zeros((5, 5))
    a[:4, :4] = A
    a[4, 0] = 1.0
    m = np.zeros((6, 6))
    m[:5, :5] = a
    m[:4, 5] = B_FORCE
    e = sla.expm(m * DT_S)
    m2 = np.zeros((7, 7))
    m2[:5, :5] = a * DT_S
    m2[:4, 5] = B_ROAD * DT_S
    m2[5, 6] = 1.0
    e2 = sla.expm(m2)
    return e[:5, :5], e[:5, 5], e2[:5, 5], e2[:5, 6]


def design_limited(u, deflection_m):
    """Scale the command so that no phase current of eq. (1) exceeds DESIGN_LIMIT_A."""
    ang = 2.0 * math.pi / PITCH_M * (deflection_m + OFFSET_M)
    c, s = math.cos(ang), math.sin(ang)
    peak = C_INV_A_PER_N * abs(u) * max(abs(2.0 * c), abs(-c + math.sqrt(3.0) * s),
                                        abs(-c - math.sqrt(3.0) * s))
    return u * DESIGN_LIMIT_A / peak if peak > DESIGN_LIMIT_A else u


def run(limit):
    """The closed loop with perfect measurement: (t, xs', controller on, diverged)."""
    phi, g_f, g_r0, g_r1 = sampled_plant()
    n = round(DURATION_S / DT_S)
    t = np.arange(n) * DT_S
    w = 2.0 * math.pi * CAM_FREQ_HZ
    r_dot = CAM_AMPLITUDE_M * w * np.cos(w * np.arange(n + 1) * DT_S)
    on = t < SWITCH_OFF_S - 1e-12
    x, xc = np.zeros(5), np.zeros(NC)
    v_s = np.empty(n)
    for k in range(n):
        meas = x[[0, 1, 2, 4]]                       # xs', xus', xs - xus, xs
        v_s[k] = x[0]
        u = output_stage(CC @ xc + DC @ meas) if on[k] else 0.0
        if limit:
            u = design_limited(u, meas[2])
        xc = AC @ xc + BC @ meas + BU * u
        x = phi @ x + g_f * u + g_r0 * r_dot[k] + g_r1 * (r_dot[k + 1] - r_dot[k])
        if not (np.all(np.abs(x) < 1e3) and np.all(np.abs(xc) < 1e9)):
            return t[:k + 1], v_s[:k + 1], on[:k + 1], True
    return t, v_s, on, False


def steady(mask, window_s=2.0):
    """The last window_s of the last run where mask holds (its last half if shorter)."""
    idx = np.flatnonzero(mask)
    end = int(idx[-1]) + 1
    before = np.flatnonzero(~mask[:end])
    start = int(before[-1]) + 1 if before.size else 0
    n_win = round(window_s / DT_S)
    n = n_win if end - start >= 2 * n_win else (end - start) // 2
    return slice(end - n, end)


def attenuation_pct(limit):
    """(1 - p2p(xs', controller on) / p2p(xs', off)) * 100 in the steady windows; None if
    the loop diverged."""
    t, v, on, diverged = run(limit)
    if diverged:
        return None, float(t[-1])
    return float((1.0 - np.ptp(v[steady(on)]) / np.ptp(v[steady(~on)])) * 100.0), None


def margins(loop):
    """Phase margin (the smallest of 180 - |arg L| over the gain crossovers) and gain margin
    (the phase crossover nearest to |L| = 1; None: there is none)."""
    _, _, _, w_pc, w_gc, _ = control.stability_margins(loop, returnall=True)
    pm = [(180.0 - abs(math.degrees(np.angle(complex(control.evalfr(loop, 1j * w))))), float(w))
          for w in np.atleast_1d(w_gc) if w > 0]
    gm = []
    for w in np.atleast_1d(w_pc):
        h = complex(control.evalfr(loop, 1j * w))
        if w > 0 and h.real < 0 and abs(h) > 0:
            gm.append((-20.0 * math.log10(abs(h)), float(w)))
    return min(pm) if pm else (None, None), min(gm, key=lambda g: abs(g[0])) if gm else (
        None, None)


def bode(path):
    omega = np.logspace(-1, math.log10(math.pi / DT_S), 600)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for name, sys_ in BODE:
        h = np.array([complex(control.evalfr(sys_, 1j * w)) for w in omega])
        ax_m.semilogx(omega, 20.0 * np.log10(np.abs(h)), label=name)
        ax_p.semilogx(omega, np.degrees(np.unwrap(np.angle(h))), label=name)
    ax_m.axvline(2.0 * math.pi * CAM_FREQ_HZ, color="0.6", ls=":")
    ax_p.axvline(2.0 * math.pi * CAM_FREQ_HZ, color="0.6", ls=":")
    ax_m.set_ylabel("magnitude, dB")
    ax_p.set_ylabel("phase, deg")
    ax_p.set_xlabel("frequency, rad/s")
    ax_m.legend()
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    fig.suptitle(TITLE)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else BODE_FILE
    results = {"margins": {}, **REPORT}
    print(TITLE)
    for name, loop in LOOPS:
        (pm, w_pm), (gm, w_gm) = margins(loop)
        results["margins"][name] = {"phase_margin_deg": pm, "phase_margin_rad_s": w_pm,
                                    "gain_margin_db": gm, "gain_margin_rad_s": w_gm}
        pm_s = "none" if pm is None else f"{pm:.1f} deg at {w_pm:.3g} rad/s"
        gm_s = "infinite" if gm is None else f"{gm:.1f} dB at {w_gm:.3g} rad/s"
        print(f"{name}: phase margin {pm_s}, gain margin {gm_s}")
    if not LOOPS:
        print("Nonlinear controller: no loop transfer function, no margins.")
    cam = f"cam {CAM_FREQ_HZ:g} Hz, {CAM_AMPLITUDE_M * 1e3:g} mm"
    for key, limit, label in (("attenuation_pct", False, f"Ideal-mode attenuation ({cam})"),
                              ("attenuation_limited_pct", True,
                               f"Ideal mode with the {DESIGN_LIMIT_A:g} A design limit")):
        att, t_div = attenuation_pct(limit)
        results[key] = att
        print(f"{label}: " + (f"{att:.1f} %" if att is not None else
                              f"none, the loop diverged at t = {t_div:.3f} s"))
    bode(path)
    print(f"Bode diagram: {path}")
    print("RESULTS = " + json.dumps(results))


if __name__ == "__main__":
    main()
'''


def _design_repr(controller) -> str:
    return repr(controller)


def python_script(controller, scenario: Scenario | None = None) -> str:
    """A standalone Python script of the design (module docstring): the text of a ``.py``.

    ``scenario`` (a :class:`qcar_web.params.Scenario`, None: the thesis's cam, 10 s, off at
    5 s) gives the cam, the run's timing and the actuator's design limit; a road that is not
    a cam is replaced by the thesis's cam (the attenuation is defined on the cam only).
    ``ValueError`` for a controller that is not one of the package's four.
    """
    key = _key(controller)
    scenario = scenario if scenario is not None else _default_scenario()
    cam, note = _cam_of(scenario)
    plant, dt_s, act = QuarterCar(), 1e-3, scenario.actuator
    label = getattr(controller, "label", key)
    head = _fill(_HEAD, {
        "LABEL": label, "DESIGN": _design_repr(controller) + (f"\nNote: {note}." if note else ""),
        "BODE": BODE_FILE, "MS": py_num(plant.ms), "MUS": py_num(plant.mus),
        "K": py_num(plant.k), "CW": py_num(plant.cw), "KW": py_num(plant.kw),
        "ROAD_INPUT": repr(plant.road_input), "DT": py_num(dt_s),
        "CINV": py_num(act.c_inv_a_per_n), "PITCH": py_num(act.pitch_m),
        "OFFSET": py_num(act.offset_m), "LIMIT": py_num(act.design_limit_a),
        "FREQ": py_num(cam.freq_hz), "AMP": py_num(cam.amplitude_m),
        "DURATION": py_num(scenario.duration_s), "SWITCH_OFF": py_num(scenario.switch_off_s)})
    title = f"TITLE = {label + ' (' + key + ')'!r}\nBODE_FILE = {BODE_FILE!r}\n"
    return head + title + KINDS[key].python_block(controller, plant, dt_s) + _TAIL


def _api_repr(obj) -> str:
    """``qw.<Class>(field=value, ...)`` of a frozen dataclass of the package."""
    if not is_dataclass(obj):
        return repr(obj)
    args = ", ".join(f"{f.name}={getattr(obj, f.name)!r}" for f in fields(obj) if f.init)
    return f"qw.{type(obj).__name__}({args})"


def _nested_imports(*objs) -> str:
    """``from <module> import <Class>`` lines for the dataclasses nested in ``objs``' fields
    (e.g. the fuzzy sets and rules), whose reprs name the bare class."""
    found = set()

    def walk(value, top):
        if is_dataclass(value) and not isinstance(value, type):
            if not top:
                found.add((type(value).__module__, type(value).__name__))
            for f in fields(value):
                walk(getattr(value, f.name), False)
        elif isinstance(value, (tuple, list)):
            for item in value:
                walk(item, False)

    for obj in objs:
        walk(obj, True)
    return "".join(f"from {mod} import {name}\n" for mod, name in sorted(found))


def notebook_script(controller, scenario: Scenario | None = None) -> str:
    """The same study with the qcar_web API (cells marked ``# %%``), the text of a ``.py``.

    Rebuilds the controller and the scenario as ``qw.<Class>(...)`` calls, prints the
    margins and the ideal-mode attenuation like :func:`python_script`, runs the scenario as
    the dashboard does and plots the response.
    """
    key = _key(controller)
    scenario = scenario if scenario is not None else _default_scenario()
    cam, note = _cam_of(scenario)
    run_kw = json.dumps({"duration_s": scenario.duration_s,
                         "switch_off_s": scenario.switch_off_s})
    return f'''# %% [markdown]
# {getattr(controller, "label", key)} on the quarter-car test bed (exported by qcar-web).
# Needs qcar_web (`pip install -e .` in the qcar-web repository) and matplotlib.
{f"# Note: {note}." if note else "# Road: the cam of the scenario."}

# %%
import qcar_web as qw
from qcar_web import analysis
from qcar_web.kinds import KINDS
{_nested_imports(controller, cam, scenario.actuator, scenario.road)}
plant = qw.QuarterCar()
ctrl = {_api_repr(controller)}
cam = {_api_repr(cam)}
actuator = {_api_repr(scenario.actuator)}
run = {run_kw}

# %% Stability margins (linear controllers; the dashboard's loops)
loops = KINDS[ctrl.key].loops(ctrl, plant)
for name, loop in loops:
    m = analysis.margins(loop)
    pm = "none" if m.phase_margin_deg is None else (
        f"{{m.phase_margin_deg:.1f}} deg at {{m.phase_margin_rad_s:.3g}} rad/s")
    gm = "infinite" if m.gain_margin_db is None else (
        f"{{m.gain_margin_db:.1f}} dB at {{m.gain_margin_rad_s:.3g}} rad/s")
    print(f"{{name}}: phase margin {{pm}}, gain margin {{gm}}")

# %% Ideal-mode attenuation on the cam, without and with the design current limit
for label, limit in (("Ideal-mode attenuation", False),
                     (f"Ideal mode with the {{actuator.design_limit_a:g}} A design limit", True)):
    res = qw.simulate(ctrl, road=cam, ideal=True, limit_in_ideal=limit, actuator=actuator, **run)
    print(f"{{label}}: " + (f"{{res.attenuation_pct:.1f}} %" if not res.diverged else
                          f"none, the loop diverged at t = {{res.t[-1]:.3f}} s"))

# %% The scenario as the dashboard runs it
scenario_road = {_api_repr(scenario.road)}
res = qw.simulate(ctrl, road=scenario_road, ideal={scenario.ideal!r},
                  limit_in_ideal={scenario.limit_in_ideal!r}, actuator=actuator, **run)
print("diverged" if res.diverged else res.metrics())

# %% Plot the sprung-mass velocity (matplotlib)
import matplotlib.pyplot as plt

plt.plot(res.t, res.sprung_velocity)
plt.xlabel("t, s")
plt.ylabel("xs', m/s")
plt.title(ctrl.label)
plt.show()
'''
