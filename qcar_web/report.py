"""The reproduction report: the model's figures beside the thesis's (issue 3, MODEL.md §4-5).

Pure functions, no printing: :func:`reproduce` runs every controller at its thesis defaults on
the 3.5 Hz cam in three modes and gathers the design figures into a JSON-ready ``dict``;
:func:`format_table` renders it as text; :func:`eps_sweep` sweeps the sliding-mode guard width
(Figs. 20-22); :func:`smc_guard_readings` repeats it under each documented reading of eq. (29)'s
guard (REPRODUCTION.md §9).  ``python -m qcar_web report [--json] [--eps-sweep]`` prints them.

Modes of each run (10 s, controller on for the first half, off for the second, as in the
thesis's experiments; attenuation from the last 2 s of each half):

- ``bed``: the test bed: sensor chain, 4 A design limit, D/A and amplifier limits.
- ``ideal``: perfect state measurement, no limits at all.
- ``ideal_with_limit``: perfect measurement, only the 4 A design limit (``limit_in_ideal``).
  The sliding mode needs it: with the thesis's gains its sampled equivalent control is
  unstable at 1 kHz (:func:`smc_equivalent_poles`), so its unlimited ideal run diverges.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import analysis, metrics, sweeps
from .actuator import Actuator
from .controllers.smc import high_frequency_fraction, switching_rate_hz
from .engine import discretize
from .kinds import CONTROLLERS, KINDS, THESIS_ATTENUATION_PCT
from .linearloop import closed_loop_poles
from .loopform import (
    MEAS_DEFLECTION,
    MEAS_SPRUNG_POS,
    MEAS_SPRUNG_VEL,
    N_MEAS,
    N_OUT,
    LoopForm,
    static_gain,
)
from .plant import QuarterCar
from .road import CamRoad
from .sensors import Sensors
from .simulation import simulate
from .validation import check_range

#: Thesis Section IV: peak-to-peak sprung velocity with the controller on / off, m/s.
#: (each kind's ``thesis_p2p_m_s``, :mod:`qcar_web.kinds`).
THESIS_P2P_M_S = {key: kind.thesis_p2p_m_s for key, kind in KINDS.items()
                  if kind.thesis_p2p_m_s is not None}
#: Figures the thesis states for the lead-lag loop (Fig. 8 caption, Section III.A text).
THESIS_LEADLAG = {"gain_margin_db": 28.2, "phase_margin_deg": 66.4,
                  "loop_gain_at_22_rad_s_db": 56.0, "bandwidth_rad_s": [10.0, 80.0]}
#: Thesis Section I: force "up to 29.6 N with a +-6-A phase current".
THESIS_FORCE_AT_6A_N = 29.6
#: Fuzzy forces the thesis states (Section III.C), error m/s -> N.
THESIS_FUZZY_FORCE_N = {"-0.1": -4.04, "0.1": 8.01}
#: Guard widths of Figs. 20-22 (0.002 ... 0.009).
DEFAULT_EPS = tuple(round(0.001 * i, 3) for i in range(2, 10))
#: Road frequency used by the thesis to quote loop gains, rad/s ("22 rad/s").
THESIS_ROAD_RAD_S = 22.0

MODES = {"bed": dict(ideal=False), "ideal": dict(ideal=True),
         "ideal_with_limit": dict(ideal=True, limit_in_ideal=True)}


# --- helpers ---------------------------------------------------------------------------------
def _f(x) -> float | None:
    """A JSON-safe float (None for None / NaN / inf)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _list(a) -> list:
    return [_f(v) for v in np.asarray(a, float).ravel()]


def _complex_list(a) -> list:
    """Complex numbers as ``[re, im]`` pairs (JSON has no complex)."""
    return [[_f(z.real), _f(z.imag)] for z in np.asarray(a, complex).ravel()]


def _margins_dict(m: analysis.Margins) -> dict:
    return {"crossover_rad_s": [_f(w) for w in m.gain_crossovers_rad_s],
            "phase_margin_deg": _f(m.phase_margin_deg),
            "phase_margin_rad_s": _f(m.phase_margin_rad_s),
            "phase_margins_deg": [_f(p) for p in m.phase_margins_deg],
            "gain_margin_db": _f(m.gain_margin_db),
            "gain_margin_rad_s": _f(m.gain_margin_rad_s),
            "phase_crossovers_rad_s": [_f(w) for w in m.phase_crossovers_rad_s],
            "stable": bool(m.stable)}


def run_summary(res) -> dict:
    """Attenuation, p2p on/off, currents, time at the limit and stability of one run."""
    out = {"diverged": bool(res.diverged), "unstable": bool(res.unstable),
           "unstable_poles": _complex_list(res.unstable_poles)}
    if res.diverged:
        out.update(attenuation_pct=None, p2p_on_m_s=None, p2p_off_m_s=None,
                   peak_phase_current_a=None, rms_phase_current_a=None,
                   fraction_at_limit=None, diverged_at_s=_f(res.t[-1]))
        return out
    m = res.metrics()
    out.update(attenuation_pct=_f(m.attenuation_pct), p2p_on_m_s=_f(m.v_p2p_on_m_s),
               p2p_off_m_s=_f(m.v_p2p_off_m_s), peak_phase_current_a=_f(m.current_peak_a),
               rms_phase_current_a=_f(m.current_rms_a),
               fraction_at_limit=_f(m.fraction_at_limit))
    return out


