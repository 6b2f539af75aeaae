"""The LQ servo with integrator and Kalman filter as a kind (:mod:`qcar_web.kinds.base`): its
parameters, its feasibility check, its loops (models a and b) and its export blocks.  The
controller itself is :class:`qcar_web.controllers.LQServo`."""
from __future__ import annotations

from ..codegen import fill, m_num, m_vec, py_num, py_tuple
from ..controllers import LQServo
from ..paramspec import choice_spec as _c
from ..paramspec import float_spec as _f
from ..plant import QuarterCar
from .base import Kind

_LQ = LQServo()

PARAMS = (
        *(_f(f"lq-q{i}", f"Q weight {name}", "", 1e-4, 1e4, q, log=True,
             tooltip=f"Diagonal state weight on {name} in the LQ cost, eq. (12).", field=f"q[{i}]")
          for i, (name, q) in enumerate(zip(("z", "xs'", "xus'", "xs-xus", "xus-xr"), _LQ.q,
                                            strict=True))),
        _f("lq-r", "Control weight R", "1/N^2", 1e-5, 1.0, _LQ.r, log=True,
           tooltip="Weight on the force in the LQ cost, eq. (12); smaller R = stronger control.",
           field="r"),
        _c("lq-integrator", "Integrator", ("on", "off"), "on" if _LQ.integrator else "off",
           ("with integrator (model b)", "without (model a)"),
           tooltip="Model b adds the integrator of eq. (9); model a is the plain LQ servo.",
           field="integrator", field_values=(True, False)),
        _f("lq-theta", "Theta (meas. noise)", "", 1e-8, 1e-2, _LQ.theta, log=True,
           tooltip="Measurement-noise intensity of xs' in the Kalman filter, eq. (17).",
           field="theta"),
        _f("lq-xi", "Xi (process noise)", "", 1e-5, 10.0, _LQ.xi, log=True,
           tooltip="Process-noise intensity through L = [0 0 0 -1]', eq. (17).", field="xi"),
        _c("lq-noise", "Kalman disturbance model", ("eq16", "plant"), _LQ.noise_input,
           ("L of eq. (16), as printed", "the plant's own road input (cw path kept)"),
           tooltip="Eq. (16)'s L ignores the road's path through the tire damper, which makes "
                   "the tire-deflection estimate swing several times the truth under the cam; "
                   "'plant' uses the road column of eq. (3) instead (docs/REPRODUCTION.md).",
           field="noise_input"),
)


def preflight(ctrl: LQServo, plant: QuarterCar | None = None) -> None:
    """``ValueError`` with the design's notes when the settings admit no LQ design."""
    design = ctrl.design(plant) if plant is not None else ctrl.design()
    if not design.feasible:
        raise ValueError("the LQ servo cannot be designed with these settings: "
                         + " ".join(design.notes))


def loops(ctrl: LQServo, plant: QuarterCar) -> tuple:
    """Both loops broken at the plant input (Fig. 12): model a, then model b."""
    return (("L model a", ctrl.loop_tf(plant, model="a")),
            ("L model b", ctrl.loop_tf(plant, model="b")))


def running_loop(ctrl: LQServo) -> str:
    """The loop the design runs: model b with the integrator, a without."""
    return "L model b" if ctrl.integrator else "L model a"


PYTHON_BLOCK = '''
# --- controller: LQ servo with (leaky) integrator and Kalman filter, eqs. (7)-(19) -----------
Q_DIAG = @@Q@@      # weights on [z, xs', xus', xs - xus, xus - xr]
R_WEIGHT = @@R@@
INTEGRATOR = @@INTEGRATOR@@          # model b (with integrator) or model a
THETA = @@THETA@@                    # measurement-noise intensity of xs'
XI = @@XI@@                          # process-noise intensity
LEAK_RAD_S = @@LEAK@@                # integrator leak z' = -leak z - xs'
NOISE_INPUT = @@NOISE@@              # Kalman process-noise column: "eq16" or "plant"
DESIGN_LEAK_FLOOR_RAD_S = 1e-6       # design leak when LEAK_RAD_S = 0 (the pure integrator's
                                     # mode is uncontrollable: G(s) has a zero at s = 0)


def augmented(leak):
    """Eq. (10) with the integrator z' = -leak z - xs': (A 5x5, B 5x1)."""
    a = np.zeros((5, 5))
    a[0, 0] = -leak
    a[0, 1] = -1.0
    a[1:, 1:] = A
    return a, np.concatenate([[0.0], B_FORCE]).reshape(5, 1)


if INTEGRATOR:
    _design_leak = LEAK_RAD_S if LEAK_RAD_S > 0.0 else DESIGN_LEAK_FLOOR_RAD_S
    _a, _b = augmented(_design_leak)
    _k = sla.solve_continuous_are(_a, _b, np.diag(Q_DIAG), np.array([[R_WEIGHT]]))
    GAINS = (_b.T @ _k)[0] / R_WEIGHT                       # [Gi, Gy, Gr1, Gr2, Gr3]
else:
    _b = B_FORCE.reshape(4, 1)
    _k = sla.solve_continuous_are(A, _b, np.diag(Q_DIAG[1:]), np.array([[R_WEIGHT]]))
    GAINS = np.concatenate([[0.0], (_b.T @ _k)[0] / R_WEIGHT])
_l = np.array([0.0, 0.0, 0.0, -1.0]) if NOISE_INPUT == "eq16" else B_ROAD
_p = sla.solve_continuous_are(A.T, C_VEL.T, XI * np.outer(_l, _l), np.array([[THETA]]))
H = (_p @ C_VEL.T)[:, 0] / THETA                            # Kalman gain, eq. (19)
# the controller: integrator + Kalman filter driven by xs' and the applied force, exact ZOH
_ac = np.zeros((5, 5))
_ac[0, 0] = -LEAK_RAD_S
_ac[1:, 1:] = A - np.outer(H, C_VEL[0])
_big = np.zeros((10, 10))
_big[:5, :5] = _ac
_big[0, 5] = -1.0                  # z' = ... - xs'
_big[1:5, 5] = H                   # filter driven by the measured xs'
_big[1:5, 9] = B_FORCE             # and by the applied force
_e = sla.expm(_big * DT_S)
NC = 5
AC, BC, BU = _e[:5, :5], _e[:5, 5:9], _e[:5, 9]
CC = np.zeros((2, 5))
CC[0, 0] = -GAINS[0]               # integrator
CC[0, 4] = -GAINS[4]               # estimated tire deflection (no sensor measures it)
DC = np.zeros((2, 4))
DC[0, :3] = -GAINS[1:4]            # measured xs', xus', xs - xus
_la = control.ss(A, B_FORCE.reshape(4, 1), GAINS[1:].reshape(1, 4), 0.0)
_ab, _bb = augmented(LEAK_RAD_S)
_lb = control.ss(_ab, _bb, GAINS.reshape(1, 5), 0.0)
LOOPS = [("L model a", _la), ("L model b", _lb)]    # broken at the plant input (Fig. 12)
BODE = [("L model a", _la), ("L model b", _lb)]
REPORT = {"gains": GAINS.tolist(), "kalman_gain": H.tolist()}


def output_stage(v):
    return v[0]
'''


