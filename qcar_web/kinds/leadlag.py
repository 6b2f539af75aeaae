"""The modified lead-lag controller as a kind (:mod:`qcar_web.kinds.base`): its parameters,
its loop ``L = C G`` and its export blocks.  The controller itself is
:class:`qcar_web.controllers.LeadLag`."""
from __future__ import annotations

from .. import analysis
from ..codegen import fill, m_num, m_vec, py_num, py_tuple
from ..controllers import LeadLag
from ..paramspec import float_spec as _f
from ..plant import QuarterCar
from .base import Kind

_LL = LeadLag()

PARAMS = (
        _f("ll-gain", "Gain K", "N s/m", 0.1, 1000.0, _LL.gain, log=True,
           tooltip="Leading coefficient of C(s) = K (s+z1)(s+z2)(s+z3)/((s+p1)(s+p2)(s+p3)), "
                   "eq. (6).",
           field="gain"),
        *(_f(f"ll-z{i + 1}", f"Zero z{i + 1}", "rad/s", 0.1, 1e4, z, log=True,
             tooltip=f"Corner frequency of zero {i + 1} (root at -z{i + 1}).",
             field=f"zeros_rad_s[{i}]")
          for i, z in enumerate(_LL.zeros_rad_s)),
        *(_f(f"ll-p{i + 1}", f"Pole p{i + 1}", "rad/s", 0.1, 1e4, p, log=True,
             tooltip=f"Corner frequency of pole {i + 1} (root at -p{i + 1}).",
             field=f"poles_rad_s[{i}]")
          for i, p in enumerate(_LL.poles_rad_s)),
)


def loops(ctrl: LeadLag, plant: QuarterCar) -> tuple:
    """The one loop of the design, ``L = C G`` broken at the plant input (Fig. 8)."""
    return (("L = CG", analysis.continuous_loop(plant, ctrl)),)


PYTHON_BLOCK = '''
# --- controller: modified lead-lag, eq. (6), on the error e = -xs' ---------------------------
GAIN_N_S_PER_M = @@GAIN@@            # leading coefficient of C(s)
ZEROS_RAD_S = @@ZEROS@@
POLES_RAD_S = @@POLES@@
PREWARP_HZ = @@PREWARP@@             # None: plain Tustin
C_S = control.zpk([-z for z in ZEROS_RAD_S], [-p for p in POLES_RAD_S], GAIN_N_S_PER_M)
C_Z = control.sample_system(C_S, DT_S, method="tustin", prewarp_frequency=None
                            if PREWARP_HZ is None else 2.0 * math.pi * PREWARP_HZ)
_cz = control.ss(C_Z)
NC = _cz.nstates
AC = np.asarray(_cz.A, float)
BC = np.zeros((NC, 4))
BC[:, 0] = -np.asarray(_cz.B, float)[:, 0]     # input e = -xs' = -meas[0]
BU = np.zeros(NC)
CC = np.zeros((2, NC))
CC[0] = np.asarray(_cz.C, float)[0]
DC = np.zeros((2, 4))
DC[0, 0] = -float(np.asarray(_cz.D)[0, 0])
LOOPS = [("L = CG", C_S * G)]
BODE = [("G", G), ("C", C_S), ("L = CG", C_S * G)]
REPORT = {"controller_z_num": np.asarray(C_Z.num[0][0], float).tolist(),
          "controller_z_den": np.asarray(C_Z.den[0][0], float).tolist()}


def output_stage(v):
    return v[0]
'''


def python_block(controller: LeadLag, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the standalone script (:func:`qcar_web.export.python_script`)."""
    return fill(PYTHON_BLOCK, {"GAIN": py_num(controller.gain),
                               "ZEROS": py_tuple(controller.zeros_rad_s),
                               "POLES": py_tuple(controller.poles_rad_s),
                               "PREWARP": repr(None if controller.prewarp_hz is None
                                               else float(controller.prewarp_hz))})


def matlab_block(controller, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the ``.m`` script (:func:`qcar_web.export.matlab_script`)."""
    prewarp = ("Cz = c2d(C, Ts_s, 'tustin');" if controller.prewarp_hz is None else
               f"Cz = c2d(C, Ts_s, 'prewarp', 2 * pi * {m_num(controller.prewarp_hz)});"
               "  % Tustin, exact at the prewarp frequency")
    return f"""
%% Controller: modified lead-lag, eq. (6), on the error e = -xs'
gain_N_s_per_m = {m_num(controller.gain)};
zeros_rad_s = {m_vec(controller.zeros_rad_s)};
poles_rad_s = {m_vec(controller.poles_rad_s)};
C = zpk(-zeros_rad_s, -poles_rad_s, gain_N_s_per_m);
{prewarp}
[numz, denz] = tfdata(Cz, 'v');
numz = numz / denz(1); denz = denz / denz(1);
printf('C(z) numerator:   %s\\n', sprintf('%.17g ', numz));
printf('C(z) denominator: %s\\n', sprintf('%.17g ', denz));
printf('RESULT numz %s\\n', sprintf('%.17g ', numz));
printf('RESULT denz %s\\n', sprintf('%.17g ', denz));
loops = {{'L = CG', C * G}};
% the sampled controller as a state space on the measurements (e = -meas(1))
[ac, bcz, cc0, dc0] = ssdata(ss(Cz));
nc = size(ac, 1);
bc = zeros(nc, 4); bc(:, 1) = -bcz;
bu = zeros(nc, 1);
cc = zeros(2, nc); cc(1, :) = cc0;
dc = zeros(2, 4); dc(1, 1) = -dc0;
linear_ctrl = true;
"""


KIND = Kind(LeadLag, PARAMS, _LL, python_block, matlab_block, loops=loops,
            thesis_attenuation_pct=76.0, thesis_p2p_m_s={"on": 0.24, "off": 1.0},
            autotune_params=("ll-gain",),
            autotune_full_params=("ll-gain", "ll-z1", "ll-z2", "ll-z3", "ll-p1", "ll-p2", "ll-p3"),
            c_state_units=("N", "N", "N"))