def smc_equivalent_poles(controller=None, plant: QuarterCar = QuarterCar(),
                         dt_s: float = 1e-3) -> np.ndarray:
    """Sampled closed-loop poles of the sliding mode's linear part, no limit, no switching.

    Eq. (29) is ``u = k (xs - xus) - (Ms w1/w2) xs' - (Ms alpha/w2) sgn(s)``; without its small
    switching term it is a static velocity feedback of ``Ms w1/w2`` (6897 N s/m at the thesis
    gains), whose sampled sprung-velocity pole sits near ``1 - (w1/w2) dt`` (-2 at 1 kHz).
    """
    from .controllers import SlidingMode
    c = SlidingMode() if controller is None else controller
    g = np.zeros(N_MEAS)
    g[MEAS_DEFLECTION] = plant.k
    g[MEAS_SPRUNG_VEL] = -plant.ms * c.w1 / c.w2
    return closed_loop_poles(static_gain(g, dt_s), discretize(plant, dt_s))


# --- the report --------------------------------------------------------------------------------
def reading_of_actuator(actuator: Actuator) -> dict:
    """``{"name", "label"}`` of the reading of the thesis an actuator is
    (:mod:`qcar_web.assumptions`), or ``{"name": None, "label": "none of the readings"}``."""
    from . import assumptions
    for r in assumptions.ALL_READINGS.values():
        if r.actuator(actuator.design_limit_a) == actuator:
            return {"name": r.name, "label": r.reading_label}
    return {"name": None, "label": "none of the readings (an actuator of its own)"}


def reproduce(plant: QuarterCar = QuarterCar(), road=None, duration_s: float = 10.0,
              sensors: Sensors = Sensors(), actuator: Actuator = Actuator(),
              dt_s: float = 1e-3, seed: int = 0, controllers: dict | None = None) -> dict:
    """Reproduce the thesis's figures with the model; a JSON-ready dict.

    Parameters
    ----------
    plant, road, duration_s, sensors, actuator, dt_s, seed
        As :func:`qcar_web.simulate` (road default: the 3.5 Hz, 0.03 m cam).
    controllers : dict key -> design, optional
        Designs to report (default: each of ``CONTROLLERS`` at its thesis defaults).

    Returns
    -------
    dict
        ``{"plant": {"num", "den", ...}, "controllers": {key: {...}}, "thesis": {key: %},
        ...}``.  Each controller entry holds ``attenuation_pct`` and ``peak_phase_current_a``
        of the test-bed run, ``attenuation_ideal_pct`` / ``attenuation_ideal_with_limit_pct``,
        the three run summaries under ``runs`` and the controller's design figures (lead-lag
        margins, LQ gains and Kalman gain, fuzzy forces, sliding-mode equivalent control).
        Unbounded or unmeasurable figures are ``None`` (JSON ``null``).
    """
    road = CamRoad(3.5) if road is None else road
    designs = {k: cls() for k, cls in CONTROLLERS.items()} if controllers is None else controllers
    num, den = (np.asarray(p, float) for p in (plant.g().num[0][0], plant.g().den[0][0]))
    out = {"plant": {"num": _list(num), "den": _list(den),
                     "natural_frequencies_hz": _list(plant.natural_frequencies_hz()),
                     "road_input": plant.road_input},
           "road": road.to_dict() if hasattr(road, "to_dict") else repr(road),
           "duration_s": float(duration_s), "dt_s": float(dt_s),
           "reading": reading_of_actuator(actuator),
           "actuator": {"force_at_6a_n": _f(actuator.max_force_n(6.0)),
                        "thesis_force_at_6a_n": THESIS_FORCE_AT_6A_N,
                        "force_at_design_limit_n": _f(actuator.max_force_n()),
                        "design_limit_a": float(actuator.design_limit_a)},
           "controllers": {}, "thesis": {k: float(v) for k, v in THESIS_ATTENUATION_PCT.items()},
           "thesis_p2p_m_s": THESIS_P2P_M_S}
    for key, design in designs.items():
        runs = {mode: run_summary(simulate(design, road=road, plant=plant, duration_s=duration_s,
                                           dt_s=dt_s, sensors=sensors, actuator=actuator,
                                           seed=seed, **kw))
                for mode, kw in MODES.items()}
        entry = {"label": getattr(design, "label", key),
                 "attenuation_pct": runs["bed"]["attenuation_pct"],
                 "peak_phase_current_a": runs["bed"]["peak_phase_current_a"],
                 "attenuation_ideal_pct": runs["ideal"]["attenuation_pct"],
                 "attenuation_ideal_with_limit_pct": runs["ideal_with_limit"]["attenuation_pct"],
                 "runs": runs}
        entry.update(_design_figures(key, design, plant, dt_s))
        out["controllers"][key] = entry
    return out


