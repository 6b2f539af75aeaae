"""The sampled controller as C99 for the bed's controller board: :func:`c_source`.

The C is generated from the design's :class:`~qcar_web.loopform.LoopForm`, the arrays the
1 kHz kernel runs (so it is the controller the dashboard simulated, whatever module designed
it): the linear part ``v = cc xc + dc m``, ``xc <- ac xc + bc m + bu u``, and the output stage
(linear, the fuzzy map's table with linear interpolation, or the sliding-mode switch with its
guard).  Every nonzero coefficient is a named ``#define`` with its unit; no allocation, no
library beyond ``math.h`` (not even that is called: the arithmetic is + - * /).

Interface (``qcar_controller.h``)::

    void   qcar_init(qcar_state *s);                        /* controller at rest */
    double qcar_step(qcar_state *s, const double meas[4]);  /* one sample: the command, N */
    double qcar_output(const qcar_state *s, const double meas[4]);
    void   qcar_update(qcar_state *s, const double meas[4], double applied_n);

``meas`` is ``(xs', xus', xs - xus, xs)`` in m/s, m/s, m, m; the result is the force command
in N before any current limit.  ``qcar_step`` feeds that command back into the controller
state (what :meth:`LoopForm.respond` does with ``applied_n=None``); a board that limits the
current calls ``qcar_output`` and then ``qcar_update`` with the force it applied (what the
simulated bed does with its design-limited command).
"""
from __future__ import annotations

from dataclasses import fields, is_dataclass

import numpy as np

from ..kinds import KINDS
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
from ..validation import check_range

HEADER = "qcar_controller.h"
SOURCE = "qcar_controller.c"
#: What each measurement is, and its unit.
MEAS_DOC = (("xs'", "m/s", "sprung-mass velocity"), ("xus'", "m/s", "unsprung-mass velocity"),
            ("xs - xus", "m", "suspension deflection (LVDT)"),
            ("xs", "m", "sprung-mass position"))
#: Units of the pre-outputs v[0] (the linear force) and v[1] (the switching function).
OUT_UNITS = ("N", "m/s")


def _num(x: float) -> str:
    """A C double literal that parses back to exactly ``x`` (shortest round-trip repr)."""
    text = repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return f"({text})"


def _ratio(num: str, den: str) -> str:
    if num == den:
        return "1"
    num = f"({num})" if "/" in num else num
    return f"{num}/({den})" if "/" in den else f"{num}/{den}"


def _design_lines(controller) -> list[str]:
    """The design's parameters, one per line, for the header's comment."""
    if not is_dataclass(controller):
        return [repr(controller)]
    return [f"  {f.name} = {getattr(controller, f.name)!r}" for f in fields(controller)]


class _Coefs:
    """Collects the named constants and their comments."""

    def __init__(self):
        self.lines: list[str] = []

    def add(self, name: str, value: float, doc: str) -> str:
        self.lines.append(f"#define {name} {_num(value)}  /* {doc} */")
        return name


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


