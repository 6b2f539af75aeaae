"""Performance metrics on simulated (or measured) records: pure functions on numpy arrays.

Records are sampled at a fixed rate (``dt_s = 1e-3`` typical).  The thesis's figure of merit is
the disturbance attenuation of MODEL.md §5, ``(1 - p2p_on / p2p_off) * 100 %`` on the
sprung-mass velocity in steady state with the controller on and off; beyond it come the comfort
and handling figures users expect (ISO 2631-1 Wk-weighted acceleration, suspension travel,
dynamic tire load) and the actuator effort (phase currents, time at the limit).

Every function returns finite floats or raises ``ValueError`` saying what is missing; none
returns NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import signal

from .validation import check_range

# ISO 2631-1:1997 (and ISO 8041) Wk parameters, Hz / dimensionless.
WK_F1_HZ, WK_F2_HZ = 0.4, 100.0          # band limiting: 2nd-order Butterworth high-/low-pass
WK_F3_HZ, WK_F4_HZ, WK_Q4 = 12.5, 12.5, 0.63   # acceleration-velocity transition
WK_F5_HZ, WK_Q5, WK_F6_HZ, WK_Q6 = 2.37, 0.91, 3.35, 0.91  # upward step
#: Nominal frequency range of the whole-body weightings, Hz (ISO 8041-1:2017, Table 1): the
#: band over which the digital Wk must meet the tolerance of :func:`wk_tolerance`.
WK_BAND_HZ = (0.5, 80.0)
#: Transition frequencies ft1..ft4 of the Wk tolerance regions, Hz (ISO 8041-1:2017, Table 4:
#: 10^(k/10) with k = -6, -2, 18, 22, i.e. 0.251, 0.631, 63.1 and 158.5 Hz).
WK_TRANSITION_HZ = tuple(10.0 ** (k / 10.0) for k in (-6, -2, 18, 22))
#: Lowest sampling rate at which the digital Wk of :func:`wk_filter` is within the ISO 8041-1
#: tolerance over :data:`WK_BAND_HZ`, Hz.  Chosen by measurement (:func:`wk_deviation`): the
#: bilinear transform compresses the response towards Nyquist, so the deviation is largest
#: at the top of each tolerance region and grows as the rate falls.  The binding limit is -11 %
#: at ft3 = 63.1 Hz, reached at 288.6 Hz; 300 Hz leaves -10.0 % there and -16.9 % at 80 Hz
#: (limit -21 %).  At 250 Hz the filter is -16 % at 63.1 Hz and -26 % (-2.7 dB) at 80 Hz.
WK_MIN_FS_HZ = 300.0
#: Relative tolerance of the rate comparison: a rate from a time vector (``1 / median(dt)``)
#: carries rounding, e.g. ``1 / 0.004 = 249.99999...``; it is compared with this slack.
FS_REL_TOL = 1e-6


# --- helpers -------------------------------------------------------------------------------
def _vec(name: str, x, ndim: int = 1) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return a


def _fs_hz(t_s: np.ndarray) -> float:
    """Sampling rate of a fixed-rate time vector, Hz."""
    dt = np.diff(t_s)
    if dt.size == 0 or np.any(dt <= 0.0):
        raise ValueError("t_s must be strictly increasing with at least two samples")
    med = float(np.median(dt))
    if np.max(np.abs(dt - med)) > 1e-3 * med:
        raise ValueError("t_s must be sampled at a fixed rate")
    return 1.0 / med


# --- elementary ----------------------------------------------------------------------------
def peak_to_peak(x) -> float:
    """max(x) - min(x)."""
    a = _vec("x", x)
    return float(np.max(a) - np.min(a))


def rms(x) -> float:
    """Root mean square, sqrt(mean(x^2))."""
    a = _vec("x", x)
    return float(np.sqrt(np.mean(a * a)))


def max_abs(x) -> float:
    """max |x|."""
    return float(np.max(np.abs(_vec("x", x))))


# --- steady-state windows and the thesis metric --------------------------------------------
def _last_segment(m: np.ndarray) -> tuple[int, int] | None:
    """``(start, end)`` indices of the last contiguous run where the boolean ``m`` is true
    (``end`` exclusive), or None if ``m`` is never true."""
    idx = np.flatnonzero(m)
    if idx.size == 0:
        return None
    end = int(idx[-1]) + 1
    before = np.flatnonzero(~m[:end])
    return (int(before[-1]) + 1 if before.size else 0), end


def _window_samples(t: np.ndarray, window_s: float) -> int:
    """``window_s`` (checked) in samples of the fixed-rate time vector ``t``."""
    window_s = check_range("window_s (s)", window_s, 0.0, math.inf, low_open=True)
    return round(window_s / (1.0 / _fs_hz(t)))


def _tail(start: int, end: int, n_win: int) -> slice:
    """The steady part of the segment ``start:end``: its last ``n_win`` samples, or its last
    half if it is shorter than ``2 * n_win``."""
    n_seg = end - start
    n = n_win if n_seg >= 2 * n_win else n_seg // 2
    return slice(end - n, end)


#: Length of the steady windows the attenuation and the time at the limit are taken over, s.
STEADY_WINDOW_S = 2.0
#: The span ``fraction_at_limit`` is a share of, in words (in :func:`summarize`,
#: :func:`steady_figures` and the Monte Carlo batch alike).
AT_LIMIT_SPAN = (f"the steady controller-on window (the last {STEADY_WINDOW_S:g} s of the "
                 f"controller-on segment, or its last half if shorter)")


def steady_window(t_s, mask, window_s: float = 2.0) -> slice:
    """Index slice of the steady-state part of the *last* contiguous run where ``mask`` is true.

    The window is the last ``window_s`` of that run, or the run's last half if the run lasts
    less than ``2 * window_s`` (so the switching transient is always left out).  Raises
    ``ValueError`` if ``mask`` is never true or the run has fewer than 4 samples.
    """
    t = _vec("t_s", t_s)
    m = np.asarray(mask, dtype=bool)
    if m.shape != t.shape:
        raise ValueError(f"mask shape {m.shape} does not match t_s shape {t.shape}")
    n_win = _window_samples(t, window_s)
    seg = _last_segment(m)
    if seg is None:
        raise ValueError("mask is never true: no segment to take a window from")
    n_seg = seg[1] - seg[0]
    if n_seg < 4:
        raise ValueError(f"the last segment has only {n_seg} sample(s); too short for a window")
    return _tail(*seg, n_win)


def attenuation_pct(t_s, v_m_s, controller_on, window_s: float = 2.0) -> float:
    """Disturbance attenuation of MODEL.md §5, %: ``(1 - p2p_on / p2p_off) * 100``.

    p2p is the peak-to-peak sprung-mass velocity in the :func:`steady_window` of the last
    controller-on segment and of the last controller-off segment.  Raises ``ValueError`` naming
    the missing segment if the controller is never on or never off, or if ``p2p_off`` is 0.
    Negative values mean the controller amplified the motion.
    """
    t = _vec("t_s", t_s)
    v = _vec("v_m_s", v_m_s)
    on = np.asarray(controller_on, dtype=bool)
    if v.shape != t.shape or on.shape != t.shape:
        raise ValueError("t_s, v_m_s and controller_on must have the same length")
    if not on.any():
        raise ValueError("no controller-on segment: attenuation needs the controller on and off")
    if on.all():
        raise ValueError("no controller-off segment: attenuation needs the controller on and off")
    p_on = peak_to_peak(v[steady_window(t, on, window_s)])
    p_off = peak_to_peak(v[steady_window(t, ~on, window_s)])
    if p_off == 0.0:
        raise ValueError("peak-to-peak velocity with the controller off is 0: nothing to attenuate")
    return float((1.0 - p_on / p_off) * 100.0)


# --- ISO 2631-1 Wk ---------------------------------------------------------------------------
def wk_analog(f_hz) -> np.ndarray:
    """|Wk(j 2 pi f)| of ISO 2631-1 (continuous time), for checks and plots."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w = lambda f: 2.0 * np.pi * f  # noqa: E731
    hh = s ** 2 / (s ** 2 + math.sqrt(2.0) * w(WK_F1_HZ) * s + w(WK_F1_HZ) ** 2)
    hl = w(WK_F2_HZ) ** 2 / (s ** 2 + math.sqrt(2.0) * w(WK_F2_HZ) * s + w(WK_F2_HZ) ** 2)
    ht = (1.0 + s / w(WK_F3_HZ)) / (1.0 + s / (WK_Q4 * w(WK_F4_HZ)) + (s / w(WK_F4_HZ)) ** 2)
    hs = ((s ** 2 + w(WK_F5_HZ) / WK_Q5 * s + w(WK_F5_HZ) ** 2)
          / (s ** 2 + w(WK_F6_HZ) / WK_Q6 * s + w(WK_F6_HZ) ** 2))
    return np.abs(hh * hl * ht * hs)