def _design_figures(key: str, design, plant: QuarterCar, dt_s: float) -> dict:
    """Controller-specific design figures for :func:`reproduce`."""
    if key == "leadlag":
        lc = analysis.continuous_loop(plant, design)
        ld = analysis.discrete_loop(plant, design, dt_s)
        mc = _margins_dict(analysis.margins(lc))
        w_road = THESIS_ROAD_RAD_S
        c_tf = design.tf()
        return {**{k: mc[k] for k in ("crossover_rad_s", "gain_margin_db", "phase_margin_deg")},
                "continuous": mc, "discrete_1khz": _margins_dict(analysis.margins(ld)),
                "loop_gain_at_22_rad_s_db": _f(analysis.loop_gain_at(lc, w_road)),
                "controller_gain_at_22_rad_s_db": _f(analysis.loop_gain_at(c_tf, w_road)),
                "controller_dc_gain_db": _f(analysis.loop_gain_at(c_tf, 0.0)),
                "sensitivity_at_22_rad_s_db": _f(analysis.sensitivity(lc, w_road)),
                "thesis": THESIS_LEADLAG}
    if key == "lq":
        d = design.design(plant)
        return {"gains": _list(d.gains), "kalman_gain": _list(d.kalman_gain),
                "feasible": bool(d.feasible),
                "integrator_uncontrollable": bool(d.integrator_uncontrollable),
                "design_leak_rad_s": _f(d.design_leak_rad_s),
                "design_notes": list(d.notes),
                "thesis_gains": [0.0013, 147.58, -25.7212, 0.0, 272.5471],
                "thesis_kalman_gain": [46.9286, 41.9643, -1.6644, -28.9742]}
    if key == "fuzzy":
        forces = {s: _f(design.force(float(s))) for s in THESIS_FUZZY_FORCE_N}
        return {"force_at_error": forces, "thesis_force_at_error": THESIS_FUZZY_FORCE_N,
                "fired_at_-0.1": list(design.inference(-0.1).fired),
                "slope_near_zero_n_s_per_m": {"-0.01": _f(design.force(-0.01) / -0.01),
                                              "0.01": _f(design.force(0.01) / 0.01)},
                "table_max_error_n": _f(design.table_max_error_n())}
    if key == "smc":
        poles = smc_equivalent_poles(design, plant, dt_s)
        return {"equivalent_velocity_gain_n_s_per_m": _f(plant.ms * design.w1 / design.w2),
                "switching_gain_n": _f(design.switching_gain_n(plant)),
                "equivalent_control_poles_1khz": _complex_list(poles),
                "equivalent_control_max_pole_modulus": _f(np.max(np.abs(poles))),
                "eps": float(design.eps), "guard": design.guard}
    return {}


# --- sliding-mode eps sweep -------------------------------------------------------------------
def eps_sweep(eps_values=DEFAULT_EPS, *, ideal: bool = False, limit_in_ideal: bool = False,
              guard: str = "deadband", plant: QuarterCar = QuarterCar(), road=None,
              duration_s: float = 10.0, sensors: Sensors = Sensors(),
              actuator: Actuator = Actuator(), seed: int = 0) -> list[dict]:
    """Sliding mode at each guard width ``eps`` (Figs. 20-22); one dict per eps.

    Keys: ``eps``, ``attenuation_pct``, ``p2p_on_m_s``, ``peak_phase_current_a``,
    ``fraction_at_limit`` (samples with a phase at the 4 A limit), ``fraction_in_band``
    (samples with ``|s| <= eps``, where the thesis's guard applies no control),
    ``switching_rate_hz`` (changes of the applied switch term) and ``hf_force_fraction``
    (force power above 50 Hz), all over the steady window of the controller-on half.
    ``s`` is computed from the measurements the controller saw.
    """
    from .controllers import SlidingMode
    eps_values = [check_range("eps", eps, 0.0, 10.0) for eps in eps_values]
    sw = sweeps.sweep(SlidingMode(guard=guard), "eps", eps_values, reduce=_eps_row,
                      road=CamRoad(3.5) if road is None else road, plant=plant,
                      duration_s=duration_s, ideal=ideal, limit_in_ideal=limit_in_ideal,
                      sensors=sensors, actuator=actuator, seed=seed)
    return list(sw.points)


def _eps_row(c, **sim_kwargs) -> dict:
    """One row of :func:`eps_sweep`: the run of sliding mode ``c`` reduced to its figures."""
    res = simulate(c, **sim_kwargs)
    row = {"eps": c.eps, **{k: v for k, v in run_summary(res).items()
                            if k in ("attenuation_pct", "p2p_on_m_s", "peak_phase_current_a",
                                     "fraction_at_limit", "diverged")}}
    if not res.diverged:
        w = metrics.steady_window(res.t, res.controller_on)
        s = c.switching_function(res.measurements[w, MEAS_SPRUNG_POS],
                                 res.measurements[w, MEAS_SPRUNG_VEL])
        row.update(fraction_in_band=_f(np.mean(np.abs(s) <= c.eps)),
                   switching_rate_hz=_f(switching_rate_hz(s, c.eps, res.t[w])),
                   hf_force_fraction=_f(high_frequency_fraction(res.force[w], res.dt_s)),
                   s_rms=_f(np.sqrt(np.mean(s * s))))
    return row