def header_declarations(nc: int, period_literal: str, c_name: str, uses_state: bool, *,
                        fixed: bool = False) -> str:
    """The declarations of ``qcar_controller.h`` (from its include guard to the end), shared
    by the float export and the fixed-point one (:mod:`.fixedpoint`): the loop's interface
    is the same in both, so the host program and the sketch build against either.

    ``period_literal``: the sample period as a C literal, s; ``fixed``: 32-bit words for the
    state and ``qcar_saturated()``, else doubles."""
    word, units = ("int32_t", "formats") if fixed else ("double", "units")
    state = (f"{word} xc[QCAR_N_STATES];  /* controller state, {units} above */" if uses_state
             else f"{word} unused;  /* a static controller has no state */")
    numeric = "1  /* the numeric type: 0 double (binary64), 1 fixed-point */" if fixed else (
        "0  /* the numeric type: 0 double (binary64), 1 fixed-point */")
    include = "\n#include <stdint.h>\n" if fixed else ""
    saturated = ("/* Whether a value saturated since the last call (then clears it). */\n"
                 "int qcar_saturated(void);\n") if fixed else ""
    return f"""#ifndef QCAR_CONTROLLER_H
#define QCAR_CONTROLLER_H
{include}
#define QCAR_SAMPLE_PERIOD_S {period_literal}  /* the period the coefficients were made for, s */
#define QCAR_N_STATES {nc}
#define QCAR_N_MEAS {N_MEAS}
#define QCAR_CONTROLLER_NAME "{c_name}"  /* the name the loop protocol's handshake sends */
#define QCAR_NUMERIC {numeric}

#ifdef __cplusplus
extern "C" {{
#endif

typedef struct {{
    {state}
}} qcar_state;

/* Put the controller at rest (every state 0), as at the start of a simulated run. */
void qcar_init(qcar_state *s);
/* One sample: the force command (N) for meas, then the state update with that command. */
double qcar_step(qcar_state *s, const double meas[QCAR_N_MEAS]);
/* The force command (N) for meas in the current state; the state is left as it is. */
double qcar_output(const qcar_state *s, const double meas[QCAR_N_MEAS]);
/* The state update with the force actually applied (N), e.g. after a current limit. */
void qcar_update(qcar_state *s, const double meas[QCAR_N_MEAS], double applied_n);
{saturated}
#ifdef __cplusplus
}}
#endif

#endif
"""


def interface_definitions(init_body: str, output_body: str, update_body: str) -> str:
    """The definitions of ``qcar_init``, ``qcar_output``, ``qcar_update`` and ``qcar_step``
    around their bodies (C lines, each ending in a newline), shared by the float and the
    fixed-point export: ``qcar_step`` is always the output, then the update with it."""
    return f"""void qcar_init(qcar_state *s)
{{
{init_body}}}

double qcar_output(const qcar_state *s, const double meas[QCAR_N_MEAS])
{{
{output_body}}}

void qcar_update(qcar_state *s, const double meas[QCAR_N_MEAS], double applied_n)
{{
{update_body}}}

double qcar_step(qcar_state *s, const double meas[QCAR_N_MEAS])
{{
    const double u = qcar_output(s, meas);
    qcar_update(s, meas, u);
    return u;
}}
"""


