"""The simulated bed one sample at a time, for a controller outside the process.

:func:`qcar_web.engine.run_kernel` steps plant, sensors, controller and actuator in one
compiled loop.  With the controller elsewhere (a C program on a pipe, a board on a serial
port) each sample is cut where the kernel calls the controller: :func:`bed_sense` is the
kernel's sample up to the measurement (the free plant step, the sensor chain, the
commutation), :func:`bed_actuate` the rest with the controller's force command (the design
limit, D/A and amplifiers, the plant's force step).  Both are compiled from the kernel's own
stage functions (the same arithmetic), and keep the bed's state in one float array between
calls, so the per-sample loop in Python (:class:`SteppedBed`) holds only numbers; the
1 kHz kernel itself is untouched.
"""
from __future__ import annotations

import numba
import numpy as np

from ..engine import (
    _FASTMATH,
    B_FORCE,
    G_FORCE,
    N_PLANT,
    STATUS_DIVERGED,
    STATUS_OK,
    _actuate,
    _commutation,
    _constants,
    _force_step,
    _free_step,
    _ideal_measure,
    _measured_commutation,
    _sense,
    new_outputs,
)
from ..simulation import Results, RunInputs

# The bed's state between calls (one float array): plant state x, the previous free step q,
# this sample's free step p, the sensor chain's 8 registers, the previous force and guide
# force, this sample's guide force and commutation (cos, sin, u_max).
_X, _Q, _P, _SS = 0, 5, 10, 15
_F_PREV, _FS_PREV, _FS, _COMM = 23, 24, 25, 26
N_BED_STATE = 29


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def bed_init(plant, ap, sp, x0, st, kc, cf):
    """Put the bed at ``x0`` (``st``'s layout above) and fill the kernel's constants ``kc``
    and the accelerometers' weights of the previous force ``cf`` (as the kernel does)."""
    _, gam, a_c, b_c = plant
    k0 = _constants(sp, ap)
    for i in range(k0.shape[0]):
        kc[i] = k0[i]
    cf[0] = b_c[B_FORCE, 0]
    cf[1] = b_c[B_FORCE, 1]
    for j in range(N_PLANT):
        cf[0] += a_c[0, j] * gam[G_FORCE, j]
        cf[1] += a_c[1, j] * gam[G_FORCE, j]
    for i in range(st.shape[0]):
        st[i] = 0.0
    for i in range(N_PLANT):
        st[_X + i] = x0[i]
        st[_Q + i] = x0[i]


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def bed_sense(k, plant, ap, sp, run, ideal, st, kc, cf, out):
    """Sample ``k`` up to the controller: writes ``out``'s plant state and measurement rows k
    (the measurement is ``out[5][k]``) and keeps the free step and commutation in ``st``."""
    phi, gam, a_c, b_c = plant
    dt, r_dot, _, _, noise, asym_c, comm_table = run
    out_x, _, _, _, _, out_m, _ = out
    x = (st[_X], st[_X + 1], st[_X + 2], st[_X + 3], st[_X + 4])
    q = (st[_Q], st[_Q + 1], st[_Q + 2], st[_Q + 3], st[_Q + 4])
    r_k = r_dot[k]
    fs = -asym_c * x[0] if x[0] < 0.0 else 0.0
    p = _free_step(x, fs, r_k, r_dot[k + 1] - r_k, phi, gam)
    if ideal:
        m = _ideal_measure(x)
        comm = _commutation(m[2], ap)
    else:
        ss = (st[_SS], st[_SS + 1], st[_SS + 2], st[_SS + 3], st[_SS + 4], st[_SS + 5],
              st[_SS + 6], st[_SS + 7])
        m, code, ss = _sense(k, q, x[2], st[_F_PREV], st[_FS_PREV], r_k, a_c, b_c, cf, sp, kc,
                             dt, ss, noise)
        for i in range(8):
            st[_SS + i] = ss[i]
        comm = _measured_commutation(code, m[2], ap, comm_table)
    for i in range(N_PLANT):
        out_x[k, i] = x[i]
        st[_P + i] = p[i]
    for i in range(4):
        out_m[k, i] = m[i]
    st[_FS] = fs
    st[_COMM], st[_COMM + 1], st[_COMM + 2] = comm


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def bed_actuate(k, u, plant, ap, ideal, design_limit, st, kc, out):
    """The rest of sample ``k`` with the force command ``u`` (N; 0 while the controller is
    off): actuator rows k of ``out``, the plant's step.  Returns ``(u_lim, ok)``: the
    design-limited command (what the controller's state update takes) and False when the
    plant left the kernel's divergence bound."""
    gam = plant[1]
    _, out_f, out_u, out_i, out_v, out_m, _ = out
    x2 = st[_X + 2]
    comm = (st[_COMM], st[_COMM + 1], st[_COMM + 2])
    u_lim, f = _actuate(u, comm, out_m[k, 2], x2, ap, kc, design_limit, not ideal, k,
                        out_i, out_v)
    out_f[k] = f
    out_u[k] = u_lim
    p = (st[_P], st[_P + 1], st[_P + 2], st[_P + 3], st[_P + 4])
    x, ok = _force_step(p, f, gam)
    for i in range(N_PLANT):
        st[_X + i] = x[i]
        st[_Q + i] = p[i]
    st[_F_PREV] = f
    st[_FS_PREV] = st[_FS]
    return u_lim, ok


class SteppedBed:
    """A prepared run (:func:`qcar_web.simulation.prepare_simulation`) stepped one sample at
    a time: ``m = sense(k)``, then ``u_lim, ok = actuate(k, u)``; :meth:`results` at the end.

    The controller's states live in the controller, so the results hold none
    (``controller_states`` has no columns).
    """

    def __init__(self, inp: RunInputs):
        self.inp = inp
        self.n = inp.n
        self.out = new_outputs(inp.n, 0)
        self._st = np.zeros(N_BED_STATE)
        self._kc = np.zeros(9)
        self._cf = np.zeros(2)
        bed_init(inp.plant_arrays, inp.ap, inp.sp, inp.run[2], self._st, self._kc, self._cf)
        self._meas = self.out[5]

    def sense(self, k: int) -> np.ndarray:
        """Sample ``k``'s measurement (a view of the results' row; 4 floats)."""
        inp = self.inp
        bed_sense(k, inp.plant_arrays, inp.ap, inp.sp, inp.run, inp.ideal, self._st, self._kc,
                  self._cf, self.out)
        return self._meas[k]

    def actuate(self, k: int, u: float) -> tuple[float, bool]:
        """Sample ``k``'s actuator and plant step with the force command ``u`` (N)."""
        inp = self.inp
        return bed_actuate(k, float(u), inp.plant_arrays, inp.ap, inp.ideal, inp.design_limit,
                           self._st, self._kc, self.out)

    def results(self, n_done: int, diverged: bool) -> Results:
        return self.inp.results(self.out, n_done, STATUS_DIVERGED if diverged else STATUS_OK,
                                with_loop=False)
