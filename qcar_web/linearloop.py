"""The ideal-mode sampled closed loop of plant and a linear controller, as matrices.

One builder for every place that needs the 1 kHz loop in closed form: its poles (stability of
a design), a python-control reference for the kernel (benchmarks, tests), the sampled LQ loop.
Same equations as the kernel with ``ideal=True`` and no current limit: ideal measurements
``m = Cm x`` (:func:`measurement_map`), the force held over a sample, the road velocity linear
between samples.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .engine import N_PLANT, DiscretePlant
from .loopform import MEAS_SPRUNG_POS, N_MEAS, LoopForm


def measurement_map() -> np.ndarray:
    """Ideal measurements as a function of the plant state: ``m = Cm @ x`` (N_MEAS x 5)."""
    cm = np.zeros((N_MEAS, N_PLANT))
    cm[0, 0] = cm[1, 1] = cm[2, 2] = 1.0
    cm[MEAS_SPRUNG_POS, 4] = 1.0
    return cm


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """``x+ = a x + b [r_k, r_k+1]``, ``xs' = c x`` over the stacked plant and controller state.

    ``n_plant`` is the number of plant states kept (4, or 5 when the controller reads the
    sprung position: otherwise that integrator is an unobservable pole at z = 1 that says
    nothing about the loop).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    n_plant: int
    dt_s: float


def closed_loop(loop: LoopForm, disc: DiscretePlant) -> ClosedLoop:
    """The closed loop of a ``STAGE_LINEAR`` controller and the sampled plant (module doc)."""
    uses_pos = bool(np.any(loop.bc[:, MEAS_SPRUNG_POS]) or np.any(loop.dc[0, MEAS_SPRUNG_POS]))
    npl = N_PLANT if uses_pos else 4
    cm = measurement_map()[:, :npl]
    phi, gam = disc.phi[:npl, :npl], disc.gam_f[:npl]
    k_x = loop.dc[0] @ cm            # u = k_x x + k_c xc
    k_c = loop.cc[0]
    nc = loop.n_states
    a = np.block([[phi + np.outer(gam, k_x), np.outer(gam, k_c)],
                  [loop.bc @ cm + np.outer(loop.bu, k_x), loop.ac + np.outer(loop.bu, k_c)]])
    b_road = np.column_stack([disc.gam_r0[:npl] - disc.gam_r1[:npl], disc.gam_r1[:npl]])
    b = np.vstack([b_road, np.zeros((nc, 2))])
    c = np.zeros((1, npl + nc))
    c[0, 0] = 1.0
    return ClosedLoop(a=a, b=b, c=c, n_plant=npl, dt_s=disc.dt_s)


def closed_loop_poles(loop: LoopForm, disc: DiscretePlant) -> np.ndarray:
    """Eigenvalues (z-plane) of :func:`closed_loop`."""
    return np.linalg.eigvals(closed_loop(loop, disc).a)
