"""Mamdani fuzzy velocity controller with an asymmetric (widened) PSF (thesis Section III.C).

One input, the error ``e = -xs'`` (m/s, regulation to ``r = 0``), one output, the commanded
force (N).  Seven input sets NLE ... PLE, seven output sets NLF ... PLF, rule ``i``: input set
``i`` -> output set ``i`` with equal weights (Table 4).  Defuzzification is the thesis's eq. (20),
the *sum of clipped areas*::

    F = sum_i g_i A_i / sum_i A_i

with ``A_i`` the area of output set ``i`` clipped at the firing strength ``h_i`` of input set
``i`` and ``g_i`` the centroid of that clipped area.  Areas and centroids are computed exactly
(piecewise-linear sets give trapezoids), no sampling.

Sets are triangles, the two end sets shoulders.  Centers and half-widths are given as
fractions of the domain half-widths, so changing a domain scales its sets.  An input end
shoulder holds membership 1 out to +-infinity; an output end shoulder is flat out to the
domain edge (the actuator's force range).  The PSF's right foot is moved out by
``psf_widening`` (the thesis's asymmetry, which lifts the force for ``0 < e < 0.4`` m/s, the
"hump" of Fig. 16; for ``e <= 0`` and for ``e`` beyond PSE's support the curve is unchanged).

No-firing convention: if a user's sets leave a gap where no rule fires, the force there is the
limit of eq. (20) at the nearest edge of the union of input supports (approached from inside):
as ``h -> 0`` a clipped set becomes a rectangle over its base, so the limit is the
base-midpoint of the output set(s) whose input set ends there, weighted by slope x base length.
The force is therefore defined and finite for every real ``e`` (and +-inf); NaN gives NaN.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..loopform import MEAS_SPRUNG_VEL, N_MEAS, N_OUT, STAGE_TABLE, LoopForm
from ..plant import QuarterCar
from ..validation import check_range

INPUT_NAMES = ("NLE", "NME", "NSE", "ESE", "PSE", "PME", "PLE")
OUTPUT_NAMES = ("NLF", "NMF", "NSF", "ESF", "PSF", "PMF", "PLF")
N_SETS = 7
PSF_INDEX = 4

#: Default table size: error grid step 1.6 m/s / 1600 = 1 mm/s; the 0.1 m/s breakpoints of
#: the default input sets fall on grid nodes, so the kinks are exact (error < 0.01 N, tested).
DEFAULT_TABLE_POINTS = 1601


def _trap_clip(left, p1, p2, right, h):
    """Area and centroid of trapezoid ``(left, p1, p2, right)`` (unit height) clipped at height
    ``h``.

    All arguments broadcast.  Where ``h == 0`` the area is 0 and the centroid is the limit
    ``h -> 0``, the base midpoint ``(left + right) / 2``.
    """
    x1 = left + h * (p1 - left)
    x2 = right - h * (right - p2)
    a_rise = 0.5 * h * (x1 - left)
    a_flat = h * (x2 - x1)
    a_fall = 0.5 * h * (right - x2)
    area = a_rise + a_flat + a_fall
    moment = (a_rise * (left + 2.0 * (x1 - left) / 3.0) + a_flat * 0.5 * (x1 + x2)
              + a_fall * (x2 + (right - x2) / 3.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        cen = np.where(area > 0, moment / np.where(area > 0, area, 1.0), 0.5 * (left + right))
    return area, cen


@dataclass(frozen=True)
class FuzzyInference:
    """One evaluation of the controller, for Figs. 18-19.

    ``firing`` are the input memberships ``h_i`` (the clip heights), ``areas`` the clipped
    output areas ``A_i`` (N x membership), ``centroids_n`` their centroids ``g_i`` (N; for a
    rule that does not fire, the h -> 0 limit, the base midpoint), ``force_n`` eq. (20).
    """

    error_m_s: float
    firing: np.ndarray
    areas: np.ndarray
    centroids_n: np.ndarray
    force_n: float
    input_names: tuple = INPUT_NAMES
    output_names: tuple = OUTPUT_NAMES

    @property
    def fired(self) -> tuple:
        """Names of the input sets with nonzero membership."""
        return tuple(n for n, h in zip(self.input_names, self.firing, strict=True) if h > 0)


def _tuple7(name, value, low, high, low_open=False):
    vals = tuple(value)
    if len(vals) != N_SETS:
        raise ValueError(f"{name} must have {N_SETS} entries, got {len(vals)}")
    return tuple(check_range(f"{name}[{i}]", v, low, high, low_open=low_open)
                 for i, v in enumerate(vals))


@dataclass(frozen=True)
class Fuzzy:
    """Mamdani fuzzy controller, thesis Section III.C; defaults reproduce Figs. 16, 18, 19.

    Parameters
    ----------
    in_domain_m_s : float
        Input (error) domain half-width, m/s (thesis: 0.8).
    out_domain_n : float
        Output (force) domain half-width, N (thesis: 30).
    in_centers, in_half_widths : 7-tuples of float
        Input set peaks and half-widths (foot distance from the peak), as fractions of
        ``in_domain_m_s``, ordered NLE ... PLE.  Ends are shoulders (1 beyond the peak).
    out_centers, out_half_widths : 7-tuples of float
        Output set peaks and half-widths as fractions of ``out_domain_n``, NLF ... PLF.  End
        shoulders are flat from the peak out to the domain edge.
    psf_widening : float
        Extra right half-width of PSF, fraction of ``out_domain_n`` (0 = symmetric controller).

    The defaults were fitted (the NMF/PMF peak, then the widening; rerun by
    ``qcar_web.report.fit_fuzzy_defaults``) so that eq. (20) gives F(-0.1 m/s) = -4.04 N,
    only NSE and NME firing, and F(+0.1 m/s) = +8.01 N.
    """

    key: ClassVar[str] = "fuzzy"
    label: ClassVar[str] = "Fuzzy (Mamdani, asymmetric)"

    in_domain_m_s: float = 0.8
    out_domain_n: float = 30.0
    in_centers: tuple = (-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0)
    in_half_widths: tuple = (0.5, 0.4375, 0.25, 0.125, 0.25, 0.4375, 0.5)
    out_centers: tuple = (-1.0, -0.233, -0.1, 0.0, 0.1, 0.233, 1.0)
    out_half_widths: tuple = (0.767, 0.1, 0.1, 0.1, 0.1, 0.1, 0.767)
    psf_widening: float = 0.439

    def __post_init__(self):
        check_range("in_domain_m_s (m/s)", self.in_domain_m_s, 0.0, 100.0, low_open=True)
        check_range("out_domain_n (N)", self.out_domain_n, 0.0, 1e5, low_open=True)
        ic = _tuple7("in_centers", self.in_centers, -10.0, 10.0)
        iw = _tuple7("in_half_widths", self.in_half_widths, 0.0, 20.0, low_open=True)
        oc = _tuple7("out_centers", self.out_centers, -1.0, 1.0)
        ow = _tuple7("out_half_widths", self.out_half_widths, 0.0, 2.0, low_open=True)
        pw = check_range("psf_widening", self.psf_widening, 0.0, 2.0)
        for name, c in (("in_centers", ic), ("out_centers", oc)):
            for i in range(N_SETS - 1):
                if not c[i] < c[i + 1]:
                    raise ValueError(f"{name} must be strictly increasing, but entry {i} = "
                                     f"{c[i]!r} >= entry {i + 1} = {c[i + 1]!r}")
        # Interior output sets must stay inside the force domain (the actuator's range).
        for i in range(1, N_SETS - 1):
            right = ow[i] + (pw if i == PSF_INDEX else 0.0)
            check_range(f"out_centers[{i}] - out_half_widths[{i}]", oc[i] - ow[i], -1.0, 1.0)
            check_range(f"out_centers[{i}] + right half-width of {OUTPUT_NAMES[i]}",
                        oc[i] + right, -1.0, 1.0)
        for name, v in (("in_centers", ic), ("in_half_widths", iw), ("out_centers", oc),
                        ("out_half_widths", ow)):
            object.__setattr__(self, name, v)
        object.__setattr__(self, "psf_widening", pw)

    # --- set geometry -------------------------------------------------------------------
    @property
    def input_breakpoints_m_s(self) -> np.ndarray:
        """(7, 3) ``[left foot, peak, right foot]`` of each input set, m/s (+-inf at the ends)."""
        c = np.asarray(self.in_centers) * self.in_domain_m_s
        w = np.asarray(self.in_half_widths) * self.in_domain_m_s
        bp = np.stack([c - w, c, c + w], axis=1)
        bp[0, 0] = -np.inf
        bp[-1, 2] = np.inf
        return bp

    @property
    def output_breakpoints_n(self) -> np.ndarray:
        """(7, 4) trapezoids ``[left, p1, p2, right]`` of the output sets, N (PSF widened)."""
        d = self.out_domain_n
        c = np.asarray(self.out_centers) * d
        w = np.asarray(self.out_half_widths) * d
        wr = w.copy()
        wr[PSF_INDEX] += self.psf_widening * d
        bp = np.stack([c - w, c, c, c + wr], axis=1)
        bp[0, :2] = -d          # NLF: flat from the domain edge to its peak
        bp[0, 3] = max(c[0] + w[0], -d + 1e-12 * d)
        bp[-1, 2:] = d          # PLF: flat from its peak to the domain edge
        bp[-1, 0] = min(c[-1] - w[-1], d - 1e-12 * d)
        return bp

    def memberships(self, e) -> np.ndarray:
        """Input memberships ``(7, ...)`` (firing strengths) at error(s) ``e``, m/s."""
        e = np.asarray(e, dtype=float)
        bp = self.input_breakpoints_m_s
        out = np.empty((N_SETS, *e.shape))
        for i, (a, c, b) in enumerate(bp):
            rise = np.ones_like(e) if i == 0 else (e - a) / (c - a)
            fall = np.ones_like(e) if i == N_SETS - 1 else (b - e) / (b - c)
            out[i] = np.clip(np.minimum(rise, fall), 0.0, 1.0)
        return out

    def _output_membership(self, y) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        out = np.empty((N_SETS, *y.shape))
        for i, (left, p1, p2, right) in enumerate(self.output_breakpoints_n):
            with np.errstate(invalid="ignore", divide="ignore"):
                rise = (np.where(y >= p1, 1.0, (y - left) / (p1 - left)) if p1 > left
                        else np.ones_like(y))
                fall = (np.where(y <= p2, 1.0, (right - y) / (right - p2)) if right > p2
                        else np.ones_like(y))
            m = np.clip(np.minimum(rise, fall), 0.0, 1.0)
            out[i] = np.where((y >= left) & (y <= right), m, 0.0)
        return out

    # --- inference ----------------------------------------------------------------------
    def _clipped(self, h):
        bp = self.output_breakpoints_n
        shape = (N_SETS,) + (1,) * (h.ndim - 1)
        left, p1, p2, right = (bp[:, j].reshape(shape) for j in range(4))
        return _trap_clip(left, p1, p2, right, h)

    def _gap_force(self, e: np.ndarray) -> np.ndarray:
        """Eq. (20)'s limit at the nearest edge of the input supports (see module docstring)."""
        bp = self.input_breakpoints_m_s
        obp = self.output_breakpoints_n
        mid = 0.5 * (obp[:, 0] + obp[:, 3])
        base = obp[:, 3] - obp[:, 0]
        # Candidate edges: right feet (reached from the left, side -1) and left feet (+1).
        pos, idx, side = [], [], []
        for i in range(N_SETS):
            for j, sd in ((2, -1), (0, +1)):
                if np.isfinite(bp[i, j]):
                    pos.append(bp[i, j]), idx.append(i), side.append(sd)
        pos, idx, side = np.array(pos), np.array(idx), np.array(side)
        wt = base[idx] / np.abs(bp[idx, 1] - pos)      # slope x base length
        out = np.empty_like(e)
        for k, x in enumerate(e):
            facing = np.where(side < 0, pos <= x, pos >= x)
            dist = np.where(facing, np.abs(pos - x), np.inf)
            if not np.any(facing):      # only for NaN input
                out[k] = np.nan
                continue
            near = facing & (dist <= dist.min() + 1e-12 * self.in_domain_m_s)
            out[k] = np.sum(wt[near] * mid[idx[near]]) / np.sum(wt[near])
        return out

    def force(self, e):
        """Commanded force, N, at error(s) ``e = -xs'`` (m/s), eq. (20), exact; vectorized."""
        e = np.asarray(e, dtype=float)
        flat = e.reshape(-1)
        h = self.memberships(flat)
        area, cen = self._clipped(h)
        tot = area.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            f = (area * cen).sum(axis=0) / np.where(tot > 0, tot, 1.0)
        gap = ~(tot > 0)
        if np.any(gap):
            f = np.where(gap, 0.0, f)
            f[gap] = self._gap_force(flat[gap])
        return f.reshape(e.shape) if e.ndim else float(f[0])

    def inference(self, e: float) -> FuzzyInference:
        """Per-rule firing strengths, clipped areas, centroids and the force for one error."""
        e = check_range("error e (m/s)", e)
        h = self.memberships(np.array([e]))
        area, cen = self._clipped(h)
        return FuzzyInference(error_m_s=e, firing=h[:, 0], areas=area[:, 0],
                              centroids_n=cen[:, 0], force_n=float(self.force(e)))

    # --- plots and tables ---------------------------------------------------------------
    def input_sets(self, n: int = 401):
        """``(e grid over the input domain (m/s), (7, n) memberships, names)`` for Fig. 15a."""
        n = int(check_range("n", n, 2, 1e6))
        x = np.linspace(-self.in_domain_m_s, self.in_domain_m_s, n)
        return x, self.memberships(x), INPUT_NAMES

    def output_sets(self, n: int = 401):
        """``(force grid over the output domain (N), (7, n) memberships, names)`` for Fig. 15b."""
        n = int(check_range("n", n, 2, 1e6))
        y = np.linspace(-self.out_domain_n, self.out_domain_n, n)
        return y, self._output_membership(y), OUTPUT_NAMES

    def table(self, n_points: int = DEFAULT_TABLE_POINTS):
        """Uniform lookup table of :meth:`force` over the input domain: ``(x0, dx, y_n)``."""
        n = int(check_range("n_points", n_points, 2, 1e6))
        x = np.linspace(-self.in_domain_m_s, self.in_domain_m_s, n)
        return float(x[0]), float(x[1] - x[0]), self.force(x)

    def table_max_error_n(self, n_points: int = DEFAULT_TABLE_POINTS, refine: int = 20) -> float:
        """Largest |linear-interpolated table - force|, N, on a ``refine``-times finer grid
        (plus every input breakpoint), over the input domain and 10 % beyond it (held ends)."""
        x0, dx, y = self.table(n_points)
        d = self.in_domain_m_s
        fine = np.linspace(-1.1 * d, 1.1 * d, int(1.1 * (n_points - 1) * refine) + 1)
        bp = self.input_breakpoints_m_s
        bp = bp[np.isfinite(bp) & (np.abs(bp) <= 1.1 * d)]
        fine = np.union1d(fine, bp)
        grid = x0 + dx * np.arange(y.size)
        approx = np.interp(fine, grid, y)
        return float(np.max(np.abs(approx - self.force(fine))))

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """Static table controller: ``v[0] = e = -xs'``, ``u = table(v[0])``."""
        dt_s = check_range("dt_s (s)", dt_s, 0.0, 1.0, low_open=True)
        x0, dx, y = self.table()
        dc = np.zeros((N_OUT, N_MEAS))
        dc[0, MEAS_SPRUNG_VEL] = -1.0
        return LoopForm(ac=np.zeros((0, 0)), bc=np.zeros((0, N_MEAS)), bu=np.zeros(0),
                        cc=np.zeros((N_OUT, 0)), dc=dc, dt_s=dt_s, stage=STAGE_TABLE,
                        table_x0=x0, table_dx=dx, table_y_n=y)
