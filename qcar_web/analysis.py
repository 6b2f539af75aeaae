"""Frequency-domain analysis of the single velocity loop, for the Bode view and the report.

The loop is ``xs' = G u``, ``u = C e``, ``e = -xs'``: unity negative feedback around
``L = C G``.  Systems are python-control ``TransferFunction`` or ``StateSpace`` objects,
continuous (``dt = 0``) or discrete (``dt`` in s, evaluated at ``z = exp(j w dt)``); all
frequencies are in rad/s.

Why not ``control.margin``: G(s) has an exact zero at s = 0 (z = 1), so the loop gain
vanishes at DC and polynomial-based routines, fed coefficients that are only nearly
cancelling, report crossings that are not there.  :func:`margins` brackets ``|L| = 1`` and
``Im L = 0, Re L < 0`` on a dense log grid, refines each with ``brentq`` and checks the
result on the frequency response itself.  The 1 kHz loop of :func:`discrete_loop` is kept
in state-space form (the plant's physical coordinates, zero-order hold) because its
polynomial coefficients, with all roots crowded near z = 1, lose several digits.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from scipy.linalg import expm
from scipy.optimize import brentq

from .plant import QuarterCar
from .validation import check_range

_PTS_PER_DECADE = 200


# --- evaluation ------------------------------------------------------------------------------
def _dt(sys) -> float:
    """Sample period of ``sys``, s (0 for continuous); refuse an unspecified one."""
    dt = sys.dt
    if dt is True:
        raise ValueError("discrete system with unspecified sample period (dt=True)")
    return float(dt or 0.0)


def _siso(sys):
    if not isinstance(sys, (control.TransferFunction, control.StateSpace)):
        raise TypeError(f"expected a control TransferFunction or StateSpace, got {type(sys)!r}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError("only single-input single-output systems are supported")
    return sys


def _trim_leading(a: np.ndarray) -> np.ndarray:
    """``a`` without its leading zeros (a view; empty if all are 0): ``np.trim_zeros(a, "f")``
    of a 1-D array, without its ~7 us of generic machinery (a slider change trims a dozen
    polynomials)."""
    nz = np.flatnonzero(a)
    return a[nz[0]:] if nz.size else a[:0]


#: Largest condition number of a state space's eigenvector matrix for which its response is
#: evaluated from the modal form (poles and residues); beyond it, by a linear solve per point.
MODAL_MAX_COND = 1e6


class Response:
    """A SISO system's frequency response as arrays, built once and evaluated many times.

    A transfer function is held as its two polynomials (Horner evaluation); a continuous
    state space in modal form ``d + sum_i r_i / (x - p_i)`` (eigen-decomposition, used when
    the eigenvectors are well conditioned, :data:`MODAL_MAX_COND`) and otherwise, like every
    discrete one (its poles crowd near z = 1), as its matrices, solving ``(xI - A) v = B``
    per point.  ``x = j w`` (continuous) or ``exp(j w dt)`` (discrete).  Built by
    :func:`response` from a python-control system (read once), or by :meth:`from_polys`
    straight from two polynomials.  Call it with frequencies in rad/s.
    """

    @classmethod
    def from_polys(cls, num, den, dt_s: float = 0.0) -> "Response":
        """A transfer function ``num / den`` (coefficients, highest power first) without a
        python-control object: its poles are then ``numpy.roots`` of ``den`` (python-control's
        common-denominator roots differ from them in the last digits only)."""
        self = cls.__new__(cls)
        self.dt, self.sys, self.is_tf, self.modal = float(dt_s), None, True, False
        self.num = _trim_leading(np.asarray(num, float))
        self.den = _trim_leading(np.asarray(den, float))
        if self.den.size == 0:
            raise ValueError("a transfer function needs a non-zero denominator")
        if self.num.size == 0:
            self.num = np.zeros(1)
        return self

    def __init__(self, sys):
        sys = _siso(sys)
        self.dt = _dt(sys)
        self.sys = sys
        self.is_tf = isinstance(sys, control.TransferFunction)
        if self.is_tf:
            self.num = _trim_leading(np.asarray(sys.num[0][0], float))
            self.den = _trim_leading(np.asarray(sys.den[0][0], float))
            if self.num.size == 0:
                self.num = np.zeros(1)
            self.modal = False
            return
        a, b, c, d = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
        self.a, self.b, self.c, self.d = a, b, c, float(d[0, 0])
        self.modal = False
        if a.shape[0] and not self.dt:
            lam, vec = np.linalg.eig(a)
            if np.linalg.cond(vec) < MODAL_MAX_COND:
                self.poles_modal = lam
                self.residues = (c @ vec)[0] * np.linalg.solve(vec, b)[:, 0]
                self.modal = True

    def x_of(self, omega_rad_s):
        """The complex frequency variable at ``omega_rad_s``: ``j w`` or ``exp(j w dt)``."""
        w = np.asarray(omega_rad_s, dtype=float)
        return np.exp(1j * w * self.dt) if self.dt else 1j * w

    def __call__(self, omega_rad_s):
        x = self.x_of(omega_rad_s)
        if self.is_tf:
            return np.polyval(self.num, x) / np.polyval(self.den, x)
        if self.modal:
            xf = np.reshape(x, (-1, 1))
            return (np.sum(self.residues / (xf - self.poles_modal), axis=1)
                    + self.d).reshape(x.shape)
        n = self.a.shape[0]
        if n == 0:
            return np.full(x.shape, self.d, dtype=complex)
        xf = x.reshape(-1)
        m = xf[:, None, None] * np.eye(n) - self.a
        v = np.linalg.solve(m, np.broadcast_to(self.b, (xf.size, n, 1)))
        return ((self.c @ v)[:, 0, 0] + self.d).reshape(x.shape)

    def at(self, omega: float) -> complex:
        """The response at one frequency (the scalar the crossing search refines): the array
        path's very number, a continuous transfer function's without numpy's overhead."""
        if self.is_tf and not self.dt:
            x = 1j * omega
            num = den = 0j
            for p in self.num:
                num = num * x + p
            for p in self.den:
                den = den * x + p
            return _divide(num, den)
        if self.modal:              # the array path's operations on one point, unreshaped
            return complex(np.sum(self.residues / (1j * omega - self.poles_modal)) + self.d)
        return complex(self(omega))

    def poles(self) -> np.ndarray:
        """Poles (s- or z-plane); a transfer function's as python-control finds them (its
        common-denominator form: the margin search's grid then is the one it always was)."""
        if self.is_tf:
            if self.sys is None:
                return np.roots(self.den).astype(complex)
            return np.asarray(self.sys.poles(), dtype=complex)
        return self.poles_modal if self.modal else np.linalg.eigvals(self.a)

    def zeros(self) -> np.ndarray:
        """Finite transmission zeros (s- or z-plane): the numerator's roots, or the finite
        generalized eigenvalues of the Rosenbrock pencil of a state space."""
        if self.is_tf:
            return np.roots(self.num) if self.num.size > 1 else np.zeros(0, complex)
        n = self.a.shape[0]
        if n == 0:
            return np.zeros(0, complex)
        big = np.block([[self.a, self.b], [self.c, np.full((1, 1), self.d)]])
        eye = np.zeros((n + 1, n + 1))
        eye[:n, :n] = np.eye(n)
        with np.errstate(all="ignore"):
            z = scipy.linalg.eigvals(big, eye)
        return z[np.isfinite(z)]

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of the unity negative-feedback loop ``L/(1 + L)``."""
        if self.is_tf:
            k = max(self.num.size, self.den.size)
            char = np.pad(self.den, (k - self.den.size, 0)) + np.pad(self.num,
                                                                    (k - self.num.size, 0))
            return np.roots(_trim_leading(char))
        if 1.0 + self.d == 0.0:
            raise ValueError("the closed loop L/(1 + L) is improper (D = -1)")
        return np.linalg.eigvals(self.a - np.outer(self.b[:, 0], self.c[0]) / (1.0 + self.d))


def _divide(a: complex, b: complex) -> complex:
    """``a / b`` by Smith's algorithm, as numpy divides complex numbers (Python's own ``/``
    can differ in the last bit): the scalar path then gives the array path's very numbers."""
    ar, ai, br, bi = a.real, a.imag, b.real, b.imag
    if abs(br) >= abs(bi):
        if br == 0.0 and bi == 0.0:
            return complex(ar / abs(br), ai / abs(bi))
        rat = bi / br
        scl = 1.0 / (br + bi * rat)
        return complex((ar + ai * rat) * scl, (ai - ar * rat) * scl)
    rat = br / bi
    scl = 1.0 / (bi + br * rat)
    return complex((ar * rat + ai) * scl, (ai * rat - ar) * scl)


