"""Run the test bed: one call from parameters to results (design once, then the 1 kHz kernel)."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from . import metrics
from .actuator import Actuator
from .controllers.base import Controller, is_controller
from .engine import (
    N_NOISE,
    N_PLANT,
    NO_COMMUTATION_TABLE,
    STATUS_DIVERGED,
    DiscretePlant,
    commutation_table,
    discretize,
    new_outputs,
    plant_kernel_arrays,
    run_kernel,
    sensor_noise,
)
from .linearloop import closed_loop_poles
from .loopform import N_MEAS, LoopForm, static_gain
from .plant import QuarterCar
from .road import CamRoad
from .sensors import SP_ACCEL_NOISE_M_S2, SP_LVDT_NOISE_M, Sensors
from .validation import check_range

MAX_DURATION_S = 120.0


@lru_cache(maxsize=64)
def road_samples(road, n: int, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The road's height and velocity at ``k dt_s``, ``k = 0..n`` (read-only arrays).

    Memoized on the (frozen, hashable) road: an ISO 8608 road costs a cosine per component
    and sample, and a slider move rarely changes the road.
    """
    xr, xr_dot = road.profile(np.arange(n + 1) * dt_s)
    xr = np.ascontiguousarray(xr, dtype=float)
    xr_dot = np.ascontiguousarray(xr_dot, dtype=float)
    xr.setflags(write=False)
    xr_dot.setflags(write=False)
    return xr, xr_dot


@lru_cache(maxsize=128)
def _designed(controller, plant: QuarterCar, dt_s: float) -> LoopForm:
    return controller.loop(plant, dt_s)


def design_loop(controller, plant: QuarterCar, dt_s: float) -> LoopForm:
    """``controller.loop(plant, dt_s)``, memoized for hashable (frozen) designs.

    A LoopForm is immutable, so sharing it is safe; the design step (Riccati, Tustin, fuzzy
    tables, matrix exponentials) then runs once per distinct parameter set per process.
    """
    try:
        hash(controller)
    except TypeError:
        return controller.loop(plant, dt_s)
    return _designed(controller, plant, dt_s)


def schedule_mask(t_s: np.ndarray, schedule) -> np.ndarray:
    """Boolean controller-on mask from switch events ``((time_s, on), ...)``, sorted by time.

    Before the first event the controller is off.
    """
    on = np.zeros(t_s.shape, dtype=bool)
    for time_s, state in sorted(schedule, key=lambda e: float(e[0])):
        on[t_s >= float(time_s) - 1e-12] = bool(state)
    return on


@lru_cache(maxsize=64)
def sample_times(n: int, dt_s: float) -> np.ndarray:
    """``k dt_s``, ``k = 0..n-1`` (s; read-only, memoized: every run of a session shares it)."""
    t = np.arange(n) * dt_s
    t.setflags(write=False)
    return t


@lru_cache(maxsize=64)
def _run_mask(n: int, dt_s: float, schedule: tuple) -> tuple[np.ndarray, np.ndarray]:
    """:func:`schedule_mask` on :func:`sample_times`, as bool and as the kernel's uint8
    (read-only, memoized on the normalized schedule)."""
    on = schedule_mask(sample_times(n, dt_s), schedule)
    on8 = on.astype(np.uint8)
    on.setflags(write=False)
    on8.setflags(write=False)
    return on, on8


def default_schedule(duration_s: float, switch_off_s: float | None = None,
                     switch_on_s: float = 0.0) -> tuple:
    """The thesis's experiment: on from ``switch_on_s``, off at ``switch_off_s``
    (default half-way)."""
    off = duration_s / 2.0 if switch_off_s is None else switch_off_s
    return ((switch_on_s, True), (off, False))


