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
* ``STAGE_TABLE``: ``u = interp(v[0])`` on a uniform grid ``table_x0 + i * table_dx``,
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

from .engine import controller_response
from .kernelspec import (  # noqa: F401  (the loop's vocabulary, public here as always)
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    GUARD_SIGN,
    MEAS_DEFLECTION,
    MEAS_SPRUNG_POS,
    MEAS_SPRUNG_VEL,
    MEAS_UNSPRUNG_VEL,
    N_MEAS,
    N_OUT,
    STAGE_LINEAR,
    STAGE_SWITCH,
    STAGE_TABLE,
)


def _f64(name: str, a, shape: tuple) -> np.ndarray:
    """``a`` as a read-only contiguous float array of exactly ``shape``, else ``ValueError``.

    Nothing is reshaped: a transposed or flattened matrix is a mistake worth a message.
    """
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    arr = np.ascontiguousarray(arr)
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
        ac_shape = np.shape(self.ac)
        if len(ac_shape) != 2 or ac_shape[0] != ac_shape[1]:
            raise ValueError(f"LoopForm.ac must be square (nc, nc), got shape {ac_shape}")
        nc = ac_shape[0]
        for name, shape in (("ac", (nc, nc)), ("bc", (nc, N_MEAS)), ("bu", (nc,)),
                            ("cc", (N_OUT, nc)), ("dc", (N_OUT, N_MEAS))):
            object.__setattr__(self, name, _f64(f"LoopForm.{name}", getattr(self, name), shape))
        ny = np.size(self.table_y_n)
        object.__setattr__(self, "table_y_n", _f64("LoopForm.table_y_n", self.table_y_n, (ny,)))
        if ny < 1:
            raise ValueError("LoopForm.table_y_n must hold at least one value")
        if self.stage == STAGE_TABLE and not (self.table_dx > 0):
            raise ValueError(f"table_dx must be > 0, got {self.table_dx!r}")
        if self.stage not in (STAGE_LINEAR, STAGE_TABLE, STAGE_SWITCH):
            raise ValueError(f"stage must be 0, 1 or 2, got {self.stage!r}")
        if self.guard not in (GUARD_DEADBAND, GUARD_BOUNDARY, GUARD_SIGN):
            raise ValueError(f"guard must be 0, 1 or 2, got {self.guard!r}")
        if not (self.dt_s > 0):
            raise ValueError(f"dt_s must be > 0, got {self.dt_s!r}")
        for name in ("ac", "bc", "bu", "cc", "dc", "table_y_n"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"LoopForm.{name} holds non-finite values")

    def kernel_arrays(self) -> tuple:
        """``(ac, bc, bu, cc, dc, table_y_n)``: the arrays the compiled kernel reads."""
        return self.ac, self.bc, self.bu, self.cc, self.dc, self.table_y_n

    def kernel_stage(self) -> tuple:
        """``(stage, guard, table_x0, table_dx, switch_gain_n, eps)``: the output stage's
        scalars as the compiled kernel reads them (two ints, then four floats)."""
        return (int(self.stage), int(self.guard), float(self.table_x0), float(self.table_dx),
                float(self.switch_gain_n), float(self.eps))

    def respond(self, measurements, applied_n=None) -> np.ndarray:
        """The controller stage alone, no plant: the force command (N, before any current
        limit) for a sequence of measurements, the controller starting from rest.

        Runs the compiled kernel's own controller stage (the same functions, the same
        arithmetic) over ``measurements`` (n, ``N_MEAS``), columns as in the module
        docstring, with the controller on at every sample.  ``applied_n`` (n,): the force
        fed back into the controller state (``bu``, e.g. the LQ servo's Kalman filter) at
        each sample; the kernel feeds the design-limited command, so passing a run's
        ``force_command`` reproduces its controller exactly.  None: the command itself (no
        limit), as the exported C controller's ``qcar_step`` does.
        """
        meas = np.asarray(measurements, dtype=np.float64)
        if meas.ndim != 2 or meas.shape[1] != N_MEAS:
            raise ValueError(f"measurements must have shape (n, {N_MEAS}), got {meas.shape}")
        if not np.all(np.isfinite(meas)):
            raise ValueError("measurements hold non-finite values")
        if applied_n is not None:
            applied_n = np.asarray(applied_n, dtype=np.float64)
            if applied_n.shape != (meas.shape[0],):
                raise ValueError(f"applied_n must have shape ({meas.shape[0]},), "
                                 f"got {applied_n.shape}")
            if not np.all(np.isfinite(applied_n)):
                raise ValueError("applied_n holds non-finite values")
        return controller_response(self.kernel_arrays(), self.kernel_stage(), meas, applied_n)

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
    dc[output] = _f64("gains", gains, (N_MEAS,))
    return LoopForm(ac=np.zeros((0, 0)), bc=np.zeros((0, N_MEAS)), bu=np.zeros(0),
                    cc=np.zeros((N_OUT, 0)), dc=dc, dt_s=dt_s)


def from_ss(a, b, c, d, inputs, dt_s: float = 1e-3, input_gains=None,
            bu=None, state_names: tuple = ()) -> LoopForm:
    """Wrap a discrete SISO/MISO state-space ``(a, b, c, d)`` as a linear LoopForm.

    ``inputs`` lists which measurement indices feed the columns of ``b``/``d``;
    ``input_gains`` (default ones) scales them, e.g. ``-1`` for the error ``e = -xs'``.
    Shapes must be exact: ``a (nc, nc)``, ``b (nc, ni)``, ``c (1, nc)``, ``d (1, ni)`` with
    ``ni = len(inputs)``; anything else raises ``ValueError`` naming the array and both shapes.
    """
    inputs = tuple(int(i) for i in inputs)
    ni = len(inputs)
    if ni == 0 or not all(0 <= i < N_MEAS for i in inputs):
        raise ValueError(f"inputs must be measurement indices 0..{N_MEAS - 1}, got {inputs}")
    a_shape = np.shape(a)
    if len(a_shape) != 2 or a_shape[0] != a_shape[1]:
        raise ValueError(f"a must be square (nc, nc), got shape {a_shape}")
    nc = a_shape[0]
    a = _f64("a", a, (nc, nc))
    b = _f64("b", b, (nc, ni))
    c = _f64("c", c, (1, nc))
    d = _f64("d", d, (1, ni))
    g = _f64("input_gains", np.ones(ni) if input_gains is None else input_gains, (ni,))
    bc = np.zeros((nc, N_MEAS))
    dc = np.zeros((N_OUT, N_MEAS))
    cc = np.zeros((N_OUT, nc))
    for j, idx in enumerate(inputs):
        bc[:, idx] += b[:, j] * g[j]
        dc[0, idx] += d[0, j] * g[j]
    cc[0] = c[0]
    return LoopForm(ac=a, bc=bc, bu=np.zeros(nc) if bu is None else bu,
                    cc=cc, dc=dc, dt_s=dt_s, state_names=state_names)
