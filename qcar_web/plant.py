"""The 2-DOF quarter car of the test bed (Table 1, eqs. 2-5 of the thesis).

State ``x = [xs', xus', xs - xus, xus - xr]`` (eq. 4), inputs the actuator force ``F`` (N)
and the road velocity ``xr'`` (m/s).  The road enters through the tire spring *and* the tire
damper, as eq. (3) says (``road_input="eq3"``, default); eq. (4) as printed drops the damper
term (``road_input="eq4"``), which MODEL.md §1 explains.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np

from .validation import check_choice, check_range

ROAD_INPUTS = ("eq3", "eq4")


@dataclass(frozen=True)
class QuarterCar:
    """Quarter-car parameters, SI units (Table 1).

    Parameters
    ----------
    ms : float
        Sprung mass, kg.
    mus : float
        Unsprung mass, kg.
    k : float
        Suspension spring, N/m.
    cw : float
        Tire damping, N s/m.
    kw : float
        Tire stiffness, N/m.
    road_input : {"eq3", "eq4"}
        How the road velocity enters: faithful eq. (3) or eq. (4) as printed.
    """

    ms: float = 2.299
    mus: float = 2.278
    k: float = 1521.0
    cw: float = 50.0
    kw: float = 156.0
    road_input: str = "eq3"

    def __post_init__(self):
        check_range("ms (kg)", self.ms, 0.01, 1e4, low_open=False)
        check_range("mus (kg)", self.mus, 0.01, 1e4)
        check_range("k (N/m)", self.k, 0.0, 1e7)
        check_range("cw (N s/m)", self.cw, 0.0, 1e5)
        check_range("kw (N/m)", self.kw, 0.0, 1e7)
        check_choice("road_input", self.road_input, ROAD_INPUTS)

    # --- state space -------------------------------------------------------------------
    @property
    def a(self) -> np.ndarray:
        """System matrix A of eq. (4), 4x4."""
        ms, mus, k, cw, kw = self.ms, self.mus, self.k, self.cw, self.kw
        return np.array([[0.0, 0.0, -k / ms, 0.0],
                         [0.0, -cw / mus, k / mus, -kw / mus],
                         [1.0, -1.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0, 0.0]])

    @property
    def b_force(self) -> np.ndarray:
        """Force input column, 1/kg (eq. 4)."""
        return np.array([1.0 / self.ms, -1.0 / self.mus, 0.0, 0.0])

    @property
    def b_road(self) -> np.ndarray:
        """Road-velocity input column: eq. (3) ``[0, cw/Mus, 0, -1]`` or eq. (4)
        ``[0, 0, 0, -1]``."""
        cw_term = self.cw / self.mus if self.road_input == "eq3" else 0.0
        return np.array([0.0, cw_term, 0.0, -1.0])

    @property
    def c_velocity(self) -> np.ndarray:
        """Output row picking the sprung-mass velocity xs'."""
        return np.array([[1.0, 0.0, 0.0, 0.0]])

    def ss(self) -> control.StateSpace:
        """Continuous state space, inputs ``[F, xr']``, outputs the four states."""
        b = np.column_stack([self.b_force, self.b_road])
        return control.ss(self.a, b, np.eye(4), np.zeros((4, 2)))

    def g(self) -> control.TransferFunction:
        """G(s) = xs'(s)/F(s) of eq. (5), with the exact zero at s = 0 kept exact."""
        num, den = _g_polys(self)
        return control.tf(list(num), list(den))

    def g_road(self) -> control.TransferFunction:
        """Open-loop transmissibility xs'(s)/xr'(s) for the chosen road input."""
        sys = control.ss(self.a, self.b_road.reshape(4, 1), self.c_velocity, 0.0)
        return control.ss2tf(sys)

    def natural_frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies of the open-loop modes, Hz, ascending."""
        ev = np.linalg.eigvals(self.a)
        return np.sort(np.abs(ev[np.abs(ev.imag) > 0]))[::2] / (2 * np.pi)


@lru_cache(maxsize=64)
def _g_polys(plant: QuarterCar) -> tuple[tuple, tuple]:
    """G(s)'s monic numerator and denominator, memoized per (frozen) plant."""
    sys = control.ss(plant.a, plant.b_force.reshape(4, 1), plant.c_velocity, 0.0)
    tf = control.ss2tf(sys)
    num = np.array(tf.num[0][0], dtype=float)
    den = np.array(tf.den[0][0], dtype=float)
    num = num / den[0]
    den = den / den[0]
    num[-1] = 0.0  # a constant force makes no steady velocity: the zero is exact
    return tuple(num), tuple(den)


def g_coefficients(plant: QuarterCar | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of G(s) as arrays (highest power first; fresh arrays, the
    caller's to change), from the memoized :func:`_g_polys` :meth:`QuarterCar.g` is built
    from: no transfer function is built for them (~30 us, on every lead-lag slider change)."""
    num, den = _g_polys(plant or QuarterCar())
    return np.array(num, dtype=float), np.array(den, dtype=float)