def response(sys) -> Response:
    """The :class:`Response` of ``sys``."""
    return sys if isinstance(sys, Response) else Response(sys)


def freq_resp(sys, omega_rad_s) -> np.ndarray:
    """Complex frequency response of a SISO system at ``omega_rad_s``.

    Continuous: at ``s = j w``; discrete: at ``z = exp(j w dt)``.  A transfer function is
    evaluated from its polynomials, a state space from its modal form or by solving
    ``(xI - A) v = B`` (:class:`Response`).
    """
    return response(sys)(omega_rad_s)


def default_omega(dt_s: float | None = None, n: int = 1000) -> np.ndarray:
    """Log-spaced frequency grid, rad/s: 0.1 to 1e4 (continuous) or to Nyquist ``pi/dt_s``."""
    hi = 1e4 if not dt_s else math.pi / check_range("dt_s (s)", dt_s, 0.0, 10.0, low_open=True)
    return np.logspace(-1.0, math.log10(hi), int(n))


def bode(sys, omega_rad_s=None) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude (dB) and phase (deg) of ``sys`` on ``omega_rad_s`` (default :func:`default_omega`).

    The phase is unwrapped along the grid (so the grid must resolve the phase changes,
    as the default grid does for this plant) and shifted by a multiple of 360 deg so that
    its first value lies in (-180, 180].
    """
    w = default_omega(_dt(sys) or None) if omega_rad_s is None else np.asarray(omega_rad_s, float)
    h = freq_resp(sys, w)
    mag_db = 20.0 * np.log10(np.abs(h))
    ph = np.unwrap(np.angle(h))
    if ph.size:
        first = np.angle(np.exp(1j * ph.flat[0]))
        ph = ph + (first - ph.flat[0])
    return mag_db, np.degrees(ph)


def loop_gain_at(loop, omega_rad_s):
    """``|L(j w)|`` in dB (float for a scalar frequency, else an array)."""
    db = 20.0 * np.log10(np.abs(freq_resp(loop, omega_rad_s)))
    return float(db) if np.ndim(db) == 0 else db


def sensitivity(loop, omega_rad_s):
    """Sensitivity ``|S| = |1/(1 + L)|`` in dB: the factor applied to disturbances at xs'."""
    db = -20.0 * np.log10(np.abs(1.0 + freq_resp(loop, omega_rad_s)))
    return float(db) if np.ndim(db) == 0 else db


