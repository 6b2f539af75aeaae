"""A design as a MATLAB/Octave script (Control System Toolbox, or Octave's control package).

:func:`matlab_script` writes a ``.m`` file that builds the plant with ``tf``/``ss``, the
controller (the lead-lag from its zeros, poles and gain, sampled by ``c2d`` with Tustin; the
LQ servo from its gains and Kalman gain, sampled by ``c2d`` with a zero-order hold; the fuzzy
map as its table; the sliding mode from its gains), prints the stability margins of the
linear loops with ``margin``, and simulates the sampled loop in ideal mode (perfect
measurement, no current limit) on the cam: ``lsim`` for the linear controllers, a
sample-by-sample loop for the nonlinear ones.  The plant is sampled by ``c2d`` with a
zero-order hold on the force *and* the road velocity (the library holds the road velocity
linear between samples instead), so its attenuation is close to, not equal to, the library's.
Machine-readable lines ``RESULT <name> <value>`` follow the readable ones.
"""
from __future__ import annotations

from ..params import Scenario
from ..plant import QuarterCar
from .scripts import _cam_of, _default_scenario, _key

#: What the script's ``RESULT`` lines are named, for the tests and the reader.
RESULT_PREFIX = "RESULT"


def _m(x) -> str:
    """A MATLAB literal of a number (17 significant digits round-trip a double)."""
    return f"{float(x):.17g}"


def _vec(xs) -> str:
    return "[" + " ".join(_m(x) for x in xs) + "]"


def _mat(a) -> str:
    return "[" + "; ".join(" ".join(_m(x) for x in row) for row in a) + "]"


def _controller(key: str, controller, plant: QuarterCar, dt_s: float) -> str:
    if key == "leadlag":
        prewarp = ("Cz = c2d(C, Ts_s, 'tustin');" if controller.prewarp_hz is None else
                   f"Cz = c2d(C, Ts_s, 'prewarp', 2 * pi * {_m(controller.prewarp_hz)});"
                   "  % Tustin, exact at the prewarp frequency")
        return f"""
%% Controller: modified lead-lag, eq. (6), on the error e = -xs'
gain_N_s_per_m = {_m(controller.gain)};
zeros_rad_s = {_vec(controller.zeros_rad_s)};
poles_rad_s = {_vec(controller.poles_rad_s)};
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
    if key == "lq":
        d = controller.design(plant)
        if not d.feasible:
            raise ValueError("LQ servo cannot be designed: " + " ".join(d.notes))
        g, h = d.gains, d.kalman_gain
        return f"""
