"""The sampled controller in Q-format integers, for a board without a floating-point unit:
:func:`c_source_fixed`.

The same :class:`~qcar_web.loopform.LoopForm` as :func:`qcar_web.export.c_source`, the same
interface (``qcar_controller.h``: ``qcar_init``, ``qcar_output``, ``qcar_update``,
``qcar_step``), computed in 32-bit signed integers:

- every signal (the four measurements, each controller state, the pre-outputs v0 and v1,
  the force) is a Q-format word of 32 bits whose fraction length is chosen from its range in
  a bed run of the design (:func:`signal_ranges`) with :data:`HEADROOM` to spare;
- every coefficient is a 32-bit word with the fraction length that fits its magnitude
  (31 significant bits);
- a product is 64 bits, shifted (rounding) to its sum's format; sums are 64-bit and saturate
  to 32 bits, counted (``qcar_saturated()``: whether a value saturated since the last call).

The measurements arrive and the force leaves as doubles at the boundary (the loop protocol's
fields): the only floating-point operations are those two conversions, which on a board
become the converters' scaling.  Right shifts of negative values are arithmetic (every C99
compiler for a board does so; the standard leaves it to the implementation).
"""
from __future__ import annotations

import math

import numpy as np

from ..loopform import (
    GUARD_BOUNDARY,
    GUARD_DEADBAND,
    N_MEAS,
    STAGE_LINEAR,
    STAGE_SWITCH,
    STAGE_TABLE,
    LoopForm,
)
from ..plant import QuarterCar
from ..simulation import simulate
from ..validation import check_range
from .csource import HEADER, MEAS_DOC, SOURCE, header_declarations, interface_definitions

#: A signal's word holds this many times the largest value seen in the bed run.
HEADROOM = 4.0
#: Fraction bits of the table position and of the boundary layer's saturation.
POS_FRAC, SAT_FRAC = 16, 30
MAX_FRAC = 60


def q_frac(max_abs: float, headroom: float = HEADROOM) -> int:
    """Fraction length of a 32-bit signal whose magnitude reaches ``max_abs`` (a signal
    that stayed 0 in the run is given the range 1)."""
    r = (float(max_abs) if max_abs > 0 else 1.0) * headroom
    return int(min(MAX_FRAC, max(0, 31 - math.ceil(math.log2(r)))))


def coef_frac(c: float) -> int:
    """Fraction length of a 32-bit coefficient ``c`` (31 significant bits)."""
    c = abs(float(c))
    if c == 0.0:
        return 0
    f = 30 - math.floor(math.log2(c))
    if f < 0:
        raise ValueError(f"coefficient {c:g} is too large for a 32-bit fixed-point word")
    return min(MAX_FRAC, f)


def signal_ranges(controller, plant: QuarterCar, dt_s: float, loop: LoopForm) -> dict:
    """The largest magnitude of each signal in a 10 s bed run of the design (the float
    controller): ``{"meas": (4,), "xc": (nc,), "v0", "v1", "u"}``."""
    res = simulate(controller, plant=plant, dt_s=dt_s)
    m = res.measurements
    xc = res.controller_states
    v = xc @ loop.cc.T + m @ loop.dc.T if len(m) else np.zeros((0, 2))
    u = np.abs(res.force_command).max(initial=0.0)
    if loop.stage == STAGE_TABLE:
        u = max(u, float(np.abs(loop.table_y_n).max()))
    if loop.stage == STAGE_SWITCH:
        u = max(u, float(np.abs(v[:, 0]).max(initial=0.0)) + abs(loop.switch_gain_n))
    return {"meas": np.abs(m).max(axis=0) if len(m) else np.zeros(N_MEAS),
            "xc": np.abs(xc).max(axis=0) if len(xc) else np.zeros(loop.n_states),
            "v0": float(np.abs(v[:, 0]).max(initial=0.0)),
            "v1": float(np.abs(v[:, 1]).max(initial=0.0)),
            "u": float(u)}


def _q(x: float, f: int) -> int:
    v = round(float(x) * 2.0 ** f)
    return max(-(2 ** 31), min(2 ** 31 - 1, v))


def _pow2(f: int) -> str:
    return repr(float(2.0 ** f))


class _Gen:
    def __init__(self):
        self.defs: list[str] = []

    def coef(self, name: str, value: float, doc: str) -> tuple[str, int]:
        value = float(value)
        f = coef_frac(value)
        q = _q(value, f)
        self.defs.append(f"#define {name} ((int32_t){q})  /* {value!r} = {q} / 2^{f} (Q.{f}); "
                         f"{doc} */")
        return name, f


