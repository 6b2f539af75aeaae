"""The 1 kHz closed-loop kernel: plant, sensors, controller and actuator, compiled by numba.

Everything here is arrays and numbers.  ``discretize`` turns a :class:`~qcar_web.plant.QuarterCar`
into exact sampled matrices (matrix exponential; force held over a sample, road velocity
interpolated linearly between samples, so a sinusoidal road is followed to O((w dt)^2));
``run_kernel`` steps the loop.  Design work never happens in here.

The plant state is eq. (4)'s four states plus the sprung position ``xs`` (an integrator of
``xs'``), which the sliding-mode controller regulates:
``x = [xs', xus', xs - xus, xus - xr, xs]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numba
import numpy as np
from scipy.linalg import expm

from .loopform import (GUARD_BOUNDARY, GUARD_DEADBAND, N_MEAS, STAGE_SWITCH, STAGE_TABLE)
from .plant import QuarterCar
from .sensors import (SP_ACC_V_PER_MS2, SP_ADC_LIM, SP_ADC_LSB, SP_HP_ALPHA, SP_LEAK_P,
                      SP_LEAK_V, SP_LVDT_LP_ALPHA, SP_LVDT_RANGE, SP_LVDT_V_PER_M,
                      SP_ACC_NOISE, SP_LVDT_NOISE)

N_PLANT = 5
STATUS_OK = 0
STATUS_DIVERGED = 1
#: A state this large (m/s or m) means the loop has left any physical meaning.
DIVERGENCE_BOUND = 1e3

# Actuator parameter vector layout.
AP_C_INV, AP_GAMMA, AP_OFFSET, AP_DESIGN_LIM, AP_GAIN_A, AP_GAIN_B, AP_GAIN_C, \
    AP_DAC_LIM, AP_DAC_LSB, AP_AMP_LIM = range(10)
N_ACT_PARAMS = 10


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


@numba.njit(cache=True, fastmath={'contract', 'arcp', 'nsz', 'afn', 'reassoc'},
            error_model='numpy')
def run_kernel(dt, phi, gam_f, gam_s, gam_r0, gam_r1, a_c, b_f, b_s, b_r, r_dot, x0,
               ac, bc, bu, cc, dc, stage, tab_x0, tab_dx, tab_y, sw_gain, sw_eps, guard,
               enabled, ideal, sp, seed, ap, limits, design_limit, asym_c,
               out_x, out_f, out_u, out_i, out_v, out_m, out_xc):
    """Step the closed loop ``len(enabled)`` samples of ``dt`` s; returns ``(n_done, status)``.

    Outputs are written into the preallocated ``out_*`` arrays (row k = sample k):
    plant state, produced force, design-limited command, phase currents, D/A volts,
    measurements, controller state.  ``design_limit`` scales the force command so no phase
    exceeds the design current; ``limits`` adds the D/A and amplifier clipping.
    """
    n = enabled.shape[0]
    nx = N_PLANT  # a compile-time constant: LLVM unrolls the 5x5 products
    rng = np.empty(1, dtype=np.uint64)
    rng[0] = _U64(seed) * _U64(6364136223846793005) + _U64(1442695040888963407)
    if rng[0] == _U64(0):
        rng[0] = _U64(1)
    nc = ac.shape[0]
    x = x0.copy()
    xn = np.zeros(nx)
    xc = np.zeros(nc)
    xcn = np.zeros(nc)
    m = np.zeros(N_MEAS)
    v = np.zeros(2)
    i_cmd = np.zeros(3)
    w = np.zeros(3)
    gains = np.array([ap[AP_GAIN_A], ap[AP_GAIN_B], ap[AP_GAIN_C]])
    inv_gains = 1.0 / gains
    # reciprocals hoisted out of the loop: divisions are the slow part of a step
    adc_lsb, inv_adc_lsb, adc_lim = sp[SP_ADC_LSB], 1.0 / sp[SP_ADC_LSB], sp[SP_ADC_LIM]
    dac_lsb, inv_dac_lsb, dac_lim = ap[AP_DAC_LSB], 1.0 / ap[AP_DAC_LSB], ap[AP_DAC_LIM]
    g_acc, inv_g_acc = sp[SP_ACC_V_PER_MS2], 1.0 / sp[SP_ACC_V_PER_MS2]
    g_lvdt, inv_g_lvdt = sp[SP_LVDT_V_PER_M], 1.0 / sp[SP_LVDT_V_PER_M]
    inv_6c = 1.0 / (6.0 * ap[AP_C_INV])
    inv_tab_dx = 1.0 / tab_dx
    f_prev = 0.0
    fs_prev = 0.0
    # sensor-chain state
    hp_s = 0.0
    hp_us = 0.0
    acc_prev_s = 0.0
    acc_prev_us = 0.0
    vel_s = 0.0
    vel_us = 0.0
    pos_s = 0.0
    lvdt_lp = 0.0
    sqrt3 = np.sqrt(3.0)
    status = 0
    k_done = n
    for k in range(n):
        # --- sensors -------------------------------------------------------------
        if ideal:
            m[0] = x[0]
            m[1] = x[1]
            m[2] = x[2]
            m[3] = x[4]
        else:
            acc_s = b_f[0] * f_prev + b_s[0] * fs_prev + b_r[0] * r_dot[k]
            acc_us = b_f[1] * f_prev + b_r[1] * r_dot[k]
            for j in range(nx):
                acc_s += a_c[0, j] * x[j]
                acc_us += a_c[1, j] * x[j]
            if k == 0:
                acc_prev_s = acc_s
                acc_prev_us = acc_us
                hp_s = 0.0
                hp_us = 0.0
            else:
                hp_s = sp[SP_HP_ALPHA] * (hp_s + acc_s - acc_prev_s)
                hp_us = sp[SP_HP_ALPHA] * (hp_us + acc_us - acc_prev_us)
            acc_prev_s = acc_s
            acc_prev_us = acc_us
            n_s = _noise(rng, sp[SP_ACC_NOISE])
            n_us = _noise(rng, sp[SP_ACC_NOISE])
            n_z = _noise(rng, sp[SP_LVDT_NOISE])
            am_s = _quantize((hp_s + n_s) * g_acc, adc_lsb, inv_adc_lsb, adc_lim) * inv_g_acc
            am_us = _quantize((hp_us + n_us) * g_acc, adc_lsb, inv_adc_lsb, adc_lim) * inv_g_acc
            vel_s = sp[SP_LEAK_V] * vel_s + dt * am_s
            vel_us = sp[SP_LEAK_V] * vel_us + dt * am_us
            pos_s = sp[SP_LEAK_P] * pos_s + dt * vel_s
            z = x[2]
            z_range = sp[SP_LVDT_RANGE]
            if z > z_range:
                z = z_range
            elif z < -z_range:
                z = -z_range
            lvdt_lp += sp[SP_LVDT_LP_ALPHA] * (z - lvdt_lp)
            m[0] = vel_s
            m[1] = vel_us
            m[2] = _quantize((lvdt_lp + n_z) * g_lvdt, adc_lsb, inv_adc_lsb, adc_lim) * inv_g_lvdt
            m[3] = pos_s
        # --- controller ----------------------------------------------------------
        for r in range(2):
            acc = 0.0
            for j in range(nc):
                acc += cc[r, j] * xc[j]
            for j in range(N_MEAS):
                acc += dc[r, j] * m[j]
            v[r] = acc
        if stage == STAGE_TABLE:
            pos = (v[0] - tab_x0) * inv_tab_dx
            nt = tab_y.shape[0]
            if pos <= 0.0:
                u = tab_y[0]
            elif pos >= nt - 1:
                u = tab_y[nt - 1]
            else:
                i0 = int(pos)
                fr = pos - i0
                u = tab_y[i0] + fr * (tab_y[i0 + 1] - tab_y[i0])
        elif stage == STAGE_SWITCH:
            s = v[1]
            if guard == GUARD_DEADBAND:
                if s > sw_eps:
                    u = v[0] - sw_gain
                elif s < -sw_eps:
                    u = v[0] + sw_gain
                else:
                    u = 0.0
            elif guard == GUARD_BOUNDARY:
                if sw_eps > 0.0:
                    sat = s / sw_eps
                    if sat > 1.0:
                        sat = 1.0
                    elif sat < -1.0:
                        sat = -1.0
                else:
                    sat = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
                u = v[0] - sw_gain * sat
            else:
                sg = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
                u = v[0] - sw_gain * sg
        else:
            u = v[0]
        if not enabled[k]:
            u = 0.0
        # --- actuator ------------------------------------------------------------
        z_comm = (x[2] if ideal else m[2]) + ap[AP_OFFSET]
        ang = ap[AP_GAMMA] * z_comm
        ca = np.cos(ang)
        sa = np.sin(ang)
        w[0] = 2.0 * ca
        w[1] = -ca + sqrt3 * sa
        w[2] = -ca - sqrt3 * sa
        peak = 0.0
        for p in range(3):
            i_cmd[p] = ap[AP_C_INV] * w[p] * u
            if abs(i_cmd[p]) > peak:
                peak = abs(i_cmd[p])
        u_lim = u
        if design_limit and peak > ap[AP_DESIGN_LIM]:
            sc = ap[AP_DESIGN_LIM] / peak
            u_lim = u * sc
            for p in range(3):
                i_cmd[p] *= sc
        if limits:
            # the motor's true commutation angle (the command used the LVDT's)
            # true angle = commanded angle + d, d = g (z - z_lvdt) is tiny (LVDT error):
            # rotate by d with a 4th-order series instead of two more trig calls
            d = ap[AP_GAMMA] * (x[2] - z_comm + ap[AP_OFFSET])
            if abs(d) < 0.05:
                d2 = d * d
                cd = 1.0 - 0.5 * d2 * (1.0 - d2 / 12.0)
                sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
                ct = ca * cd - sa * sd
                st = sa * cd + ca * sd
            else:
                ct = np.cos(ang + d)
                st = np.sin(ang + d)
            f_out = 0.0
            for p in range(3):
                volt = _quantize(i_cmd[p] * inv_gains[p], dac_lsb, inv_dac_lsb, dac_lim)
                cur = volt * gains[p]
                if cur > ap[AP_AMP_LIM]:
                    cur = ap[AP_AMP_LIM]
                elif cur < -ap[AP_AMP_LIM]:
                    cur = -ap[AP_AMP_LIM]
                out_v[k, p] = volt
                out_i[k, p] = cur
            f_out = (2.0 * ct * out_i[k, 0] + (-ct + sqrt3 * st) * out_i[k, 1]
                     + (-ct - sqrt3 * st) * out_i[k, 2]) * inv_6c
        else:
            for p in range(3):
                out_i[k, p] = i_cmd[p]
                out_v[k, p] = i_cmd[p] * inv_gains[p]
            f_out = u_lim
        # --- controller state update -------------------------------------------
        for r in range(nc):
            acc = bu[r] * u_lim
            for j in range(nc):
                acc += ac[r, j] * xc[j]
            for j in range(N_MEAS):
                acc += bc[r, j] * m[j]
            xcn[r] = acc
        # --- record sample k -------------------------------------------------------
        for j in range(nx):
            out_x[k, j] = x[j]
        for j in range(N_MEAS):
            out_m[k, j] = m[j]
        for j in range(nc):
            out_xc[k, j] = xc[j]
        out_f[k] = f_out
        out_u[k] = u_lim
        # --- plant step ------------------------------------------------------------
        fs = -asym_c * x[0] if x[0] < 0.0 else 0.0
        dr = r_dot[k + 1] - r_dot[k]
        bad = False
        for r in range(nx):
            acc = gam_f[r] * f_out + gam_s[r] * fs + gam_r0[r] * r_dot[k] + gam_r1[r] * dr
            for j in range(nx):
                acc += phi[r, j] * x[j]
            xn[r] = acc
            if not (abs(acc) < DIVERGENCE_BOUND):
                bad = True
        for r in range(nc):
            xc[r] = xcn[r]
            if not (abs(xcn[r]) < 1e9):
                bad = True
        for r in range(nx):
            x[r] = xn[r]
        f_prev = f_out
        fs_prev = fs
        if bad:
            status = STATUS_DIVERGED
            k_done = k + 1
            break
    return k_done, status