def wk_tolerance(f_hz) -> tuple[np.ndarray, np.ndarray]:
    """ISO 8041-1:2017 Table 5 tolerance on the Wk weighting factor, as fractions of it.

    Returns ``(lower, upper)``: -11 % / +12 % (about +-1 dB) for ft2 <= f <= ft3, -21 % / +26 %
    (about +-2 dB) between ft1 and ft2 and between ft3 and ft4, and no lower limit (-100 %) /
    +26 % outside ft1..ft4 (:data:`WK_TRANSITION_HZ`).  A response ``|H|`` conforms at ``f`` if
    ``lower <= |H| / |Wk| - 1 <= upper``.
    """
    f = np.asarray(f_hz, dtype=float)
    ft1, ft2, ft3, ft4 = WK_TRANSITION_HZ
    central = (f >= ft2) & (f <= ft3)
    skirt = ((f >= ft1) & (f < ft2)) | ((f > ft3) & (f <= ft4))
    lower = np.where(central, -0.11, np.where(skirt, -0.21, -1.0))
    upper = np.where(central, 0.12, 0.26)
    return lower, upper


def wk_rate_problem(fs_hz: float) -> str | None:
    """Why the digital Wk cannot be used at ``fs_hz`` (Hz), or None if it can.

    The rate must be at least :data:`WK_MIN_FS_HZ` up to the relative slack
    :data:`FS_REL_TOL`, so a rate computed from a sampled time vector is not refused by its
    rounding.  Raises ``ValueError`` if ``fs_hz`` is not a rate at all (not a number, <= 0).
    """
    fs = check_range("fs_hz (Hz)", fs_hz, 0.0, 1e7, low_open=True)
    if fs < WK_MIN_FS_HZ * (1.0 - FS_REL_TOL):
        lo, hi = WK_BAND_HZ
        return (f"fs_hz = {fs:.6g} Hz is below {WK_MIN_FS_HZ:g} Hz, the lowest rate at which "
                f"the digital ISO 2631-1 Wk filter stays within the ISO 8041-1 tolerance over "
                f"{lo:g}-{hi:g} Hz (sample at dt_s <= {1.0 / WK_MIN_FS_HZ:.4g} s)")
    return None