@dataclass(frozen=True, eq=False)
class Results:
    """One run at the control rate; arrays of length n (row k = sample k, time ``t[k]``).

    Plant truth: ``sprung_velocity`` xs', ``unsprung_velocity`` xus', ``deflection`` xs - xus,
    ``tire_deflection`` xus - xr, ``sprung_position`` xs (m/s, m).  Actuator: ``force``
    produced (N), ``force_command`` after the design limit (N), ``phase_currents`` (n, 3) A,
    ``dac_voltages`` (n, 3) V.  ``measurements`` (n, 4) what the controller saw,
    ``controller_states`` (n, nc), ``controller_on`` mask, road ``road_position``/``road_velocity``.
    ``asymmetry_n_s_per_m`` is the run's guide asymmetry (extra damping on downward motion,
    N s/m; 0 = symmetric), kept so the derived signals see the plant the kernel stepped.
    """

    t: np.ndarray
    state: np.ndarray
    force: np.ndarray
    force_command: np.ndarray
    phase_currents: np.ndarray
    dac_voltages: np.ndarray
    measurements: np.ndarray
    controller_states: np.ndarray
    controller_on: np.ndarray
    road_position: np.ndarray
    road_velocity: np.ndarray
    plant: QuarterCar
    actuator: Actuator
    ideal: bool
    diverged: bool = False
    loop: LoopForm | None = None
    discrete_plant: DiscretePlant | None = None
    state_names: tuple = ()
    controller_key: str = "open"
    dt_s: float = 1e-3
    asymmetry_n_s_per_m: float = 0.0

    # --- plant truth ---------------------------------------------------------------
    @property
    def sprung_velocity(self) -> np.ndarray:
        return self.state[:, 0]

    @property
    def unsprung_velocity(self) -> np.ndarray:
        return self.state[:, 1]

    @property
    def deflection(self) -> np.ndarray:
        return self.state[:, 2]

    @property
    def tire_deflection(self) -> np.ndarray:
        return self.state[:, 3]

    @property
    def sprung_position(self) -> np.ndarray:
        return self.state[:, 4]

    @property
    def guide_force(self) -> np.ndarray:
        """Guide-asymmetry force on the sprung mass, N, held over each sample as the kernel
        applies it: ``-c xs'`` while ``xs' < 0`` (c = ``asymmetry_n_s_per_m``), else 0."""
        return -self.asymmetry_n_s_per_m * np.minimum(self.sprung_velocity, 0.0)

    @property
    def sprung_acceleration(self) -> np.ndarray:
        """xs'' from eq. (2) at the start of each sample, m/s^2.

        The actuator force and the guide-asymmetry force are those held over the sample, so
        this is the acceleration of the plant the kernel steps (the spring term then varies
        within the sample with the deflection).
        """
        p = self.plant
        return (-p.k * self.deflection + self.force + self.guide_force) / p.ms

    @property
    def tire_deflection_rate(self) -> np.ndarray:
        """d/dt (xus - xr) = xus' - xr', m/s."""
        return self.unsprung_velocity - self.road_velocity

    @cached_property
    def closed_loop_poles(self) -> np.ndarray:
        """Discrete poles of the linear closed loop (ideal measurement, no limits); empty for
        nonlinear controllers and the open loop.  Computed on first use."""
        if self.loop is None or not self.loop.is_linear or not self.controller_on.any():
            return np.zeros(0, complex)
        return closed_loop_poles(self.loop, self.discrete_plant)

    @property
    def unstable(self) -> bool:
        """True if the linear closed loop has a pole outside the unit circle, or the run
        diverged."""
        return self.diverged or bool(np.any(np.abs(self.closed_loop_poles) > 1.0 + 1e-9))

    @property
    def unstable_poles(self) -> np.ndarray:
        """Discrete closed-loop poles with |z| > 1."""
        p = self.closed_loop_poles
        return p[np.abs(p) > 1.0 + 1e-9]

    # --- metrics -------------------------------------------------------------------
    @property
    def attenuation_pct(self) -> float:
        """The thesis metric (MODEL.md §5): ``(1 - p2p_on / p2p_off) * 100``.

        Raises ``ValueError`` (never returns NaN) when the run diverged or lacks an on or off
        segment.
        """
        if self.diverged:
            raise ValueError(f"the closed loop diverged at t = {self.t[-1]:.3f} s; "
                             "no attenuation can be measured")
        return metrics.attenuation_pct(self.t, self.sprung_velocity, self.controller_on)

    @cached_property
    def steady_windows(self) -> "metrics.SteadyWindows":
        """The steady controller-on and -off windows (:func:`qcar_web.metrics.steady_windows`,
        2 s), found on first use and shared by :meth:`steady_figures`, :meth:`metrics` and
        the dashboard's plots of them.  Raises ``ValueError`` for a run of fewer than two
        samples (one that diverged at once)."""
        return metrics.steady_windows(self.t, self.controller_on)

    def steady_figures(self) -> "metrics.SteadyFigures":
        """The readout's three figures of :meth:`metrics` (attenuation, steady-window peak
        current, fraction at the limit), from the same windows, without the rest."""
        return metrics.steady_figures(
            self.t, self.sprung_velocity, self.phase_currents, self.controller_on,
            self.actuator.phase_limits_a(hardware=not self.ideal), windows=self.steady_windows)

    def metrics(self) -> "metrics.Metrics":
        """Every comfort, handling and effort figure of the run (see :mod:`qcar_web.metrics`).

        Does not raise for a run that did not diverge: a figure the run cannot give is
        ``None`` (attenuation without an on or off segment; the Wk-weighted acceleration when
        ``1 / dt_s`` is below :data:`qcar_web.metrics.WK_MIN_FS_HZ`, with the reason in
        ``acc_wk_unavailable``).
        """
        return metrics.summarize(
            self.t, self.sprung_velocity, self.sprung_acceleration, self.deflection,
            self.tire_deflection, self.tire_deflection_rate, self.phase_currents,
            self.controller_on, self.actuator.phase_limits_a(hardware=not self.ideal),
            kw=self.plant.kw, cw=self.plant.cw, windows=self.steady_windows)