%% Controller: LQ servo with (leaky) integrator and Kalman filter, eqs. (7)-(19)
% Gains [Gi Gy Gr1 Gr2 Gr3] (eq. 15) and Kalman gain H (eq. 19) as qcar-web designed them
% for Q = diag({_vec(controller.q)}), R = {_m(controller.r)}, theta = {_m(controller.theta)},
% xi = {_m(controller.xi)}, integrator {'on' if controller.integrator else 'off (model a)'}.
gains = {_vec(g)};
H = {_vec(h)}';
leak_rad_s = {_m(d.loop_leak_rad_s)};   % integrator z' = -leak z - xs'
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
    loop = controller.loop(plant, dt_s)
    if key == "fuzzy":
        y = loop.table_y_n
        rows = " ...\n    ".join(" ".join(_m(v) for v in y[i:i + 6]) for i in range(0, y.size, 6))
        return f"""
%% Controller: Mamdani fuzzy map of e = -xs' as its lookup table (eq. (20) on a grid)
table_x0_m_s = {_m(loop.table_x0)};
table_dx_m_s = {_m(loop.table_dx)};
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
w1_per_s = {_m(controller.w1)};
w2 = {_m(controller.w2)};
alpha_m_s2 = {_m(controller.alpha)};
eps_m_s = {_m(controller.eps)};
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


def matlab_script(controller, scenario: Scenario | None = None) -> str:
    """The design as a MATLAB/Octave ``.m`` script (module docstring), as text.

    ``scenario`` as for :func:`qcar_web.export.python_script` (its cam and timing; None: the
    thesis's cam).  ``ValueError`` for a controller that is not one of the package's four.
    """
    key = _key(controller)
    scenario = scenario if scenario is not None else _default_scenario()
    cam, note = _cam_of(scenario)
    plant, dt_s, act = QuarterCar(), 1e-3, scenario.actuator
    label = getattr(controller, "label", key)
    design = repr(controller)
    head = f"""% {label} ({key}) on the quarter-car active-suspension test bed,
% exported by qcar-web.
% Design: {design}
% {('Note: ' + note + '.') if note else 'Road: the cam of the scenario.'}
% Runs in MATLAB (Control System Toolbox) and in GNU Octave with its control package.
% Prints the margins of the linear loops (margin), the sampled controller, and the ideal-mode
% attenuation on the cam (perfect measurement, no current limit; the plant sampled by c2d
% with a zero-order hold on force and road velocity).
if exist('OCTAVE_VERSION', 'builtin'), pkg load control; end

%% Plant: Table 1 and eq. (4), state [xs', xus', xs - xus, xus - xr]
Ms_kg = {_m(plant.ms)}; Mus_kg = {_m(plant.mus)}; k_N_per_m = {_m(plant.k)};
cw_N_s_per_m = {_m(plant.cw)}; kw_N_per_m = {_m(plant.kw)};
A = [0, 0, -k_N_per_m / Ms_kg, 0;
     0, -cw_N_s_per_m / Mus_kg, k_N_per_m / Mus_kg, -kw_N_per_m / Mus_kg;
     1, -1, 0, 0;
     0, 1, 0, 0];
Bf = [1 / Ms_kg; -1 / Mus_kg; 0; 0];
Br = [0; {'cw_N_s_per_m / Mus_kg' if plant.road_input == 'eq3' else '0'}; 0; -1];
Cv = [1, 0, 0, 0];
G = tf(ss(A, Bf, Cv, 0));              % G(s) = xs'/F, eq. (5)
Ts_s = {_m(dt_s)};                     % control period, s (1 kHz)

%% The run: the cam, controller on from 0 s, off at switch_off_s
cam_freq_Hz = {_m(cam.freq_hz)}; cam_amplitude_m = {_m(cam.amplitude_m)};
duration_s = {_m(scenario.duration_s)}; switch_off_s = {_m(scenario.switch_off_s)};
% actuator: the design current limit (used by the nonlinear controllers' runs)
c_inv_A_per_N = {_m(act.c_inv_a_per_n)}; pitch_m = {_m(act.pitch_m)};
offset_m = {_m(act.offset_m)}; design_limit_A = {_m(act.design_limit_a)};
"""
    tail = """
%% Margins of the linear loops
for i = 1:size(loops, 1)
  if isempty(loops{i, 1}), continue; end
  [gm, pm_deg, wpc, wgc] = margin(loops{i, 2});
  printf('%s: phase margin %.1f deg at %.3g rad/s, gain margin %.4g (abs) at %.3g rad/s\\n', ...
         loops{i, 1}, pm_deg, wgc, gm, wpc);
  printf('RESULT pm_deg:%s %.17g\\n', loops{i, 1}, pm_deg);
  printf('RESULT pm_rad_s:%s %.17g\\n', loops{i, 1}, wgc);
end
if isempty(loops), printf('Nonlinear controller: no loop transfer function, no margins.\\n'); end

%% Ideal-mode runs: 5-state plant [eq. (4) states, xs] sampled with a zero-order hold
A5 = [A, zeros(4, 1); 1, 0, 0, 0, 0];
Pz = c2d(ss(A5, [[Bf; 0], [Br; 0]], eye(5), zeros(5, 2)), Ts_s, 'zoh');
[phi, gam] = ssdata(Pz);
n = round(duration_s / Ts_s);
t = (0:n - 1)' * Ts_s;
w = 2 * pi * cam_freq_Hz;
rdot = cam_amplitude_m * w * cos(w * t);
on = t < switch_off_s - 1e-12;
k_on = sum(on);
M = [eye(2, 5); 0, 0, 1, 0, 0; 0, 0, 0, 0, 1];    % measurements [xs' xus' xs-xus xs] = M x
runs = {};                                         % {label, RESULT name, xs', diverged at}
ideal_label = sprintf('Ideal-mode attenuation (cam %g Hz, %g mm, road held per sample)', ...
                      cam_freq_Hz, cam_amplitude_m * 1e3);
if linear_ctrl
  % closed loop (state [x; xc], input the road velocity) by lsim, then the open loop from
  % the state where it ended
  Dm = dc(1, :) * M;
  Acl = [phi + gam(:, 1) * Dm, gam(:, 1) * cc(1, :); bc * M + bu * Dm, ac + bu * cc(1, :)];
  Bcl = [gam(:, 2); zeros(nc, 1)];
  [~, ~, xcl] = lsim(ss(Acl, Bcl, eye(5 + nc), zeros(5 + nc, 1), Ts_s), rdot(1:k_on), ...
                     t(1:k_on));
  xe = Acl * xcl(end, :)' + Bcl * rdot(k_on);
  [~, ~, xol] = lsim(ss(phi, gam(:, 2), eye(5), zeros(5, 1), Ts_s), rdot(k_on + 1:end), ...
                     t(k_on + 1:end) - t(k_on + 1), xe(1:5));
  runs(end + 1, :) = {ideal_label, 'attenuation_pct', [xcl(:, 1); xol(:, 1)], NaN};
else
  % sample by sample, without and with the design current limit of eq. (1)'s phase currents
  for limited = [false, true]
    x = zeros(5, 1); xc = zeros(nc, 1); vs = zeros(n, 1); t_div = NaN;
    for k = 1:n
      m = M * x;
      vs(k) = x(1);
      u = 0;
      if on(k), u = stage(cc * xc + dc * m); end
      if limited
        ang = 2 * pi / pitch_m * (m(3) + offset_m);
        peak = c_inv_A_per_N * abs(u) * max(abs([2 * cos(ang), -cos(ang) + sqrt(3) * sin(ang), ...
                                                 -cos(ang) - sqrt(3) * sin(ang)]));
        if peak > design_limit_A, u = u * design_limit_A / peak; end
      end
      xc = ac * xc + bc * m + bu * u;
      x = phi * x + gam(:, 1) * u + gam(:, 2) * rdot(k);
      if any(abs(x) >= 1e3), t_div = t(k); break; end
    end
    if limited
      runs(end + 1, :) = {sprintf('Ideal mode with the %g A design limit', design_limit_A), ...
                          'attenuation_limited_pct', vs, t_div};
    else
      runs(end + 1, :) = {ideal_label, 'attenuation_pct', vs, t_div};
    end
  end
end
% attenuation (1 - p2p(xs', on) / p2p(xs', off)) * 100 over the last 2 s of each segment
% (or its last half when it is shorter than 4 s)
win = round(2 / Ts_s);
p2p = @(v) max(v) - min(v);
for i = 1:size(runs, 1)
  vs = runs{i, 3};
  if ~isnan(runs{i, 4})
    printf('%s: none, the loop diverged at t = %.3f s\\n', runs{i, 1}, runs{i, 4});
    printf('RESULT %s NaN\\n', runs{i, 2});
    continue;
  end
  seg_on = vs(k_on - min(win, floor(k_on / 2)) + 1:k_on);
  seg_off = vs(n - min(win, floor((n - k_on) / 2)) + 1:n);
  att = (1 - p2p(seg_on) / p2p(seg_off)) * 100;
  printf('%s: %.1f %%\\n', runs{i, 1}, att);
  printf('RESULT %s %.17g\\n', runs{i, 2}, att);
end
"""
    return head + _controller(key, controller, plant, dt_s) + tail
