"""Mamdani fuzzy velocity controller with an asymmetric (widened) PSF (thesis Section III.C).

One input, the error ``e = -xs'`` (m/s, regulation to ``r = 0``), one output, the commanded
force (N).  The system is data: input sets, output sets (each a :class:`FuzzySet`: a name, a
shape ``"tri"``/``"trap"`` and its breakpoints in SI units) and a rule table
(:class:`FuzzyRule`: input set -> output set, with a weight).  The default is the thesis's:
seven input sets NLE ... PLE, seven output sets NLF ... PLF, rule ``i``: input set ``i`` ->
output set ``i`` with equal weights (Table 4).  :meth:`Fuzzy.from_knobs` builds such a system
from the scaling knobs the dashboard offered first (domains, centres and half-widths as
fractions of the domains, the PSF widening).

Inference is Mamdani with min implication (each rule's output set clipped at its firing
strength ``h_r = weight_r * mu_in(e)``) and the thesis's eq. (20), the *sum of clipped areas*::

    F = sum_r g_r A_r / sum_r A_r

with ``A_r`` the area of rule ``r``'s clipped output set and ``g_r`` its centroid.  That is the
centroid of the *sum* of the clipped sets (the Fuzzy Logic Toolbox's ``AggMethod='sum'``), not of
their maximum (its default ``'max'``): the two differ wherever two clipped sets overlap.
Areas and centroids are computed exactly (piecewise-linear sets give trapezoids), no sampling.

The input is clipped to the input range ``[-in_domain_m_s, in_domain_m_s]`` (as the Toolbox
does), so an end set whose flat top reaches the range edge acts as a shoulder out to
+-infinity; the kernel's table holds its end values the same way.  Output sets lie inside the
force range.  A valid system fires at least one rule everywhere in the input range, so the
force is defined and finite for every real ``e`` (and +-inf); NaN gives NaN.
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..loopform import MEAS_SPRUNG_VEL, N_MEAS, N_OUT, STAGE_TABLE, LoopForm
from ..plant import QuarterCar
from ..validation import check_choice, check_range

INPUT_NAMES = ("NLE", "NME", "NSE", "ESE", "PSE", "PME", "PLE")
OUTPUT_NAMES = ("NLF", "NMF", "NSF", "ESF", "PSF", "PMF", "PLF")
N_SETS = 7
PSF_INDEX = 4
#: Set shapes and their number of breakpoints (the Toolbox's trimf / trapmf).
SHAPES = {"tri": 3, "trap": 4}
#: Most sets per variable and most rules a system may hold (bounded work per design).
MAX_SETS = 15
MAX_RULES = 40
#: A set's name: a letter, then letters, digits or '_', at most 12 characters.
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,11}$")

#: Default table size: error grid step 1.6 m/s / 1600 = 1 mm/s; the 0.1 m/s breakpoints of
#: the default input sets fall on grid nodes, so the kinks are exact (error < 0.01 N, tested).
DEFAULT_TABLE_POINTS = 1601


@dataclass(frozen=True)
class FuzzySet:
    """One membership function: ``name``, ``shape`` (``"tri"``: ``(a, b, c)``, peak at ``b``;
    ``"trap"``: ``(a, b, c, d)``, flat top from ``b`` to ``c``) and its ``points`` in the
    variable's unit (m/s for an input set, N for an output set), ``a <= b (<= c) <= last``.

    Equal neighbouring points make a vertical side (membership 1 at the point itself, as the
    Toolbox's trimf/trapmf).  Checked by :class:`Fuzzy` (which knows the variable).
    """

    name: str
    shape: str
    points: tuple

    @property
    def trapezoid(self) -> tuple:
        """``(a, b, c, d)``; a triangle is the trapezoid with ``b == c``."""
        p = self.points
        return (p[0], p[1], p[1], p[2]) if self.shape == "tri" else tuple(p)


@dataclass(frozen=True)
class FuzzyRule:
    """``IF e IS input THEN F IS output`` with ``weight`` in (0, 1] (Table 4: all 1)."""

    input: str
    output: str
    weight: float = 1.0


def _mu(x, a, b, c, d):
    """Trapezoid ``(a, b, c, d)`` membership at ``x`` (vectorized); NaN stays NaN."""
    with np.errstate(invalid="ignore", divide="ignore"):
        rise = (np.where(x >= b, 1.0, (x - a) / (b - a)) if b > a
                else np.where(x >= a, 1.0, np.where(x < a, 0.0, x)))
        fall = (np.where(x <= c, 1.0, (d - x) / (d - c)) if d > c
                else np.where(x <= d, 1.0, np.where(x > d, 0.0, x)))
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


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
    """One evaluation of the controller, for Figs. 18-19 and the rule viewer.

    Per rule (in :attr:`Fuzzy.rules` order): ``firing`` the strengths ``h_r`` (the clip
    heights), ``areas`` the clipped output areas ``A_r`` (N x membership), ``centroids_n``
    their centroids ``g_r`` (N; for a rule that does not fire, the h -> 0 limit, the base
    midpoint); ``force_n`` eq. (20).  ``input_names``/``output_names`` name each rule's sets.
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
        """Names of the input sets of the rules that fire (nonzero strength), each once."""
        return tuple(dict.fromkeys(n for n, h in zip(self.input_names, self.firing, strict=True)
                                   if h > 0))


def _tuple7(name, value, low, high, low_open=False):
    vals = tuple(value)
    if len(vals) != N_SETS:
        raise ValueError(f"{name} must have {N_SETS} entries, got {len(vals)}")
    return tuple(check_range(f"{name}[{i}]", v, low, high, low_open=low_open)
                 for i, v in enumerate(vals))


#: The thesis's knobs (fractions of the domains; fitted to F(-0.1) = -4.04 N, F(+0.1) = 8.01 N
#: by ``qcar_web.report.fit_fuzzy_defaults``).
KNOB_DEFAULTS = dict(in_domain_m_s=0.8, out_domain_n=30.0,
                     in_centers=(-1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0),
                     in_half_widths=(0.5, 0.4375, 0.25, 0.125, 0.25, 0.4375, 0.5),
                     out_centers=(-1.0, -0.233, -0.1, 0.0, 0.1, 0.233, 1.0),
                     out_half_widths=(0.767, 0.1, 0.1, 0.1, 0.1, 0.1, 0.767),
                     psf_widening=0.439)


def knob_sets(in_domain_m_s=0.8, out_domain_n=30.0, in_centers=KNOB_DEFAULTS["in_centers"],
              in_half_widths=KNOB_DEFAULTS["in_half_widths"],
              out_centers=KNOB_DEFAULTS["out_centers"],
              out_half_widths=KNOB_DEFAULTS["out_half_widths"], psf_widening=0.439) -> dict:
    """The seven-set system the scaling knobs describe, as :class:`Fuzzy` keyword arguments.

    ``in_centers``/``in_half_widths``: input set peaks and half-widths (foot distance from the
    peak) as fractions of ``in_domain_m_s``; the end sets are shoulders (flat from the range
    edge to their peak).  ``out_centers``/``out_half_widths``: the same for the output sets and
    ``out_domain_n``; the end sets are flat from the range edge to their peak.
    ``psf_widening``: extra right half-width of PSF, fraction of ``out_domain_n`` (0 = the
    symmetric controller).  Rules: Table 4 (set ``i`` -> set ``i``).
    """
    di = check_range("in_domain_m_s (m/s)", in_domain_m_s, 0.0, 100.0, low_open=True)
    d = check_range("out_domain_n (N)", out_domain_n, 0.0, 1e5, low_open=True)
    ic = _tuple7("in_centers", in_centers, -10.0, 10.0)
    iw = _tuple7("in_half_widths", in_half_widths, 0.0, 20.0, low_open=True)
    oc = _tuple7("out_centers", out_centers, -1.0, 1.0)
    ow = _tuple7("out_half_widths", out_half_widths, 0.0, 2.0, low_open=True)
    pw = check_range("psf_widening", psf_widening, 0.0, 2.0)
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
    c = np.asarray(ic) * di
    w = np.asarray(iw) * di
    left, right = c - w, c + w
    inputs = [FuzzySet(INPUT_NAMES[0], "trap", (*(float(min(-di, c[0])),) * 2, float(c[0]),
                                                 float(right[0])))]
    inputs += [FuzzySet(INPUT_NAMES[i], "tri", (float(left[i]), float(c[i]), float(right[i])))
               for i in range(1, N_SETS - 1)]
    inputs.append(FuzzySet(INPUT_NAMES[-1], "trap", (float(left[-1]), float(c[-1]),
                                                      *(float(max(di, c[-1])),) * 2)))
    c = np.asarray(oc) * d
    w = np.asarray(ow) * d
    wr = w.copy()
    wr[PSF_INDEX] += pw * d
    outputs = [FuzzySet(OUTPUT_NAMES[0], "trap",
                        (-d, -d, float(c[0]), float(max(c[0] + w[0], -d + 1e-12 * d))))]
    outputs += [FuzzySet(OUTPUT_NAMES[i], "tri", (float(c[i] - w[i]), float(c[i]),
                                                  float(c[i] + wr[i])))
                for i in range(1, N_SETS - 1)]
    outputs.append(FuzzySet(OUTPUT_NAMES[-1], "trap",
                            (float(min(c[-1] - w[-1], d - 1e-12 * d)), float(c[-1]), d, d)))
    rules = tuple(FuzzyRule(a, b) for a, b in zip(INPUT_NAMES, OUTPUT_NAMES, strict=True))
    return dict(in_domain_m_s=di, out_domain_n=d, inputs=tuple(inputs), outputs=tuple(outputs),
                rules=rules)


_DEFAULT = knob_sets()


def _check_sets(kind: str, sets, unit: str) -> tuple:
    """Validated :class:`FuzzySet` tuple of one variable (``kind``: "input"/"output")."""
    sets = tuple(sets)
    if not 1 <= len(sets) <= MAX_SETS:
        raise ValueError(f"the {kind} needs 1 to {MAX_SETS} sets, got {len(sets)}")
    out, seen = [], set()
    for k, s in enumerate(sets):
        if not isinstance(s, FuzzySet):
            raise ValueError(f"{kind} set {k + 1} is not a FuzzySet")
        if not isinstance(s.name, str) or not NAME_RE.match(s.name):
            raise ValueError(f"{kind} set {k + 1}: name {str(s.name)[:20]!r} must be a letter "
                             "then up to 11 letters, digits or '_'")
        if s.name in seen:
            raise ValueError(f"{kind} set {s.name}: the name is used twice")
        seen.add(s.name)
        check_choice(f"{kind} set {s.name}: shape", s.shape, tuple(SHAPES))
        pts = tuple(s.points) if isinstance(s.points, (tuple, list)) else ()
        if len(pts) != SHAPES[s.shape]:
            raise ValueError(f"{kind} set {s.name}: a {s.shape} has {SHAPES[s.shape]} "
                             f"breakpoints, got {len(pts)}")
        pts = tuple(check_range(f"{kind} set {s.name}: breakpoint {j + 1} ({unit})", p)
                    for j, p in enumerate(pts))
        if any(pts[j] > pts[j + 1] for j in range(len(pts) - 1)):
            raise ValueError(f"{kind} set {s.name}: breakpoints out of order "
                             f"({', '.join(f'{p:g}' for p in pts)}); they must not decrease")
        if not pts[0] < pts[-1]:
            raise ValueError(f"{kind} set {s.name}: its base has zero width ({pts[0]:g} {unit})")
        out.append(FuzzySet(s.name, s.shape, pts))
    return tuple(out)


@dataclass(frozen=True)
class Fuzzy:
    """Mamdani fuzzy controller, thesis Section III.C; defaults reproduce Figs. 16, 18, 19.

    Parameters
    ----------
    in_domain_m_s : float
        Input (error) range half-width, m/s (thesis: 0.8): the input is clipped to
        ``[-in_domain_m_s, in_domain_m_s]``, the kernel's table spans it.
    out_domain_n : float
        Output (force) range half-width, N (thesis: 30); every output set lies inside it.
    inputs, outputs : tuples of :class:`FuzzySet`
        The input sets (breakpoints in m/s) and output sets (N).
    rules : tuple of :class:`FuzzyRule`
        Input set name -> output set name, with a weight.

    The default is :func:`knob_sets` at :data:`KNOB_DEFAULTS`: eq. (20) gives
    F(-0.1 m/s) = -4.04 N, only NSE and NME firing, and F(+0.1 m/s) = +8.01 N.
    ``ValueError`` names the bad set or rule: breakpoints out of order, a set outside the
    force range, a rule naming an unknown set, or an input range that some stretch of no
    rule covers.
    """

    key: ClassVar[str] = "fuzzy"
    label: ClassVar[str] = "Fuzzy (Mamdani, asymmetric)"

    in_domain_m_s: float = _DEFAULT["in_domain_m_s"]
    out_domain_n: float = _DEFAULT["out_domain_n"]
    inputs: tuple = _DEFAULT["inputs"]
    outputs: tuple = _DEFAULT["outputs"]
    rules: tuple = _DEFAULT["rules"]

    def __post_init__(self):
        di = check_range("in_domain_m_s (m/s)", self.in_domain_m_s, 0.0, 100.0, low_open=True)
        d = check_range("out_domain_n (N)", self.out_domain_n, 0.0, 1e5, low_open=True)
        inputs = _check_sets("input", self.inputs, "m/s")
        outputs = _check_sets("output", self.outputs, "N")
        tol = 1e-9 * d
        for s in outputs:
            for p in s.points:
                if not -d - tol <= p <= d + tol:
                    raise ValueError(f"output set {s.name}: breakpoint {p:g} N is outside the "
                                     f"force range [{-d:g}, {d:g}] N")
        rules = tuple(self.rules)
        if not 1 <= len(rules) <= MAX_RULES:
            raise ValueError(f"the rule table needs 1 to {MAX_RULES} rules, got {len(rules)}")
        in_names = {s.name for s in inputs}
        out_names = {s.name for s in outputs}
        checked = []
        for k, r in enumerate(rules):
            if not isinstance(r, FuzzyRule):
                raise ValueError(f"rule {k + 1} is not a FuzzyRule")
            what = f"rule {k + 1} ({str(r.input)[:12]} -> {str(r.output)[:12]})"
            if r.input not in in_names:
                raise ValueError(f"{what}: no input set named {str(r.input)[:12]!r}")
            if r.output not in out_names:
                raise ValueError(f"{what}: no output set named {str(r.output)[:12]!r}")
            w = check_range(f"{what}: weight", r.weight, 0.0, 1.0, low_open=True)
            checked.append(FuzzyRule(r.input, r.output, w))
        for name, v in (("in_domain_m_s", di), ("out_domain_n", d), ("inputs", inputs),
                        ("outputs", outputs), ("rules", tuple(checked))):
            object.__setattr__(self, name, v)
        self._check_coverage()

    # --- construction -------------------------------------------------------------------
    @classmethod
    def from_knobs(cls, **knobs) -> Fuzzy:
        """The seven-set system of the scaling knobs (:func:`knob_sets`'s arguments)."""
        return cls(**knob_sets(**knobs))

    def replaced(self, **changes) -> Fuzzy:
        """A copy with fields changed; a new ``in_domain_m_s``/``out_domain_n`` scales that
        variable's sets with it (as the knobs' fractions did), so a study of a domain sweeps
        the same design stretched."""
        sets = {}
        for dom, name in (("in_domain_m_s", "inputs"), ("out_domain_n", "outputs")):
            if dom in changes and name not in changes:
                new = check_range(dom, changes[dom], 0.0, 1e5, low_open=True)
                k = new / getattr(self, dom)
                sets[name] = tuple(FuzzySet(s.name, s.shape, tuple(p * k for p in s.points))
                                   for s in getattr(self, name))
        return dataclasses.replace(self, **changes, **sets)

    # --- set geometry -------------------------------------------------------------------
    @property
    def input_names(self) -> tuple:
        return tuple(s.name for s in self.inputs)

    @property
    def output_names(self) -> tuple:
        return tuple(s.name for s in self.outputs)

    @property
    def input_breakpoints_m_s(self) -> np.ndarray:
        """(n_inputs, 4) trapezoids ``[a, b, c, d]`` of the input sets, m/s."""
        return np.array([s.trapezoid for s in self.inputs], dtype=float)

    @property
    def output_breakpoints_n(self) -> np.ndarray:
        """(n_outputs, 4) trapezoids ``[a, b, c, d]`` of the output sets, N."""
        return np.array([s.trapezoid for s in self.outputs], dtype=float)

    def _clip_input(self, e):
        return np.clip(np.asarray(e, dtype=float), -self.in_domain_m_s, self.in_domain_m_s)

    def memberships(self, e) -> np.ndarray:
        """Input memberships ``(n_inputs, ...)`` at error(s) ``e``, m/s (clipped to the range)."""
        e = self._clip_input(e)
        return np.stack([_mu(e, *s.trapezoid) for s in self.inputs])

    def output_memberships(self, y) -> np.ndarray:
        """Output set memberships ``(n_outputs, ...)`` at force(s) ``y``, N (0 outside a set)."""
        y = np.asarray(y, dtype=float)
        return np.stack([np.where((y >= s.trapezoid[0]) & (y <= s.trapezoid[3]),
                                  _mu(y, *s.trapezoid), 0.0) for s in self.outputs])

    def rule_strengths(self, e) -> np.ndarray:
        """Firing strengths ``(n_rules, ...)``: weight x membership of each rule's input set."""
        mu = self.memberships(e)
        idx = {n: i for i, n in enumerate(self.input_names)}
        return np.stack([r.weight * mu[idx[r.input]] for r in self.rules])

    def _check_coverage(self):
        """``ValueError`` naming the stretch of the input range where no rule fires."""
        di = self.in_domain_m_s
        used = {r.input for r in self.rules}
        pts = {-di, di}
        for s in self.inputs:
            pts.update(p for p in s.points if -di <= p <= di)
        pts = np.array(sorted(pts))
        cand = np.union1d(pts, 0.5 * (pts[1:] + pts[:-1]))
        h = self.rule_strengths(cand).sum(axis=0)
        bad = np.flatnonzero(~(h > 0))
        if bad.size == 0:
            return
        run = bad[: np.argmax(np.diff(np.append(bad, bad[-1] + 2)) > 1) + 1]
        lo, hi = cand[run[0]], cand[run[-1]]
        used_sets = [s for s in self.inputs if s.name in used]
        ends = [s for s in used_sets if s.points[-1] <= lo]
        starts = [s for s in used_sets if s.points[0] >= hi]
        where = f"at e = {lo:g} m/s" if lo == hi else f"between e = {lo:g} and {hi:g} m/s"
        near = []
        if ends:
            near.append(f"after {max(ends, key=lambda s: s.points[-1]).name}")
        if starts:
            near.append(f"before {min(starts, key=lambda s: s.points[0]).name}")
        raise ValueError(f"the input range is not covered {where}"
                         + (f" ({', '.join(near)})" if near else "")
                         + ": no rule fires there; widen or move a set")

    # --- inference ----------------------------------------------------------------------
    def _clipped(self, h):
        idx = {n: i for i, n in enumerate(self.output_names)}
        bp = np.array([self.outputs[idx[r.output]].trapezoid for r in self.rules], dtype=float)
        shape = (len(self.rules),) + (1,) * (h.ndim - 1)
        left, p1, p2, right = (bp[:, j].reshape(shape) for j in range(4))
        return _trap_clip(left, p1, p2, right, h)

    def force(self, e):
        """Commanded force, N, at error(s) ``e = -xs'`` (m/s), eq. (20), exact; vectorized."""
        e = np.asarray(e, dtype=float)
        flat = e.reshape(-1)
        h = self.rule_strengths(flat)
        area, cen = self._clipped(h)
        tot = area.sum(axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            f = (area * cen).sum(axis=0) / tot
        return f.reshape(e.shape) if e.ndim else float(f[0])

    def inference(self, e: float) -> FuzzyInference:
        """Per-rule firing strengths, clipped areas, centroids and the force for one error."""
        e = check_range("error e (m/s)", e)
        h = self.rule_strengths(np.array([e]))
        area, cen = self._clipped(h)
        return FuzzyInference(error_m_s=e, firing=h[:, 0], areas=area[:, 0],
                              centroids_n=cen[:, 0], force_n=float(self.force(e)),
                              input_names=tuple(r.input for r in self.rules),
                              output_names=tuple(r.output for r in self.rules))

    # --- plots and tables ---------------------------------------------------------------
    def input_sets(self, n: int = 401):
        """``(e grid over the input range (m/s), (n_inputs, n) memberships, names)``."""
        n = int(check_range("n", n, 2, 1e6))
        x = np.linspace(-self.in_domain_m_s, self.in_domain_m_s, n)
        return x, self.memberships(x), self.input_names

    def output_sets(self, n: int = 401):
        """``(force grid over the output range (N), (n_outputs, n) memberships, names)``."""
        n = int(check_range("n", n, 2, 1e6))
        y = np.linspace(-self.out_domain_n, self.out_domain_n, n)
        return y, self.output_memberships(y), self.output_names

    def table(self, n_points: int = DEFAULT_TABLE_POINTS):
        """Uniform lookup table of :meth:`force` over the input range: ``(x0, dx, y_n)``."""
        n = int(check_range("n_points", n_points, 2, 1e6))
        x = np.linspace(-self.in_domain_m_s, self.in_domain_m_s, n)
        return float(x[0]), float(x[1] - x[0]), self.force(x)

    def table_max_error_n(self, n_points: int = DEFAULT_TABLE_POINTS, refine: int = 20) -> float:
        """Largest |linear-interpolated table - force|, N, on a ``refine``-times finer grid
        (plus every input breakpoint), over the input range and 10 % beyond it (held ends)."""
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
