"""The 1 kHz closed-loop kernel: plant, sensors, controller and actuator, compiled by numba.

Everything here is arrays and numbers.  ``discretize`` turns a :class:`~qcar_web.plant.QuarterCar`
into exact sampled matrices (matrix exponential; force held over a sample, road velocity
interpolated linearly between samples, so a sinusoidal road is followed to O((w dt)^2));
``run_kernel`` steps the loop.  Design work never happens in here.

One sample is four small stages, each a compiled function inlined into the loop: sense (the
bed's sensor chain, or the ideal measurement), the controller's output stage (linear, table
or switching), actuate (eq. 1, the design limit, D/A and amplifiers), and the controller and
plant steps.  The loop takes its data grouped as it is made (plant, controller, actuator and
sensor vectors, the run's inputs, the outputs) and is compiled once per mode
(:func:`_compile_loop`).

The plant state is eq. (4)'s four states plus the sprung position ``xs`` (an integrator of
``xs'``), which the sliding-mode controller regulates:
``x = [xs', xus', xs - xus, xus - xr, xs]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType

import numba
import numpy as np
from scipy.linalg import expm

from .actuator import (
    AP_AMP_GAIN_A_PER_V,
    AP_AMP_LIMIT_A,
    AP_C_INV_A_PER_N,
    AP_DAC_LIMIT_V,
    AP_DAC_LSB_V,
    AP_DESIGN_LIMIT_A,
    AP_GAMMA_RAD_PER_M,
    AP_OFFSET_M,
)
from .loopform import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    N_MEAS,
    N_OUT,
    STAGE_LINEAR,
    STAGE_SWITCH,
    STAGE_TABLE,
)
from .plant import QuarterCar
from .sensors import (
    SP_ACCEL_HIGHPASS_ALPHA,
    SP_ACCEL_V_PER_M_S2,
    SP_ADC_LIMIT_V,
    SP_ADC_LSB_V,
    SP_LVDT_LOWPASS_ALPHA,
    SP_LVDT_RANGE_M,
    SP_LVDT_V_PER_M,
    SP_POSITION_LEAK_FACTOR,
    SP_VELOCITY_LEAK_FACTOR,
)

N_PLANT = 5
STATUS_OK = 0
STATUS_DIVERGED = 1
#: A plant state this large (m/s or m) means the loop has left any physical meaning.
DIVERGENCE_BOUND = 1e3
#: The same for a controller state (its units vary: integrals, filter states).
CONTROLLER_STATE_BOUND = 1e9

# Rows of the plant's input matrices as the kernel receives them (DiscretePlant.kernel_arrays):
# sampled ``gam`` (4, 5): force, sprung-only force, road velocity at k, its change over k..k+1;
# continuous ``b_c`` (3, 5): force, sprung-only force, road velocity (for the accelerometers).
G_FORCE, G_SPRUNG, G_ROAD0, G_ROAD1 = range(4)
B_FORCE, B_SPRUNG, B_ROAD = range(3)

# Sensor-chain state (kernel-internal): high-passed accelerations, previous raw accelerations,
# integrated velocities and position, LVDT low-pass output.
(_SS_HP_S, _SS_HP_US, _SS_ACC_PREV_S, _SS_ACC_PREV_US, _SS_VEL_S, _SS_VEL_US, _SS_POS_S,
 _SS_LVDT_LP) = range(8)
_N_SENSOR_STATE = 8
#: Ideal measurements: the plant states the bed's sensors stand for (``m = x[these]``).
_IDEAL_MEASURED_STATE = (0, 1, 2, 4)
# Derived constants the stages use (reciprocals hoisted out of the loop: a division is the
# slowest operation of a step).
(_K_INV_ADC_LSB, _K_INV_ACC_GAIN, _K_INV_LVDT_GAIN, _K_INV_DAC_LSB, _K_INV_6C, _K_INV_GAIN_A,
 _K_INV_GAIN_B, _K_INV_GAIN_C) = range(8)
_SQRT3 = 1.7320508075688772
#: Below this commutation-angle error (rad) a 4th-order series replaces two trig calls.
_SMALL_ANGLE_RAD = 0.05
#: The kernel's compile options: contraction and reassociation of the small dot products.
_FASTMATH = {'contract', 'arcp', 'nsz', 'afn', 'reassoc'}


def continuous_matrices(plant: QuarterCar):
    """Continuous ``(A, b_force, b_sprung, b_road)`` of the 5-state plant."""
    a = np.zeros((N_PLANT, N_PLANT))
    a[:4, :4] = plant.a
    a[4, 0] = 1.0
    bf = np.zeros(N_PLANT)
    bf[:4] = plant.b_force
    bs = np.zeros(N_PLANT)
    bs[0] = 1.0 / plant.ms
    br = np.zeros(N_PLANT)
    br[:4] = plant.b_road
    return a, bf, bs, br


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """Exact sampled plant: ``x+ = phi x + gam_f F + gam_s Fs + gam_r0 r_k + gam_r1 (r_k+1 - r_k)``.

    ``F`` is the actuator force and ``Fs`` a force on the sprung mass only (the guide asymmetry),
    both held over the sample; ``r`` is the road velocity xr', linear between samples.
    """

    phi: np.ndarray
    gam_f: np.ndarray
    gam_s: np.ndarray
    gam_r0: np.ndarray
    gam_r1: np.ndarray
    a: np.ndarray
    b_f: np.ndarray
    b_s: np.ndarray
    b_r: np.ndarray
    dt_s: float


@lru_cache(maxsize=256)
def discretize(plant: QuarterCar, dt_s: float = 1e-3) -> DiscretePlant:
    """Sample the plant exactly: ZOH on the forces, first-order hold on the road velocity.

    Memoized on the (frozen, hashable) plant and the period: a pure function whose result
    is read-only, so the per-process cache holds no user state.
    """
    a, bf, bs, br = continuous_matrices(plant)
    n = N_PLANT
    # forces: ZOH via expm([[A, B], [0, 0]] dt)
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a
    m[:n, n] = bf
    m[:n, n + 1] = bs
    e = expm(m * dt_s)
    phi, gam_f, gam_s = e[:n, :n], e[:n, n].copy(), e[:n, n + 1].copy()
    # road: x(h) = phi x + G0 r_k + G1 dr with r(t) = r_k + dr t/h
    m2 = np.zeros((n + 2, n + 2))
    m2[:n, :n] = a * dt_s
    m2[:n, n] = br * dt_s
    m2[n, n + 1] = 1.0
    e2 = expm(m2)
    gam_r0, gam_r1 = e2[:n, n].copy(), e2[:n, n + 1].copy()
    arrays = [np.ascontiguousarray(v) for v in (phi, gam_f, gam_s, gam_r0, gam_r1, a, bf, bs, br)]
    for v in arrays:
        v.setflags(write=False)
    return DiscretePlant(*arrays, float(dt_s))


@lru_cache(maxsize=256)
def plant_kernel_arrays(disc: DiscretePlant) -> tuple:
    """``(phi, gam, a_c, b_c)``: the plant as the kernel reads it (rows ``G_*``, ``B_*``)."""
    arrays = (disc.phi, np.vstack([disc.gam_f, disc.gam_s, disc.gam_r0, disc.gam_r1]), disc.a,
              np.vstack([disc.b_f, disc.b_s, disc.b_r]))
    for v in arrays:
        v.setflags(write=False)
    return arrays


@numba.njit(cache=True, error_model='numpy')
def _quantize(v, lsb, inv_lsb, lim):
    """Clip to +-lim and round to the converter's step (``inv_lsb = 1/lsb``, no division)."""
    if v > lim:
        v = lim
    elif v < -lim:
        v = -lim
    return np.floor(v * inv_lsb + 0.5) * lsb