def _wk_sos(fs: float) -> np.ndarray:
    w = lambda f: 2.0 * fs * math.tan(math.pi * f / fs)  # noqa: E731  prewarped, rad/s
    w1, w2, w3, w4, w5, w6 = (w(f) for f in (WK_F1_HZ, WK_F2_HZ, WK_F3_HZ, WK_F4_HZ,
                                               WK_F5_HZ, WK_F6_HZ))
    r2 = math.sqrt(2.0)
    analog = [([1.0, 0.0, 0.0], [1.0, r2 * w1, w1 ** 2]),
              ([0.0, 0.0, w2 ** 2], [1.0, r2 * w2, w2 ** 2]),
              ([0.0, 1.0 / w3, 1.0], [1.0 / w4 ** 2, 1.0 / (WK_Q4 * w4), 1.0]),
              ([1.0, w5 / WK_Q5, w5 ** 2], [1.0, w6 / WK_Q6, w6 ** 2])]
    sos = []
    for b, a in analog:
        bz, az = signal.bilinear(b, a, fs)
        bz = np.pad(bz, (3 - len(bz), 0))
        az = np.pad(az, (3 - len(az), 0))
        sos.append(np.concatenate([bz, az]) / az[0])
    return np.array(sos)


def wk_deviation(fs_hz: float, f_hz) -> np.ndarray:
    """``|H(f)| / |Wk(f)| - 1`` of the digital Wk at ``fs_hz`` against :func:`wk_analog`.

    Defined for any rate above 2 x 100 Hz (the low-pass corner must be below Nyquist), so the
    error below :data:`WK_MIN_FS_HZ` can be measured too; compare with :func:`wk_tolerance`.
    """
    fs = check_range("fs_hz (Hz)", fs_hz, 2.0 * WK_F2_HZ, 1e7, low_open=True)
    f = np.asarray(f_hz, dtype=float)
    _, h = signal.sosfreqz(_wk_sos(fs), worN=f, fs=fs)
    return np.abs(h) / wk_analog(f) - 1.0