def _term(coef: str, fc: int, sig: str, fs: int, fout: int) -> str:
    """``coef * sig`` (formats Q.fc, Q.fs) shifted to Q.fout, as a 64-bit term."""
    sh = fc + fs - fout
    return f"qshift((int64_t){coef} * (int64_t)({sig}), {sh})"


def _accumulate(var: str, terms: list[str]) -> list[str]:
    """C lines summing ``terms`` into the 64-bit ``var``, saturating at each step."""
    return [f"    int64_t {var} = 0;", *(f"    {var} = qadd({var}, {t});" for t in terms)]


def _state_update(loop: LoopForm, g: _Gen, names: tuple, fm: list, fx: list, fu: int
                  ) -> list[str]:
    """C lines of the state update ``next = bu u + ac xc + bc m`` in each state's format
    (``fm``, ``fx``, ``fu``: the measurements', states' and force's fractional bits); the
    coefficients are added to ``g``."""
    nc = loop.n_states
    update = []
    for r in range(nc):
        terms = []
        if loop.bu[r] != 0.0:
            c, fc = g.coef(f"QCAR_BU_{r}", loop.bu[r], f"state {r} per applied force")
            terms.append(_term(c, fc, "uq", fu, fx[r]))
        for j in range(nc):
            if loop.ac[r, j] != 0.0:
                c, fc = g.coef(f"QCAR_AC_{r}_{j}", loop.ac[r, j], f"state {r} per state {j}")
                terms.append(_term(c, fc, f"s->xc[{j}]", fx[j], fx[r]))
        for j in range(N_MEAS):
            if loop.bc[r, j] != 0.0:
                c, fc = g.coef(f"QCAR_BC_{r}_{j}", loop.bc[r, j], f"state {r} per meas[{j}]")
                terms.append(_term(c, fc, f"mq[{j}]", fm[j], fx[r]))
        update += [f"    {{  /* state {r}: {names[r]}, Q.{fx[r]} */"]
        update += ["    " + line for line in _accumulate("a", terms)]
        update += [f"        next[{r}] = qsat32(a);", "    }"]
    return update