_U64 = numba.uint64
_XS_MULT = np.uint64(0x2545F4914F6CDD1D)
_INV_2_53 = 1.0 / 9007199254740992.0


@numba.njit(cache=True)
def _xorshift(st):
    """xorshift64* step on the one-element state ``st``; returns a uniform in [0, 1)."""
    x = st[0]
    x ^= x >> _U64(12)
    x ^= x << _U64(25)
    x ^= x >> _U64(27)
    st[0] = x
    return float((x * _XS_MULT) >> _U64(11)) * _INV_2_53


@numba.njit(cache=True)
def _noise(st, sigma):
    """Approximately normal noise of RMS ``sigma``: the sum of four uniforms (Irwin-Hall),
    rescaled to unit variance; bounded at +-3.46 sigma.  ~10x cheaper than an exact normal,
    and sensor noise on the bed is not known to be Gaussian anyway."""
    if sigma == 0.0:
        return 0.0
    acc = _xorshift(st) + _xorshift(st) + _xorshift(st) + _xorshift(st)
    return sigma * (acc - 2.0) * 1.7320508075688772


#: Columns of the sensor-noise array (:func:`sensor_noise`): accelerometers, LVDT.
NOISE_ACC_S, NOISE_ACC_US, NOISE_LVDT = range(3)
N_NOISE = 3