@lru_cache(maxsize=16)
def wk_filter(fs_hz: float) -> np.ndarray:
    """ISO 2631-1 Wk weighting as second-order sections (scipy ``sos``) at ``fs_hz``.

    Four analog sections (band-limiting high-pass f1 = 0.4 Hz and low-pass f2 = 100 Hz,
    Q = 1/sqrt 2; a-v transition f3 = f4 = 12.5 Hz, Q4 = 0.63; upward step f5 = 2.37 Hz,
    Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91), each discretized by the bilinear transform with its
    break frequencies prewarped (``w -> 2 fs tan(w / (2 fs))``), so every corner lands exactly.
    Raises ``ValueError`` (:func:`wk_rate_problem`) below :data:`WK_MIN_FS_HZ`, where the
    response leaves the ISO 8041-1 tolerance.  Memoized per rate (a pure function).
    """
    fs = check_range("fs_hz (Hz)", fs_hz, 0.0, 1e7, low_open=True)
    problem = wk_rate_problem(fs)
    if problem is not None:
        raise ValueError(problem)
    out = _wk_sos(fs)
    out.setflags(write=False)  # memoized per rate: shared, so read-only
    return out


def wk_weighted(acc_m_s2, fs_hz: float) -> np.ndarray:
    """Wk-weighted acceleration, m/s^2 (causal filtering from rest, as a meter does).

    The 0.4 Hz high-pass settles in a few seconds; evaluate RMS on a later window.
    """
    a = _vec("acc_m_s2", acc_m_s2)
    return signal.sosfilt(wk_filter(fs_hz).copy(), a)  # sosfilt wants a writable sos


def wk_weighted_rms(acc_m_s2, fs_hz: float, discard_s: float = 0.0) -> float:
    """ISO 2631-1 weighted RMS acceleration a_w, m/s^2, skipping the first ``discard_s``."""
    aw = wk_weighted(acc_m_s2, fs_hz)
    n0 = round(check_range("discard_s (s)", discard_s, 0.0) * float(fs_hz))
    if n0 >= aw.size:
        raise ValueError(f"discard_s = {discard_s!r} leaves no samples")
    return rms(aw[n0:])


# --- handling and actuator -----------------------------------------------------------------
def dynamic_tire_load_n(tire_deflection_m, tire_deflection_rate_m_s, kw: float,
                        cw: float) -> np.ndarray:
    """Dynamic tire load, N: ``-(kw (xus - xr) + cw (xus' - xr'))``.

    Positive = more load than static (the tire compressed); its RMS is the usual road-holding
    figure (compare it with the static load (Ms + Mus) g).
    """
    d = _vec("tire_deflection_m", tire_deflection_m)
    r = _vec("tire_deflection_rate_m_s", tire_deflection_rate_m_s)
    if d.shape != r.shape:
        raise ValueError("tire deflection and its rate must have the same length")
    kw = check_range("kw (N/m)", kw, 0.0)
    cw = check_range("cw (N s/m)", cw, 0.0)
    return -(kw * d + cw * r)


