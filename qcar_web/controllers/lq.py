"""LQ servo with integrator and its Kalman filter (thesis Section III.B, eqs. 7-19).

Augmented state (eq. 10) ``x = [z, xs', xus', xs - xus, xus - xr]`` with the integrator
``z' = -xs'`` (eq. 9, r = 0), control ``u = -G x`` (eq. 11), ``G`` from the CARE (eq. 13)
with ``Q = diag(q)`` and ``R = r``.

**The integrator mode is uncontrollable.**  G(s) = xs'/F has an exact zero at s = 0 (a
constant force makes no steady velocity), so ``z + xs`` is a conserved quantity whatever the
force: the augmented pair (A, B) fails the PBH test at s = 0, and no stabilizing CARE solution
exists (SciPy and python-control both say so; the thesis's eq. (14) is not a stabilizing
solution either, see :meth:`LQServo.design`).  This module detects it with a PBH test and, by
default, makes the integrator slightly leaky, ``z' = -leak z - xs'`` with ``leak_rad_s`` a
parameter (default 0.01 rad/s, a 100 s time constant, far below the 10 rad/s lower crossover).
The mode then sits at ``-leak`` in closed loop, and eq. (15)'s Gy and Gr come out to 6 or more
significant digits; Gi is ~ -7e-4 (thesis 0.0013): near zero either way.  The same leak is used
in the sampled controller, so the 1 kHz loop is asymptotically stable (with a pure integrator
the closed loop keeps a pole at z = 1).  ``leak_rad_s = 0`` keeps the pure integrator in the
controller; the gains are then the leak -> 0 limit (designed with ``DESIGN_LEAK_FLOOR_RAD_S``)
and the design notes say that the loop is only marginally stable.

Kalman filter (eqs. 16-19): plant model (eq. 7), process noise through ``L = [0, 0, 0, -1]^T``
with intensity ``xi``, measurement xs' with intensity ``theta``; ``H = P C^T / theta``.
The filter cannot see the road, so under a persistent road its estimate is the truth plus the
road filtered by ``(sI - (Ap - H C))^-1 Bd``; with eq. (16)'s L that error is large, whichever
road model drives the plant (``noise_input`` offers the plant's own road column, which changes
H; docs/REPRODUCTION.md §5).

Sampled controller (:meth:`LQServo.loop`), states in this order (``STATE_NAMES``)::

    0  integrator       z, driven by -xs' (m[0])
    1  xs'_hat          Kalman estimate of xs'           m/s
    2  xus'_hat         Kalman estimate of xus'          m/s
    3  defl_hat         Kalman estimate of xs - xus      m
    4  tire_defl_hat    Kalman estimate of xus - xr      m   (TIRE_DEFLECTION_STATE)

The force uses the measured xs' (m[0]), xus' (m[1]) and xs - xus (m[2], LVDT), the integrator
state and the *estimated* tire deflection, which no sensor measures:
``u = -(Gi z + Gy m0 + Gr1 m1 + Gr2 m2 + Gr3 tire_defl_hat)``.  The filter is driven by m[0]
and the applied force (``LoopForm.bu``).  Discretization: exact zero-order hold (matrix
exponential) of the continuous controller at ``dt_s``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np
import scipy.linalg as sla

from ..engine import discretize
from ..linearloop import closed_loop_poles
from ..loopform import MEAS_DEFLECTION, MEAS_SPRUNG_VEL, MEAS_UNSPRUNG_VEL, N_MEAS, N_OUT, LoopForm
from ..plant import QuarterCar
from ..validation import check_choice, check_range

STATE_NAMES = ("integrator", "xs'_hat", "xus'_hat", "defl_hat", "tire_defl_hat")
INTEGRATOR_STATE = 0
TIRE_DEFLECTION_STATE = 4
#: The controller states holding the Kalman estimates of the plant states xs', xus', xs - xus,
#: xus - xr (the plant's own state order, ``Results.state[:, :4]``).
ESTIMATE_STATES = (1, 2, 3, 4)
#: Process-noise input of the Kalman filter, eq. (16): the road enters the tire deflection.
KALMAN_L = np.array([0.0, 0.0, 0.0, -1.0])
#: Leak (rad/s) used for the *design* when ``leak_rad_s = 0`` and the pure integrator is
#: uncontrollable: the gains are then the leak -> 0 limit (checked converged to 7 digits).
DESIGN_LEAK_FLOOR_RAD_S = 1e-6
#: Relative PBH threshold: a mode is uncontrollable when the smallest singular value of
#: ``[lambda I - A, B]`` is below this times ``||[A, B]||``.
PBH_RTOL = 1e-10
LOOP_MODELS = ("a", "b")
#: Where the Kalman filter's process noise enters: eq. (16) as printed, or the plant's own
#: road column (``QuarterCar.b_road``, which for the faithful eq. (3) also drives xus').
NOISE_INPUTS = ("eq16", "plant")


def pbh_uncontrollable(a, b, rtol: float = PBH_RTOL) -> tuple[np.ndarray, np.ndarray]:
    """Modes of ``(a, b)`` that fail the PBH rank test.

    Returns
    -------
    eigenvalues : ndarray, complex
        Uncontrollable eigenvalues of ``a``.
    directions : ndarray, shape (n_unc, n)
        Their left eigenvectors ``w`` (``w^H a = lambda w^H``, ``w^H b = 0``), unit norm.
    """
    a = np.atleast_2d(np.asarray(a, float))
    b = np.asarray(b, float).reshape(a.shape[0], -1)
    n = a.shape[0]
    scale = max(1.0, np.linalg.norm(np.hstack([a, b]), 2))
    vals, dirs = [], []
    for lam in np.linalg.eigvals(a):
        m = np.hstack([lam * np.eye(n) - a, b])
        u, s, _ = np.linalg.svd(m)
        if s[-1] < rtol * scale:
            w = u[:, -1].conj()
            k = np.argmax(np.abs(w))
            w = w * (abs(w[k]) / w[k])  # fix the phase: largest entry real positive
            vals.append(lam)
            dirs.append(np.real_if_close(w, tol=1e6))
    return np.array(vals, complex), np.array(dirs).reshape(len(dirs), n)


def augmented(plant: QuarterCar, leak_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Augmented model (eq. 10) with integrator ``z' = -leak z - xs'``: ``(A 5x5, B 5x1)``."""
    a = np.zeros((5, 5))
    a[0, 0] = -leak_rad_s
    a[0, 1] = -1.0
    a[1:, 1:] = plant.a
    b = np.concatenate([[0.0], plant.b_force]).reshape(5, 1)
    return a, b