def _output_stage(loop: LoopForm, k: _Coefs, v0: str, v1: str, v0_unit: str
                  ) -> tuple[list[str], str, str]:
    """The C of the loop's output stage: ``(body lines of qcar_output, the force table's
    definition or "", the stage's one-line description)``.  ``v0``, ``v1``: the C
    expressions of the pre-outputs; the stage's constants are added to ``k``."""
    table = ""
    body = [f"    const double v0 = {v0};  /* linear part, {v0_unit} */"]
    if loop.stage == STAGE_LINEAR:
        stage_doc = "linear: the force command is v0"
        body.append("    return v0;")
    elif loop.stage == STAGE_TABLE:
        y = loop.table_y_n
        stage_doc = (f"lookup table: the force is the table of v0 (the fuzzy map), linear "
                     f"between its {y.size} points, end values held outside")
        k.add("QCAR_TABLE_X0_M_S", loop.table_x0, "table's first abscissa (v0), m/s")
        k.add("QCAR_TABLE_DX_M_S", loop.table_dx, "table step, m/s")
        k.lines.append("#define QCAR_TABLE_INV_DX_S_PER_M (1.0 / QCAR_TABLE_DX_M_S)"
                       "  /* 1 / step, s/m */")
        k.lines.append(f"#define QCAR_TABLE_POINTS {y.size}  /* table length */")
        rows = [", ".join(_num(v)[1:-1] for v in y[i:i + 4]) for i in range(0, y.size, 4)]
        table = ("/* Force table, N, at QCAR_TABLE_X0_M_S + i QCAR_TABLE_DX_M_S. */\n"
                 "static const double QCAR_TABLE_FORCE_N[QCAR_TABLE_POINTS] = {\n    "
                 + ",\n    ".join(rows) + "\n};\n\n")
        body += ["    const double pos = (v0 - QCAR_TABLE_X0_M_S) * QCAR_TABLE_INV_DX_S_PER_M;",
                 "    int i0;",
                 "    double fr;",
                 "    if (pos <= 0.0) return QCAR_TABLE_FORCE_N[0];",
                 "    if (pos >= QCAR_TABLE_POINTS - 1) "
                 "return QCAR_TABLE_FORCE_N[QCAR_TABLE_POINTS - 1];",
                 "    i0 = (int)pos;",
                 "    fr = pos - i0;",
                 "    return QCAR_TABLE_FORCE_N[i0] + fr * (QCAR_TABLE_FORCE_N[i0 + 1] - "
                 "QCAR_TABLE_FORCE_N[i0]);"]
    else:
        k.add("QCAR_SWITCH_GAIN_N", loop.switch_gain_n, "switching force amplitude, N")
        k.add("QCAR_GUARD_EPS_M_S", loop.eps, "chattering guard width on s, m/s")
        body.append(f"    const double sw = {v1};  /* switching function s, m/s */")
        if loop.guard == GUARD_DEADBAND:
            stage_doc = ("sliding mode, dead-band guard: v0 -/+ the switching force outside "
                         "|s| <= eps, no control at all inside")
            body += ["    if (sw > QCAR_GUARD_EPS_M_S) return v0 - QCAR_SWITCH_GAIN_N;",
                     "    if (sw < -QCAR_GUARD_EPS_M_S) return v0 + QCAR_SWITCH_GAIN_N;",
                     "    return 0.0;"]
        elif loop.guard == GUARD_BOUNDARY and loop.eps > 0.0:
            stage_doc = "sliding mode, boundary layer: v0 - switching force * sat(s / eps)"
            body += ["    double sat = sw / QCAR_GUARD_EPS_M_S;",
                     "    if (sat > 1.0) sat = 1.0;",
                     "    if (sat < -1.0) sat = -1.0;",
                     "    return v0 - QCAR_SWITCH_GAIN_N * sat;"]
        else:
            stage_doc = "sliding mode, sign: v0 - switching force * sgn(s)"
            body += ["    const double sgn = sw > 0.0 ? 1.0 : (sw < 0.0 ? -1.0 : 0.0);",
                     "    return v0 - QCAR_SWITCH_GAIN_N * sgn;"]
    return body, table, stage_doc


