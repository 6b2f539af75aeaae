"""The sliding-mode controller as a kind (:mod:`qcar_web.kinds.base`): its parameters
(weights, switching gain, the chattering guard eps) and its export blocks.  The controller
itself is :class:`qcar_web.controllers.SlidingMode`."""
from __future__ import annotations

from ..codegen import fill, m_num, py_num
from ..controllers import SlidingMode
from ..paramspec import choice_spec as _c
from ..paramspec import float_spec as _f
from ..plant import QuarterCar
from .base import Kind

_SM = SlidingMode()

PARAMS = (
        _f("smc-w1", "w1", "1/s", 1.0, 1e4, _SM.w1, log=True,
           tooltip="Position weight of the switching function s = w1 xs + w2 xs'.", field="w1"),
        _f("smc-w2", "w2", "", 1e-3, 10.0, _SM.w2, log=True,
           tooltip="Velocity weight of s; the sliding line has slope -w1/w2.", field="w2"),
        _f("smc-alpha", "alpha", "m/s^2", 1e-5, 1.0, _SM.alpha, log=True,
           tooltip="Switching gain of eq. (29).", field="alpha"),
        _f("smc-epsilon", "eps (guard)", "", 0.0, 0.02, _SM.eps, 0.0005,
           tooltip="Chattering guard width on s (Figs. 20-22 sweep 0.002 to 0.009).", field="eps"),
        _c("smc-guard", "Guard", ("deadband", "boundary", "sign"), _SM.guard,
           ("thesis dead band", "boundary layer", "pure sign"),
           tooltip="Dead band: no control while |s| <= eps (thesis); boundary: sat(s/eps).",
           field="guard"),
)


PYTHON_BLOCK = '''
# --- controller: sliding mode on xs, eq. (29), s = w1 xs + w2 xs' -----------------------------
W1_PER_S = @@W1@@
W2 = @@W2@@
ALPHA_M_S2 = @@ALPHA@@
EPS_M_S = @@EPS@@                   # chattering guard width on s
GUARD = @@GUARD@@                   # "deadband" (the thesis's), "boundary" or "sign"
SWITCH_GAIN_N = MS_KG * ALPHA_M_S2 / W2
NC = 0
AC, BC, BU, CC = np.zeros((0, 0)), np.zeros((0, 4)), np.zeros(0), np.zeros((2, 0))
DC = np.zeros((2, 4))
DC[0, 2] = K_N_PER_M               # u_eq = k (xs - xus) - (Ms w1 / w2) xs'
DC[0, 0] = -MS_KG * W1_PER_S / W2
DC[1, 3] = W1_PER_S                # v1 = s
DC[1, 0] = W2
LOOPS = []                         # nonlinear: no loop transfer function, no margins
BODE = [("G", G)]
REPORT = {"switching_gain_n": SWITCH_GAIN_N}


def output_stage(v):
    s = v[1]
    if GUARD == "deadband":
        if s > EPS_M_S:
            return v[0] - SWITCH_GAIN_N
        if s < -EPS_M_S:
            return v[0] + SWITCH_GAIN_N
        return 0.0
    if GUARD == "boundary" and EPS_M_S > 0.0:
        return v[0] - SWITCH_GAIN_N * min(1.0, max(-1.0, s / EPS_M_S))
    return v[0] - SWITCH_GAIN_N * float(np.sign(s))
'''


def python_block(controller: SlidingMode, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the standalone script (:func:`qcar_web.export.python_script`)."""
    return fill(PYTHON_BLOCK, {"W1": py_num(controller.w1), "W2": py_num(controller.w2),
                               "ALPHA": py_num(controller.alpha), "EPS": py_num(controller.eps),
                               "GUARD": repr(controller.guard)})


def matlab_block(controller, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the ``.m`` script (:func:`qcar_web.export.matlab_script`)."""
    loop = controller.loop(plant, dt_s)
    guard = {0: "deadband", 1: "boundary", 2: "sign"}[int(loop.guard)]
    if guard == "deadband":
        law = ("stage = @(v) (abs(v(2)) > eps_m_s) * (v(1) - switch_gain_N * sign(v(2)));"
               "  % no control inside |s| <= eps")
    elif guard == "boundary" and loop.eps > 0:
        law = "stage = @(v) v(1) - switch_gain_N * min(1, max(-1, v(2) / eps_m_s));"
    else:
        law = "stage = @(v) v(1) - switch_gain_N * sign(v(2));"
    return f"""
%% Controller: sliding mode on xs, eq. (29), s = w1 xs + w2 xs' ({guard} guard)
w1_per_s = {m_num(controller.w1)};
w2 = {m_num(controller.w2)};
alpha_m_s2 = {m_num(controller.alpha)};
eps_m_s = {m_num(controller.eps)};
switch_gain_N = Ms_kg * alpha_m_s2 / w2;
nc = 0; ac = zeros(0); bc = zeros(0, 4); bu = zeros(0, 1); cc = zeros(2, 0);
dc = zeros(2, 4);
dc(1, 3) = k_N_per_m; dc(1, 1) = -Ms_kg * w1_per_s / w2;   % equivalent control
dc(2, 4) = w1_per_s;  dc(2, 1) = w2;                      % v(2) = s
{law}
printf('RESULT dc %s\\n', sprintf('%.17g ', dc'));
printf('RESULT switch_gain_N %.17g\\n', switch_gain_N);
loops = {{}};
linear_ctrl = false;
"""


KIND = Kind(SlidingMode, PARAMS, _SM, python_block, matlab_block,
            thesis_attenuation_pct=55.0, thesis_p2p_m_s={"on": 0.40, "off": 0.88},
            autotune_params=("smc-alpha", "smc-w1"),
            autotune_full_params=("smc-alpha", "smc-w1", "smc-w2"), limit_in_ideal=True)