# --- fuzzy defaults, re-derived ---------------------------------------------------------------
#: Decimals the fuzzy defaults are written with: the fit is the default to half a unit there.
FUZZY_FIT_DECIMALS = 3


def fit_fuzzy_defaults(base=None, xtol: float = 1e-12) -> dict:
    """Re-derive the fuzzy defaults the thesis's two stated forces fix (Section III.C).

    The thesis draws the sets (Fig. 15) and states two forces of eq. (20):
    F(-0.1 m/s) = -4.04 N with only NSE and NME firing, and F(+0.1 m/s) = +8.01 N.  With the
    input sets, the domains and the output half-widths as drawn (``base``: the knobs of
    :func:`~qcar_web.controllers.fuzzy.knob_sets`, default
    :data:`~qcar_web.controllers.fuzzy.KNOB_DEFAULTS`), two parameters remain, one per force:

    1. the NMF/PMF peak ``c`` (``out_centers[1] = -c``, ``out_centers[5] = +c``): F(-0.1)
       involves only NSF and NMF, so it fixes ``c`` alone (``scipy.optimize.brentq`` on
       ``F(-0.1; c) + 4.04``, monotone in ``c`` over the bracket, which keeps the sets
       ordered and inside the domain);
    2. then ``psf_widening`` ``w`` from F(+0.1) (PSE, PME fire: PSF, PMF), by ``brentq`` on
       ``F(+0.1; c, w) - 8.01``, monotone in ``w`` up to the domain edge.

    Returns a JSON-ready dict: ``fitted`` and ``defaults`` (``pmf_peak``, ``psf_widening``,
    fractions of the domains), ``max_abs_difference``, ``forces_n`` (at the fit and at the
    defaults, by error), ``fired_at_-0.1`` (at the fit) and the thesis's forces.
    """
    from scipy.optimize import brentq

    from .controllers import Fuzzy
    from .controllers.fuzzy import KNOB_DEFAULTS
    base = dict(KNOB_DEFAULTS, **(base or {}))
    f_neg, f_pos = THESIS_FUZZY_FORCE_N["-0.1"], THESIS_FUZZY_FORCE_N["0.1"]
    oc = base["out_centers"]
    ow = base["out_half_widths"]

    def with_peak(c, w=base["psf_widening"]):
        centers = (*oc[:1], -c, *oc[2:5], c, *oc[6:])
        return Fuzzy.from_knobs(**dict(base, out_centers=centers, psf_widening=w))

    # c between the NSF/PSF peak and the end set's peak, NMF/PMF feet inside the domain
    lo = oc[4] + 1e-6
    hi = min(oc[6], 1.0 - ow[5]) - 1e-6
    c = brentq(lambda x: with_peak(x).force(-0.1) - f_neg, lo, hi, xtol=xtol)
    w_hi = 1.0 - oc[4] - ow[4]                       # PSF's widened foot at the domain edge
    w = brentq(lambda x: with_peak(c, x).force(0.1) - f_pos, 0.0, w_hi, xtol=xtol)
    fit = with_peak(c, w)
    fitted = {"pmf_peak": float(c), "psf_widening": float(w)}
    defaults = {"pmf_peak": float(oc[5]), "psf_widening": float(base["psf_widening"])}
    base = Fuzzy.from_knobs(**base)
    return {"fitted": fitted, "defaults": defaults,
            "max_abs_difference": max(abs(fitted[k] - defaults[k]) for k in fitted),
            "forces_n": {"fit": {e: _f(fit.force(float(e))) for e in THESIS_FUZZY_FORCE_N},
                         "defaults": {e: _f(base.force(float(e))) for e in THESIS_FUZZY_FORCE_N}},
            "fired_at_-0.1": list(fit.inference(-0.1).fired),
            "thesis_force_n": dict(THESIS_FUZZY_FORCE_N)}


def format_fuzzy_fit(fit: dict) -> str:
    """:func:`fit_fuzzy_defaults` as text: fitted values beside the package defaults."""
    rows = [f"{'parameter':14s} {'fitted':>12s} {'default':>9s} {'difference':>11s}"]
    for k, v in fit["fitted"].items():
        d = fit["defaults"][k]
        rows.append(f"{k:14s} {v:12.6f} {d:9.{FUZZY_FIT_DECIMALS}f} {v - d:+11.2e}")
    fn = fit["forces_n"]
    rows.append("")
    for e in fit["thesis_force_n"]:
        rows.append(f"F({float(e):+.1f} m/s): fit {fn['fit'][e]:+.4f} N, defaults "
                    f"{fn['defaults'][e]:+.4f} N, thesis {fit['thesis_force_n'][e]:+.2f} N")
    rows.append("fired at -0.1 m/s (fit): " + ", ".join(fit["fired_at_-0.1"]))
    return "\n".join(rows)


# --- text -------------------------------------------------------------------------------------
def _fmt(x, spec: str = ".1f", none: str = "-") -> str:
    return none if x is None else format(x, spec)