def suspension_travel(deflection_m) -> dict:
    """Suspension travel ``xs - xus`` figures, m: ``p2p_m``, ``max_abs_m``, ``rms_m``."""
    return {"p2p_m": peak_to_peak(deflection_m), "max_abs_m": max_abs(deflection_m),
            "rms_m": rms(deflection_m)}


@dataclass(frozen=True)
class CurrentStats:
    """Phase-current figures, A (per phase A, B, C and over all phases)."""

    peak_phase_a: tuple
    rms_phase_a: tuple
    peak_a: float
    rms_a: float
    fraction_at_limit: float


def phase_current_stats(i_abc_a, limit_a, tol_a: float = 1e-3) -> CurrentStats:
    """Peak and RMS currents and the fraction of samples where any phase is at its limit.

    Parameters
    ----------
    i_abc_a : array (n, 3)
        Phase currents, A.
    limit_a : float or array (3,)
        Current limit (per phase if an array), A, > 0.
    tol_a : float
        A sample counts as at the limit if ``|i| >= limit - tol_a`` in any phase.

    The overall RMS is ``sqrt(mean(i^2))`` over all phases and samples.
    """
    i = _vec("i_abc_a", i_abc_a, ndim=2)
    if i.shape[1] != 3:
        raise ValueError(f"i_abc_a must have shape (n, 3), got {i.shape}")
    lim = np.broadcast_to(np.asarray(limit_a, dtype=float), (3,))
    for k, v in enumerate(lim):
        check_range(f"limit_a[{k}] (A)", v, 0.0, math.inf, low_open=True)
    tol = check_range("tol_a (A)", tol_a, 0.0)
    mag = np.abs(i)
    # per phase, column by column: the same numbers as numpy's axis reductions over the
    # (n, 3) array (a maximum and an "or" have no rounding), at a quarter of their cost
    at = mag[:, 0] >= lim[0] - tol
    for k in (1, 2):
        at |= mag[:, k] >= lim[k] - tol
    return CurrentStats(peak_phase_a=tuple(float(mag[:, k].max()) for k in range(3)),
                        rms_phase_a=tuple(float(x) for x in np.sqrt(np.mean(i * i, axis=0))),
                        peak_a=float(mag.max()), rms_a=float(np.sqrt(np.mean(i * i))),
                        fraction_at_limit=float(np.mean(at)))


# --- everything at once --------------------------------------------------------------------
@dataclass(frozen=True)
class Metrics:
    """All figures of one run (SI units in the names).

    ``window`` says which steady window the per-window figures use: the last controller-on
    segment (``"on"``), else the last off segment (``"off"``), each as :func:`steady_window`
    takes it; a record whose segments are all shorter than 4 samples uses all of it
    (``"all"``).  ``window_t0_s``/``window_t1_s`` bound it.  ``v_p2p_on_m_s``,
    ``v_p2p_off_m_s`` and ``attenuation_pct`` are ``None`` when the run has no usable on (resp.
    off) segment (attenuation also when ``v_p2p_off_m_s`` is 0, nothing to attenuate).
    ``acc_wk_rms_m_s2`` is the Wk filter run over the whole record from rest, then RMS over the
    window; it is ``None`` below :data:`WK_MIN_FS_HZ`, where the digital filter leaves the ISO
    8041-1 tolerance, and ``acc_wk_unavailable`` then says why (``""`` otherwise).  Every other
    field is a finite float.  ``fraction_at_limit`` is over the window too: the share of
    :data:`AT_LIMIT_SPAN` (on a run with a controller-on segment) with a phase at its limit, as
    the Monte Carlo batch counts it.
    """

    window: str
    window_t0_s: float
    window_t1_s: float
    v_p2p_on_m_s: float | None
    v_p2p_off_m_s: float | None
    attenuation_pct: float | None
    v_p2p_m_s: float
    v_rms_m_s: float
    acc_rms_m_s2: float
    acc_wk_rms_m_s2: float | None
    travel_p2p_m: float
    travel_max_abs_m: float
    travel_rms_m: float
    tire_load_rms_n: float
    tire_load_max_abs_n: float
    current_peak_a: float
    current_rms_a: float
    current_peak_phase_a: tuple
    current_rms_phase_a: tuple
    fraction_at_limit: float
    acc_wk_unavailable: str = ""