def python_block(controller: LQServo, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the standalone script (:func:`qcar_web.export.python_script`)."""
    return fill(PYTHON_BLOCK, {"Q": py_tuple(controller.q), "R": py_num(controller.r),
                               "INTEGRATOR": repr(bool(controller.integrator)),
                               "THETA": py_num(controller.theta), "XI": py_num(controller.xi),
                               "LEAK": py_num(controller.leak_rad_s),
                               "NOISE": repr(controller.noise_input)})


def matlab_block(controller, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the ``.m`` script (:func:`qcar_web.export.matlab_script`)."""
    d = controller.design(plant)
    if not d.feasible:
        raise ValueError("LQ servo cannot be designed: " + " ".join(d.notes))
    g, h = d.gains, d.kalman_gain
    return f"""
%% Controller: LQ servo with (leaky) integrator and Kalman filter, eqs. (7)-(19)
% Gains [Gi Gy Gr1 Gr2 Gr3] (eq. 15) and Kalman gain H (eq. 19) as qcar-web designed them
% for Q = diag({m_vec(controller.q)}), R = {m_num(controller.r)}, theta = {m_num(controller.theta)},
% xi = {m_num(controller.xi)}, integrator {'on' if controller.integrator else 'off (model a)'}.
gains = {m_vec(g)};
H = {m_vec(h)}';
leak_rad_s = {m_num(d.loop_leak_rad_s)};   % integrator z' = -leak z - xs'
% continuous controller: states [z, xs'_hat, xus'_hat, defl_hat, tire_defl_hat], inputs
% [xs' (measured), applied force]; sampled with a zero-order hold by c2d
ac_c = zeros(5); ac_c(1, 1) = -leak_rad_s; ac_c(2:5, 2:5) = A - H * Cv;
b_c = [[-1; H], [0; Bf]];
Kz = c2d(ss(ac_c, b_c, eye(5), zeros(5, 2)), Ts_s, 'zoh');
[ac, bkz] = ssdata(Kz);
nc = 5;
bc = zeros(5, 4); bc(:, 1) = bkz(:, 1);
bu = bkz(:, 2);
cc = zeros(2, 5); cc(1, 1) = -gains(1); cc(1, 5) = -gains(5);
dc = zeros(2, 4); dc(1, 1:3) = -gains(2:4);
printf('RESULT ac %s\\n', sprintf('%.17g ', ac'));
printf('RESULT bc %s\\n', sprintf('%.17g ', bc'));
printf('RESULT bu %s\\n', sprintf('%.17g ', bu));
Aaug = [-leak_rad_s, -1, 0, 0, 0; zeros(4, 1), A];
Baug = [0; Bf];
loops = {{'L model a', ss(A, Bf, gains(2:5), 0); 'L model b', ss(Aaug, Baug, gains, 0)}};
linear_ctrl = true;
"""


KIND = Kind(LQServo, PARAMS, _LQ, python_block, matlab_block, preflight=preflight,
            loops=loops, running_loop=running_loop, thesis_attenuation_pct=70.0,
            thesis_p2p_m_s={"on": 0.28, "off": 0.89}, autotune_params=("lq-r",),
            autotune_full_params=("lq-r", *(f"lq-q{i}" for i in range(5))),
            c_state_units=("m", "m/s", "m/s", "m", "m"))