@numba.njit(cache=True)
def fill_noise(seed, sigma_acc, sigma_lvdt, out):
    """Row k of ``out`` (n, ``N_NOISE``): sample k's sensor noise, in the order the chain
    draws it (sprung and unsprung accelerometer, m/s^2, then the LVDT, m) from the xorshift
    stream seeded by ``seed``.  Independent of the loop's state, so it is drawn beforehand,
    off the loop's critical path."""
    st = np.empty(1, dtype=np.uint64)
    st[0] = _U64(seed) * _U64(6364136223846793005) + _U64(1442695040888963407)
    if st[0] == _U64(0):
        st[0] = _U64(1)
    for k in range(out.shape[0]):
        out[k, NOISE_ACC_S] = _noise(st, sigma_acc)
        out[k, NOISE_ACC_US] = _noise(st, sigma_acc)
        out[k, NOISE_LVDT] = _noise(st, sigma_lvdt)


@lru_cache(maxsize=16)
def sensor_noise(seed: int, n: int, sigma_acc_m_s2: float, sigma_lvdt_m: float) -> np.ndarray:
    """The bed's sensor noise for ``n`` samples (read-only, layout ``NOISE_*``).

    Memoized on its scalars: a slider move keeps the seed, so every run of a tuning session
    reuses one draw (240 KB for 10 s).
    """
    out = np.empty((int(n), N_NOISE))
    fill_noise(int(seed), float(sigma_acc_m_s2), float(sigma_lvdt_m), out)
    out.setflags(write=False)
    return out