# --- closed loop -------------------------------------------------------------------------------
def closed_loop_poles(loop) -> np.ndarray:
    """Poles of the unity negative-feedback loop ``L/(1 + L)`` (s-plane or z-plane): the roots
    of ``den + num``, or the eigenvalues of ``A - B C / (1 + D)`` (:class:`Response`)."""
    return np.asarray(response(loop).closed_loop_poles())


def closed_loop_stable(loop) -> bool:
    """True when every closed-loop pole is in the open left half-plane (inside the unit circle)."""
    r = response(loop)
    return _poles_stable(r.closed_loop_poles(), r.dt)


def _poles_stable(p, dt) -> bool:
    p = np.asarray(p)
    return bool(np.all(np.abs(p) < 1.0)) if dt else bool(np.all(p.real < 0.0))


# --- loops -------------------------------------------------------------------------------------
def _controller_tf(controller, dt_s: float | None):
    """Accept a control system or an object with ``.tf()`` / ``.discrete(dt_s)``."""
    if isinstance(controller, (control.TransferFunction, control.StateSpace)):
        return controller
    if dt_s and hasattr(controller, "discrete"):
        return controller.discrete(dt_s)
    if hasattr(controller, "tf"):
        return controller.tf()
    raise TypeError(f"cannot make a transfer function of {type(controller)!r}")


def continuous_loop(plant: QuarterCar | control.TransferFunction, controller):
    """Continuous loop transfer function ``L(s) = C(s) G(s)``."""
    g = plant.g() if isinstance(plant, QuarterCar) else _siso(plant)
    c = _controller_tf(controller, None)
    if _dt(c) or _dt(g):
        raise ValueError("continuous_loop needs continuous plant and controller")
    return c * g


def discrete_loop(plant: QuarterCar | control.TransferFunction | control.StateSpace,
                  controller, dt_s: float = 1e-3) -> control.StateSpace:
    """The sampled loop ``L(z) = C(z) G_zoh(z)`` at period ``dt_s``, as a state space.

    ``plant``: a :class:`QuarterCar` (its physical state space is held) or a continuous G.
    ``controller``: a discrete system at ``dt_s``, a continuous one (Tustin-discretized
    here) or an object with ``.discrete(dt_s)`` such as ``LeadLag``.
    """
    dt_s = check_range("dt_s (s)", dt_s, 1e-6, 1.0)
    if isinstance(plant, QuarterCar):
        gc = control.ss(plant.a, plant.b_force.reshape(4, 1), plant.c_velocity, 0.0)
    else:
        gc = control.ss(_siso(plant))
        if _dt(gc):
            raise ValueError("discrete_loop needs the continuous plant (it applies the ZOH)")
    gd = control.sample_system(gc, dt_s, method="zoh")
    cd = _controller_tf(controller, dt_s)
    if not _dt(cd):
        cd = control.sample_system(cd, dt_s, method="tustin")
    elif not math.isclose(_dt(cd), dt_s, rel_tol=1e-9):
        raise ValueError(f"controller sampled at {_dt(cd)} s, loop at dt_s = {dt_s} s")
    return control.series(control.ss(cd), gd)


