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

A sample's time is one chain of dependent steps (state, sensors, controller, commutation,
converters, force, next state), so the stages pass small tuples (registers, not arrays), the
force enters the plant's and the accelerometers' sums as their last product, and in bed mode
the commutation of the measured position is read from a table of every LVDT code
(:func:`commutation_table`) instead of two trigonometric calls per sample (what that
changed, measured: docs/performance.md).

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
from .kernelspec import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    N_MEAS,
    STAGE_LINEAR,
    STAGE_SWITCH,
    STAGE_TABLE,
)
from .plant import QuarterCar
from .sensors import (
    N_SENSOR_PARAMS,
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
# Derived constants the stages use (reciprocals hoisted out of the loop: a division is the
# slowest operation of a step).
(_K_INV_ADC_LSB, _K_INV_ACC_GAIN, _K_INV_LVDT_GAIN, _K_INV_DAC_LSB, _K_INV_6C, _K_INV_GAIN_A,
 _K_INV_GAIN_B, _K_INV_GAIN_C, _K_LVDT_STEP_M) = range(9)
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
def _code(v, inv_lsb, lim):
    """A converter's code of ``v`` (a float): clipped to +-lim, rounded to the step
    (``inv_lsb = 1/lsb``, no division)."""
    if v > lim:
        v = lim
    elif v < -lim:
        v = -lim
    return np.floor(v * inv_lsb + 0.5)


@numba.njit(cache=True, error_model='numpy')
def _quantize(v, lsb, inv_lsb, lim):
    """``v`` through a converter: :func:`_code` times the step."""
    return _code(v, inv_lsb, lim) * lsb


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
    kc = np.empty(9)
    kc[_K_INV_ADC_LSB] = 1.0 / sp[SP_ADC_LSB_V]
    kc[_K_INV_ACC_GAIN] = 1.0 / sp[SP_ACCEL_V_PER_M_S2]
    kc[_K_INV_LVDT_GAIN] = 1.0 / sp[SP_LVDT_V_PER_M]
    kc[_K_INV_DAC_LSB] = 1.0 / ap[AP_DAC_LSB_V]
    kc[_K_INV_6C] = 1.0 / (6.0 * ap[AP_C_INV_A_PER_N])
    for p in range(3):
        kc[_K_INV_GAIN_A + p] = 1.0 / ap[AP_AMP_GAIN_A_PER_V + p]
    kc[_K_LVDT_STEP_M] = sp[SP_ADC_LSB_V] * kc[_K_INV_LVDT_GAIN]
    return kc


# --- the commutation (eq. 1), per measured position or from a table per LVDT code -------------
#: Columns of the commutation table: the angle's cosine and sine, and the largest command (N)
#: whose peak phase current is the design limit.
CT_COS, CT_SIN, CT_U_MAX = range(3)
N_CT = 3
#: The largest table :func:`commutation_table` builds (A/D codes; 2**17 + 1 rows, 3 MB): a
#: finer converter has its commutation computed per sample.
MAX_TABLE_CODES = 2 ** 17 + 1


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _commutation(z_m, ap):
    """Eq. (1) at the measured position ``z_m``: ``(cos, sin, u_max)`` of the commutation angle,
    with ``u_max`` (N) the largest command whose peak phase current is the design limit
    (the peak of ``c_inv u (2 cos, -cos + sqrt3 sin, -cos - sqrt3 sin)``)."""
    ang = ap[AP_GAMMA_RAD_PER_M] * (z_m + ap[AP_OFFSET_M])
    ca = np.cos(ang)
    sa = np.sin(ang)
    peak = max(abs(2.0 * ca), max(abs(-ca + _SQRT3 * sa), abs(-ca - _SQRT3 * sa)))
    return ca, sa, ap[AP_DESIGN_LIMIT_A] / (ap[AP_C_INV_A_PER_N] * peak)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy')
def _fill_commutation(ap, kc, out):
    """Row ``c`` of ``out``: :func:`_commutation` at LVDT code ``c - half`` (the position the
    kernel measures for that code, ``code * _K_LVDT_STEP_M``)."""
    half = (out.shape[0] - 1) // 2
    for c in range(out.shape[0]):
        ca, sa, u_max = _commutation(float(c - half) * kc[_K_LVDT_STEP_M], ap)
        out[c, CT_COS] = ca
        out[c, CT_SIN] = sa
        out[c, CT_U_MAX] = u_max


def _half_codes(sp) -> int:
    """The largest A/D code magnitude (the swing clipped, then rounded to the step)."""
    return int(np.floor(sp[SP_ADC_LIMIT_V] / sp[SP_ADC_LSB_V] + 0.5))


@lru_cache(maxsize=8)
def _commutation_table(ap_bytes: bytes, lsb_v: float, limit_v: float, v_per_m: float
                       ) -> np.ndarray:
    sp = np.ones(N_SENSOR_PARAMS)
    sp[SP_ADC_LSB_V], sp[SP_ADC_LIMIT_V], sp[SP_LVDT_V_PER_M] = lsb_v, limit_v, v_per_m
    ap = np.frombuffer(ap_bytes, dtype=np.float64)
    half = _half_codes(sp)
    out = np.empty((2 * half + 1, N_CT))
    _fill_commutation(ap, _constants(sp, ap), out)
    out.setflags(write=False)
    return out


def commutation_table(ap: np.ndarray, sp: np.ndarray) -> np.ndarray:
    """Eq. (1)'s commutation for every code the bed's LVDT converter can give (read-only,
    ``(2 half + 1, N_CT)``, columns ``CT_*``), or an empty table when there are more than
    :data:`MAX_TABLE_CODES`.

    The commutation angle is a function of the *measured* position, which the A/D makes one
    of a few thousand values in a run: the kernel reads its cosine, sine and current-limited
    command from here instead of computing two trigonometric functions on every sample's
    critical path (what a motor drive's sine table does).  The rows are
    :func:`_commutation` of the very values the kernel measures, so a run is the same with
    the table or without it (on this machine to the last bit; a test checks the converter
    codes and the rest to rounding).  Memoized on the scalars it
    depends on (the actuator's vector and the converter's step, swing and LVDT gain).
    """
    if 2 * _half_codes(sp) + 1 > MAX_TABLE_CODES:
        return NO_COMMUTATION_TABLE
    return _commutation_table(np.ascontiguousarray(ap, dtype=np.float64).tobytes(),
                              float(sp[SP_ADC_LSB_V]), float(sp[SP_ADC_LIMIT_V]),
                              float(sp[SP_LVDT_V_PER_M]))


#: The table of a run without one (ideal mode, a batch): the commutation per sample.
NO_COMMUTATION_TABLE = np.empty((0, N_CT))
NO_COMMUTATION_TABLE.setflags(write=False)


# --- the stages of one sample ---------------------------------------------------------------
# The loop is bound by one chain of dependent steps per sample: the plant state, the sensors,
# the controller, the commutation, the converters, the force, the next plant state.  The
# stages therefore take small tuples (values in registers, not arrays in memory), and the
# plant's and the accelerometers' sums are split so that the force, the chain's last value,
# enters each of them as one product (:func:`_free_step`, :func:`_force_step`).

@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _measured_commutation(code, z_m, ap, comm_table):
    """The commutation (cos, sin, u_max) at the LVDT's measured position: the row of
    :func:`commutation_table` for its A/D ``code``, or computed from ``z_m`` (m) when the run
    has no table.  The closed loop and the stepped bed both take it from here."""
    n_codes = comm_table.shape[0]
    if n_codes > 0:
        i = min(max(int(code) + (n_codes - 1) // 2, 0), n_codes - 1)
        return comm_table[i, CT_COS], comm_table[i, CT_SIN], comm_table[i, CT_U_MAX]
    return _commutation(z_m, ap)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _row5(mat, r, x):
    """``mat[r] . x`` for the plant's 5-tuple ``x``, as a balanced sum."""
    return (((mat[r, 0] * x[0] + mat[r, 1] * x[1]) + (mat[r, 2] * x[2] + mat[r, 3] * x[3]))
            + mat[r, 4] * x[4])


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _free_row(r, x, fs, r_k, dr, phi, gam):
    return (gam[G_SPRUNG, r] * fs + gam[G_ROAD0, r] * r_k + gam[G_ROAD1, r] * dr) + _row5(
        phi, r, x)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _free_step(x, fs, r_k, dr, phi, gam):
    """The next plant state without this sample's actuator force (``DiscretePlant``):
    ``phi x + gam_s fs + gam_r0 r_k + gam_r1 dr``, a 5-tuple."""
    return (_free_row(0, x, fs, r_k, dr, phi, gam), _free_row(1, x, fs, r_k, dr, phi, gam),
            _free_row(2, x, fs, r_k, dr, phi, gam), _free_row(3, x, fs, r_k, dr, phi, gam),
            _free_row(4, x, fs, r_k, dr, phi, gam))


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _force_step(p, f, gam):
    """``(x_next, ok)``: the free state ``p`` plus the force's share ``gam_f f``; ``ok`` False
    if a state left ``DIVERGENCE_BOUND`` (or is not a number)."""
    x = (p[0] + gam[G_FORCE, 0] * f, p[1] + gam[G_FORCE, 1] * f, p[2] + gam[G_FORCE, 2] * f,
         p[3] + gam[G_FORCE, 3] * f, p[4] + gam[G_FORCE, 4] * f)
    ok = (abs(x[0]) < DIVERGENCE_BOUND and abs(x[1]) < DIVERGENCE_BOUND
          and abs(x[2]) < DIVERGENCE_BOUND and abs(x[3]) < DIVERGENCE_BOUND
          and abs(x[4]) < DIVERGENCE_BOUND)
    return x, ok


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _sense(k, q, z, f_prev, fs_prev, r_k, a_c, b_c, cf, sp, kc, dt, ss, noise):
    """The bed's sensor chain for sample k: accelerometers (high-pass, noise, A/D) integrated
    to velocities and the sprung position, the LVDT (range, anti-alias, noise, A/D).

    The accelerations are eq. (2)'s at the start of the sample, with the force held over the
    previous one.  The state there is ``q + gam_f f_prev`` (``q``: the previous sample's
    :func:`_free_step`), so the accelerations are ``a_c q + cf f_prev + ...`` with
    ``cf = a_c gam_f + b_force`` (one product on the force).  ``z`` is the deflection
    there (the LVDT's input).  ``ss`` is the chain's state
    (an 8-tuple, layout ``_SS_*``), ``noise`` the array of :func:`sensor_noise`.  Returns
    ``(m, lvdt_code, ss)``: the 4-tuple measurement, the LVDT's A/D code (a float) and the
    new state.
    """
    acc_s = (b_c[B_SPRUNG, 0] * fs_prev + b_c[B_ROAD, 0] * r_k + _row5(a_c, 0, q)) + cf[0] * f_prev
    acc_us = (b_c[B_ROAD, 1] * r_k + _row5(a_c, 1, q)) + cf[1] * f_prev
    if k == 0:
        hp_s = 0.0
        hp_us = 0.0
    else:
        alpha = sp[SP_ACCEL_HIGHPASS_ALPHA]
        hp_s = alpha * (ss[_SS_HP_S] + acc_s - ss[_SS_ACC_PREV_S])
        hp_us = alpha * (ss[_SS_HP_US] + acc_us - ss[_SS_ACC_PREV_US])
    lsb, inv_lsb, lim = sp[SP_ADC_LSB_V], kc[_K_INV_ADC_LSB], sp[SP_ADC_LIMIT_V]
    g_acc, inv_g_acc = sp[SP_ACCEL_V_PER_M_S2], kc[_K_INV_ACC_GAIN]
    am_s = _quantize((hp_s + noise[k, NOISE_ACC_S]) * g_acc, lsb, inv_lsb, lim) * inv_g_acc
    am_us = _quantize((hp_us + noise[k, NOISE_ACC_US]) * g_acc, lsb, inv_lsb, lim) * inv_g_acc
    vel_s = sp[SP_VELOCITY_LEAK_FACTOR] * ss[_SS_VEL_S] + dt * am_s
    vel_us = sp[SP_VELOCITY_LEAK_FACTOR] * ss[_SS_VEL_US] + dt * am_us
    pos_s = sp[SP_POSITION_LEAK_FACTOR] * ss[_SS_POS_S] + dt * vel_s
    z_range = sp[SP_LVDT_RANGE_M]
    if z > z_range:
        z = z_range
    elif z < -z_range:
        z = -z_range
    lp = ss[_SS_LVDT_LP] + sp[SP_LVDT_LOWPASS_ALPHA] * (z - ss[_SS_LVDT_LP])
    code = _code((lp + noise[k, NOISE_LVDT]) * sp[SP_LVDT_V_PER_M], inv_lsb, lim)
    m = (vel_s, vel_us, code * kc[_K_LVDT_STEP_M], pos_s)
    return m, code, (hp_s, hp_us, acc_s, acc_us, vel_s, vel_us, pos_s, lp)


@numba.njit(cache=True, inline='always')
def _ideal_measure(x):
    """The ideal measurement: the plant states the bed's sensors stand for (sprung and
    unsprung velocity, deflection, sprung position), a 4-tuple like :func:`_sense`'s."""
    return x[0], x[1], x[2], x[4]


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _dot4(mat, r, m):
    return (mat[r, 0] * m[0] + mat[r, 1] * m[1]) + (mat[r, 2] * m[2] + mat[r, 3] * m[3])


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _controller_outputs(xc, m, cc, dc):
    """The linear part's pre-outputs ``(v0, v1) = cc xc + dc m`` (``m`` a 4-tuple)."""
    a0 = 0.0
    a1 = 0.0
    for j in range(xc.shape[0]):
        a0 += cc[0, j] * xc[j]
        a1 += cc[1, j] * xc[j]
    return a0 + _dot4(dc, 0, m), a1 + _dot4(dc, 1, m)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _output_stage(v0, v1, stage, guard, table_x0, inv_table_dx, table_y, switch_gain, eps):
    """The static stage after the linear part: force command ``u`` from ``v`` (loopform)."""
    if stage == STAGE_LINEAR:
        return v0
    if stage == STAGE_TABLE:
        pos = (v0 - table_x0) * inv_table_dx
        nt = table_y.shape[0]
        if pos <= 0.0:
            return table_y[0]
        if pos >= nt - 1:
            return table_y[nt - 1]
        i0 = int(pos)
        fr = pos - i0
        return table_y[i0] + fr * (table_y[i0 + 1] - table_y[i0])
    if stage == STAGE_SWITCH:
        if guard == GUARD_DEADBAND:
            if v1 > eps:
                return v0 - switch_gain
            if v1 < -eps:
                return v0 + switch_gain
            return 0.0
        if guard == GUARD_BOUNDARY:
            sat = _sign(v1)
            if eps > 0.0:
                sat = min(1.0, max(-1.0, v1 / eps))
            return v0 - switch_gain * sat
        return v0 - switch_gain * _sign(v1)
    return v0


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _actuate(u, comm, z_comm, z_true, ap, kc, design_limit, hardware, k, cur, volt):
    """The motor drive: phase currents for ``u`` at the measured position ``z_comm`` (eq. 1,
    ``comm`` its :func:`_commutation`), the design limit, then (``hardware``) D/A and
    amplifier clipping per phase and the force of the currents that flow at the true
    position ``z_true``.

    Writes the currents and D/A volts into row ``k`` of ``cur`` and ``volt``; returns
    ``(u_lim, force)``.  The design limit clips the command to ``comm``'s ``u_max``: the same
    as scaling the currents down to the limit, without a division on the loop's chain.
    """
    ca, sa, u_max = comm
    u_lim = u
    if design_limit:
        u_lim = min(u_max, max(-u_max, u))
    c_inv = ap[AP_C_INV_A_PER_N]
    w0 = c_inv * (2.0 * ca)
    w1 = c_inv * (-ca + _SQRT3 * sa)
    w2 = c_inv * (-ca - _SQRT3 * sa)
    if not hardware:
        cur[k, 0] = w0 * u_lim
        cur[k, 1] = w1 * u_lim
        cur[k, 2] = w2 * u_lim
        for p in range(3):
            volt[k, p] = cur[k, p] * kc[_K_INV_GAIN_A + p]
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
        ang = ap[AP_GAMMA_RAD_PER_M] * (z_comm + ap[AP_OFFSET_M])
        ct = np.cos(ang + d)
        st = np.sin(ang + d)
    lsb, inv_lsb, lim = ap[AP_DAC_LSB_V], kc[_K_INV_DAC_LSB], ap[AP_DAC_LIMIT_V]
    amp_lim = ap[AP_AMP_LIMIT_A]
    vq0 = _quantize(u_lim * (w0 * kc[_K_INV_GAIN_A]), lsb, inv_lsb, lim)
    vq1 = _quantize(u_lim * (w1 * kc[_K_INV_GAIN_B]), lsb, inv_lsb, lim)
    vq2 = _quantize(u_lim * (w2 * kc[_K_INV_GAIN_C]), lsb, inv_lsb, lim)
    c0 = min(amp_lim, max(-amp_lim, vq0 * ap[AP_AMP_GAIN_A_PER_V]))
    c1 = min(amp_lim, max(-amp_lim, vq1 * ap[AP_AMP_GAIN_A_PER_V + 1]))
    c2 = min(amp_lim, max(-amp_lim, vq2 * ap[AP_AMP_GAIN_A_PER_V + 2]))
    volt[k, 0] = vq0
    volt[k, 1] = vq1
    volt[k, 2] = vq2
    cur[k, 0] = c0
    cur[k, 1] = c1
    cur[k, 2] = c2
    force = ((2.0 * ct) * c0 + (-ct + _SQRT3 * st) * c1 + (-ct - _SQRT3 * st) * c2) * kc[_K_INV_6C]
    return u_lim, force


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _controller_step(xc, m, u_lim, ac, bc, bu, xcn):
    """The controller's next state ``xcn = ac xc + bc m + bu u_lim`` (taken by :func:`_commit`
    after the plant step: the two are independent, and interleaving them is faster)."""
    nc = xc.shape[0]
    for r in range(nc):
        acc = bu[r] * u_lim
        for j in range(nc):
            acc += ac[r, j] * xc[j]
        xcn[r] = acc + _dot4(bc, r, m)


@numba.njit(cache=True, fastmath=_FASTMATH, error_model='numpy', inline='always')
def _commit(xc, xcn):
    """``xc <- xcn``; False if a controller state left ``CONTROLLER_STATE_BOUND``."""
    ok = True
    for r in range(xc.shape[0]):
        xc[r] = xcn[r]
        if not (abs(xcn[r]) < CONTROLLER_STATE_BOUND):
            ok = False
    return ok


@numba.njit(cache=True, inline='always')
def _store5(out, k, x):
    out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = x


@numba.njit(cache=True, inline='always')
def _store4(out, k, m):
    out[k, 0], out[k, 1], out[k, 2], out[k, 3] = m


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
        dt, r_dot, x0, enabled, noise, asym_c, comm_table = run
        out_x, out_f, out_u, out_i, out_v, out_m, out_xc = out
        n = enabled.shape[0]
        nc = ac.shape[0]
        kc = _constants(sp, ap)
        inv_table_dx = 1.0 / table_dx
        # the accelerometers' and the LVDT's weights of the previous force (see _sense)
        cf = np.empty(2)
        cf[0] = b_c[B_FORCE, 0]
        cf[1] = b_c[B_FORCE, 1]
        for j in range(N_PLANT):
            cf[0] += a_c[0, j] * gam[G_FORCE, j]
            cf[1] += a_c[1, j] * gam[G_FORCE, j]
        x = (x0[0], x0[1], x0[2], x0[3], x0[4])
        q = x
        xc = np.zeros(nc)
        xcn = np.zeros(nc)
        ss = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        f_prev = 0.0
        fs_prev = 0.0
        for k in range(n):
            r_k = r_dot[k]
            fs = -asym_c * x[0] if x[0] < 0.0 else 0.0
            p = _free_step(x, fs, r_k, r_dot[k + 1] - r_k, phi, gam)
            # sense, and the commutation at the measured position
            if ideal:
                m = _ideal_measure(x)
                comm = _commutation(m[2], ap)
            else:
                m, code, ss = _sense(k, q, x[2], f_prev, fs_prev, r_k, a_c, b_c, cf, sp, kc,
                                     dt, ss, noise)
                comm = _measured_commutation(code, m[2], ap, comm_table)
            _store5(out_x, k, x)
            _store4(out_m, k, m)
            for j in range(nc):
                out_xc[k, j] = xc[j]
            # controller output stage
            v0, v1 = _controller_outputs(xc, m, cc, dc)
            u = 0.0
            if enabled[k]:
                u = _output_stage(v0, v1, stage_kind, guard, table_x0, inv_table_dx, table_y,
                                  switch_gain, eps)
            # actuate
            u_lim, f = _actuate(u, comm, m[2], x[2], ap, kc, design_limit, not ideal, k,
                                out_i, out_v)
            out_f[k] = f
            out_u[k] = u_lim
            # controller and plant step
            _controller_step(xc, m, u_lim, ac, bc, bu, xcn)
            x, ok = _force_step(p, f, gam)
            ok = _commit(xc, xcn) and ok
            q = p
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
    run : ``(dt, r_dot, x0, enabled, noise, asym_c, commutation)``: period (s), road velocity
        at every sample boundary (n + 1), initial state, controller-on mask (n), the sensor
        noise of :func:`sensor_noise` ((n, ``N_NOISE``); not read in ideal mode, may be empty
        there), guide asymmetry (N s/m on the sprung mass's downward motion), the
        :func:`commutation_table` of ``ap`` and ``sp`` (bed mode; empty: the commutation is
        computed per sample, with the same result).
    ideal : perfect measurement, and neither D/A nor amplifier (the test bed otherwise).
    design_limit : limit the command so no phase exceeds the design current.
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
    for k in range(meas.shape[0]):
        m = (meas[k, 0], meas[k, 1], meas[k, 2], meas[k, 3])
        v0, v1 = _controller_outputs(xc, m, cc, dc)
        u = _output_stage(v0, v1, stage_kind, guard, table_x0, inv_table_dx, table_y,
                          switch_gain, eps)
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