def run(loop: LoopForm | None, road=None, plant: QuarterCar = QuarterCar(),
        duration_s: float = 10.0, ideal: bool = False, *, schedule=None,
        sensors: Sensors = Sensors(), actuator: Actuator = Actuator(),
        asymmetry_n_s_per_m: float = 0.0, seed: int = 0, controller_key: str = "open",
        limit_in_ideal: bool = False) -> Results:
    """Run an already-designed loop (``None`` = open loop).  See :func:`simulate`."""
    road = CamRoad() if road is None else road
    duration_s = check_range("duration_s (s)", duration_s, 0.05, MAX_DURATION_S)
    asymmetry_n_s_per_m = check_range("asymmetry_n_s_per_m (N s/m)", asymmetry_n_s_per_m, 0.0, 1e4)
    if loop is None:
        loop = static_gain(np.zeros(N_MEAS))
        schedule = ((0.0, False),) if schedule is None else schedule
    dt = loop.dt_s
    n = round(duration_s / dt)
    t = sample_times(n, dt)
    xr, xr_dot = road_samples(road, n, dt)
    schedule = default_schedule(duration_s) if schedule is None else schedule
    on, on8 = _run_mask(n, dt, tuple((float(time_s), bool(state)) for time_s, state in schedule))
    disc = discretize(plant, dt)
    nc = loop.n_states
    out = new_outputs(n, nc)
    out_x, out_f, out_u, out_i, out_v, out_m, out_xc = out
    sp, ap = sensors.kernel_params(dt), actuator.kernel_params()
    noise = (np.empty((0, N_NOISE)) if ideal else
             sensor_noise(int(seed), n, sp[SP_ACCEL_NOISE_M_S2], sp[SP_LVDT_NOISE_M]))
    n_done, status = run_kernel(
        plant_kernel_arrays(disc), loop.kernel_arrays(), loop.kernel_stage(),
        ap, sp,
        (dt, xr_dot, np.zeros(N_PLANT), on8, noise, asymmetry_n_s_per_m,
         NO_COMMUTATION_TABLE if ideal else commutation_table(ap, sp)),
        bool(ideal), (not ideal) or limit_in_ideal, out)
    cut = slice(0, n_done)
    return Results(t=t[cut], state=out_x[cut], force=out_f[cut], force_command=out_u[cut],
                   phase_currents=out_i[cut], dac_voltages=out_v[cut], measurements=out_m[cut],
                   controller_states=out_xc[cut], controller_on=on[cut],
                   road_position=xr[:n][cut], road_velocity=xr_dot[:n][cut], plant=plant,
                   actuator=actuator, ideal=bool(ideal), diverged=status == STATUS_DIVERGED,
                   loop=loop, discrete_plant=disc, state_names=tuple(loop.state_names),
                   controller_key=controller_key, dt_s=dt,
                   asymmetry_n_s_per_m=asymmetry_n_s_per_m)