# --- margins -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Margins:
    """Stability margins of a loop ``L`` under unity negative feedback.

    Attributes
    ----------
    gain_crossovers_rad_s : tuple of float
        Every frequency where ``|L| = 1``, ascending.
    phase_at_gain_crossovers_deg : tuple of float
        ``arg L`` there, in (-180, 180].
    phase_margins_deg : tuple of float
        Per gain crossover, the smallest rotation (lag or lead) that puts ``L`` on -1:
        ``180 - |arg L|``.  Stability itself is judged from the closed-loop poles.
    phase_margin_deg, phase_margin_rad_s : float or None
        The smallest of them and its frequency (None without a gain crossover).
    phase_crossovers_rad_s : tuple of float
        Every frequency where ``arg L = -180 (mod 360)``, i.e. ``Im L = 0, Re L < 0``.
    gain_margins_db : tuple of float
        Per phase crossover, ``-20 log10 |L|`` (negative: a gain *decrease* reaches -1).
    gain_margin_db, gain_margin_rad_s : float or None
        The one of smallest magnitude and its frequency; None when no phase crossover
        exists (the gain can grow without bound).
    stable : bool
        Closed-loop stability from the poles.
    omega_max_rad_s : float
        Upper end of the search (Nyquist for a discrete loop).
    closed_loop_poles : tuple of complex
        The poles of ``L/(1 + L)`` the stability is judged from (s-plane, or z-plane for a
        discrete loop).
    """

    gain_crossovers_rad_s: tuple
    phase_at_gain_crossovers_deg: tuple
    phase_margins_deg: tuple
    phase_margin_deg: float | None
    phase_margin_rad_s: float | None
    phase_crossovers_rad_s: tuple
    gain_margins_db: tuple
    gain_margin_db: float | None
    gain_margin_rad_s: float | None
    stable: bool
    omega_max_rad_s: float
    closed_loop_poles: tuple = ()


