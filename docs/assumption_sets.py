"""Print docs/REPRODUCTION.md §8: each controller the thesis ran, under each reading, 3.5 Hz cam.

Run: ``.venv/bin/python docs/assumption_sets.py`` (a table per reading, its bounds, then its
eps sweep).  The six readings are the two choices of :mod:`qcar_web.assumptions` combined.
"""
import numpy as np

from qcar_web import CONTROLLERS, CamRoad, QuarterCar, analysis, simulate
from qcar_web import assumptions as A
from qcar_web.kinds import KINDS
from qcar_web.report import eps_sweep

ROAD = CamRoad(3.5, 0.03)
#: Section IV, measured on the bed: on / off peak-to-peak velocity (m/s), attenuation (%),
#: for every registered kind the thesis ran (a kind it did not run, skyhook, has no row).
THESIS = {key: (k.thesis_p2p_m_s["on"], k.thesis_p2p_m_s["off"], round(k.thesis_attenuation_pct))
          for key, k in KINDS.items() if k.thesis_p2p_m_s is not None}
MODES = (("bed", dict(ideal=False)), ("ideal+limit", dict(ideal=True, limit_in_ideal=True)))


def row(key, act, kw):
    """One table row and its (|attenuation diff|, |on-velocity diff|)."""
    r = simulate(CONTROLLERS[key](), road=ROAD, actuator=act, **kw)
    m, on = r.metrics(), r.controller_on
    over = A.exceedance_fraction(r.phase_currents, on, 4.0)
    peak = float(np.max(np.abs(r.phase_currents[on])))
    v_on, v_off, pct = THESIS[key]
    d, dv = m.attenuation_pct - pct, m.v_p2p_on_m_s - v_on
    cells = (f"{m.attenuation_pct:.1f}", f"{m.v_p2p_on_m_s:.3f} / {m.v_p2p_off_m_s:.3f}",
             f"{peak:.2f}", f"{100 * over:.1f} %", f"{pct}", f"{v_on:.2f} / {v_off:.2f}",
             f"{d:+.1f}", f"{dv:+.3f}")
    return "| " + " | ".join(cells) + " |", (abs(d), abs(dv))


for name, reading in A.ALL_READINGS.items():
    act = reading.actuator(4.0)
    bounds = {mode: (analysis.lower_bound(ROAD, QuarterCar(), act, hardware=hw).attenuation_pct,
                     analysis.attenuation_ceiling(ROAD, QuarterCar(), act, hardware=hw))
              for mode, hw in (("bed", True), ("ideal+limit", False))}
    shown = "; ".join(f"{mode} {lo:.1f}-{hi:.1f} %" for mode, (lo, hi) in bounds.items())
    print(f"\n### {name} ({reading.reading_label}): C = {act.c_inv_a_per_n:.5f} A/N, clamp "
          f"{act.design_limit_a:g} A; best achievable between the lower and upper bound: "
          f"{shown}\n")
    print("| controller | mode | atten % | on / off m/s | peak A (on) | > 4 A (on) | thesis % "
          "| thesis on / off | diff pts | on diff m/s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    errs = {}
    for mode, kw in MODES:
        for key in THESIS:
            text, err = row(key, act, kw)
            print(f"| {key} | {mode} " + text)
            errs.setdefault(mode, []).append(err)
    for mode, e in errs.items():
        e = np.array(e)
        print(f"\n{name} {mode}: mean |diff| {e[:, 0].mean():.1f} points, "
              f"mean |on diff| {e[:, 1].mean():.3f} m/s")
    for mode, kw in MODES:
        sweep = eps_sweep(actuator=act, **{k: v for k, v in kw.items() if v})
        print(f"eps sweep {mode}: "
              + ", ".join(f"{p['eps']:.3f}: {p['attenuation_pct']:.1f}" for p in sweep))
