"""The kernel's vocabulary: the measurement vector's indices, the output stages, the guards.

Shared by :mod:`qcar_web.loopform` (the controller as arrays, where the meaning of each is
documented) and :mod:`qcar_web.engine` (the compiled 1 kHz loop that reads them), so neither
imports the other for them.
"""

#: Length of the measurement vector and of the pre-output vector.
N_MEAS = 4
N_OUT = 2

#: Measurement indices: xs', xus', xs - xus (LVDT), xs.
MEAS_SPRUNG_VEL = 0
MEAS_UNSPRUNG_VEL = 1
MEAS_DEFLECTION = 2
MEAS_SPRUNG_POS = 3

#: Output stages: linear, lookup table, sliding-mode switch.
STAGE_LINEAR = 0
STAGE_TABLE = 1
STAGE_SWITCH = 2

#: Sliding-mode guards: the thesis's dead band, a boundary layer, the pure sign.
GUARD_DEADBAND = 0
GUARD_BOUNDARY = 1
GUARD_SIGN = 2