def _root_freqs(loop, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (rad/s) and damping ratios of the loop's poles and zeros."""
    loop = response(loop)
    roots = [np.asarray(loop.poles())]
    try:
        roots.append(np.asarray(loop.zeros()))
    except (np.linalg.LinAlgError, ValueError):  # a degenerate pencil: grid without them
        pass
    r = np.concatenate(roots) if roots else np.zeros(0)
    if dt:
        r = r[np.abs(r) > 0]
        r = np.log(r.astype(complex)) / dt  # equivalent s-plane roots
    wn = np.abs(r)
    keep = wn > 1e-12
    wn, r = wn[keep], r[keep]
    zeta = np.where(wn > 0, -r.real / np.where(wn > 0, wn, 1.0), 1.0)
    return wn, zeta


def margin_grid(loop, n_per_decade: int = _PTS_PER_DECADE) -> np.ndarray:
    """Dense log grid for the margin search: three decades beyond the loop's corners either
    side (to Nyquist for a discrete loop), refined around lightly damped roots."""
    dt = response(loop).dt
    wn, zeta = _root_freqs(loop, dt)
    lo = 1e-3 * (wn.min() if wn.size else 1.0)
    hi = math.pi / dt if dt else 1e3 * (wn.max() if wn.size else 1.0)
    lo = min(lo, 1e-3 * hi)
    w = np.logspace(math.log10(lo), math.log10(hi), int(n_per_decade * math.log10(hi / lo)) + 2)
    extra = [wi * (1.0 + max(abs(z), 1e-6) * np.linspace(-4, 4, 33))
             for wi, z in zip(wn, zeta, strict=True) if abs(z) < 0.1]
    if extra:
        w = np.concatenate([w, *extra])
    w = np.unique(w[(w >= lo) & (w <= hi)])
    if dt:
        w = w[w < hi * (1 - 1e-9)]  # the Nyquist point itself is handled separately
    return w


def _brackets(f: np.ndarray) -> np.ndarray:
    """Indices i with a sign change of f between grid points i and i+1."""
    return np.nonzero(np.signbit(f[:-1]) != np.signbit(f[1:]))[0]


def _refine(f, w: np.ndarray, fw: np.ndarray) -> list:
    """Roots of ``f`` bracketed by sign changes of its grid values ``fw``, refined by brentq."""
    out = []
    for i in _brackets(fw):
        try:
            out.append(brentq(f, w[i], w[i + 1], xtol=1e-14, rtol=1e-13))
        except ValueError:          # f hit a pole (NaN/inf) inside the bracket
            pass
    return out


def _unique(ws, rtol=1e-9) -> list:
    out = []
    for w in sorted(ws):
        if not out or w > out[-1] * (1 + rtol):
            out.append(w)
    return out


def margins(loop, omega_max_rad_s: float | None = None) -> Margins:
    """All gain and phase crossovers of ``loop`` and the margins they give (see :class:`Margins`).

    Robust to the exact zero of G at s = 0: crossings are bracketed on the frequency
    response of a dense grid (:func:`margin_grid`), refined with ``brentq`` and each one
    checked on ``L`` itself (``|ln|L|| < 1e-3``; ``|arg L + 180| < 0.1 deg``), which rejects
    sign changes across poles.  Pass a discrete loop as the state space of
    :func:`discrete_loop`: its transfer-function form loses digits near z = 1.
    """
    loop = response(loop)
    at = loop.at
    dt = loop.dt
    w = margin_grid(loop)
    if omega_max_rad_s is not None:
        w = w[w <= omega_max_rad_s]
    with np.errstate(all="ignore"):
        h = loop(w)
        ok = np.isfinite(h) & (h != 0)     # drop grid points that hit a pole or zero exactly
        w, h = w[ok], h[ok]
        gc = _refine(lambda x: math.log(abs(at(x))), w, np.log(np.abs(h)))
        gc = [x for x in gc if abs(math.log(abs(at(x)))) < 1e-3]   # not across a pole
        pc = _refine(lambda x: at(x).imag / abs(at(x)), w, h.imag / np.abs(h))
        pc = [x for x in pc if at(x).real < 0 and abs(np.degrees(np.angle(-at(x)))) < 0.1]
    w_max = float(w[-1]) if w.size else 0.0
    if dt and omega_max_rad_s is None:
        w_max = math.pi / dt
        v = complex(loop(w_max))
        if np.isfinite(v) and v.real < 0:
            pc.append(w_max)
    gc, pc = _unique(gc), _unique(pc)

    phase = [float(np.degrees(np.angle(loop(x)))) for x in gc]
    pms = [180.0 - abs(p) for p in phase]
    gms = [float(-20.0 * np.log10(abs(loop(x)))) for x in pc]
    i_pm = int(np.argmin(pms)) if pms else None
    i_gm = int(np.argmin(np.abs(gms))) if gms else None
    cl = np.asarray(loop.closed_loop_poles())
    return Margins(
        gain_crossovers_rad_s=tuple(float(x) for x in gc),
        phase_at_gain_crossovers_deg=tuple(phase),
        phase_margins_deg=tuple(pms),
        phase_margin_deg=None if i_pm is None else pms[i_pm],
        phase_margin_rad_s=None if i_pm is None else float(gc[i_pm]),
        phase_crossovers_rad_s=tuple(float(x) for x in pc),
        gain_margins_db=tuple(gms),
        gain_margin_db=None if i_gm is None else gms[i_gm],
        gain_margin_rad_s=None if i_gm is None else float(pc[i_gm]),
        stable=_poles_stable(cl, dt),
        omega_max_rad_s=w_max,
        closed_loop_poles=tuple(complex(p) for p in cl),
    )


# --- the current limit's bounds on attenuation ---------------------------------------------------
#: Steps per cam period of the upper bound's force waveform: 128 is within 0.02 point of 256
#: and 1024 on the thesis's cams and takes ~15 ms (256: ~60 ms) per new road or actuator.
CEILING_POINTS = 128
#: Most linear programs :func:`lower_bound` solves (each with bounds tightened to the path of
#: the last answer).
LOWER_BOUND_ITERATIONS = 25


@dataclass(frozen=True, eq=False)
class Ceiling:
    """An upper bound on the attenuation any controller can reach on a cam road, and the force
    waveform that attains it (:func:`ceiling`).

    Attributes
    ----------
    attenuation_pct : float
        Upper bound on ``(1 - p2p_on / p2p_off) * 100`` for every controller, %: the optimum
        over forces held on ``n_points`` steps, which approaches the bound over all bounded
        forces from below as the steps shrink (within 0.1 point at 128 steps).
    force_bound_n : float
        The largest force the current limits allow at any commutation angle, N.
    t_s, force_n, velocity_on_m_s, velocity_off_m_s : ndarray
        One period of the best force waveform and the sprung velocities with and without it.
    sinusoid_pct : float
        The best a sinusoidal force of amplitude ``force_bound_n`` reaches, % (for comparison).
    """

    attenuation_pct: float
    force_bound_n: float
    t_s: np.ndarray
    force_n: np.ndarray
    velocity_on_m_s: np.ndarray
    velocity_off_m_s: np.ndarray
    sinusoid_pct: float


@dataclass(frozen=True, eq=False)
class LowerBound:
    """An attenuation some force reaches while respecting the current limit at its own
    commutation angle along its own path (:func:`lower_bound`): what is achievable at least.

    ``attenuation_pct``, %; ``force_n`` its waveform over one period (held on the steps of
    ``t_s``); ``worst_angle_pct`` the attenuation of the best force held within the limit at
    *every* angle (the iteration's fallback, achievable whatever the path); ``iterations``
    the linear programs solved; ``converged``: the last one's force respects the limit on its
    own path.
    """

    attenuation_pct: float
    t_s: np.ndarray
    force_n: np.ndarray
    worst_angle_pct: float
    iterations: int
    converged: bool


def _phase_caps(actuator, hardware: bool) -> np.ndarray:
    """Each phase's current limit, A (3,): the design limit, and with ``hardware`` the D/A
    through each amplifier's gain and the amplifiers' own limit."""
    caps = np.full(3, float(actuator.design_limit_a))
    if hardware:
        caps = np.minimum(caps, np.minimum(actuator.dac_limit_v
                                           * np.asarray(actuator.amp_gains_a_per_v),
                                           actuator.amp_limit_a))
    return caps


def exact_force_limit_n(deflection_m, actuator, hardware: bool = True) -> np.ndarray:
    """The largest force eq. (1) delivers unclipped at suspension deflection ``deflection_m``
    (its commutation angle ``g (z + offset)``), N: ``min_p cap_p / (C |w_p(theta)|)``, every
    phase within its limit (:func:`_phase_caps`)."""
    ang = actuator.gamma_rad_per_m * (np.asarray(deflection_m, dtype=float) + actuator.offset_m)
    w = np.abs(np.stack([2.0 * np.cos(ang), -np.cos(ang) + np.sqrt(3.0) * np.sin(ang),
                         -np.cos(ang) - np.sqrt(3.0) * np.sin(ang)], axis=-1))
    caps = _phase_caps(actuator, hardware)
    return np.min(caps / (actuator.c_inv_a_per_n * np.maximum(w, 1e-300)), axis=-1)


def force_bound_n(actuator, hardware: bool = True) -> float:
    """Largest force the actuator's limits allow at any commutation angle, N.

    Eq. (1): the largest phase current for force ``f`` at angle ``theta`` is
    ``C_inv |f| max_p |w_p(theta)|`` with ``max_p |w_p|`` between sqrt(3) and 2, so the
    scaling to the design limit ``I`` keeps ``|f| <= I / (sqrt(3) C_inv)`` (16.7 N at 4 A).
    With ``hardware`` the D/A (``dac_limit_v`` times each amplifier's gain) and amplifier
    limits then clip each phase on its own; the force of the clipped currents grows with the
    command, so its largest value is taken at the design limit, maximized over the angle on a
    fine grid.  Without ``hardware`` (ideal mode with the limit) only the scaling applies.
    """
    bound = actuator.design_limit_a / (math.sqrt(3.0) * actuator.c_inv_a_per_n)
    if not hardware:
        return bound
    c = actuator.c_inv_a_per_n
    caps = _phase_caps(actuator, True)
    theta = np.linspace(0.0, 2.0 * math.pi, 7201)
    w = 2.0 * np.cos(theta[:, None] - np.array([0.0, 2.0, -2.0]) * math.pi / 3.0)
    u = actuator.design_limit_a / (c * np.max(np.abs(w), axis=1))
    cur = np.clip(c * w * u[:, None], -caps, caps)
    return float(min(bound, np.max(np.sum(w * cur, axis=1)) / (6.0 * c)))


def _response(plant: QuarterCar, column: np.ndarray, omega_rad_s: np.ndarray) -> np.ndarray:
    """``xs'`` per unit input through ``column`` at ``j omega``: ``c (j w I - A)^-1 column``."""
    return _state_response(plant, column, omega_rad_s)[:, 0]


def _state_response(plant: QuarterCar, column: np.ndarray, omega_rad_s) -> np.ndarray:
    """Every state per unit input through ``column`` at ``j omega``, shape (len(omega), 4)."""
    a = plant.a
    eye = np.eye(a.shape[0])
    return np.array([np.linalg.solve(1j * w * eye - a, column) for w in omega_rad_s])


class _Periodic:
    """One cam period on ``n`` steps: the open loop's states and the states a force held on
    each step adds, in periodic steady state, at the steps and at their midpoints."""

    def __init__(self, road, plant: QuarterCar, n: int):
        self.n, self.plant = n, plant
        w0 = 2.0 * math.pi * road.freq_hz
        self.t = np.arange(n) / (n * road.freq_hz)
        self.dt = 1.0 / (n * road.freq_hz)
        tt = np.concatenate([self.t, self.t + 0.5 * self.dt])
        ph = _state_response(plant, plant.b_road, [w0])[0] * road.amplitude_m * w0
        self.v_off_phasor = ph[0]
        self.x_off = np.real(ph[None, :] * np.exp(1j * w0 * tt)[:, None])     # (2n, 4)

        def held(dt):
            big = np.zeros((5, 5))
            big[:4, :4], big[:4, 4] = plant.a, plant.b_force
            e = expm(big * dt)
            return e[:4, :4], e[:4, 4]
        self.ad, self.bd = held(self.dt)
        self.ad_h, self.bd_h = held(0.5 * self.dt)
        x = np.linalg.solve(np.eye(4) - np.linalg.matrix_power(self.ad, n), self.bd)
        cols = np.empty((n, 4))              # cols[m] = Ad^m (I - Ad^n)^-1 Bd
        for m in range(n):
            cols[m] = x
            x = self.ad @ x
        lag = (np.arange(n)[:, None] - np.arange(n)[None, :] - 1) % n
        self.h_states = cols[lag]            # (n, n, 4): state at step k per force on step j
        self.h = self.h_states[:, :, 0]

    def states(self, force) -> np.ndarray:
        """The states with ``force`` held on the steps, at the steps then the midpoints,
        shape (2n, 4)."""
        xk = np.einsum("kjs,j->ks", self.h_states, force)
        mid = xk @ self.ad_h.T + np.outer(force, self.bd_h)
        return self.x_off + np.concatenate([xk, mid])


def _min_p2p(h, v_off, bounds):
    """The linear program: forces within ``bounds`` (a (lo, hi) per step) minimizing the
    peak-to-peak of ``v_off + h F`` at the steps; the forces."""
    from scipy.optimize import linprog

    n = h.shape[0]
    cost = np.zeros(n + 2)
    cost[-2], cost[-1] = -1.0, 1.0
    ones = np.ones((n, 1))
    a_ub = np.block([[h, np.zeros((n, 1)), -ones], [-h, ones, np.zeros((n, 1))]])
    b_ub = np.concatenate([-v_off, v_off])
    sol = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=[*bounds, (None, None), (None, None)],
                  method="highs")
    if sol.status != 0:
        raise ValueError(f"the bound's linear program failed: {sol.message}")
    return sol.x[:n]