@dataclass(frozen=True, eq=False)
class LQDesign:
    """Everything the LQ servo design produced, for the UI and the report.

    Attributes
    ----------
    feasible : bool
        False when the CARE or FARE had no stabilizing solution; the gains are then NaN and
        ``notes`` say why.
    gains : ndarray (5,)
        ``[Gi, Gy, Gr1, Gr2, Gr3]`` (N per state unit); ``Gi = 0`` for model a.
    care : ndarray
        Riccati solution K (5x5 model b, 4x4 model a).
    kalman_gain, kalman_p : ndarray
        H (4,) of eq. (19) and P (4x4) of eq. (18).
    design_leak_rad_s, loop_leak_rad_s : float
        Integrator leak used for the gains and in the sampled controller, rad/s.
    integrator_uncontrollable : bool
        PBH verdict on the thesis's pure-integrator model (True for any quarter car: G(0) = 0).
    uncontrollable_modes, uncontrollable_directions : ndarray
        Eigenvalues and left eigenvectors of the pure-integrator model that fail PBH
        (direction ~ ``[1, 0, 0, 1, 1]/sqrt(3)``: ``z + xs`` cannot be moved by the force).
    state_feedback_poles, observer_poles : ndarray
        Continuous poles of ``A - B G`` (ideal state feedback) and ``Ap - H C``.
    notes : tuple of str
        Plain-language diagnosis for the user.
    """

    feasible: bool
    gains: np.ndarray
    care: np.ndarray
    kalman_gain: np.ndarray
    kalman_p: np.ndarray
    design_leak_rad_s: float
    loop_leak_rad_s: float
    integrator_uncontrollable: bool
    uncontrollable_modes: np.ndarray
    uncontrollable_directions: np.ndarray
    state_feedback_poles: np.ndarray
    observer_poles: np.ndarray
    notes: tuple