def format_table(data: dict) -> str:
    """The report of :func:`reproduce` as a plain-text table plus design figures."""
    lines = []
    p = data["plant"]
    lines.append("Plant G(s) = xs'/F (eq. 5): num " + ", ".join(f"{v:.4g}" for v in p["num"])
                 + "; den " + ", ".join(f"{v:.4g}" for v in p["den"]))
    a = data["actuator"]
    if "reading" in data:
        lines.append(f"Reading: {data['reading']['label']} (qcar_web.assumptions; the "
                     f"dashboard's and qw.Actuator()'s default is as printed)")
    lines.append(f"Actuator: {a['force_at_6a_n']:.2f} N at 6 A from eq. (1) (thesis: "
                 f"{a['thesis_force_at_6a_n']} N); {a['force_at_design_limit_n']:.2f} N at the "
                 f"{a['design_limit_a']:g} A design limit")
    lines.append("")
    hdr = (f"{'controller':<11}{'bed %':>7}{'ideal %':>9}{'ideal+4A %':>11}{'on m/s':>8}"
           f"{'off m/s':>8}{'Ipk A':>7}{'at lim':>7}{'thesis %':>9}{'thesis on/off':>15}")
    lines += [hdr, "-" * len(hdr)]
    for key, c in data["controllers"].items():
        bed = c["runs"]["bed"]
        ideal = c["attenuation_ideal_pct"]
        ideal_s = "diverged" if c["runs"]["ideal"]["diverged"] else _fmt(ideal)
        tp = data.get("thesis_p2p_m_s", {}).get(key)
        tps = f"{tp['on']:.2f}/{tp['off']:.2f}" if tp else "-"
        lines.append(f"{key:<11}{_fmt(c['attenuation_pct']):>7}{ideal_s:>9}"
                     f"{_fmt(c['attenuation_ideal_with_limit_pct']):>11}"
                     f"{_fmt(bed['p2p_on_m_s'], '.3f'):>8}{_fmt(bed['p2p_off_m_s'], '.3f'):>8}"
                     f"{_fmt(c['peak_phase_current_a'], '.2f'):>7}"
                     f"{_fmt(bed['fraction_at_limit'], '.2f'):>7}"
                     f"{_fmt(data['thesis'].get(key), '.0f'):>9}{tps:>15}")
    lines.append("(bed: sensors + 4 A limit + D/A + amplifiers; ideal: perfect states, no limits; "
                 "ideal+4A: perfect states, 4 A design limit; on/off/Ipk/at lim: bed run)")
    ctl = data["controllers"]
    if "leadlag" in ctl:
        c = ctl["leadlag"]
        cc, cd = c["continuous"], c["discrete_1khz"]
        lines += ["", "Lead-lag (eq. 6)  model vs thesis:",
                  "  crossovers, continuous: "
                  f"{', '.join(f'{w:.2f}' for w in cc['crossover_rad_s'])}"
                  f" rad/s; 1 kHz: {', '.join(f'{w:.2f}' for w in cd['crossover_rad_s'])} rad/s"
                  f"   (thesis bandwidth [10, 80])",
                  f"  phase margin: {_fmt(cc['phase_margin_deg'])} deg continuous, "
                  f"{_fmt(cd['phase_margin_deg'])} deg 1 kHz   (thesis 66.4)",
                  f"  gain margin:  {_fmt(cc['gain_margin_db'], '.1f', 'unbounded')} continuous, "
                  f"{_fmt(cd['gain_margin_db'])} dB 1 kHz at {_fmt(cd['gain_margin_rad_s'], '.0f')}"
                  f" rad/s   (thesis 28.2 dB)",
                  f"  |L(j22)| = {c['loop_gain_at_22_rad_s_db']:.1f} dB, |C(j22)| = "
                  f"{c['controller_gain_at_22_rad_s_db']:.1f} dB, |C(0)| = "
                  f"{c['controller_dc_gain_db']:.1f} dB   (thesis: 56 dB at 22 rad/s)"]
    if "lq" in ctl:
        c = ctl["lq"]
        lines += ["", "LQ servo:",
                  "  G = [" + ", ".join(f"{g:.6g}" for g in c["gains"]) + "]   (eq. 15: "
                  "[0.0013, 147.58, -25.7212, 0, 272.5471])",
                  "  H = [" + ", ".join(f"{h:.6g}" for h in c["kalman_gain"]) + "]   (eq. 19: "
                  "[46.9286, 41.9643, -1.6644, -28.9742])",
                  f"  integrator uncontrollable (PBH): {c['integrator_uncontrollable']}"]
    if "fuzzy" in ctl:
        c = ctl["fuzzy"]
        f = c["force_at_error"]
        lines += ["", f"Fuzzy: F(-0.1) = {f['-0.1']:.3f} N (thesis -4.04), F(+0.1) = "
                      f"{f['0.1']:.3f} N (thesis 8.01); fired at -0.1: "
                      f"{', '.join(c['fired_at_-0.1'])}"]
    if "smc" in ctl:
        c = ctl["smc"]
        lines += ["", f"Sliding mode: equivalent velocity gain Ms w1/w2 = "
                      f"{c['equivalent_velocity_gain_n_s_per_m']:.0f} N s/m, largest sampled pole "
                      f"|z| = {c['equivalent_control_max_pole_modulus']:.3f} without a limit; "
                      f"switching term {c['switching_gain_n']:.4f} N"]
    return "\n".join(lines)