def _check_cam(road):
    from .road import CamRoad

    if not isinstance(road, CamRoad):
        raise ValueError("the attenuation bounds are defined for the periodic cam road only "
                         f"(got {type(road).__name__})")
    if not road.amplitude_m > 0:
        raise ValueError("the attenuation bounds need a cam of non-zero amplitude")


def ceiling(road=None, plant: QuarterCar | None = None, actuator=None,
            n_points: int = CEILING_POINTS, hardware: bool = True) -> Ceiling:
    """The current limit's upper bound on the attenuation of a cam road (see :class:`Ceiling`).

    The bound.  In steady state under the cam ``xr = a sin(w t)`` every signal of a run that
    attenuates is periodic; the sprung velocity is ``v = v_off + G * F`` (the plant is linear,
    ``G`` from force to ``xs'``), and whatever the controller, its force obeys ``|F(t)| <=
    F_max`` (:func:`force_bound_n`, the best commutation angle's force: ``hardware``: with the
    D/A and amplifier limits of the test bed, else the design limit alone as in ideal mode).
    The smallest peak-to-peak of ``v`` over all such forces is a linear program (minimize
    ``hi - lo`` subject to ``lo <= v_k <= hi`` and ``|F_k| <= F_max``) over forces held
    constant on ``n_points`` steps of one period, the response exact at the steps (matrix
    exponential, periodic steady state).  Held forces are a subset of the bounded waveforms,
    so the program's optimum approaches the bound from below as the steps shrink (a test
    checks 128 against 1024 steps to 0.1 point); ``p2p_on`` taken at the steps only can
    overstate the attenuation too.  It is an *upper* bound: no force that a real motor
    delivers at its own commutation angle along its own path does better, and
    :func:`lower_bound` gives what such a force achieves.  Not covered: the guide asymmetry (a
    nonlinear damping, ``asymmetry_n_s_per_m > 0``) and transients (the metric's windows start
    after them).

    Raises ``ValueError`` for a road other than :class:`~qcar_web.road.CamRoad` (the
    attenuation metric needs a periodic steady state) or a cam of zero amplitude.
    """
    from .actuator import Actuator
    from .road import CamRoad

    road = CamRoad() if road is None else road
    plant = QuarterCar() if plant is None else plant
    actuator = Actuator() if actuator is None else actuator
    _check_cam(road)
    n = int(check_range("n_points", n_points, 16, 4096))
    n -= n % 2
    per = _Periodic(road, plant, n)
    v_off = per.x_off[:n, 0]
    f_max = force_bound_n(actuator, hardware)
    force = _min_p2p(per.h, v_off, [(-f_max, f_max)] * n)
    v_on = v_off + per.h @ force
    p2p_off = 2.0 * abs(per.v_off_phasor)
    att = 100.0 * (1.0 - min(p2p_off, float(np.ptp(v_on))) / p2p_off)
    w0 = 2.0 * math.pi * road.freq_hz
    g1 = abs(_response(plant, plant.b_force, [w0])[0])
    sinusoid = 100.0 * min(1.0, g1 * f_max / abs(per.v_off_phasor))
    t = per.t.copy()
    v_off = v_off.copy()
    for arr in (t, force, v_on, v_off):
        arr.setflags(write=False)
    return Ceiling(attenuation_pct=float(att), force_bound_n=float(f_max), t_s=t, force_n=force,
                   velocity_on_m_s=v_on, velocity_off_m_s=v_off, sinusoid_pct=float(sinusoid))


