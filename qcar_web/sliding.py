"""What a sliding-mode run did on its switching surface: reaching, sliding, chattering, limit.

Pure functions of arrays (no Dash), for the readout and the phase plane of the dashboard and
for the eps study.  ``s = w1 xs + w2 xs'`` is computed from the *measurements* the controller
saw (the guard of eq. (29) acts on them, not on the plant's truth), and "on the surface" means
inside the guard band ``|s| <= eps`` (where the thesis's dead band applies no switching).

- :func:`reaching_index` / :func:`reaching_time_s`: the first sample with the controller on
  that lies on the surface, and the time it took to get there;
- :func:`fraction_on_surface`: the share of samples with ``|s| <= eps``;
- :func:`~qcar_web.controllers.smc.switching_rate_hz` and
  :func:`~qcar_web.controllers.smc.high_frequency_fraction` (chattering) are the controller
  module's, used here as they are;
- :func:`phase_labels`: each sample as reaching (off the surface, ``s s' < 0``: the reaching
  condition holds), sliding (on the surface) or leaving (off it, ``s s' >= 0``);
- :func:`at_limit_mask`: the samples where a phase current is at its cap;
- :func:`run_figures`: all of them for one run over the steady controller-on window.
"""
from __future__ import annotations

import numpy as np

from .controllers.smc import high_frequency_fraction, switching_rate_hz
from .loopform import MEAS_SPRUNG_POS, MEAS_SPRUNG_VEL
from .validation import check_range

#: Tolerance of "at the limit", A (as :func:`qcar_web.metrics.phase_current_stats`).
LIMIT_TOL_A = 1e-3
#: The chattering measure's cutoff, Hz.
CHATTER_CUTOFF_HZ = 50.0


def reaching_index(s, eps: float, on=None) -> int | None:
    """Index of the first sample with the controller on (``on``, default all) and
    ``|s| <= eps``; None if the trajectory never reaches the band."""
    s = np.asarray(s, float)
    eps = check_range("eps", eps, 0.0)
    on = np.ones(s.shape, bool) if on is None else np.asarray(on, bool)
    hit = np.flatnonzero(on & (np.abs(s) <= eps))
    return int(hit[0]) if hit.size else None


def reaching_time_s(t_s, s, eps: float, on=None) -> float | None:
    """Time from the controller's first sample on to the first sample on the surface, s;
    None if the band is never reached."""
    t = np.asarray(t_s, float)
    on = np.ones(t.shape, bool) if on is None else np.asarray(on, bool)
    k = reaching_index(s, eps, on)
    first = np.flatnonzero(on)
    if k is None or not first.size:
        return None
    return float(t[k] - t[first[0]])


def fraction_on_surface(s, eps: float) -> float:
    """Share of the samples with ``|s| <= eps``, 0..1 (0 for no samples)."""
    s = np.asarray(s, float)
    eps = check_range("eps", eps, 0.0)
    return float(np.mean(np.abs(s) <= eps)) if s.size else 0.0


#: :func:`phase_labels` values and their names.
OFF, REACHING, SLIDING, LEAVING = 0, 1, 2, 3
PHASE_NAMES = {REACHING: "reaching (s s' < 0)", SLIDING: "sliding (|s| <= eps)",
               LEAVING: "leaving (s s' >= 0)"}


def phase_labels(s, eps: float, dt_s: float, on=None) -> np.ndarray:
    """Per sample: :data:`OFF` (controller off), :data:`SLIDING` (``|s| <= eps``),
    :data:`REACHING` (outside the band with ``s s' < 0``, ``s'`` by central differences) or
    :data:`LEAVING` (outside with ``s s' >= 0``)."""
    s = np.asarray(s, float)
    eps = check_range("eps", eps, 0.0)
    dt_s = check_range("dt_s", dt_s, 0.0, low_open=True)
    on = np.ones(s.shape, bool) if on is None else np.asarray(on, bool)
    sd = np.gradient(s, dt_s) if s.size > 1 else np.zeros_like(s)
    out = np.where(np.abs(s) <= eps, SLIDING, np.where(s * sd < 0, REACHING, LEAVING))
    return np.where(on, out, OFF).astype(np.int8)


def at_limit_mask(phase_currents_a, caps_a, tol_a: float = LIMIT_TOL_A) -> np.ndarray:
    """Samples where any phase is at its cap (``|i| >= cap - tol_a``), shape (n,)."""
    i = np.abs(np.asarray(phase_currents_a, float))
    return np.any(i >= np.asarray(caps_a, float) - tol_a, axis=1)


def surface_signal(controller, measurements) -> np.ndarray:
    """``s`` of a sliding-mode ``controller`` from the run's measurements (n, 4)."""
    m = np.asarray(measurements, float)
    return controller.switching_function(m[:, MEAS_SPRUNG_POS], m[:, MEAS_SPRUNG_VEL])


def run_figures(controller, res) -> dict:
    """The run's sliding figures: ``reaching_time_s`` (from switch-on, whole run; None if
    never), and over the steady controller-on window ``fraction_on_surface``,
    ``switching_rate_hz`` (changes among the guard's three bands per second),
    ``hf_force_fraction`` (force power above :data:`CHATTER_CUTOFF_HZ`) and
    ``fraction_at_limit`` (a phase at its cap: the design limit, and on the bed the D/A and
    amplifiers)."""
    s = surface_signal(controller, res.measurements)
    caps = res.actuator.phase_limits_a(hardware=not res.ideal)
    w = res.steady_windows.on
    if w is None:
        raise ValueError("the run has no controller-on segment of 4 samples or more: no steady "
                         "window to take the sliding figures over")
    return dict(
        reaching_time_s=reaching_time_s(res.t, s, controller.eps, res.controller_on),
        fraction_on_surface=fraction_on_surface(s[w], controller.eps),
        switching_rate_hz=switching_rate_hz(s[w], controller.eps, res.t[w]),
        hf_force_fraction=high_frequency_fraction(res.force[w], res.dt_s, CHATTER_CUTOFF_HZ),
        fraction_at_limit=float(np.mean(at_limit_mask(res.phase_currents[w], caps))))