@numba.njit(cache=True, inline='always')
def _sign(s):
    return 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def _constants(sp, ap):
    """Reciprocals of the sensor and actuator parameters (layout ``_K_*``)."""
    kc = np.empty(8)
    kc[_K_INV_ADC_LSB] = 1.0 / sp[SP_ADC_LSB_V]
    kc[_K_INV_ACC_GAIN] = 1.0 / sp[SP_ACCEL_V_PER_M_S2]
    kc[_K_INV_LVDT_GAIN] = 1.0 / sp[SP_LVDT_V_PER_M]
    kc[_K_INV_DAC_LSB] = 1.0 / ap[AP_DAC_LSB_V]
    kc[_K_INV_6C] = 1.0 / (6.0 * ap[AP_C_INV_A_PER_N])
    for p in range(3):
        kc[_K_INV_GAIN_A + p] = 1.0 / ap[AP_AMP_GAIN_A_PER_V + p]
    return kc


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _sense(k, x, f_prev, fs_prev, r_k, a_c, b_c, sp, kc, dt, ss, noise, m):
    """The bed's sensor chain for sample k: accelerometers (high-pass, noise, A/D) integrated
    to velocities and the sprung position, the LVDT (range, anti-alias, noise, A/D); into ``m``.

    The accelerations are eq. (2)'s at the start of the sample, with the force held over the
    previous one.  ``ss`` is the chain's state (layout ``_SS_*``), ``noise`` the noise
    array of :func:`sensor_noise`.
    """
    acc_s = b_c[B_FORCE, 0] * f_prev + b_c[B_SPRUNG, 0] * fs_prev + b_c[B_ROAD, 0] * r_k
    acc_us = b_c[B_FORCE, 1] * f_prev + b_c[B_ROAD, 1] * r_k
    for j in range(N_PLANT):
        acc_s += a_c[0, j] * x[j]
        acc_us += a_c[1, j] * x[j]
    if k == 0:
        ss[_SS_HP_S] = 0.0
        ss[_SS_HP_US] = 0.0
    else:
        alpha = sp[SP_ACCEL_HIGHPASS_ALPHA]
        ss[_SS_HP_S] = alpha * (ss[_SS_HP_S] + acc_s - ss[_SS_ACC_PREV_S])
        ss[_SS_HP_US] = alpha * (ss[_SS_HP_US] + acc_us - ss[_SS_ACC_PREV_US])
    ss[_SS_ACC_PREV_S] = acc_s
    ss[_SS_ACC_PREV_US] = acc_us
    n_s = noise[k, NOISE_ACC_S]
    n_us = noise[k, NOISE_ACC_US]
    n_z = noise[k, NOISE_LVDT]
    lsb, inv_lsb, lim = sp[SP_ADC_LSB_V], kc[_K_INV_ADC_LSB], sp[SP_ADC_LIMIT_V]
    g_acc, inv_g_acc = sp[SP_ACCEL_V_PER_M_S2], kc[_K_INV_ACC_GAIN]
    am_s = _quantize((ss[_SS_HP_S] + n_s) * g_acc, lsb, inv_lsb, lim) * inv_g_acc
    am_us = _quantize((ss[_SS_HP_US] + n_us) * g_acc, lsb, inv_lsb, lim) * inv_g_acc
    ss[_SS_VEL_S] = sp[SP_VELOCITY_LEAK_FACTOR] * ss[_SS_VEL_S] + dt * am_s
    ss[_SS_VEL_US] = sp[SP_VELOCITY_LEAK_FACTOR] * ss[_SS_VEL_US] + dt * am_us
    ss[_SS_POS_S] = sp[SP_POSITION_LEAK_FACTOR] * ss[_SS_POS_S] + dt * ss[_SS_VEL_S]
    z = x[2]
    z_range = sp[SP_LVDT_RANGE_M]
    if z > z_range:
        z = z_range
    elif z < -z_range:
        z = -z_range
    ss[_SS_LVDT_LP] += sp[SP_LVDT_LOWPASS_ALPHA] * (z - ss[_SS_LVDT_LP])
    m[0] = ss[_SS_VEL_S]
    m[1] = ss[_SS_VEL_US]
    m[2] = _quantize((ss[_SS_LVDT_LP] + n_z) * sp[SP_LVDT_V_PER_M], lsb, inv_lsb,
                     lim) * kc[_K_INV_LVDT_GAIN]
    m[3] = ss[_SS_POS_S]


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _output_stage(v, stage, guard, table_x0, inv_table_dx, table_y, switch_gain, eps):
    """The static stage after the linear part: force command ``u`` from ``v`` (loopform)."""
    if stage == STAGE_LINEAR:
        return v[0]
    if stage == STAGE_TABLE:
        pos = (v[0] - table_x0) * inv_table_dx
        nt = table_y.shape[0]
        if pos <= 0.0:
            return table_y[0]
        if pos >= nt - 1:
            return table_y[nt - 1]
        i0 = int(pos)
        fr = pos - i0
        return table_y[i0] + fr * (table_y[i0 + 1] - table_y[i0])
    if stage == STAGE_SWITCH:
        s = v[1]
        if guard == GUARD_DEADBAND:
            if s > eps:
                return v[0] - switch_gain
            if s < -eps:
                return v[0] + switch_gain
            return 0.0
        if guard == GUARD_BOUNDARY:
            sat = _sign(s)
            if eps > 0.0:
                sat = min(1.0, max(-1.0, s / eps))
            return v[0] - switch_gain * sat
        return v[0] - switch_gain * _sign(s)
    return v[0]


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _actuate(u, z_comm, z_true, ap, kc, design_limit, hardware, i_cmd, k, cur, volt):
    """The motor drive: phase currents for ``u`` at the measured position ``z_comm`` (eq. 1),
    the design-limit scaling, then (``hardware``) D/A and amplifier clipping per phase and the
    force of the currents that flow at the true position ``z_true``.

    Writes the currents and D/A volts into row ``k`` of ``cur`` and ``volt``; returns
    ``(u_lim, force)``.
    """
    ang = ap[AP_GAMMA_RAD_PER_M] * (z_comm + ap[AP_OFFSET_M])
    ca = np.cos(ang)
    sa = np.sin(ang)
    c_inv = ap[AP_C_INV_A_PER_N]
    i_cmd[0] = c_inv * (2.0 * ca) * u
    i_cmd[1] = c_inv * (-ca + _SQRT3 * sa) * u
    i_cmd[2] = c_inv * (-ca - _SQRT3 * sa) * u
    peak = 0.0
    for p in range(3):
        if abs(i_cmd[p]) > peak:
            peak = abs(i_cmd[p])
    u_lim = u
    if design_limit and peak > ap[AP_DESIGN_LIMIT_A]:
        sc = ap[AP_DESIGN_LIMIT_A] / peak
        u_lim = u * sc
        for p in range(3):
            i_cmd[p] *= sc
    if not hardware:
        for p in range(3):
            cur[k, p] = i_cmd[p]
            volt[k, p] = i_cmd[p] * kc[_K_INV_GAIN_A + p]
        return u_lim, u_lim
    # the true commutation angle differs from the commanded one by the LVDT's error d,
    # which is tiny: rotate by d with a 4th-order series instead of two more trig calls
    d = ap[AP_GAMMA_RAD_PER_M] * (z_true - z_comm)
    if abs(d) < _SMALL_ANGLE_RAD:
        d2 = d * d
        cd = 1.0 - 0.5 * d2 * (1.0 - d2 / 12.0)
        sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
        ct = ca * cd - sa * sd
        st = sa * cd + ca * sd
    else:
        ct = np.cos(ang + d)
        st = np.sin(ang + d)
    lsb, inv_lsb, lim = ap[AP_DAC_LSB_V], kc[_K_INV_DAC_LSB], ap[AP_DAC_LIMIT_V]
    amp_lim = ap[AP_AMP_LIMIT_A]
    for p in range(3):
        vq = _quantize(i_cmd[p] * kc[_K_INV_GAIN_A + p], lsb, inv_lsb, lim)
        volt[k, p] = vq
        cur[k, p] = min(amp_lim, max(-amp_lim, vq * ap[AP_AMP_GAIN_A_PER_V + p]))
    force = (2.0 * ct * cur[k, 0] + (-ct + _SQRT3 * st) * cur[k, 1]
             + (-ct - _SQRT3 * st) * cur[k, 2]) * kc[_K_INV_6C]
    return u_lim, force


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _controller_outputs(xc, m, cc, dc, v):
    """The linear part's pre-outputs ``v = cc xc + dc m``."""
    for r in range(N_OUT):
        acc = 0.0
        for j in range(xc.shape[0]):
            acc += cc[r, j] * xc[j]
        for j in range(N_MEAS):
            acc += dc[r, j] * m[j]
        v[r] = acc


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _controller_step(xc, m, u_lim, ac, bc, bu, xcn):
    """The controller's next state ``xcn = ac xc + bc m + bu u_lim`` (taken by :func:`_commit`
    after the plant step: the two are independent, and interleaving them is faster)."""
    nc = xc.shape[0]
    for r in range(nc):
        acc = bu[r] * u_lim
        for j in range(nc):
            acc += ac[r, j] * xc[j]
        for j in range(N_MEAS):
            acc += bc[r, j] * m[j]
        xcn[r] = acc


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _commit(xc, xcn):
    """``xc <- xcn``; False if a controller state left ``CONTROLLER_STATE_BOUND``."""
    ok = True
    for r in range(xc.shape[0]):
        xc[r] = xcn[r]
        if not (abs(xcn[r]) < CONTROLLER_STATE_BOUND):
            ok = False
    return ok


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _plant_step(x, f, fs, r_k, dr, phi, gam, xn):
    """Exact sampled plant step (``DiscretePlant``); False if a state left the bound."""
    ok = True
    for r in range(N_PLANT):
        acc = (gam[G_FORCE, r] * f + gam[G_SPRUNG, r] * fs + gam[G_ROAD0, r] * r_k
               + gam[G_ROAD1, r] * dr)
        for j in range(N_PLANT):
            acc += phi[r, j] * x[j]
        xn[r] = acc
        if not (abs(acc) < DIVERGENCE_BOUND):
            ok = False
    for r in range(N_PLANT):
        x[r] = xn[r]
    return ok

