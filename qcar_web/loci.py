"""Design views of the linear loops: pole-zero map, root locus, Nyquist, Nichols, LQ pole map.

Pure numerics (no Dash, no figures): the dashboard's ``loop-view`` draws what these return.
The loop is the one of :mod:`qcar_web.analysis`: ``L = C G`` under unity negative feedback
(the lead-lag's ``L(s) = K C1(s) G(s)`` with ``C1`` the unit-gain compensator), or the LQ
servo's loop broken at the plant input.  Frequencies in rad/s, gains in the lead-lag's unit
(N s/m).

- :func:`root_locus` samples the closed-loop poles of ``1 + K C1 G`` over a gain grid
  (python-control's ``root_locus_map``, which also sorts the branches);
  :func:`gain_at_point` is the gain that puts a closed-loop pole at a point ``s``
  (``K = -1 / (C1 G)(s)``, its real part: exact on the locus, the projection near it).
- :func:`nyquist_data` gives ``L(j w)`` (continuous) and ``L(e^{j w T})`` (the sampled
  1 kHz loop of :func:`analysis.discrete_loop`) and the clockwise encirclements of -1, which
  with the open loop's unstable poles give the closed loop's by the Nyquist criterion
  ``Z = N + P``.
- :func:`lq_pole_paths`: the LQ servo's state-feedback poles as R moves and its estimator
  poles as Xi moves over their ranges (the Kalman filter depends on Xi / Theta only).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from . import analysis
from .plant import QuarterCar

#: Gain grid of the lead-lag root locus: the ``ll-gain`` range, extended a decade each way.
LOCUS_GAINS = np.logspace(-2.0, 4.0, 240)
#: Frequency grid of the Nyquist and Nichols curves, rad/s (decades either side of the loop's
#: corners: the curve starts and ends at the loop's DC and high-frequency values).
NYQUIST_OMEGA = np.logspace(-3.0, 6.0, 1800)


def unit_gain_loop(plant: QuarterCar, leadlag) -> control.TransferFunction:
    """``C1 G``: the lead-lag loop with the gain K taken out (``L = K C1 G``)."""
    c1 = control.zpk([-z for z in leadlag.zeros_rad_s], [-p for p in leadlag.poles_rad_s], 1.0)
    return c1 * plant.g()


def gain_at_point(loop1, s: complex) -> float:
    """The gain ``K`` with ``1 + K L1(s) = 0`` at the s-plane point ``s`` (``L1`` unit gain).

    Exactly the locus gain when ``s`` is on the locus; for a point near it, the real part of
    ``-1 / L1(s)`` (python-control's own click rule).  ``ValueError`` where ``L1(s)`` is 0 or
    not finite, or the gain is not positive (a point of the complementary locus).
    """
    s = complex(s)
    num, den = (np.asarray(x[0][0], float) for x in (loop1.num, loop1.den))
    with np.errstate(all="ignore"):
        h = complex(np.polyval(num, s) / np.polyval(den, s))
    if not np.isfinite(h) or h == 0:
        raise ValueError(f"the loop has a pole or zero at s = {s:.4g}")
    k = (-1.0 / h).real
    if not math.isfinite(k) or k <= 0:
        raise ValueError(f"no positive gain puts a closed-loop pole at s = {s:.4g}")
    return float(k)


@dataclass(frozen=True, eq=False)
class Locus:
    """Closed-loop poles ``loci[i, j]`` (branch j) at gain ``gains[i]``; open-loop roots."""

    gains: np.ndarray
    loci: np.ndarray
    open_poles: np.ndarray
    open_zeros: np.ndarray


def root_locus(loop1, gains=LOCUS_GAINS) -> Locus:
    """The root locus of ``1 + K loop1`` over ``gains`` (python-control's root_locus_map)."""
    data = control.root_locus_map(loop1, np.asarray(gains, float))
    return Locus(gains=np.asarray(data.gains, float), loci=np.asarray(data.loci, complex),
                 open_poles=np.asarray(loop1.poles(), complex),
                 open_zeros=np.asarray(loop1.zeros(), complex))


def encirclements(h: np.ndarray) -> int:
    """Clockwise encirclements of -1 by the closed curve ``h`` (``L`` along the contour).

    The winding of ``1 + L`` about 0 from its unwrapped phase; the contour (``s = j w`` for
    w from -inf to inf, or ``z = e^{j w T}`` once round) must be sampled finely enough that
    ``1 + L`` turns less than pi between samples.
    """
    f = 1.0 + np.asarray(h, complex)
    ang = np.unwrap(np.angle(np.concatenate([f, f[:1]])))
    return round(-(ang[-1] - ang[0]) / (2.0 * math.pi))


@dataclass(frozen=True, eq=False)
class Nyquist:
    """``L`` along the positive-frequency half of the contour, continuous and sampled."""

    omega_rad_s: np.ndarray
    h: np.ndarray
    omega_d_rad_s: np.ndarray
    h_d: np.ndarray
    encirclements: int
    encirclements_d: int
    open_unstable: int
    open_unstable_d: int
    #: Smallest distance of the continuous curve to -1: 1 / (the peak of |S|).
    modulus_margin: float

    @property
    def closed_unstable(self) -> int:
        """Closed-loop poles in the right half-plane by the Nyquist criterion ``N + P``."""
        return self.encirclements + self.open_unstable

    @property
    def closed_unstable_d(self) -> int:
        """Closed-loop poles outside the unit circle for the sampled loop, ``N + P``."""
        return self.encirclements_d + self.open_unstable_d


def nyquist_data(loop, loop_d=None, omega=NYQUIST_OMEGA, n_d: int = 1500) -> Nyquist:
    """Nyquist curves of a continuous ``loop`` and (optionally) its sampled ``loop_d``.

    The full contour is the positive-frequency half and its mirror image (``L(-jw)`` is the
    conjugate); a proper loop is constant on the infinite semicircle, so nothing is added
    there.  ``loop`` must have no poles on the imaginary axis (true of every loop here: G has
    a zero, not a pole, at s = 0).
    """
    w = np.asarray(omega, float)
    h = analysis.freq_resp(loop, w)
    full = np.concatenate([np.conj(h[::-1]), h])
    p_open = int(np.sum(np.asarray(loop.poles()).real > 0))
    if loop_d is not None:
        dt = float(loop_d.dt)
        wd = np.linspace(0.0, math.pi / dt, n_d)
        hd = analysis.freq_resp(loop_d, wd)
        full_d = np.concatenate([np.conj(hd[::-1]), hd[1:]])
        n_d_enc = encirclements(full_d)
        p_d = int(np.sum(np.abs(np.asarray(loop_d.poles())) > 1.0))
    else:
        wd, hd, n_d_enc, p_d = np.zeros(0), np.zeros(0, complex), 0, 0
    return Nyquist(omega_rad_s=w, h=h, omega_d_rad_s=wd, h_d=hd,
                   encirclements=encirclements(full), encirclements_d=n_d_enc,
                   open_unstable=p_open, open_unstable_d=p_d,
                   modulus_margin=float(np.min(np.abs(1.0 + h))))


def nichols_data(loop, omega=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(omega, phase_deg, mag_db)`` of ``loop`` for a Nichols chart (phase unwrapped)."""
    w = analysis.default_omega(n=600) if omega is None else np.asarray(omega, float)
    mag, ph = analysis.bode(loop, w)
    return w, ph, mag


@dataclass(frozen=True, eq=False)
class PolePaths:
    """The LQ servo's poles now and as one weight sweeps its range.

    ``feedback[i]``: state-feedback poles at ``r_values[i]``; ``estimator[i]``: Kalman
    estimator poles at ``xi_values[i]`` (rows of infeasible designs are dropped).
    """

    feedback_now: np.ndarray
    estimator_now: np.ndarray
    r_values: np.ndarray
    feedback: np.ndarray
    xi_values: np.ndarray
    estimator: np.ndarray


def _sweep(rng, now: float, n: int) -> np.ndarray:
    """``n`` log-spaced values over ``rng`` with ``now`` added when it is inside."""
    v = np.logspace(math.log10(rng[0]), math.log10(rng[1]), n)
    return np.union1d(v, [now]) if rng[0] < now < rng[1] and not np.any(np.isclose(v, now)) \
        else v


def lq_pole_paths(servo, plant: QuarterCar | None = None, r_range=(1e-5, 1.0),
                  xi_range=(1e-5, 10.0), n: int = 12) -> PolePaths:
    """State-feedback poles against R and estimator poles against Xi for ``servo``.

    ``n`` log-spaced weights over each range, and the design's own weight among them (when
    inside the range), so each path passes through the design's poles: a pole-map handle
    dropped where it stands maps back to the weight it has.
    """
    import dataclasses

    plant = plant or QuarterCar()
    d = servo.design(plant)
    if not d.feasible:
        raise ValueError("LQ servo cannot be designed: " + " ".join(d.notes))
    rs, xis = (_sweep(rng, now, n) for rng, now in ((r_range, servo.r), (xi_range, servo.xi)))
    fb, r_ok, est, xi_ok = [], [], [], []
    for r in rs:
        dd = dataclasses.replace(servo, r=float(r)).design(plant)
        if dd.feasible:
            fb.append(np.sort_complex(dd.state_feedback_poles))
            r_ok.append(r)
    for xi in xis:
        dd = dataclasses.replace(servo, xi=float(xi)).design(plant)
        if dd.feasible:
            est.append(np.sort_complex(dd.observer_poles))
            xi_ok.append(xi)
    return PolePaths(feedback_now=np.asarray(d.state_feedback_poles, complex),
                     estimator_now=np.asarray(d.observer_poles, complex),
                     r_values=np.asarray(r_ok), feedback=np.asarray(fb, complex),
                     xi_values=np.asarray(xi_ok), estimator=np.asarray(est, complex))