def lower_bound(road=None, plant: QuarterCar | None = None, actuator=None,
                n_points: int = CEILING_POINTS, hardware: bool = True,
                max_iterations: int = LOWER_BOUND_ITERATIONS) -> LowerBound:
    """An attenuation that a force respecting the limit at its own angle reaches: a lower bound
    on the best achievable (:class:`LowerBound`), beside :func:`ceiling`'s upper bound.

    The motor's force limit depends on the commutation angle ``g (xs - xus + offset)``
    (:func:`exact_force_limit_n`: every phase unclipped), and the angle on the path the force
    itself makes.  The iteration: solve :func:`ceiling`'s linear program with per-step
    bounds, compute the deflection that force makes (periodic steady state, at the steps and
    their midpoints), tighten each step's bound to the smallest limit the path meets over the
    step, and solve again, until the force respects the limit along its own path.  Bounds only
    shrink, so the iteration ends; every iterate that respects the limit on its own path is
    achievable (a controller that applies it open loop, in steady state), and the best is
    kept.  The best force held within the limit at *every* angle (``worst_angle_pct``) is
    always achievable and is the floor.  The peak-to-peak is taken at the steps and the
    midpoints.  Raises ``ValueError`` as :func:`ceiling`.
    """
    from .actuator import Actuator
    from .road import CamRoad

    road = CamRoad() if road is None else road
    plant = QuarterCar() if plant is None else plant
    actuator = Actuator() if actuator is None else actuator
    _check_cam(road)
    n = int(check_range("n_points", n_points, 16, 4096))
    n -= n % 2
    iters = int(check_range("max_iterations", max_iterations, 1, 200))
    per = _Periodic(road, plant, n)
    v_off = per.x_off[:n, 0]
    p2p_off = 2.0 * abs(per.v_off_phasor)

    def attenuation(force):
        v = per.states(force)[:, 0]
        return 100.0 * (1.0 - min(p2p_off, float(np.ptp(v))) / p2p_off)

    def path_limit(force):
        d = per.states(force)[:, 2]
        lim = exact_force_limit_n(d, actuator, hardware)
        # over step k: its start, its midpoint and its end (the next step's start)
        return np.minimum(np.minimum(lim[:n], lim[n:]), np.roll(lim[:n], -1))

    floor_n = float(np.min(exact_force_limit_n(np.linspace(0.0, actuator.pitch_m, 2001),
                                               actuator, hardware)))
    floor_force = _min_p2p(per.h, v_off, [(-floor_n, floor_n)] * n)
    best_att, best_force = attenuation(floor_force), floor_force
    floor_att = best_att
    bound = np.full(n, force_bound_n(actuator, hardware))
    converged, done = False, 0
    for _ in range(iters):
        done += 1
        force = _min_p2p(per.h, v_off, [(-b, b) for b in bound])
        lim = path_limit(force)
        if np.all(np.abs(force) <= lim * (1.0 + 1e-9)):
            att = attenuation(force)
            if att > best_att:
                best_att, best_force = att, force
            converged = True
            break
        bound = np.minimum(bound, np.maximum(lim, floor_n))
    t = per.t.copy()
    best_force = np.array(best_force)
    for arr in (t, best_force):
        arr.setflags(write=False)
    return LowerBound(attenuation_pct=float(best_att), t_s=t, force_n=best_force,
                      worst_angle_pct=float(floor_att), iterations=done, converged=converged)


def attenuation_ceiling(road=None, plant: QuarterCar | None = None, actuator=None,
                        hardware: bool = True) -> float:
    """An upper bound on the attenuation (%) any controller can reach on the cam ``road``
    (default 3.5 Hz, 30 mm) with the actuator's current limits; :func:`ceiling` derives it and
    :func:`lower_bound` what is achievable at least."""
    return limit_ceiling_cached(road, plant, actuator, hardware).attenuation_pct


@functools.lru_cache(maxsize=64)
def limit_ceiling_cached(road, plant, actuator, hardware: bool = True) -> Ceiling:
    """:func:`ceiling` memoized on the (frozen, hashable) road, plant and actuator: a pure
    function of them with a read-only result, so the per-process cache holds no user state."""
    return ceiling(road, plant, actuator, hardware=hardware)


@functools.lru_cache(maxsize=64)
def lower_bound_cached(road, plant, actuator, hardware: bool = True) -> LowerBound:
    """:func:`lower_bound` memoized as :func:`limit_ceiling_cached`."""
    return lower_bound(road, plant, actuator, hardware=hardware)