@dataclass(frozen=True)
class SteadyWindows:
    """The steady windows of one record (:func:`steady_windows`), found once and shared by
    every figure taken over them.

    ``on`` and ``off``: the :func:`steady_window` of the last controller-on and -off
    segment, or None where that segment is missing or shorter than 4 samples; ``which`` and
    ``window``: the one the per-window figures use (see :class:`Metrics`: ``"on"``, else
    ``"off"``, else ``"all"`` of the record).
    """

    on: slice | None
    off: slice | None
    which: str
    window: slice


def steady_windows(t_s, controller_on, window_s: float = 2.0) -> SteadyWindows:
    """:class:`SteadyWindows` of a record: both :func:`steady_window` calls at once, the time
    vector checked (and its rate found) once for the two.

    Raises ``ValueError`` for a malformed ``t_s`` (not finite, not fixed-rate, fewer than two
    samples), a mask of another length or a bad ``window_s``; a missing or too short segment
    is None instead.
    """
    t = _vec("t_s", t_s)
    on = np.asarray(controller_on, dtype=bool)
    if on.shape != t.shape:
        raise ValueError(f"controller_on shape {on.shape} does not match t_s shape {t.shape}")
    n_win = _window_samples(t, window_s)
    found = []
    for m in (on, ~on):
        seg = _last_segment(m)
        found.append(_tail(*seg, n_win) if seg is not None and seg[1] - seg[0] >= 4 else None)
    w_on, w_off = found
    which, w = (("on", w_on) if w_on is not None else ("off", w_off) if w_off is not None
                else ("all", slice(0, t.size)))
    return SteadyWindows(on=w_on, off=w_off, which=which, window=w)


def _checked_windows(windows, n: int) -> SteadyWindows:
    """``windows`` if they are :class:`SteadyWindows` of a record of ``n`` samples."""
    if not isinstance(windows, SteadyWindows):
        raise ValueError(f"windows must be SteadyWindows, got {type(windows).__name__}")
    for w in (windows.on, windows.off, windows.window):
        if w is not None and not (0 <= w.start < w.stop <= n):
            raise ValueError(f"windows {windows} do not fit a record of {n} samples")
    return windows


@dataclass(frozen=True)
class SteadyFigures:
    """The part of :class:`Metrics` the dashboard's readout shows, from the same windows:
    ``attenuation_pct`` (None as there), ``current_peak_a`` and ``fraction_at_limit``."""

    attenuation_pct: float | None
    current_peak_a: float
    fraction_at_limit: float


def _attenuation(v, w_on, w_off):
    """``(p2p on, p2p off, attenuation %)`` over the windows (None where a window is)."""
    p_on = peak_to_peak(v[w_on]) if w_on is not None else None
    p_off = peak_to_peak(v[w_off]) if w_off is not None else None
    att = float((1.0 - p_on / p_off) * 100.0) if (p_on is not None and p_off) else None
    return p_on, p_off, att


def steady_figures(t_s, xs_dot_m_s, i_abc_a, controller_on, limit_a, *,
                   window_s: float = 2.0, tol_a: float = 1e-3,
                   windows: SteadyWindows | None = None) -> SteadyFigures:
    """:class:`SteadyFigures`: what :func:`summarize` gives for these three figures, without
    the comfort, handling and Wk figures (the readout's share of a slider change).

    ``windows``: the record's :func:`steady_windows` when the caller holds them already
    (``Results.steady_windows``: found once per run); else they are found here.
    """
    t = _vec("t_s", t_s)
    v = _vec("xs_dot_m_s", xs_dot_m_s)
    on = np.asarray(controller_on, dtype=bool)
    if v.shape != t.shape or on.shape != t.shape:
        raise ValueError("t_s, xs_dot_m_s and controller_on must have the same length")
    sw = (steady_windows(t, on, window_s) if windows is None
          else _checked_windows(windows, t.size))
    cur = phase_current_stats(np.asarray(i_abc_a, dtype=float)[sw.window], limit_a, tol_a)
    return SteadyFigures(attenuation_pct=_attenuation(v, sw.on, sw.off)[2],
                         current_peak_a=cur.peak_a, fraction_at_limit=cur.fraction_at_limit)


