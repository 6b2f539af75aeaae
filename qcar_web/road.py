"""Road inputs: the test bed's rotating cam (Table 3), a bump, a smoothed step and ISO 8608 roads.

Every road is a frozen dataclass with ``profile(t_s) -> (xr_m, xr_dot_m_s)``: the road height
and its exact (analytic) time derivative, vectorized over a time array.  The simulation drives
the plant with ``xr'`` (the state holds the tire deflection ``xus - xr``), so every profile has a
finite, continuous velocity: the bump and step are C1, never true discontinuities.

``to_dict`` / :func:`road_from_dict` give a JSON-friendly ``{"kind": ..., <fields>}`` form for the
UI's URL/JSON state.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import ClassVar

import numpy as np

from .validation import check_choice, check_range

#: Table 3 of the thesis: bolt turns on the drill trigger -> cam (road) frequency, Hz.
CAM_TURNS_HZ = {3.0: 3.5, 4.5: 4.0, 5.0: 5.0}
#: UI presets, label -> frequency in Hz (Table 3).
CAM_PRESETS = {"3.5 Hz (3 bolt turns)": 3.5, "4 Hz (4.5 bolt turns)": 4.0,
               "5 Hz (5 bolt turns)": 5.0}

#: ISO 8608 road classes: geometric-mean displacement PSD Gd(n0) at n0 = 0.1 cycles/m, m^3.
ISO8608_GD0_M3 = {c: 16e-6 * 4.0 ** i for i, c in enumerate("ABCDEFGH")}
ISO8608_N0_CYC_M = 0.1


def _time(t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    if not np.all(np.isfinite(t)):
        raise ValueError("t_s must contain only finite times (s)")
    return t


def _raised_cosine(tau: np.ndarray, duration: float):
    """Rise 0 -> 1 as (1 - cos(pi tau / T)) / 2 over 0 <= tau <= T, and its derivative (1/s)."""
    u = np.clip(tau / duration, 0.0, 1.0)
    inside = (tau > 0.0) & (tau < duration)
    y = 0.5 * (1.0 - np.cos(np.pi * u))
    dy = np.where(inside, 0.5 * np.pi / duration * np.sin(np.pi * u), 0.0)
    return y, dy


class _Road:
    """Shared serialization: ``{"kind": kind, <dataclass fields>}``."""

    kind: ClassVar[str] = ""

    def to_dict(self) -> dict:
        d = {"kind": self.kind}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = list(v) if isinstance(v, tuple) else v
        return d


@dataclass(frozen=True)
class CamRoad(_Road):
    """The rotating cam of the test bed: ``xr = a sin(2 pi f t)`` (Section II, Table 3).

    Parameters
    ----------
    freq_hz : float
        Cam frequency, Hz, in [0.05, 50].  The thesis runs 3.5 Hz (about 22 rad/s).
    amplitude_m : float
        Cam amplitude ``a``, m, in [0, 0.1]; the bed's is 0.03 m.
    """

    kind: ClassVar[str] = "cam"
    freq_hz: float = 3.5
    amplitude_m: float = 0.03

    def __post_init__(self):
        object.__setattr__(self, "freq_hz", check_range("freq_hz (Hz)", self.freq_hz, 0.05, 50.0))
        object.__setattr__(self, "amplitude_m",
                           check_range("amplitude_m (m)", self.amplitude_m, 0.0, 0.1))

    @classmethod
    def from_turns(cls, turns: float, amplitude_m: float = 0.03) -> "CamRoad":
        """The cam at one of Table 3's bolt windings (3, 4.5 or 5 turns); no interpolation,
        since the thesis gives only those three points."""
        turns = check_choice("turns", float(turns) if isinstance(turns, (int, float)) else turns,
                             tuple(CAM_TURNS_HZ))
        return cls(freq_hz=CAM_TURNS_HZ[turns], amplitude_m=amplitude_m)

    @property
    def label(self) -> str:
        return f"cam {self.freq_hz:g} Hz, {self.amplitude_m * 1e3:g} mm"

    def profile(self, t_s):
        t = _time(t_s)
        w = 2.0 * np.pi * self.freq_hz
        return self.amplitude_m * np.sin(w * t), self.amplitude_m * w * np.cos(w * t)


@dataclass(frozen=True)
class BumpRoad(_Road):
    """A single raised-cosine bump ``h (1 - cos(2 pi (t - t0) / L)) / 2`` on ``[t0, t0 + L]``.

    C1: height and velocity are continuous (zero velocity at both ends).  A negative height is
    a pothole.

    Parameters
    ----------
    height_m : float
        Bump height, m, in [-0.1, 0.1].
    length_s : float
        Time the tire takes to cross it, s, in [0.005, 10].
    start_s : float
        Time the bump starts, s, in [0, 1000].
    """

    kind: ClassVar[str] = "bump"
    height_m: float = 0.02
    length_s: float = 0.1
    start_s: float = 0.5

    def __post_init__(self):
        object.__setattr__(self, "height_m", check_range("height_m (m)", self.height_m, -0.1, 0.1))
        object.__setattr__(self, "length_s",
                           check_range("length_s (s)", self.length_s, 0.005, 10.0))
        object.__setattr__(self, "start_s", check_range("start_s (s)", self.start_s, 0.0, 1000.0))

    @property
    def label(self) -> str:
        return (f"bump {self.height_m * 1e3:g} mm over {self.length_s * 1e3:g} ms "
                f"at {self.start_s:g} s")

    def profile(self, t_s):
        t = _time(t_s)
        tau = t - self.start_s
        u = np.clip(tau / self.length_s, 0.0, 1.0)
        inside = (tau > 0.0) & (tau < self.length_s)
        w = 2.0 * np.pi / self.length_s
        xr = 0.5 * self.height_m * (1.0 - np.cos(2.0 * np.pi * u))
        xr_dot = np.where(inside, 0.5 * self.height_m * w * np.sin(2.0 * np.pi * u), 0.0)
        return xr, xr_dot


@dataclass(frozen=True)
class StepRoad(_Road):
    """A step of ``height_m`` at ``start_s``, smoothed by a half-cosine over ``rise_s`` (C1).

    A tire cannot follow a true discontinuity and the engine needs a finite road velocity
    (peak ``pi h / (2 rise_s)``); keep ``rise_s`` a few simulation steps long at least.

    Parameters
    ----------
    height_m : float
        Step height, m, in [-0.1, 0.1].
    start_s : float
        Step start, s, in [0, 1000].
    rise_s : float
        Rise time, s, in [0.001, 10].
    """

    kind: ClassVar[str] = "step"
    height_m: float = 0.01
    start_s: float = 0.5
    rise_s: float = 0.01

    def __post_init__(self):
        object.__setattr__(self, "height_m", check_range("height_m (m)", self.height_m, -0.1, 0.1))
        object.__setattr__(self, "start_s", check_range("start_s (s)", self.start_s, 0.0, 1000.0))
        object.__setattr__(self, "rise_s", check_range("rise_s (s)", self.rise_s, 0.001, 10.0))

    @property
    def label(self) -> str:
        return (f"step {self.height_m * 1e3:g} mm at {self.start_s:g} s "
                f"(rise {self.rise_s * 1e3:g} ms)")

    def profile(self, t_s):
        t = _time(t_s)
        y, dy = _raised_cosine(t - self.start_s, self.rise_s)
        return self.height_m * y, self.height_m * dy


@dataclass(frozen=True)
class IsoRoad(_Road):
    """ISO 8608 random road seen at constant speed: a sum of cosines with random phases.

    Target one-sided displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-2`` (m^3, n in cycles/m,
    n0 = 0.1 cycles/m, Gd(n0) the class's geometric mean: A 16e-6 ... H 262144e-6).  The spatial
    band ``band_cyc_m`` (default 0.011-2.83 cycles/m, wavelengths 0.35-91 m: the band of the
    standard's classification) is cut into ``n_components`` log-spaced bins; bin k contributes
    ``A_k cos(2 pi n_k x + phi_k)`` with ``A_k^2 / 2`` equal to the exact integral of Gd over the
    bin, n_k drawn uniformly inside the bin and phi_k uniformly in [0, 2 pi), both from
    ``np.random.default_rng(seed)`` (reproducible; the jitter keeps the road aperiodic).  So the
    variance is exactly ``Gd(n0) n0^2 (1/n_lo - 1/n_hi)`` and band-averaged PSDs match Gd.
    Time: ``x = speed t``, so the temporal band is ``speed * band`` Hz (0.11-28 Hz at 10 m/s);
    the derivative is exact.

    Parameters
    ----------
    road_class : {"A", ..., "H"}
    speed_m_s : float
        Vehicle speed, m/s, in [0.5, 60].
    seed : int
        Random seed, >= 0.
    n_components : int
        Number of cosines, in [1, 5000].
    band_cyc_m : (float, float)
        Spatial band, cycles/m, 1e-3 <= n_lo < n_hi <= 100.
    """

    kind: ClassVar[str] = "iso"
    road_class: str = "C"
    speed_m_s: float = 10.0
    seed: int = 0
    n_components: int = 200
    band_cyc_m: tuple = (0.011, 2.83)
    _waves: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        rc = self.road_class.upper() if isinstance(self.road_class, str) else self.road_class
        object.__setattr__(self, "road_class", check_choice("road_class", rc, tuple("ABCDEFGH")))
        object.__setattr__(self, "speed_m_s",
                           check_range("speed_m_s (m/s)", self.speed_m_s, 0.5, 60.0))
        object.__setattr__(self, "seed", self._int("seed", self.seed, 0, 2**63 - 1))
        object.__setattr__(self, "n_components",
                           self._int("n_components", self.n_components, 1, 5000))
        try:
            lo, hi = self.band_cyc_m
        except (TypeError, ValueError):
            raise ValueError(f"band_cyc_m must be a pair (n_lo, n_hi) in cycles/m, "
                             f"got {self.band_cyc_m!r}") from None
        lo = check_range("band_cyc_m[0] (cycles/m)", lo, 1e-3, 100.0, high_open=True)
        hi = check_range("band_cyc_m[1] (cycles/m)", hi, lo, 100.0, low_open=True)
        object.__setattr__(self, "band_cyc_m", (lo, hi))
        object.__setattr__(self, "_waves", self._make_waves())

    @staticmethod
    def _int(name, value, low, high) -> int:
        x = check_range(name, value, low, high)
        if x != int(x):
            raise ValueError(f"{name} = {value!r} must be an integer")
        return int(x)

    def _make_waves(self):
        lo, hi = self.band_cyc_m
        edges = np.geomspace(lo, hi, self.n_components + 1)
        rng = np.random.default_rng(self.seed)
        n_k = rng.uniform(edges[:-1], edges[1:])
        phi = rng.uniform(0.0, 2.0 * np.pi, self.n_components)
        c = self.gd0_m3 * ISO8608_N0_CYC_M ** 2          # Gd(n) = c / n^2
        power = c * (1.0 / edges[:-1] - 1.0 / edges[1:])  # integral of Gd over each bin, m^2
        amp = np.sqrt(2.0 * power)
        return n_k, amp, phi

    @property
    def gd0_m3(self) -> float:
        """The class's Gd(n0), m^3."""
        return ISO8608_GD0_M3[self.road_class]

    def gd_m3(self, n_cyc_m) -> np.ndarray:
        """Target displacement PSD Gd(n), m^3 (one-sided, n in cycles/m)."""
        n = np.asarray(n_cyc_m, dtype=float)
        return self.gd0_m3 * (n / ISO8608_N0_CYC_M) ** -2.0

    @property
    def variance_m2(self) -> float:
        """Exact variance of the realized road height, m^2."""
        lo, hi = self.band_cyc_m
        return self.gd0_m3 * ISO8608_N0_CYC_M ** 2 * (1.0 / lo - 1.0 / hi)

    @property
    def label(self) -> str:
        return f"ISO 8608 class {self.road_class}, {self.speed_m_s:g} m/s (seed {self.seed})"

    def to_dict(self) -> dict:
        d = super().to_dict()
        d.pop("_waves", None)
        return d

    def profile(self, t_s):
        t = _time(t_s)
        n_k, amp, phi = self._waves
        w_k = 2.0 * np.pi * n_k * self.speed_m_s         # rad/s
        xr = np.zeros_like(t)
        xr_dot = np.zeros_like(t)
        for w, a, p in zip(w_k, amp, phi, strict=True):   # O(len(t)) memory for long records
            arg = w * t + p
            xr += a * np.cos(arg)
            xr_dot -= a * w * np.sin(arg)
        return xr, xr_dot


ROAD_KINDS = {cls.kind: cls for cls in (CamRoad, BumpRoad, StepRoad, IsoRoad)}


def road_from_dict(d: dict):
    """Rebuild a road from :meth:`to_dict` output ``{"kind": ..., <fields>}``."""
    if not isinstance(d, dict):
        raise ValueError(f"a road must be given as a dict, got {type(d).__name__}")
    d = dict(d)
    kind = check_choice("kind", d.pop("kind", None), tuple(ROAD_KINDS))
    cls = ROAD_KINDS[kind]
    allowed = {f.name for f in fields(cls) if f.init}
    unknown = set(d) - allowed
    if unknown:
        raise ValueError(f"unknown field(s) for a {kind} road: {', '.join(sorted(unknown))}; "
                         f"allowed: {', '.join(sorted(allowed))}")
    if "band_cyc_m" in d and isinstance(d["band_cyc_m"], list):
        d["band_cyc_m"] = tuple(d["band_cyc_m"])
    return cls(**d)
