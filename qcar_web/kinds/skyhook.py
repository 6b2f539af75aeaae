"""The skyhook damper: the reference every suspension course starts from (Karnopp, 1974).

Not one of the thesis's four controllers: the classic law an active suspension is measured
against.  The actuator pushes as if a damper tied the sprung mass to the sky, and optionally
one tied the wheel to the ground ("groundhook")::

    F = -c_sky xs' + c_ground xus'

(``F`` acts on the sprung mass, ``-F`` on the wheel: the groundhook term damps the wheel's
absolute motion).  Both velocities are measured on the bed (the integrated accelerometers),
so the controller is static: no states, one gain row on the measurements.  Its loop, broken
at the plant input, is ``L(s) = K (sI - A)^-1 B`` with ``K = [c_sky, -c_ground, 0, 0]`` on
the state ``[xs', xus', xs - xus, xus - xr]``.

This module is the whole kind: the controller, its parameters (``sky-c``, ``sky-ground``),
its loop and its export blocks; its dashboard side is :mod:`qcar_web.ui.kinds.skyhook`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import control
import numpy as np

from ..codegen import fill, m_num, py_num
from ..loopform import MEAS_SPRUNG_VEL, MEAS_UNSPRUNG_VEL, N_MEAS, LoopForm, static_gain
from ..paramspec import float_spec
from ..plant import QuarterCar
from ..validation import check_range
from .base import Kind

#: Allowed damping coefficients, N s/m.
DAMPING_RANGE = (0.0, 1e5)


@dataclass(frozen=True)
class Skyhook:
    """Skyhook (and groundhook) damping by the actuator: ``F = -c_sky xs' + c_ground xus'``.

    Parameters
    ----------
    c_sky_n_s_per_m : float
        The sky damper's coefficient on the sprung-mass velocity, N s/m; > 0.
    c_ground_n_s_per_m : float
        The ground damper's coefficient on the unsprung-mass velocity, N s/m; >= 0 (0: pure
        skyhook).
    """

    key: ClassVar[str] = "skyhook"
    label: ClassVar[str] = "Skyhook"

    c_sky_n_s_per_m: float = 200.0
    c_ground_n_s_per_m: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "c_sky_n_s_per_m", check_range(
            "c_sky_n_s_per_m (N s/m)", self.c_sky_n_s_per_m, *DAMPING_RANGE, low_open=True))
        object.__setattr__(self, "c_ground_n_s_per_m", check_range(
            "c_ground_n_s_per_m (N s/m)", self.c_ground_n_s_per_m, *DAMPING_RANGE))

    def gains(self) -> np.ndarray:
        """``K`` of ``F = -K x`` on the plant state ``[xs', xus', xs - xus, xus - xr]``."""
        return np.array([self.c_sky_n_s_per_m, -self.c_ground_n_s_per_m, 0.0, 0.0])

    def loop_tf(self, plant: QuarterCar | None = None) -> control.StateSpace:
        """The loop broken at the plant input, ``L = K (sI - A)^-1 B`` (negative feedback)."""
        plant = plant or QuarterCar()
        return control.ss(plant.a, plant.b_force.reshape(4, 1), self.gains().reshape(1, 4), 0.0)

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """The 1 kHz form: no states, the force a gain row on the measured velocities."""
        dt_s = check_range("dt_s (s)", dt_s, 0.0, 1.0, low_open=True)
        gains = np.zeros(N_MEAS)
        gains[MEAS_SPRUNG_VEL] = -self.c_sky_n_s_per_m
        gains[MEAS_UNSPRUNG_VEL] = self.c_ground_n_s_per_m
        return static_gain(gains, dt_s)


PARAMS = (
    float_spec("sky-c", "c_sky", "N s/m", 1.0, 5000.0, Skyhook.c_sky_n_s_per_m, log=True,
               tooltip="The sky damper on the sprung-mass velocity: F = -c_sky xs' (+ the "
                       "groundhook term).", field="c_sky_n_s_per_m"),
    float_spec("sky-ground", "c_ground", "N s/m", 0.0, 2000.0, Skyhook.c_ground_n_s_per_m,
               10.0, tooltip="The groundhook damper on the wheel's velocity: F gains "
                             "+c_ground xus' (0 = pure skyhook).",
               field="c_ground_n_s_per_m"),
)


def loops(ctrl: Skyhook, plant: QuarterCar) -> tuple:
    """The one loop, broken at the plant input."""
    return (("L = K G", ctrl.loop_tf(plant)),)


PYTHON_BLOCK = '''
# --- controller: skyhook (+ groundhook) damping, F = -c_sky xs' + c_ground xus' -------------
C_SKY_N_S_PER_M = @@CSKY@@
C_GROUND_N_S_PER_M = @@CGROUND@@
NC = 0
AC, BC, BU, CC = np.zeros((0, 0)), np.zeros((0, 4)), np.zeros(0), np.zeros((2, 0))
DC = np.zeros((2, 4))
DC[0, 0] = -C_SKY_N_S_PER_M        # measured xs'
DC[0, 1] = C_GROUND_N_S_PER_M      # measured xus'
_l = control.ss(A, B_FORCE.reshape(4, 1),
                np.array([[C_SKY_N_S_PER_M, -C_GROUND_N_S_PER_M, 0.0, 0.0]]), 0.0)
LOOPS = [("L = K G", _l)]          # broken at the plant input, F = -K x
BODE = [("G", G), ("L = K G", _l)]
REPORT = {}


def output_stage(v):
    return v[0]
'''


def python_block(controller: Skyhook, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the standalone script (:func:`qcar_web.export.python_script`)."""
    return fill(PYTHON_BLOCK, {"CSKY": py_num(controller.c_sky_n_s_per_m),
                               "CGROUND": py_num(controller.c_ground_n_s_per_m)})


def matlab_block(controller: Skyhook, plant: QuarterCar, dt_s: float) -> str:
    """The controller's block of the ``.m`` script (:func:`qcar_web.export.matlab_script`)."""
    return f"""
%% Controller: skyhook (+ groundhook) damping, F = -c_sky xs' + c_ground xus'
c_sky_N_s_per_m = {m_num(controller.c_sky_n_s_per_m)};
c_ground_N_s_per_m = {m_num(controller.c_ground_n_s_per_m)};
nc = 0; ac = zeros(0); bc = zeros(0, 4); bu = zeros(0, 1); cc = zeros(2, 0);
dc = zeros(2, 4); dc(1, 1) = -c_sky_N_s_per_m; dc(1, 2) = c_ground_N_s_per_m;
printf('RESULT dc %s\\n', sprintf('%.17g ', dc'));
loops = {{'L = K G', ss(A, Bf, [c_sky_N_s_per_m, -c_ground_N_s_per_m, 0, 0], 0)}};
linear_ctrl = true;
"""


KIND = Kind(Skyhook, PARAMS, Skyhook(), python_block, matlab_block, loops=loops,
            autotune_params=("sky-c",), autotune_full_params=("sky-c", "sky-ground"))
