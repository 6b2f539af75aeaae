"""The Mamdani fuzzy controller as a kind (:mod:`qcar_web.kinds.base`): its parameters (the
domains, the set-width knobs and the designer's edited text), how a design is built from
them, and its export blocks.  The controller itself is :class:`qcar_web.controllers.Fuzzy`."""
from __future__ import annotations

from ..codegen import fill, m_num, py_num
from ..controllers import Fuzzy, fuzzytext
from ..controllers.fuzzy import KNOB_DEFAULTS
from ..paramspec import ParamSpec
from ..paramspec import float_spec as _f
from ..plant import QuarterCar
from .base import Kind

_FZ = KNOB_DEFAULTS

PARAMS = (
        _f("fz-in-domain", "Error domain", "m/s", 0.1, 3.0, _FZ["in_domain_m_s"], 0.01,
           tooltip="Half-width of the input (error e = -xs') universe.", field="in_domain_m_s"),
        _f("fz-out-domain", "Force domain", "N", 5.0, 100.0, _FZ["out_domain_n"], 0.5,
           tooltip="Half-width of the output (force) universe.", field="out_domain_n"),
        _f("fz-in-width", "Input set width", "x", 0.7, 2.0, 1.0, 0.05,
           tooltip="Scales every input set's half-width (1 = the thesis's sets; below 2/3 the "
                   "sets leave gaps where no rule fires)."),
        _f("fz-out-width", "Output set width", "of domain", 0.02, 0.3, _FZ["out_half_widths"][3],
           0.01,
           tooltip="Half-width of the five interior output sets, fraction of the force domain."),
        _f("fz-psf-widening", "PSF widening", "of domain", 0.0, 0.6, _FZ["psf_widening"], 0.01,
           tooltip="Extra right half-width of PSF (the thesis's asymmetry, Fig. 16); "
                   "0 = symmetric."),
        _f("fz-error", "Error shown", "m/s", -1.0, 1.0, 0.1, 0.01,
           tooltip="The error at which the rule firing (Figs. 18-19) is drawn; display only."),
        ParamSpec("fz-sets", "Edited sets and rules", "", 0, 0, "", kind="text",
                  check=fuzzytext.check,
                  tooltip="The fuzzy designer's sets (fractions of the domains) and rules as "
                          "one text; empty = the knobs' sets. Moving a width or the PSF "
                          "widening replaces it with the knobs' sets; the domains scale it."),
)


def extra_kwargs(p: dict) -> dict:
    """The fuzzy knobs that have no single field: the two widths that scale several sets at
    once and the PSF widening (arguments of :meth:`Fuzzy.from_knobs`)."""
    ow = p["fz-out-width"]
    return {"in_half_widths": tuple(w * p["fz-in-width"] for w in _FZ["in_half_widths"]),
            "out_half_widths": (_FZ["out_half_widths"][0], ow, ow, ow, ow, ow,
                                _FZ["out_half_widths"][-1]),
            "psf_widening": p["fz-psf-widening"]}


def build(kwargs: dict, p: dict) -> Fuzzy:
    """The knobs' design (:meth:`Fuzzy.from_knobs`), or, when the designer's text
    ``fz-sets`` is set, that design on the domains."""
    if p.get("fz-sets"):
        return fuzzytext.decode(p["fz-sets"], kwargs["in_domain_m_s"], kwargs["out_domain_n"])
    return Fuzzy.from_knobs(**kwargs)


PYTHON_BLOCK = '''
# --- controller: Mamdani fuzzy map of e = -xs' as its lookup table ---------------------------
# (eq. (20) evaluated by qcar-web on a uniform grid; linear between points, ends held)
TABLE_X0_M_S = @@X0@@
TABLE_DX_M_S = @@DX@@
TABLE_FORCE_N = np.array(@@TABLE@@)
NC = 0
AC, BC, BU, CC = np.zeros((0, 0)), np.zeros((0, 4)), np.zeros(0), np.zeros((2, 0))
DC = np.zeros((2, 4))
DC[0, 0] = -1.0                    # v0 = e = -xs'
LOOPS = []                         # nonlinear: no loop transfer function, no margins
BODE = [("G", G)]
REPORT = {}


def output_stage(v):
    pos = (v[0] - TABLE_X0_M_S) * (1.0 / TABLE_DX_M_S)
    n = TABLE_FORCE_N.size
    if pos <= 0.0:
        return TABLE_FORCE_N[0]
    if pos >= n - 1:
        return TABLE_FORCE_N[n - 1]
    i0 = int(pos)
    return TABLE_FORCE_N[i0] + (pos - i0) * (TABLE_FORCE_N[i0 + 1] - TABLE_FORCE_N[i0])
'''


def python_block(controller: Fuzzy, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the standalone script (:func:`qcar_web.export.python_script`)."""
    loop = controller.loop(plant, dt_s)
    rows = ",\n    ".join(", ".join(py_num(v) for v in loop.table_y_n[i:i + 6])
                          for i in range(0, loop.table_y_n.size, 6))
    return fill(PYTHON_BLOCK, {"X0": py_num(loop.table_x0), "DX": py_num(loop.table_dx),
                               "TABLE": "[\n    " + rows + "]"})


def matlab_block(controller, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the ``.m`` script (:func:`qcar_web.export.matlab_script`)."""
    loop = controller.loop(plant, dt_s)
    y = loop.table_y_n
    rows = " ...\n    ".join(" ".join(m_num(v) for v in y[i:i + 6]) for i in range(0, y.size, 6))
    return f"""
%% Controller: Mamdani fuzzy map of e = -xs' as its lookup table (eq. (20) on a grid)
table_x0_m_s = {m_num(loop.table_x0)};
table_dx_m_s = {m_num(loop.table_dx)};
table_force_N = [{rows}];
n_table = numel(table_force_N);
table_pos = @(e) min(max((e - table_x0_m_s) / table_dx_m_s, 0), n_table - 1);
table_i0 = @(p) min(floor(p), n_table - 2);        % linear between points, ends held
stage = @(v) table_force_N(table_i0(table_pos(v(1))) + 1) + (table_pos(v(1)) ...
             - table_i0(table_pos(v(1)))) * (table_force_N(table_i0(table_pos(v(1))) + 2) ...
             - table_force_N(table_i0(table_pos(v(1))) + 1));
nc = 0; ac = zeros(0); bc = zeros(0, 4); bu = zeros(0, 1); cc = zeros(2, 0);
dc = zeros(2, 4); dc(1, 1) = -1;          % v(1) = e = -xs'
printf('RESULT table %s\\n', sprintf('%.17g ', table_force_N));
loops = {{}};
linear_ctrl = false;
"""


KIND = Kind(Fuzzy, PARAMS, Fuzzy(), python_block, matlab_block, build=build,
            extra_kwargs=extra_kwargs, thesis_attenuation_pct=78.0,
            thesis_p2p_m_s={"on": 0.22, "off": 1.0}, autotune_params=("fz-out-domain",),
            autotune_full_params=("fz-out-domain", "fz-in-domain"))