@numba.njit(cache=True)
def new_outputs(n, nc):
    """The kernel's ``out`` tuple for ``n`` samples and ``nc`` controller states, uninitialized
    (the kernel writes every row it reaches; the rest is cut off): ``(x, f, u, i, v, m, xc)``
    as :func:`run_kernel` describes.  Compiled, so a batch's threads call it as well."""
    return (np.empty((n, N_PLANT)), np.empty(n), np.empty(n), np.empty((n, 3)),
            np.empty((n, 3)), np.empty((n, N_MEAS)), np.empty((n, nc)))


def _compile_loop(ideal: bool, design_limit: bool, stage_kind: int):
    """The closed loop compiled for one mode.

    ``ideal``, ``design_limit`` and the output stage are constants of the compiled loop
    (closure cells, which numba folds and keys its disk cache on), so each mode's loop carries
    no branch on them and LLVM can schedule the stages of one sample together.  Each variant
    compiles on first use.
    """

    @numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
    def closed_loop(plant, ctrl, stage, ap, sp, run, out):
        phi, gam, a_c, b_c = plant
        ac, bc, bu, cc, dc, table_y = ctrl
        _, guard, table_x0, table_dx, switch_gain, eps = stage
        dt, r_dot, x0, enabled, noise, asym_c = run
        out_x, out_f, out_u, out_i, out_v, out_m, out_xc = out
        n = enabled.shape[0]
        nc = ac.shape[0]
        kc = _constants(sp, ap)
        inv_table_dx = 1.0 / table_dx
        x = x0.copy()
        xn = np.zeros(N_PLANT)
        xc = np.zeros(nc)
        xcn = np.zeros(nc)
        m = np.zeros(N_MEAS)
        v = np.zeros(N_OUT)
        i_cmd = np.zeros(3)
        ss = np.zeros(_N_SENSOR_STATE)
        f_prev = 0.0
        fs_prev = 0.0
        for k in range(n):
            # sense
            if ideal:
                for j in range(N_MEAS):
                    m[j] = x[_IDEAL_MEASURED_STATE[j]]
            else:
                _sense(k, x, f_prev, fs_prev, r_dot[k], a_c, b_c, sp, kc, dt, ss, noise, m)
            for j in range(N_PLANT):
                out_x[k, j] = x[j]
            for j in range(N_MEAS):
                out_m[k, j] = m[j]
            for j in range(nc):
                out_xc[k, j] = xc[j]
            # controller output stage
            _controller_outputs(xc, m, cc, dc, v)
            u = 0.0
            if enabled[k]:
                u = _output_stage(v, stage_kind, guard, table_x0, inv_table_dx, table_y,
                                  switch_gain, eps)
            # actuate
            u_lim, f = _actuate(u, m[2], x[2], ap, kc, design_limit, not ideal, i_cmd, k,
                                out_i, out_v)
            out_f[k] = f
            out_u[k] = u_lim
            # controller and plant step
            _controller_step(xc, m, u_lim, ac, bc, bu, xcn)
            fs = -asym_c * x[0] if x[0] < 0.0 else 0.0
            ok = _plant_step(x, f, fs, r_dot[k], r_dot[k + 1] - r_dot[k], phi, gam, xn)
            ok = _commit(xc, xcn) and ok
            f_prev = f
            fs_prev = fs
            if not ok:
                return k + 1, STATUS_DIVERGED
        return n, STATUS_OK

    return closed_loop