def simulate(controller: Controller | None = None, road=None, plant: QuarterCar = QuarterCar(),
             duration_s: float = 10.0, ideal: bool = False, *, switch_off_s: float | None = None,
             schedule=None, dt_s: float = 1e-3, sensors: Sensors = Sensors(),
             actuator: Actuator = Actuator(), asymmetry_n_s_per_m: float = 0.0,
             seed: int = 0, limit_in_ideal: bool = False) -> Results:
    """Simulate the quarter-car test bed under ``controller`` (``None`` = open loop).

    Parameters
    ----------
    controller : a controller design (``qw.LeadLag()``, ...) or None
        Designed once here (``controller.loop(plant, dt_s)``), then run at ``dt_s``.
    road : road object, default ``CamRoad(3.5 Hz, 0.03 m)``
    plant : QuarterCar
    duration_s : float
        Length of the run, s (0.05 to 120).
    ideal : bool
        True: perfect state measurement, no noise, no limits (still sampled with hold).
    switch_off_s : float, optional
        When the controller is switched off (default half-way), as in the thesis's runs.
    schedule : sequence of (time_s, on), optional
        General on/off schedule; overrides ``switch_off_s``.
    dt_s : float
        Control period, s (1 ms on the bed's DS1104).
    sensors, actuator : Sensors, Actuator
        Test-bed hardware (ignored in ideal mode).
    asymmetry_n_s_per_m : float
        Extra damping on the sprung mass's downward motion, N s/m: the bed's guides make it
        move faster upward than downward (thesis III.C).  0 = symmetric.
    seed : int
        Seed of the sensor noise.
    limit_in_ideal : bool
        In ideal mode, still scale the force command to the design current limit
        (``actuator.design_limit_a``).  The thesis's sliding-mode gains need it: their sampled
        equivalent control alone is unstable at 1 kHz (see ``docs/REPRODUCTION.md``).
    """
    dt_s = check_range("dt_s (s)", dt_s, 1e-4, 1e-2)
    duration_s = check_range("duration_s (s)", duration_s, 0.05, MAX_DURATION_S)
    if controller is not None and not is_controller(controller):
        raise TypeError(f"controller must be None or a controller design (key, label and "
                        f"loop(plant, dt_s) -> LoopForm), got {type(controller).__name__}")
    if schedule is None and controller is not None:
        if switch_off_s is not None:
            check_range("switch_off_s (s)", switch_off_s, 0.0, duration_s)
        schedule = default_schedule(duration_s, switch_off_s)
    loop = (static_gain(np.zeros(N_MEAS), dt_s) if controller is None
            else design_loop(controller, plant, dt_s))
    if controller is None:
        schedule = ((0.0, False),)
    key = "open" if controller is None else controller.key
    return run(loop, road, plant, duration_s, ideal, schedule=schedule, sensors=sensors,
               actuator=actuator, asymmetry_n_s_per_m=asymmetry_n_s_per_m, seed=seed,
               controller_key=key, limit_in_ideal=limit_in_ideal)


def precompile() -> None:
    """Compile, or load from numba's disk cache, every loop variant :func:`simulate` reaches.

    The kernel is compiled per mode and output stage (:func:`qcar_web.engine.run_kernel`),
    each on first use; a server calls this once before it forks, and an image at build time,
    so no request pays for a compilation.
    """
    from .kinds import CONTROLLERS

    for cls in CONTROLLERS.values():
        for ideal, limit in ((False, False), (True, False), (True, True)):
            simulate(cls(), duration_s=0.1, ideal=ideal, limit_in_ideal=limit)