def c_source_fixed(controller, plant: QuarterCar = QuarterCar(), dt_s: float = 1e-3,
                   ranges: dict | None = None) -> dict:
    """C99 of the sampled ``controller`` in Q-format integers (module docstring):
    ``{"qcar_controller.h": ..., "qcar_controller.c": ...}``.  ``ranges``: the signals'
    magnitudes (default :func:`signal_ranges` of a bed run)."""
    dt_s = check_range("dt_s (s)", dt_s, 1e-6, 1.0)
    loop: LoopForm = controller.loop(plant, dt_s)
    key = getattr(controller, "key", "controller")
    c_name = "".join(ch for ch in str(key) if ch.isalnum() or ch in "-_")[:23] or "controller"
    label = getattr(controller, "label", type(controller).__name__)
    rng = signal_ranges(controller, plant, dt_s, loop) if ranges is None else ranges
    nc = loop.n_states
    fm = [q_frac(r) for r in rng["meas"]]
    fx = [q_frac(r) for r in rng["xc"]]
    fv0, fv1, fu = q_frac(rng["v0"]), q_frac(rng["v1"]), q_frac(rng["u"])
    g = _Gen()
    names = tuple(loop.state_names) or tuple(f"state {i}" for i in range(nc))

    def linear(r: int, fout: int) -> list[str]:
        terms = []
        for j in range(nc):
            if loop.cc[r, j] != 0.0:
                c, fc = g.coef(f"QCAR_CC_{r}_{j}", loop.cc[r, j], f"v{r} per state {j}")
                terms.append(_term(c, fc, f"s->xc[{j}]", fx[j], fout))
        for j in range(N_MEAS):
            if loop.dc[r, j] != 0.0:
                c, fc = g.coef(f"QCAR_DC_{r}_{j}", loop.dc[r, j], f"v{r} per meas[{j}]")
                terms.append(_term(c, fc, f"mq[{j}]", fm[j], fout))
        return terms

    body = [*_accumulate("a0", linear(0, fv0)), "    const int32_t v0 = qsat32(a0);"]
    if loop.stage == STAGE_LINEAR:
        stage_doc = "linear: the force command is v0"
        body += [f"    return qtod(qsat32(qshift((int64_t)v0, {fv0 - fu})), {_pow2(-fu)});"]
    elif loop.stage == STAGE_TABLE:
        y = loop.table_y_n
        stage_doc = f"lookup table of v0 ({y.size} points, linear between, ends held)"
        x0 = _q(loop.table_x0, fv0)
        c, fc = g.coef("QCAR_TABLE_INV_DX", 1.0 / loop.table_dx, "1 / table step, s/m")
        table = ", ".join(str(_q(v, fu)) for v in y)
        g.defs.append(f"#define QCAR_TABLE_X0 ((int64_t){x0})  /* table start, Q.{fv0} */")
        g.defs.append(f"#define QCAR_TABLE_POINTS {y.size}")
        g.defs.append(f"static const int32_t QCAR_TABLE_FORCE[QCAR_TABLE_POINTS] = {{{table}}};"
                      f"  /* N, Q.{fu} */")
        body += [f"    const int64_t pos = qshift(((int64_t)v0 - QCAR_TABLE_X0) * {c}, "
                 f"{fv0 + fc - POS_FRAC});  /* Q.{POS_FRAC} */",
                 "    int64_t i0, fr;",
                 f"    if (pos <= 0) return qtod(QCAR_TABLE_FORCE[0], {_pow2(-fu)});",
                 f"    if (pos >= ((int64_t)(QCAR_TABLE_POINTS - 1) << {POS_FRAC})) "
                 f"return qtod(QCAR_TABLE_FORCE[QCAR_TABLE_POINTS - 1], {_pow2(-fu)});",
                 f"    i0 = pos >> {POS_FRAC};",
                 f"    fr = pos & ((1 << {POS_FRAC}) - 1);",
                 "    return qtod(qsat32(QCAR_TABLE_FORCE[i0] + qshift(fr * "
                 "((int64_t)QCAR_TABLE_FORCE[i0 + 1] - QCAR_TABLE_FORCE[i0]), "
                 f"{POS_FRAC})), {_pow2(-fu)});"]
    else:
        body += [*_accumulate("a1", linear(1, fv1)), "    const int32_t sw = qsat32(a1);"]
        gain = _q(loop.switch_gain_n, fu)
        eps = _q(loop.eps, fv1)
        g.defs.append(f"#define QCAR_SWITCH_GAIN ((int64_t){gain})  /* N, Q.{fu} */")
        g.defs.append(f"#define QCAR_GUARD_EPS ((int64_t){eps})  /* m/s, Q.{fv1} */")
        body.append(f"    const int64_t u0 = qshift((int64_t)v0, {fv0 - fu});")
        if loop.guard == GUARD_DEADBAND:
            stage_doc = "sliding mode, dead-band guard"
            body += [f"    if (sw > QCAR_GUARD_EPS) return qtod(qsat32(u0 - QCAR_SWITCH_GAIN), "
                     f"{_pow2(-fu)});",
                     f"    if (sw < -QCAR_GUARD_EPS) return qtod(qsat32(u0 + QCAR_SWITCH_GAIN), "
                     f"{_pow2(-fu)});",
                     "    return 0.0;"]
        elif loop.guard == GUARD_BOUNDARY and loop.eps > 0.0:
            stage_doc = "sliding mode, boundary layer"
            c, fc = g.coef("QCAR_INV_EPS", 1.0 / loop.eps, "1 / eps, s/m")
            one = 1 << SAT_FRAC
            body += [f"    int64_t sat = qshift((int64_t)sw * {c}, {fv1 + fc - SAT_FRAC});",
                     f"    if (sat > {one}) sat = {one};",
                     f"    if (sat < -{one}) sat = -{one};",
                     "    return qtod(qsat32(u0 - qshift(QCAR_SWITCH_GAIN * sat, "
                     f"{SAT_FRAC})), {_pow2(-fu)});"]
        else:
            stage_doc = "sliding mode, sign"
            body += [f"    if (sw > 0) return qtod(qsat32(u0 - QCAR_SWITCH_GAIN), {_pow2(-fu)});",
                     f"    if (sw < 0) return qtod(qsat32(u0 + QCAR_SWITCH_GAIN), {_pow2(-fu)});",
                     f"    return qtod(qsat32(u0), {_pow2(-fu)});"]
    update = _state_update(loop, g, names, fm, fx, fu)
    meas_doc = "\n".join(f" *   meas[{j}] = {sym:8s} {unit:4s} Q.{fm[j]}  "
                         f"(|max| {rng['meas'][j]:.3g} in the bed run)"
                         for j, (sym, unit, _) in enumerate(MEAS_DOC))
    state_doc = ("\n".join(f" *   xc[{j}] {names[j]}: Q.{fx[j]}  (|max| {rng['xc'][j]:.3g})"
                           for j in range(nc)) if nc else " *   (none: a static controller)")
    uses_state = nc > 0
    header = f"""/* qcar_controller.h: {label} ({key}) in fixed point (Q-format, 32-bit words,
 * 64-bit products and sums, saturating), sampled at {dt_s:g} s.  Generated by
 * qcar_web.export.fixedpoint.c_source_fixed from the design's LoopForm.  C99, no allocation,
 * no floating point but the conversions of the measurements in and the force out.
 *
 * Formats (Q.f: a value is the word / 2^f), each from the signal's range in a bed run of the
 * design times {HEADROOM:g}:
{meas_doc}
{state_doc}
 *   v0 Q.{fv0}, v1 Q.{fv1}, force Q.{fu}  (|max| {rng['v0']:.3g}, {rng['v1']:.3g}, {rng['u']:.3g})
 * Coefficients: each its own Q format, listed in qcar_controller.c.
 * Output stage: {stage_doc}.
 */
{header_declarations(nc, f"({float(dt_s)!r})", c_name, uses_state, fixed=True)}"""
    fm_list = ", ".join(_pow2(f) for f in fm)
    conv = ("    int32_t mq[QCAR_N_MEAS];\n    int i;\n"
            "    for (i = 0; i < QCAR_N_MEAS; ++i) mq[i] = qfromd(meas[i], MEAS_SCALE[i]);\n")
    out_unused = "" if uses_state else "    (void)s;\n"
    if uses_state:
        upd = ("    int32_t next[QCAR_N_STATES];\n" + conv
               + f"    const int32_t uq = qfromd(applied_n, {_pow2(fu)});\n"
               + ("" if np.any(loop.bu != 0.0) else "    (void)uq;\n")
               + "\n".join(update)
               + "\n    for (i = 0; i < QCAR_N_STATES; ++i) s->xc[i] = next[i];\n")
        init = "    int i;\n    for (i = 0; i < QCAR_N_STATES; ++i) s->xc[i] = 0;\n"
    else:
        upd = "    (void)s;\n    (void)meas;\n    (void)applied_n;\n"
        init = "    s->unused = 0;\n"
    definitions = interface_definitions(
        "    qcar_sat_flag = 0;\n" + init,
        out_unused + conv + "    (void)mq;\n" + "\n".join(body) + "\n", upd)
    source = f"""/* qcar_controller.c: {label} ({key}) in fixed point; see qcar_controller.h. */
#include "qcar_controller.h"

static int qcar_sat_flag;

/* a + b, saturating at the 64-bit limits. */
static int64_t qadd(int64_t a, int64_t b)
{{
    if (b > 0 && a > INT64_MAX - b) {{ qcar_sat_flag = 1; return INT64_MAX; }}
    if (b < 0 && a < INT64_MIN - b) {{ qcar_sat_flag = 1; return INT64_MIN; }}
    return a + b;
}}
static int32_t qsat32(int64_t a)
{{
    if (a > INT32_MAX) {{ qcar_sat_flag = 1; return INT32_MAX; }}
    if (a < INT32_MIN) {{ qcar_sat_flag = 1; return INT32_MIN; }}
    return (int32_t)a;
}}
/* a * 2^-sh, rounded to nearest (arithmetic right shift); a left shift saturates. */
static int64_t qshift(int64_t a, int sh)
{{
    if (sh > 0) {{
        if (sh > 62) return 0;
        return (a + ((int64_t)1 << (sh - 1))) >> sh;
    }}
    if (sh < 0) {{
        const int l = -sh;
        if (l > 62 || a > (INT64_MAX >> l) || a < (INT64_MIN >> l)) {{
            if (a == 0) return 0;
            qcar_sat_flag = 1;
            return a > 0 ? INT64_MAX : INT64_MIN;
        }}
        return a * ((int64_t)1 << l);
    }}
    return a;
}}
/* The boundary conversions: a double to Q (scale = 2^f), saturating; Q to a double. */
static int32_t qfromd(double x, double scale)
{{
    const double v = x * scale;
    if (!(v < 2147483647.0)) {{ qcar_sat_flag = 1; return v != v ? 0 : INT32_MAX; }}
    if (!(v > -2147483648.0)) {{ qcar_sat_flag = 1; return INT32_MIN; }}
    return (int32_t)(v >= 0.0 ? v + 0.5 : v - 0.5);
}}
static double qtod(int32_t q, double inv_scale) {{ return (double)q * inv_scale; }}

static const double MEAS_SCALE[QCAR_N_MEAS] = {{{fm_list}}};

/* Coefficients: value = word / 2^f. */
{chr(10).join(g.defs)}

int qcar_saturated(void)
{{
    const int s = qcar_sat_flag;
    qcar_sat_flag = 0;
    return s;
}}

{definitions}"""
    return {HEADER: header, SOURCE: source}