def summarize(t_s, xs_dot_m_s, xs_ddot_m_s2, susp_deflection_m, tire_deflection_m,
              tire_deflection_rate_m_s, i_abc_a, controller_on, limit_a, *, kw: float,
              cw: float, window_s: float = 2.0, tol_a: float = 1e-3,
              windows: SteadyWindows | None = None) -> Metrics:
    """Compute every metric of this module for one run (see :class:`Metrics` for windows).

    Arrays are length n (``i_abc_a`` is (n, 3)); ``controller_on`` is a boolean mask;
    ``kw`` (N/m) and ``cw`` (N s/m) are the plant's tire stiffness and damping.  Raises
    ``ValueError`` only for malformed input (shapes, non-finite values, an irregular or too
    short time vector, bad ``kw``/``cw``/``limit_a``/``window_s``); a figure the record cannot
    give is ``None`` instead (see :class:`Metrics`).  ``windows``: the record's
    :func:`steady_windows` when the caller holds them already (as :func:`steady_figures`).
    """
    t = _vec("t_s", t_s)
    n = t.size
    arrays = {"xs_dot_m_s": xs_dot_m_s, "xs_ddot_m_s2": xs_ddot_m_s2,
              "susp_deflection_m": susp_deflection_m, "tire_deflection_m": tire_deflection_m,
              "tire_deflection_rate_m_s": tire_deflection_rate_m_s}
    arr = {k: _vec(k, v) for k, v in arrays.items()}
    for k, v in arr.items():
        if v.size != n:
            raise ValueError(f"{k} has {v.size} samples, t_s has {n}")
    i_abc = _vec("i_abc_a", i_abc_a, ndim=2)
    if i_abc.shape[0] != n:
        raise ValueError(f"i_abc_a has {i_abc.shape[0]} samples, t_s has {n}")
    on = np.asarray(controller_on, dtype=bool)
    if on.shape != t.shape:
        raise ValueError("controller_on must have the same length as t_s")
    fs = _fs_hz(t)
    sw = steady_windows(t, on, window_s) if windows is None else _checked_windows(windows, n)
    which, w = sw.which, sw.window

    v = arr["xs_dot_m_s"]
    p_on, p_off, att = _attenuation(v, sw.on, sw.off)
    wk_problem = wk_rate_problem(fs)
    acc_wk = (rms(wk_weighted(arr["xs_ddot_m_s2"], fs)[w]) if wk_problem is None else None)
    load = dynamic_tire_load_n(arr["tire_deflection_m"], arr["tire_deflection_rate_m_s"], kw, cw)
    travel = suspension_travel(arr["susp_deflection_m"][w])
    cur = phase_current_stats(i_abc[w], limit_a, tol_a)
    return Metrics(
        window=which, window_t0_s=float(t[w][0]), window_t1_s=float(t[w][-1]),
        v_p2p_on_m_s=p_on, v_p2p_off_m_s=p_off, attenuation_pct=att,
        v_p2p_m_s=peak_to_peak(v[w]), v_rms_m_s=rms(v[w]),
        acc_rms_m_s2=rms(arr["xs_ddot_m_s2"][w]), acc_wk_rms_m_s2=acc_wk,
        travel_p2p_m=travel["p2p_m"], travel_max_abs_m=travel["max_abs_m"],
        travel_rms_m=travel["rms_m"],
        tire_load_rms_n=rms(load[w]), tire_load_max_abs_n=max_abs(load[w]),
        current_peak_a=cur.peak_a, current_rms_a=cur.rms_a,
        current_peak_phase_a=cur.peak_phase_a, current_rms_phase_a=cur.rms_phase_a,
        fraction_at_limit=cur.fraction_at_limit, acc_wk_unavailable=wk_problem or "")