#: Relative Riccati residual above which a solver's answer is not taken as a solution.
CARE_RESIDUAL_RTOL = 1e-6


def _solve_care(a, b, q, r):
    """The stabilizing CARE solution, or None when there is none (no exception escapes).

    The solver's answer is checked, not trusted: where no stabilizing solution exists some
    LAPACK builds raise and others return a matrix.  It is accepted only when it is finite,
    solves the Riccati equation to ``CARE_RESIDUAL_RTOL`` of the equation's own scale, and
    makes ``a - b r^-1 b^T k`` asymptotically stable.
    """
    try:
        k = sla.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not np.all(np.isfinite(k)):
        return None
    g = np.linalg.solve(r, b.T @ k)
    terms = (a.T @ k, k @ a, k @ b @ g, q)
    residual = np.linalg.norm(terms[0] + terms[1] - terms[2] + terms[3])
    scale = max(1.0, *(np.linalg.norm(t) for t in terms))
    if not residual <= CARE_RESIDUAL_RTOL * scale:
        return None
    if np.any(np.linalg.eigvals(a - b @ g).real >= 0.0):
        return None
    return k


@dataclass(frozen=True)
class LQServo:
    """LQ servo with integrator (model b) or without (model a), plus the Kalman filter.

    Parameters
    ----------
    q : tuple of 5 float
        Diagonal state weights on ``[z, xs', xus', xs - xus, xus - xr]`` (eq. 12), >= 0.
        Model a uses the last four.
    r : float
        Control weight R on the force, 1/N^2 scale, > 0 (eq. 12: 0.005).
    integrator : bool
        True: model b (eq. 10, with integrator).  False: model a, the standard LQ servo on the
        four plant states.
    theta : float
        Measurement-noise intensity of xs' in the FARE (eq. 17), > 0.
    xi : float
        Process-noise intensity through ``L`` (eq. 17), >= 0.
    leak_rad_s : float
        Integrator leak, rad/s, ``z' = -leak z - xs'``; regularizes the uncontrollable integrator
        mode (module docstring).  0 keeps the pure integrator of the thesis.
    noise_input : {"eq16", "plant"}
        Kalman process-noise column: ``L = [0, 0, 0, -1]^T`` of eq. (16) (default), or the
        plant's road column.  ``L`` acts only through the Kalman gain H (the filter is driven
        by xs' and F alone and never sees the road): under the 3.5 Hz cam eq. (16)'s H leaves
        a tire-deflection estimate error several times the true deflection, which Gr3 feeds
        back against the velocity term; the ``"plant"`` column gives a different H and a much
        smaller error (docs/REPRODUCTION.md §5 has the figures).
    """

    key: ClassVar[str] = "lq"
    label: ClassVar[str] = "LQ servo + Kalman"

    q: tuple = (0.01, 170.0, 0.01, 0.01, 0.01)
    r: float = 0.005
    integrator: bool = True
    theta: float = 1e-5
    xi: float = 0.01
    leak_rad_s: float = 0.01
    noise_input: str = "eq16"

    def __post_init__(self):
        try:
            q = tuple(self.q)
        except TypeError:
            raise ValueError(f"q must be a sequence of 5 weights, got {self.q!r}") from None
        if len(q) != 5:
            raise ValueError(f"q must hold 5 diagonal weights [z, xs', xus', xs-xus, xus-xr], "
                             f"got {len(q)}")
        q = tuple(check_range(f"q[{i}] (weight, must be >= 0 for Q to be positive "
                              f"semi-definite)", v, 0.0, math.inf) for i, v in enumerate(q))
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "r", check_range("r (control weight R, must be > 0)", self.r,
                                                  0.0, math.inf, low_open=True))
        check_choice("integrator", self.integrator, (True, False))
        object.__setattr__(self, "integrator", bool(self.integrator))
        object.__setattr__(self, "theta", check_range(
            "theta (measurement noise intensity, must be > 0)", self.theta, 0.0, math.inf,
            low_open=True))
        object.__setattr__(self, "xi", check_range(
            "xi (process noise intensity, must be >= 0)", self.xi, 0.0, math.inf))
        object.__setattr__(self, "leak_rad_s", check_range(
            "leak_rad_s (integrator leak, rad/s)", self.leak_rad_s, 0.0, 100.0))
        check_choice("noise_input", self.noise_input, NOISE_INPUTS)

    # --- design ------------------------------------------------------------------------
    def design(self, plant: QuarterCar | None = None) -> LQDesign:
        """Solve CARE and FARE, run the PBH check; never raises (see ``LQDesign.feasible``).

        Note on eq. (14): the printed K is not a stabilizing CARE solution of eq. (10) and
        ``R^-1 B^T K`` of it does not give eq. (15); its large entries form the rank-one
        pattern ``1.1078 w w^T`` with ``w = [1, 0, 0, -1, -1]``, the uncontrollable direction
        (sign of z flipped) that :func:`pbh_uncontrollable` finds.
        """
        return _design(self, plant or QuarterCar())

    def gains(self, plant: QuarterCar | None = None) -> np.ndarray:
        """``[Gi, Gy, Gr1, Gr2, Gr3]`` (eq. 15); ``Gi = 0`` for model a.

        ValueError if infeasible."""
        return self._feasible(plant).gains.copy()

    def care(self, plant: QuarterCar | None = None) -> np.ndarray:
        """Riccati solution K of eq. (13) for the model actually designed (with the leak)."""
        return self._feasible(plant).care.copy()

    def kalman_gain(self, plant: QuarterCar | None = None) -> np.ndarray:
        """Kalman gain ``H`` (4,) of eq. (19), as :meth:`gains` returns G; the FARE solution
        ``P`` of eq. (18) is ``design(plant).kalman_p``.  ValueError if infeasible."""
        return self._feasible(plant).kalman_gain.copy()

    def design_notes(self, plant: QuarterCar | None = None) -> tuple[str, ...]:
        """Plain-language diagnosis (PBH result, regularization, stability) for the UI."""
        return self.design(plant).notes

    def _feasible(self, plant) -> LQDesign:
        d = self.design(plant)
        if not d.feasible:
            raise ValueError("LQ servo cannot be designed: " + " ".join(d.notes))
        return d

    # --- analysis ------------------------------------------------------------------------
    def loop_tf(self, plant: QuarterCar | None = None, model: str = "b") -> control.StateSpace:
        """Loop transfer function broken at the plant input (Fig. 12), full state feedback.

        The loop is broken at the force u, the only scalar signal of the loop, where the LQ
        loop is SISO and its classical guarantees (|1 + L| >= 1) hold:
        ``L(s) = G (sI - A)^-1 B`` with ideal state measurement (the Kalman filter is not in
        this loop).  ``model="a"``: plant states only, gains ``[Gy, Gr]``; ``model="b"``: the
        augmented model with the (leaky) integrator and ``[Gi, Gy, Gr]``.  As in the thesis,
        both use this design's gains.  Negative feedback: closed loop ``1 / (1 + L)``.
        """
        check_choice("model", model, LOOP_MODELS)
        plant = plant or QuarterCar()
        d = self._feasible(plant)
        if model == "a":
            return control.ss(plant.a, plant.b_force.reshape(4, 1), d.gains[1:].reshape(1, 4), 0.0)
        a, b = augmented(plant, d.loop_leak_rad_s)
        return control.ss(a, b, d.gains.reshape(1, 5), 0.0)

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """The 1 kHz controller as run on the bed (module docstring: states, measurements)."""
        dt_s = check_range("dt_s (s)", dt_s, 0.0, 1.0, low_open=True)
        plant = plant or QuarterCar()
        d = self._feasible(plant)
        h, g = d.kalman_gain, d.gains
        # continuous controller: xc' = ac xc + bm m + bu u
        ac = np.zeros((5, 5))
        ac[0, 0] = -d.loop_leak_rad_s
        ac[1:, 1:] = plant.a - np.outer(h, plant.c_velocity[0])
        bm = np.zeros((5, N_MEAS))
        bm[0, MEAS_SPRUNG_VEL] = -1.0
        bm[1:, MEAS_SPRUNG_VEL] = h
        bu = np.concatenate([[0.0], plant.b_force])
        # exact ZOH of [m, u] held over one sample
        nin = N_MEAS + 1
        big = np.zeros((5 + nin, 5 + nin))
        big[:5, :5] = ac
        big[:5, 5:5 + N_MEAS] = bm
        big[:5, -1] = bu
        e = sla.expm(big * dt_s)
        cc = np.zeros((N_OUT, 5))
        cc[0, INTEGRATOR_STATE] = -g[0]
        cc[0, TIRE_DEFLECTION_STATE] = -g[4]
        dc = np.zeros((N_OUT, N_MEAS))
        dc[0, MEAS_SPRUNG_VEL] = -g[1]
        dc[0, MEAS_UNSPRUNG_VEL] = -g[2]
        dc[0, MEAS_DEFLECTION] = -g[3]
        return LoopForm(ac=e[:5, :5], bc=e[:5, 5:5 + N_MEAS], bu=e[:5, -1], cc=cc, dc=dc,
                        dt_s=dt_s, state_names=STATE_NAMES)

    def sampled_closed_loop_poles(self, plant: QuarterCar | None = None,
                                  dt_s: float = 1e-3) -> np.ndarray:
        """Poles of the ZOH plant + :meth:`loop` controller at ``dt_s``, ideal measurements."""
        plant = plant or QuarterCar()
        return closed_loop_poles(self.loop(plant, dt_s), discretize(plant, dt_s))

    def unstable_poles(self, plant: QuarterCar | None = None, dt_s: float = 1e-3,
                       tol: float = 1e-9) -> dict[str, np.ndarray]:
        """Poles that are not asymptotically stable, per loop; all empty for a sound design.

        Keys: ``"state_feedback"`` (continuous, Re >= -tol), ``"observer"`` (continuous),
        ``"sampled_loop"`` (plant + 1 kHz controller, ``|z| >= 1 - tol``).
        """
        d = self.design(plant)
        if not d.feasible:
            raise ValueError("LQ servo cannot be designed: " + " ".join(d.notes))
        sf, ob = d.state_feedback_poles, d.observer_poles
        zs = self.sampled_closed_loop_poles(plant, dt_s)
        return {"state_feedback": sf[sf.real >= -tol], "observer": ob[ob.real >= -tol],
                "sampled_loop": zs[np.abs(zs) >= 1.0 - tol]}