def format_eps_table(rows: list[dict]) -> str:
    """The rows of :func:`eps_sweep` as a text table."""
    hdr = (f"{'eps':>6}{'atten %':>9}{'on m/s':>8}{'at limit':>10}{'in band':>9}"
           f"{'switch Hz':>11}{'>50 Hz':>8}")
    lines = [hdr, "-" * len(hdr)]
    for r in rows:
        if r.get("diverged"):
            lines.append(f"{r['eps']:>6.3f}  diverged")
            continue
        lines.append(f"{r['eps']:>6.3f}{_fmt(r['attenuation_pct']):>9}"
                     f"{_fmt(r['p2p_on_m_s'], '.3f'):>8}{_fmt(r['fraction_at_limit'], '.3f'):>10}"
                     f"{_fmt(r['fraction_in_band'], '.4f'):>9}"
                     f"{_fmt(r['switching_rate_hz'], '.1f'):>11}"
                     f"{_fmt(r['hf_force_fraction'], '.3f'):>8}")
    return "\n".join(lines)


# --- sliding mode: readings of eq. (29)'s guard (Figs. 20-22) ---------------------------------
#: The accelerometer chain's volts per m/s^2 at a unity-gain conditioner: 10.28 mV/g (II.B.2).
ACCEL_V_PER_M_S2 = 10.28e-3 / 9.80665

#: Readings of eq. (29) and its guard, name -> (GuardReading keywords, what is assumed).
SMC_GUARD_READINGS = {
    "si": ({}, "s in m and m/s, no control while |s| <= eps (the package's default)"),
    "boundary": ({"guard": "boundary"},
                 "eq. (30) as the textbook limiter sat(s/eps) on the switching term"),
    "volts": ({"surface_scale": ACCEL_V_PER_M_S2},
              "s from the integrated accelerometer volts, 10.28 mV/g, unity conditioner"),
    "volts_x100": ({"surface_scale": 100 * ACCEL_V_PER_M_S2},
                   "as 'volts' through the model's x100 conditioner (Sensors.accel_amp_gain)"),
    "dspace": ({"surface_scale": 0.1 * ACCEL_V_PER_M_S2},
               "as 'volts' read by a DS1104 A/D block (volts / 10; dSPACE, not the thesis)"),
    "volts_alpha": ({"surface_scale": ACCEL_V_PER_M_S2, "alpha_in_surface_units": True},
                    "as 'volts' with alpha in volts too: switching force Ms alpha / (w2 c)"),
    "position": ({"surface_scale": 1.0 / 300.0},
                 "s / w1, the surface in metres of xs (w1 = 300)"),
    "delay": ({"delay_eps_s": True},
              "eps as a time delay, s, before the law is applied (eps / dt samples), no band"),
}


@dataclass(frozen=True)
class GuardReading:
    """The sliding mode of eq. (29) under one reading of its guard: a controller design.

    Parameters
    ----------
    eps : float
        The guard's parameter: band on the scaled ``s`` or, with ``delay_eps_s``, a delay, s.
    guard : {"deadband", "boundary", "sign"}
        As :class:`~qcar_web.controllers.SlidingMode`.
    surface_scale : float
        ``c``: the guard sees ``c (w1 xs + w2 xs')`` (``c`` = volts per SI unit, say).
    alpha_in_surface_units : bool
        ``alpha`` counted in the scaled units: the switching force is ``Ms alpha / (w2 c)``.
    delay_eps_s : bool
        ``eps`` is a transport delay of ``round(eps / dt)`` samples on the whole law (a shift
        register of the measurements in the controller state); the band is then 0.
    w1, w2, alpha : float
        Eq. (29)'s gains (thesis defaults).
    """

    key: ClassVar[str] = "smc"
    label: ClassVar[str] = "Sliding mode (guard reading)"

    eps: float = 0.004
    guard: str = "deadband"
    surface_scale: float = 1.0
    alpha_in_surface_units: bool = False
    delay_eps_s: bool = False
    w1: float = 300.0
    w2: float = 0.1
    alpha: float = 0.001

    def __post_init__(self):
        check_range("surface_scale", self.surface_scale, 0.0, 1e6, low_open=True)
        self.design()                                     # validates eps, guard and the gains

    def design(self):
        """The :class:`~qcar_web.controllers.SlidingMode` with the band the guard applies."""
        from .controllers import SlidingMode
        return SlidingMode(w1=self.w1, w2=self.w2, alpha=self.alpha,
                           eps=0.0 if self.delay_eps_s else self.eps, guard=self.guard)

    def delay_samples(self, dt_s: float = 1e-3) -> int:
        """Samples of transport delay: ``round(eps / dt)`` with ``delay_eps_s``, else 0."""
        return round(self.eps / dt_s) if self.delay_eps_s else 0

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """Eq. (29) as a ``STAGE_SWITCH`` LoopForm: row 1 of ``dc`` scaled, optional delay."""
        plant = plant or QuarterCar()
        lf = self.design().loop(plant, dt_s)
        dc = np.array(lf.dc)
        dc[1] *= self.surface_scale
        gain = lf.switch_gain_n / (self.surface_scale if self.alpha_in_surface_units else 1.0)
        n = self.delay_samples(dt_s)
        if n == 0:
            return dataclasses.replace(lf, dc=dc, switch_gain_n=gain)
        nc = n * N_MEAS                                   # xc = [m(k-1), ..., m(k-n)]
        ac = np.zeros((nc, nc))
        ac[N_MEAS:, :-N_MEAS] = np.eye(nc - N_MEAS)
        bc = np.zeros((nc, N_MEAS))
        bc[:N_MEAS] = np.eye(N_MEAS)
        cc = np.zeros((N_OUT, nc))
        cc[:, -N_MEAS:] = dc
        return dataclasses.replace(lf, ac=ac, bc=bc, bu=np.zeros(nc), cc=cc,
                                   dc=np.zeros((N_OUT, N_MEAS)), switch_gain_n=gain)

    def guard_signal(self, measurements, dt_s: float = 1e-3) -> np.ndarray:
        """The (scaled, delayed) ``s`` the guard saw at each sample, from the measurements."""
        m = np.asarray(measurements, float)
        n = self.delay_samples(dt_s)
        if n:
            m = np.vstack([np.zeros((n, m.shape[1])), m[:-n]])
        return self.surface_scale * (self.w1 * m[:, MEAS_SPRUNG_POS]
                                     + self.w2 * m[:, MEAS_SPRUNG_VEL])