#: The compiled loops by ``(ideal, design_limit, stage)`` (compiled code, nothing per user).
_LOOPS = MappingProxyType({
    (ideal, limit, sk): _compile_loop(ideal, limit, sk)
    for ideal in (False, True) for limit in (False, True)
    for sk in (STAGE_LINEAR, STAGE_TABLE, STAGE_SWITCH)})


def run_kernel(plant, ctrl, stage, ap, sp, run, ideal: bool, design_limit: bool, out):
    """Step the closed loop ``len(enabled)`` samples; returns ``(n_done, status)``.

    Parameters (grouped as the data they describe)
    ----------------------------------------------
    plant : ``(phi, gam, a_c, b_c)`` of :func:`plant_kernel_arrays`.
    ctrl : ``(ac, bc, bu, cc, dc, table_y)`` of :meth:`LoopForm.kernel_arrays`.
    stage : ``(stage, guard, table_x0, table_dx, switch_gain, eps)`` of
        :meth:`LoopForm.kernel_stage`.
    ap, sp : actuator and sensor parameter vectors (``Actuator``/``Sensors.kernel_params``).
    run : ``(dt, r_dot, x0, enabled, noise, asym_c)``: period (s), road velocity at every
        sample boundary (n + 1), initial state, controller-on mask (n), the sensor noise of
        :func:`sensor_noise` ((n, ``N_NOISE``); not read in ideal mode, may be empty there),
        guide asymmetry (N s/m on the sprung mass's downward motion).
    ideal : perfect measurement, and neither D/A nor amplifier (the test bed otherwise).
    design_limit : scale the command so no phase exceeds the design current.
    out : ``(x, f, u, i, v, m, xc)`` preallocated, row k = sample k: plant state, force
        produced, design-limited command, phase currents, D/A volts, measurements,
        controller state.
    """
    loop = _LOOPS[bool(ideal), bool(design_limit), int(stage[0])]
    return loop(plant, ctrl, stage, ap, sp, run, out)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def _respond(ctrl, stage, meas, applied, use_applied, out_u):
    """The controller stage alone over a measurement sequence: the loop's own stage
    functions (:func:`_controller_outputs`, :func:`_output_stage`, :func:`_controller_step`)
    with the force fed back taken from ``applied`` (``use_applied``) or the command itself."""
    ac, bc, bu, cc, dc, table_y = ctrl
    stage_kind, guard, table_x0, table_dx, switch_gain, eps = stage
    inv_table_dx = 1.0 / table_dx
    nc = ac.shape[0]
    xc = np.zeros(nc)
    xcn = np.zeros(nc)
    m = np.zeros(N_MEAS)
    v = np.zeros(N_OUT)
    for k in range(meas.shape[0]):
        for j in range(N_MEAS):
            m[j] = meas[k, j]
        _controller_outputs(xc, m, cc, dc, v)
        u = _output_stage(v, stage_kind, guard, table_x0, inv_table_dx, table_y, switch_gain,
                          eps)
        out_u[k] = u
        _controller_step(xc, m, applied[k] if use_applied else u, ac, bc, bu, xcn)
        for r in range(nc):
            xc[r] = xcn[r]


def controller_response(ctrl, stage, measurements, applied_n=None) -> np.ndarray:
    """Force command (N, before any current limit) of the controller stage alone.

    ``ctrl``/``stage`` as for :func:`run_kernel`; ``measurements`` (n, ``N_MEAS``);
    ``applied_n`` (n,) the force fed back into the controller state at each sample (the
    kernel feeds the design-limited command), None: the command itself.  The controller
    starts from rest, as in the kernel.  See :meth:`qcar_web.loopform.LoopForm.respond`.
    """
    meas = np.ascontiguousarray(measurements, dtype=np.float64)
    n = meas.shape[0]
    use = applied_n is not None
    applied = (np.ascontiguousarray(applied_n, dtype=np.float64) if use else np.zeros(n))
    out = np.empty(n)
    _respond(ctrl, stage, meas, applied, use, out)
    return out
