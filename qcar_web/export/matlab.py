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

from ..codegen import m_num as _m
from ..kinds import KINDS
from ..params import Scenario
from ..plant import QuarterCar
from .scripts import _cam_of, _default_scenario, _key

#: What the script's ``RESULT`` lines are named, for the tests and the reader.
RESULT_PREFIX = "RESULT"


def matlab_script(controller, scenario: Scenario | None = None) -> str:
    """The design as a MATLAB/Octave ``.m`` script (module docstring), as text.

    ``scenario`` as for :func:`qcar_web.export.python_script` (its cam and timing; None: the
    thesis's cam).  ``ValueError`` for a controller that is not a registered kind.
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
    return head + KINDS[key].matlab_block(controller, plant, dt_s) + tail