def c_source(controller, plant: QuarterCar = QuarterCar(), dt_s: float = 1e-3) -> dict:
    """C99 of the sampled ``controller``: ``{"qcar_controller.h": ..., "qcar_controller.c": ...}``.

    ``controller`` is designed for ``plant`` at ``dt_s`` (``controller.loop(plant, dt_s)``);
    the module docstring gives the interface.  ``ValueError`` when the design cannot be
    built (the controller's own message).
    """
    dt_s = check_range("dt_s (s)", dt_s, 1e-6, 1.0)
    loop: LoopForm = controller.loop(plant, dt_s)
    key = getattr(controller, "key", "controller")
    c_name = "".join(ch for ch in str(key) if ch.isalnum() or ch in "-_")[:23] or "controller"
    label = getattr(controller, "label", type(controller).__name__)
    nc = loop.n_states
    names = tuple(loop.state_names) or tuple(f"state {i}" for i in range(nc))
    units = KINDS[key].c_state_units if key in KINDS else ()
    if len(units) != nc:
        units = ("(state unit)",) * nc
    out_units = (("m/s",) if loop.stage == STAGE_TABLE else ("N",)) + OUT_UNITS[1:]
    k = _Coefs()
    meas_terms = {r: [] for r in range(2)}
    state_terms = {r: [] for r in range(2)}
    # pre-outputs v = cc xc + dc m (the kernel's order: states, then measurements)
    for r in range(2 if loop.stage == STAGE_SWITCH else 1):
        for j in range(nc):
            if loop.cc[r, j] != 0.0:
                nm = k.add(f"QCAR_CC_{r}_{j}", loop.cc[r, j],
                           f"v[{r}] per state {j} ({names[j]}): {_ratio(out_units[r], units[j])}")
                state_terms[r].append(f"{nm} * s->xc[{j}]")
        for j in range(N_MEAS):
            if loop.dc[r, j] != 0.0:
                sym, unit, _ = MEAS_DOC[j]
                nm = k.add(f"QCAR_DC_{r}_{j}", loop.dc[r, j],
                           f"v[{r}] per meas[{j}] = {sym}: {_ratio(out_units[r], unit)}")
                meas_terms[r].append(f"{nm} * meas[{j}]")
    # state update xc+ = bu u + ac xc + bc m
    update = []
    for r in range(nc):
        terms = []
        if loop.bu[r] != 0.0:
            terms.append(k.add(f"QCAR_BU_{r}", loop.bu[r],
                               f"state {r} ({names[r]}) per applied force: "
                               f"{_ratio(units[r], 'N')}") + " * applied_n")
        for j in range(nc):
            if loop.ac[r, j] != 0.0:
                terms.append(k.add(f"QCAR_AC_{r}_{j}", loop.ac[r, j],
                                   f"state {r} ({names[r]}) per state {j} ({names[j]}): "
                                   f"{_ratio(units[r], units[j])}") + f" * s->xc[{j}]")
        for j in range(N_MEAS):
            if loop.bc[r, j] != 0.0:
                sym, unit, _ = MEAS_DOC[j]
                terms.append(k.add(f"QCAR_BC_{r}_{j}", loop.bc[r, j],
                                   f"state {r} ({names[r]}) per meas[{j}] = {sym}: "
                                   f"{_ratio(units[r], unit)}") + f" * meas[{j}]")
        update.append(f"    next[{r}] = {_sum(terms)};")
    # the output stage
    v0 = _sum(state_terms[0] + meas_terms[0])
    v1 = _sum(state_terms[1] + meas_terms[1])
    body, table, stage_doc = _output_stage(loop, k, v0, v1, out_units[0])
    uses_state = nc > 0
    meas_doc = "\n".join(f" *   meas[{j}] = {sym:8s} {doc}, {unit}"
                         for j, (sym, unit, doc) in enumerate(MEAS_DOC))
    state_doc = ("\n".join(f" *   xc[{j}] {names[j]}, {units[j]}" for j in range(nc))
                 if nc else " *   (none: a static controller)")
    design = "\n".join(f" * {line}" for line in _design_lines(controller))
    header = f"""/* qcar_controller.h: {label} ({key}) for the quarter-car test bed, sampled at
 * {dt_s:g} s ({1.0 / dt_s:g} Hz).  Generated by qcar_web.export.c_source from the design's
 * LoopForm (the arrays the simulator's 1 kHz kernel runs).  C99, no allocation.
 *
 * Design:
{design}
 *
 * Measurements each sample (as the bed's sensors deliver them):
{meas_doc}
 * Controller states:
{state_doc}
 * Output stage: {stage_doc}.
 * The result is the force command in N before any current limit.
 */
{header_declarations(nc, _num(dt_s), c_name, uses_state)}"""
    unused_out = "" if uses_state else "    (void)s;\n"
    if uses_state:
        unused_u = "" if np.any(loop.bu != 0.0) else "    (void)applied_n;\n"
        update_body = ("    double next[QCAR_N_STATES];\n    int i;\n" + unused_u
                       + "\n".join(update)
                       + "\n    for (i = 0; i < QCAR_N_STATES; ++i) s->xc[i] = next[i];\n")
        init_body = "    int i;\n    for (i = 0; i < QCAR_N_STATES; ++i) s->xc[i] = 0.0;\n"
    else:
        update_body = "    (void)s;\n    (void)meas;\n    (void)applied_n;\n"
        init_body = "    s->unused = 0.0;\n"
    meas_used = any(meas_terms.values())
    unused_meas = "" if meas_used else "    (void)meas;\n"
    definitions = interface_definitions(
        init_body, unused_out + unused_meas + "\n".join(body) + "\n", update_body)
    source = f"""/* qcar_controller.c: {label} ({key}); see qcar_controller.h. */
#include <math.h>
#include "qcar_controller.h"

/* Coefficients (discrete, for QCAR_SAMPLE_PERIOD_S). */
{chr(10).join(k.lines)}

{table}{definitions}"""
    return {HEADER: header, SOURCE: source}