def _guard_row(c: GuardReading, mode: str, road, duration_s: float) -> dict:
    """One eps of one reading: attenuation, p2p on/off, time at the limit, fraction in band."""
    res = simulate(c, road=road, duration_s=duration_s, **MODES[mode])
    r = run_summary(res)
    row = {"eps": c.eps, **{k: r[k] for k in ("attenuation_pct", "p2p_on_m_s", "p2p_off_m_s",
                                              "fraction_at_limit", "diverged")}}
    band = None
    if not res.diverged:
        w = metrics.steady_window(res.t, res.controller_on)
        s = c.guard_signal(res.measurements, res.dt_s)[w]
        band = _f(np.mean(np.abs(s) <= c.design().eps))
    row["fraction_in_band"] = band
    return row


def smc_guard_readings(eps_values=DEFAULT_EPS, readings=None,
                       modes=("bed", "ideal_with_limit"), road=None,
                       duration_s: float = 10.0) -> dict:
    """The eps sweep of Figs. 20-22 under each reading of eq. (29)'s guard.

    Parameters
    ----------
    eps_values : sequence of float
        Guard parameters (default 0.002 ... 0.009).
    readings : dict name -> GuardReading keywords, optional
        Default: every entry of :data:`SMC_GUARD_READINGS`.
    modes : sequence of str
        Keys of :data:`MODES`.
    road, duration_s
        As :func:`qcar_web.simulate` (road default: the 3.5 Hz cam).

    Returns
    -------
    dict
        ``{name: {"assumes": str, mode: {"rows": [...], "trend": thesis_trend(rows)}}}``; a
        row holds ``eps``, ``attenuation_pct``, ``p2p_on_m_s``, ``p2p_off_m_s``,
        ``fraction_at_limit``, ``fraction_in_band`` (steady on-window) and ``diverged``.
    """
    road = CamRoad(3.5) if road is None else road
    eps_values = [check_range("eps", e, 0.0, 10.0) for e in eps_values]
    if readings is None:
        readings = {k: kw for k, (kw, _) in SMC_GUARD_READINGS.items()}
    out = {}
    for name, kw in readings.items():
        entry = {"assumes": SMC_GUARD_READINGS.get(name, (None, repr(kw)))[1]}
        for mode in modes:
            rows = [_guard_row(GuardReading(eps=e, **kw), mode, road, duration_s)
                    for e in eps_values]
            entry[mode] = {"rows": rows, "trend": thesis_trend(rows)}
        out[name] = entry
    return out


def thesis_trend(rows, flat_pts: float = 2.0, drop_pts: float = 5.0) -> dict:
    """Whether an eps sweep shows Figs. 20-22's trend (Section III.D's words, made numbers).

    "No significant difference ... from 0.002 to 0.006": attenuation spread over those eps
    at most ``flat_pts``; "distinctively degraded from 0.007" and "significantly degraded"
    at 0.009: A(0.007) below A(0.006), and A(0.009) at least ``drop_pts`` below A(0.006).

    Returns ``{"flat_spread_pts", "drop_at_0.007_pts", "drop_at_0.009_pts", "reproduces"}``
    (drops relative to A(0.006); None where a run diverged or an eps is missing).
    """
    a = {round(r["eps"], 6): r.get("attenuation_pct") for r in rows}
    flat = [a.get(round(0.001 * i, 6)) for i in range(2, 7)]
    a6, a7, a9 = a.get(0.006), a.get(0.007), a.get(0.009)
    if any(v is None for v in (*flat, a7, a9)):
        return {"flat_spread_pts": None, "drop_at_0.007_pts": None, "drop_at_0.009_pts": None,
                "reproduces": False}
    spread, d7, d9 = max(flat) - min(flat), a6 - a7, a6 - a9
    return {"flat_spread_pts": spread, "drop_at_0.007_pts": d7, "drop_at_0.009_pts": d9,
            "reproduces": bool(spread <= flat_pts and d7 > 0 and d9 >= drop_pts)}


