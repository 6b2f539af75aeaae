"""The compact numeric form of a sampled controller that the 1 kHz kernel runs.

Every controller of the package turns its parameters into one :class:`LoopForm`:
a discrete linear state-space part followed by a static output stage.  The kernel
sees only arrays and numbers, so it can be compiled; all design work (Riccati
equations, Tustin, fuzzy inference tables) happens before, once per parameter change.

Measurement vector ``m`` (length ``N_MEAS``), what the bed's sensors deliver each sample:

====  =====================================================  ======
idx   signal                                                 unit
====  =====================================================  ======
0     sprung-mass velocity xs' (accelerometer, integrated)   m/s
1     unsprung-mass velocity xus' (accelerometer, integ.)    m/s
2     suspension deflection xs - xus (LVDT)                  m
3     sprung-mass position xs (velocity integrated again)    m
====  =====================================================  ======

Per sample ``k`` the kernel computes::

    v      = cc @ xc + dc @ m                       # (N_OUT,) pre-outputs
    u      = stage(v)                               # commanded force, N
    u_lim  = design-limit(u)                        # scaled to the phase-current limit
    xc    <- ac @ xc + bc @ m + bu * u_lim          # controller state update

with ``stage`` one of

* ``STAGE_LINEAR``: ``u = v[0]``;
* ``STAGE_TABLE``: ``u = interp(v[0])`` on a uniform grid ``table_x0_m_s + i*table_dx``,
  end values held outside the grid;
* ``STAGE_SWITCH``: sliding mode, ``s = v[1]``, ``u = v[0] - switch_gain * guard(s)``
  where the guard is ``GUARD_DEADBAND`` (thesis: no control at all while ``|s| <= eps``),
  ``GUARD_BOUNDARY`` (``sat(s/eps)``) or ``GUARD_SIGN`` (``sgn(s)``).

``bu`` feeds the (design-limited) command back into the controller state, which an
observer such as the LQ servo's Kalman filter needs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

N_MEAS = 4
N_OUT = 2

MEAS_SPRUNG_VEL = 0
MEAS_UNSPRUNG_VEL = 1
MEAS_DEFLECTION = 2
MEAS_SPRUNG_POS = 3

STAGE_LINEAR = 0
STAGE_TABLE = 1
STAGE_SWITCH = 2

GUARD_DEADBAND = 0
GUARD_BOUNDARY = 1
GUARD_SIGN = 2


def _f64(a, shape) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(shape))
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class LoopForm:
    """A sampled controller as arrays, ready for the compiled kernel.

    Parameters
    ----------
    ac, bc, bu, cc, dc : array_like
        Discrete state-space matrices, shapes ``(nc, nc)``, ``(nc, N_MEAS)``, ``(nc,)``,
        ``(N_OUT, nc)``, ``(N_OUT, N_MEAS)``.  ``nc`` may be 0 (a static controller).
    dt_s : float
        Sample period the matrices were discretized for, s.
    stage : int
        ``STAGE_LINEAR``, ``STAGE_TABLE`` or ``STAGE_SWITCH``.
    table_y_n : array_like
        Force table for ``STAGE_TABLE``, N, on the grid ``table_x0 + i * table_dx``.
    switch_gain_n, eps, guard : float, float, int
        ``STAGE_SWITCH`` parameters (see module docstring).
    state_names : tuple of str
        Names of the controller states, for plots (e.g. the Kalman estimates).
    """

    ac: np.ndarray
    bc: np.ndarray
    bu: np.ndarray
    cc: np.ndarray
    dc: np.ndarray
    dt_s: float = 1e-3
    stage: int = STAGE_LINEAR
    table_x0: float = 0.0
    table_dx: float = 1.0
    table_y_n: np.ndarray = field(default_factory=lambda: np.zeros(1))
    switch_gain_n: float = 0.0
    eps: float = 0.0
    guard: int = GUARD_DEADBAND
    state_names: tuple = ()

    def __post_init__(self):
        nc = int(np.asarray(self.ac).size ** 0.5 + 0.5) if np.asarray(self.ac).size else 0
        object.__setattr__(self, "ac", _f64(self.ac, (nc, nc)))
        object.__setattr__(self, "bc", _f64(self.bc, (nc, N_MEAS)))
        object.__setattr__(self, "bu", _f64(self.bu, (nc,)))
        object.__setattr__(self, "cc", _f64(self.cc, (N_OUT, nc)))
        object.__setattr__(self, "dc", _f64(self.dc, (N_OUT, N_MEAS)))
        object.__setattr__(self, "table_y_n", _f64(self.table_y_n, (-1,)))
        if self.stage not in (STAGE_LINEAR, STAGE_TABLE, STAGE_SWITCH):
            raise ValueError(f"stage must be 0, 1 or 2, got {self.stage!r}")
        if self.guard not in (GUARD_DEADBAND, GUARD_BOUNDARY, GUARD_SIGN):
            raise ValueError(f"guard must be 0, 1 or 2, got {self.guard!r}")
        if not (self.dt_s > 0):
            raise ValueError(f"dt_s must be > 0, got {self.dt_s!r}")
        for name in ("ac", "bc", "bu", "cc", "dc", "table_y_n"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"LoopForm.{name} holds non-finite values")

    @property
    def n_states(self) -> int:
        """Number of controller states ``nc``."""
        return self.ac.shape[0]

    @property
    def is_linear(self) -> bool:
        """True when the whole controller is linear (``STAGE_LINEAR``)."""
        return self.stage == STAGE_LINEAR


def static_gain(gains, dt_s: float = 1e-3, output: int = 0) -> LoopForm:
    """A memoryless linear controller ``u = gains @ m`` (length-``N_MEAS`` gains)."""
    dc = np.zeros((N_OUT, N_MEAS))
    dc[output] = np.asarray(gains, dtype=float).reshape(N_MEAS)
    return LoopForm(ac=np.zeros((0, 0)), bc=np.zeros((0, N_MEAS)), bu=np.zeros(0),
                    cc=np.zeros((N_OUT, 0)), dc=dc, dt_s=dt_s)


def from_ss(a, b, c, d, inputs, dt_s: float = 1e-3, input_gains=None,
            bu=None, state_names: tuple = ()) -> LoopForm:
    """Wrap a discrete SISO/MISO state-space ``(a, b, c, d)`` as a linear LoopForm.

    ``inputs`` lists which measurement indices feed the columns of ``b``/``d``;
    ``input_gains`` (default ones) scales them, e.g. ``-1`` for the error ``e = -xs'``.
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    nc = a.shape[0] if a.size else 0
    b = np.asarray(b, dtype=float).reshape(nc, len(inputs))
    c = np.asarray(c, dtype=float).reshape(1, nc)
    d = np.asarray(d, dtype=float).reshape(1, len(inputs))
    g = np.ones(len(inputs)) if input_gains is None else np.asarray(input_gains, float)
    bc = np.zeros((nc, N_MEAS))
    dc = np.zeros((N_OUT, N_MEAS))
    cc = np.zeros((N_OUT, nc))
    for j, idx in enumerate(inputs):
        bc[:, idx] += b[:, j] * g[j]
        dc[0, idx] += d[0, j] * g[j]
    cc[0] = c[0]
    return LoopForm(ac=a.reshape(nc, nc), bc=bc, bu=np.zeros(nc) if bu is None else bu,
                    cc=cc, dc=dc, dt_s=dt_s, state_names=state_names)