def _read_only(*arrays) -> tuple:
    for x in arrays:
        x.setflags(write=False)
    return arrays


@functools.lru_cache(maxsize=16)
def _integrator_pbh(plant: QuarterCar) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(modes, directions, integrator uncontrollable)``: :func:`pbh_uncontrollable` on the
    thesis's pure-integrator model (eq. 10), a property of the (frozen) plant alone, so a
    change of a weight does not redo it (read-only arrays: shared)."""
    a0, b0 = augmented(plant, 0.0)
    unc_vals, unc_dirs = pbh_uncontrollable(a0, b0)
    unc_int = bool(np.any(np.abs(unc_vals) < 1e-6 * max(1.0, np.linalg.norm(a0, 2))))
    return (*_read_only(unc_vals, unc_dirs), unc_int)


@functools.lru_cache(maxsize=64)
def _kalman(plant: QuarterCar, xi: float, theta: float, noise_input: str) -> tuple:
    """The Kalman filter of eqs. (16)-(19): ``(h, p, observer poles)``, or None when the FARE
    (the CARE of the dual pair) has no stabilizing solution.  It depends on the plant and
    the noise model only, not on the LQ weights: memoized on them (read-only arrays)."""
    c = plant.c_velocity
    l_col = KALMAN_L if noise_input == "eq16" else plant.b_road
    p = _solve_care(plant.a.T, c.T, xi * np.outer(l_col, l_col), np.array([[theta]]))
    if p is None:
        return None
    h = (p @ c.T)[:, 0] / theta
    return _read_only(h, p, np.linalg.eigvals(plant.a - np.outer(h, c[0])))


@functools.lru_cache(maxsize=64)
def _design(servo: LQServo, plant: QuarterCar) -> LQDesign:
    notes = []
    nan5 = np.full(5, np.nan)
    # PBH on the thesis's pure-integrator model (eq. 10)
    unc_vals, unc_dirs, unc_int = _integrator_pbh(plant)
    if servo.integrator:
        if unc_int:
            notes.append("PBH test: the integrator mode z' = -xs' is uncontrollable, because "
                         "G(s) has an exact zero at s = 0 (a constant force makes no steady "
                         "velocity, so z + xs cannot be changed by the force). The CARE of "
                         "eq. (13) has no stabilizing solution as printed.")
        leak_loop = servo.leak_rad_s
        leak_design = servo.leak_rad_s
        if leak_design == 0.0 and unc_int:
            leak_design = DESIGN_LEAK_FLOOR_RAD_S
            notes.append(f"Integrator leak 0 requested: gains designed with a leak of "
                         f"{leak_design:g} rad/s (the leak -> 0 limit); the controller keeps "
                         f"the pure integrator, so the closed loop keeps a pole at s = 0 "
                         f"(z = 1): marginally stable.")
        elif unc_int:
            notes.append(f"Regularized: leaky integrator z' = -{leak_design:g} z - xs' "
                         f"(time constant {1 / leak_design:.3g} s) in design and controller; "
                         f"the mode then sits at s = -{leak_design:g} rad/s.")
        a, b = augmented(plant, leak_design)
        q = np.diag(servo.q)
    else:
        leak_loop = leak_design = servo.leak_rad_s
        a, b = plant.a, plant.b_force.reshape(4, 1)
        q = np.diag(servo.q[1:])
        notes.append("Model a: standard LQ servo on the four plant states (Gi = 0); the "
                     "integrator state is only monitored.")
    r = np.array([[servo.r]])
    k = _solve_care(a, b, q, r)
    feasible = k is not None
    if feasible:
        g = (b.T @ k)[0] / servo.r
        gains = g if servo.integrator else np.concatenate([[0.0], g])
        sf_poles = np.linalg.eigvals(a - b @ g.reshape(1, -1))
        if np.any(sf_poles.real >= 0):
            notes.append("The state-feedback closed loop is not asymptotically stable.")
    else:
        bad, _ = pbh_uncontrollable(a, b)
        notes.append("CARE: no stabilizing solution"
                     + (f" (uncontrollable modes {np.round(bad, 6).tolist()})." if bad.size
                        else "."))
        k, gains, sf_poles = np.full(a.shape, np.nan), nan5, np.full(a.shape[0], np.nan)
    # Kalman filter, eqs. (16)-(19): FARE is the CARE of the dual pair
    kalman = _kalman(plant, servo.xi, servo.theta, servo.noise_input)
    if kalman is None:
        feasible = False
        notes.append("FARE (Kalman filter): no stabilizing solution.")
        h, p, ob_poles = np.full(4, np.nan), np.full((4, 4), np.nan), np.full(4, np.nan)
    else:
        h, p, ob_poles = kalman
        if np.any(ob_poles.real >= 0):
            notes.append("The Kalman filter (observer) is not asymptotically stable.")
    arrays = [np.array(x) for x in (gains, k, h, p, unc_vals, unc_dirs, sf_poles, ob_poles)]
    for x in arrays:
        x.setflags(write=False)  # the design is cached and shared: keep it immutable
    gains, k, h, p, unc_vals, unc_dirs, sf_poles, ob_poles = arrays
    return LQDesign(feasible=feasible, gains=gains, care=k, kalman_gain=h, kalman_p=p,
                    design_leak_rad_s=leak_design, loop_leak_rad_s=leak_loop,
                    integrator_uncontrollable=unc_int, uncontrollable_modes=unc_vals,
                    uncontrollable_directions=unc_dirs, state_feedback_poles=sf_poles,
                    observer_poles=ob_poles, notes=tuple(notes))