def smc_scale_scan(scales, eps_values=DEFAULT_EPS, mode: str = "bed", road=None,
                   duration_s: float = 10.0) -> list[dict]:
    """The dead-band reading at any surface scale ``c`` (not only the documented ones).

    With the dead band, ``|c s| <= eps`` is ``|s| <= eps / c`` and nothing else depends on
    ``c``, so one scan over ``c`` covers every unit ``s`` could have been computed in.
    Returns one dict per scale: ``surface_scale``, ``attenuation_pct`` (list, per eps) and
    the :func:`thesis_trend` keys.
    """
    road = CamRoad(3.5) if road is None else road
    out = []
    for c in scales:
        rows = [_guard_row(GuardReading(eps=e, surface_scale=c), mode, road, duration_s)
                for e in eps_values]
        out.append({"surface_scale": float(c),
                    "attenuation_pct": [r["attenuation_pct"] for r in rows],
                    **thesis_trend(rows)})
    return out


def format_guard_readings(data: dict) -> str:
    """:func:`smc_guard_readings` as text: one table per reading and mode, then the trend."""
    hdr = (f"{'eps':>6}{'atten %':>9}{'on m/s':>8}{'off m/s':>9}{'at limit':>10}"
           f"{'in band':>9}")
    lines = []
    for name, entry in data.items():
        for mode, d in entry.items():
            if mode == "assumes":
                continue
            lines += ["", f"{name} ({mode}): {entry['assumes']}", hdr, "-" * len(hdr)]
            for r in d["rows"]:
                if r.get("diverged"):
                    lines.append(f"{r['eps']:>6.3f}  diverged")
                    continue
                lines.append(f"{r['eps']:>6.3f}{_fmt(r['attenuation_pct']):>9}"
                             f"{_fmt(r['p2p_on_m_s'], '.3f'):>8}"
                             f"{_fmt(r['p2p_off_m_s'], '.3f'):>9}"
                             f"{_fmt(r['fraction_at_limit'], '.3f'):>10}"
                             f"{_fmt(r['fraction_in_band'], '.3f'):>9}")
            t = d["trend"]
            lines.append(f"spread 0.002-0.006: {_fmt(t['flat_spread_pts'])} pts; drop at 0.007: "
                         f"{_fmt(t['drop_at_0.007_pts'])}, at 0.009: "
                         f"{_fmt(t['drop_at_0.009_pts'])} pts; thesis trend: "
                         f"{'yes' if t['reproduces'] else 'no'}")
    return "\n".join(lines[1:])


def format_guard_summary(data: dict, mode: str = "bed") -> str:
    """:func:`smc_guard_readings` for one mode as one line per reading: attenuation per eps,
    then the :func:`thesis_trend` figures (spread, drops at 0.007 and 0.009, verdict)."""
    first = next(iter(data.values()))[mode]["rows"]
    hdr = (f"{'reading':<12}" + "".join(f"{r['eps']:>7.3f}" for r in first)
           + f"{'spread':>8}{'d.007':>7}{'d.009':>7}  trend")
    lines = [f"attenuation %, {mode}", hdr, "-" * len(hdr)]
    for name, entry in data.items():
        d = entry[mode]
        t = d["trend"]
        lines.append(f"{name:<12}" + "".join(f"{_fmt(r['attenuation_pct'], '.1f', 'div'):>7}"
                                             for r in d["rows"])
                     + f"{_fmt(t['flat_spread_pts']):>8}{_fmt(t['drop_at_0.007_pts']):>7}"
                     f"{_fmt(t['drop_at_0.009_pts']):>7}  {'yes' if t['reproduces'] else 'no'}")
    return "\n".join(lines)


def format_scale_scan(rows: list[dict], mode: str = "bed") -> str:
    """:func:`smc_scale_scan` in one line: how many scales pass, and the spread over
    0.002-0.006 of those whose attenuation drops by 5 points or more at 0.009."""
    big = [r for r in rows if r["drop_at_0.009_pts"] is not None
           and r["drop_at_0.009_pts"] >= 5.0]
    line = (f"{mode}: {sum(r['reproduces'] for r in rows)} of {len(rows)} scales reproduce; "
            f"scales with a drop at 0.009 >= 5 pts: {len(big)}")
    if big:
        sp = [r["flat_spread_pts"] for r in big]
        line += (f" (c = {min(r['surface_scale'] for r in big):.3g} ... "
                 f"{max(r['surface_scale'] for r in big):.3g}), their spread over 0.002-0.006: "
                 f"{min(sp):.1f} ... {max(sp):.1f} pts")
    return line
