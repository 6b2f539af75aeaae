/* The car in motion (qcar_web/ui/viewmodels/animation.py sends the run; this file plays it).
   Everything here runs in the browser: requestAnimationFrame, no server request per frame.
   - #car-animation: the quarter car as the bed is (cam and follower, tire spring, wheel mass,
     suspension spring, the linear motor between wheel and body, body mass), the motor force
     as an arrow, whether the controller is on, and "tire in tension" (the contact red) where
     the linear tire pulls the wheel down; one scale for the whole run (carFrame), so no spring
     is ever drawn shorter than its coils and the cam's shaft stays inside its disk;
   - #anim-play (play / pause), #anim-speed (0.05x-1x), #anim-time (scrub);
   - a time cursor on the velocity and current graphs (an overlay placed from the graph's
     own axes: no relayout, so no relayoutData event and no server round trip);
   - .param-play buttons step a parameter through its range, one step after the figures of
     the last one arrived, and put it back where it was at the end (or on a second press). */
(function () {
  "use strict";
  const SVG = "http://www.w3.org/2000/svg";
  const PX_PER_M = 1500;                // drawn to scale: at most 1.5 px per mm (see carFrame)
  const ROOM_PX = 156;                  // the drawing's height the motion may take, px
  const FORCE_PX_PER_N = 1.6, FORCE_MAX_PX = 70;
  const POS_STEP = 1e-5, FORCE_STEP = 0.1;
  const A = {data: null, t: 0, speed: 0.25, playing: false, last: null, pushed: null,
             pushAt: 0, svg: null, parts: null};
  window.qcarAnim = A;                  // for tests and the console
  A.overlay = function (t, cls) { overlay(t, cls); };

  function unpack(b64, step) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) { bytes[i] = bin.charCodeAt(i); }
    const ints = new Int16Array(bytes.buffer);
    const out = new Float64Array(ints.length);
    for (let i = 0; i < ints.length; i++) { out[i] = ints[i] * step; }
    return out;
  }

  function sample(arr, t) {            // Catmull-Rom between the samples at data.fps
    const f = t * A.data.fps, n = arr.length;
    const k = Math.max(0, Math.min(n - 1, Math.floor(f))), u = f - k;
    const p = i => arr[Math.max(0, Math.min(n - 1, i))];
    const p0 = p(k - 1), p1 = p(k), p2 = p(k + 1), p3 = p(k + 2);
    return 0.5 * ((2 * p1) + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u * u +
                  (-p0 + 3 * p1 - 3 * p2 + p3) * u * u * u);
  }

  function isOn(t) {
    return A.data.on.some(s => t >= s[0] && t < s[1]);
  }

  function inTension(t) {
    return (A.data.tension || []).some(s => t >= s[0] && t <= s[1]);
  }

  /* The drawing of run d, one scale for everything (px per m): the largest (at most
     PX_PER_M) at which the run's extremes fit the 360 px drawing, every spring keeping a
     length at its most compressed (the tire 14 px, the suspension 28 px) and the cam a
     disk of radius e + 10 px around an eccentric e = the road amplitude at that scale, so
     its shaft is always inside it.  Rest positions (px, y down): the shaft, the plate's top,
     the wheel's top, the body's top. */
  function carFrame(d) {
    let amp = 0, comp = 0, susp = 0, up = 0;
    for (let i = 0; i < d.xr.length; i++) {
      amp = Math.max(amp, Math.abs(d.xr[i]));
      comp = Math.max(comp, d.xr[i] - d.xus[i]);     // the tire compressed
      susp = Math.max(susp, d.xus[i] - d.xs[i]);     // the suspension compressed
      up = Math.max(up, d.xs[i]);
    }
    const need = 3 * amp + comp + susp + up;
    const s = need > 0 ? Math.min(PX_PER_M, ROOM_PX / (1.04 * need)) : PX_PER_M;
    const e = amp * s, r = Math.max(16, e + 10);
    const shaft = 344 - e - r, plate0 = shaft - r - 6;
    const tire0 = comp * s + 14, spring0 = susp * s + 28;
    const wheel0 = plate0 - tire0 - 26, body0 = wheel0 - spring0 - 50;
    return {s: s, e: e, r: r, shaft: shaft, plate0: plate0, wheel0: wheel0, body0: body0};
  }

  /* Where everything is drawn at time t (px), from the run's frame: what draw() sets and
     the tests check (the tire's and the spring's lengths, the cam's disk about its shaft). */
  function geometry(t) {
    const d = A.data, F = A.frame || (A.frame = carFrame(d));
    const xr = sample(d.xr, t), xus = sample(d.xus, t), xs = sample(d.xs, t);
    const yPlate = F.plate0 - xr * F.s, yWheel = F.wheel0 - xus * F.s;
    const yBody = F.body0 - xs * F.s;
    const ang = d.cam_hz ? d.cam_hz * 2 * Math.PI * t : 0;
    return {s: F.s, e: F.e, r: F.r, shaftX: 110, shaftY: F.shaft,
            camX: 110 + F.e * Math.cos(ang), camY: F.shaft - xr * F.s,
            yPlate: yPlate, yWheel: yWheel, yBody: yBody,
            tireLen: yPlate - (yWheel + 26), springLen: yWheel - 24 - (yBody + 50),
            tension: inTension(t)};
  }
  A.geometry = geometry;

  function el(name, attrs, parent) {
    const e = document.createElementNS(SVG, name);
    for (const k in attrs) { e.setAttribute(k, attrs[k]); }
    if (parent) { parent.appendChild(e); }
    return e;
  }

  function zigzag(x, y0, y1, turns, w) {  // a spring from y0 (bottom) to y1 (top)
    const pts = [[x, y0]], n = 2 * turns, h = (y1 - y0) / (n + 2);
    pts.push([x, y0 + h]);
    for (let i = 0; i < n; i++) { pts.push([x + (i % 2 ? -w : w), y0 + h * (i + 1.5)]); }
    pts.push([x, y1 - h]); pts.push([x, y1]);
    return pts.map(p => p[0].toFixed(1) + "," + p[1].toFixed(1)).join(" ");
  }

  function build(host) {
    host.textContent = "";
    const svg = el("svg", {viewBox: "0 0 300 360", class: "car-svg", role: "img",
                           "aria-labelledby": "car-title"}, host);
    el("title", {id: "car-title"}, svg).textContent =
      "The quarter car of the test bed, moving with the simulated run";
    const P = {};
    el("rect", {x: 0, y: 348, width: 300, height: 12, fill: "#ddd"}, svg);
    P.cam = el("circle", {cx: 110, cy: 318, r: 26, fill: "#E69F00", "fill-opacity": 0.35,
                          stroke: "#000", "stroke-width": 1.5}, svg);
    P.shaft = el("circle", {cx: 110, cy: 318, r: 3, fill: "#000"}, svg);
    P.crank = el("line", {x1: 110, y1: 318, stroke: "#000", "stroke-width": 2}, svg);
    P.camLabel = el("text", {x: 200, y: 336, class: "car-label"}, svg);
    P.camLabel.textContent = "cam (road)";
    P.plate = el("rect", {x: 70, width: 80, height: 6, fill: "#555"}, svg);
    P.tire = el("polyline", {fill: "none", stroke: "#000", "stroke-width": 1.5}, svg);
    P.tireLabel = el("text", {x: 4, y: 262, class: "car-label"}, svg);
    P.tireLabel.textContent = "tire kt";
    P.wheel = el("rect", {x: 70, width: 80, height: 26, rx: 3, fill: "#56B4E9",
                          stroke: "#000"}, svg);
    P.wheelLabel = el("text", {x: 110, "text-anchor": "middle", class: "car-label"}, svg);
    P.wheelLabel.textContent = "wheel mus";
    P.spring = el("polyline", {fill: "none", stroke: "#000", "stroke-width": 1.5}, svg);
    P.springLabel = el("text", {x: 4, y: 160, class: "car-label"}, svg);
    P.springLabel.textContent = "spring k";
    P.stator = el("rect", {x: 128, width: 20, height: 24, fill: "#999", stroke: "#000"}, svg);
    P.rod = el("rect", {x: 135, width: 6, fill: "#333"}, svg);
    P.motorLabel = el("text", {x: 154, class: "car-label"}, svg);
    P.motorLabel.textContent = "linear motor";
    P.body = el("rect", {x: 55, width: 110, height: 50, rx: 4, fill: "#0072B2",
                         "fill-opacity": 0.8, stroke: "#000"}, svg);
    P.bodyLabel = el("text", {x: 110, "text-anchor": "middle",
                              class: "car-label car-on-dark"}, svg);
    P.bodyLabel.textContent = "body ms";
    P.arrow = el("line", {x1: 240, x2: 240, stroke: "#D55E00", "stroke-width": 5,
                          "marker-end": "url(#car-head)"}, svg);
    const defs = el("defs", {}, svg);
    const m = el("marker", {id: "car-head", markerWidth: 4, markerHeight: 4, refX: 2, refY: 2,
                            orient: "auto", markerUnits: "strokeWidth"}, defs);
    el("path", {d: "M0,0 L4,2 L0,4 z", fill: "#D55E00"}, m);
    P.forceText = el("text", {x: 240, "text-anchor": "middle", class: "car-label car-force"}, svg);
    P.status = el("text", {x: 290, y: 20, "text-anchor": "end", class: "car-status"}, svg);
    P.clock = el("text", {x: 10, y: 20, class: "car-clock"}, svg);
    A.svg = svg; A.parts = P;
  }

  function draw() {
    const host = document.getElementById("car-animation");
    if (!host) { return; }
    if (!A.data) {
      if (host.dataset.state !== "empty") {
        host.textContent = "No run to animate (the design cannot be run, or it diverged).";
        host.dataset.state = "empty";
        A.svg = null;
      }
      return;
    }
    if (!A.svg || !host.contains(A.svg)) { build(host); }
    host.dataset.state = "ready";
    host.dataset.t = A.t.toFixed(3);
    const d = A.data, P = A.parts, t = A.t;
    const g = geometry(t);
    const f = sample(d.force, t), on = isOn(t);
    // cam: an eccentric disk turning at the road frequency, its centre g.e from the shaft
    // (the road amplitude at the drawing's scale); elsewhere a plate moving with xr
    if (d.cam_hz) {
      P.cam.setAttribute("r", g.r.toFixed(1));
      P.cam.setAttribute("cx", g.camX.toFixed(1));
      P.cam.setAttribute("cy", g.camY.toFixed(1));
      P.shaft.setAttribute("cy", g.shaftY.toFixed(1));
      P.crank.setAttribute("y1", g.shaftY.toFixed(1));
      P.crank.setAttribute("x2", g.camX.toFixed(1));
      P.crank.setAttribute("y2", g.camY.toFixed(1));
      P.cam.style.display = ""; P.shaft.style.display = ""; P.crank.style.display = "";
      P.camLabel.textContent = "cam " + d.cam_hz.toFixed(2) + " Hz";
    } else {
      P.cam.style.display = "none"; P.shaft.style.display = "none"; P.crank.style.display = "none";
      P.camLabel.textContent = "road";
    }
    P.camLabel.setAttribute("y", Math.min(340, g.shaftY + 4).toFixed(1));
    const yPlate = g.yPlate, yWheel = g.yWheel, yBody = g.yBody;
    P.plate.setAttribute("y", yPlate.toFixed(1));
    P.wheel.setAttribute("y", yWheel.toFixed(1));
    P.wheelLabel.setAttribute("y", (yWheel + 17).toFixed(1));
    P.tire.setAttribute("points", zigzag(110, yPlate, yWheel + 26, 3, 12));
    // the linear tire in tension: a real wheel would leave the road here
    P.tire.setAttribute("stroke", g.tension ? "#D55E00" : "#000");
    P.tire.setAttribute("stroke-width", g.tension ? "2.5" : "1.5");
    P.plate.setAttribute("fill", g.tension ? "#D55E00" : "#555");
    P.tireLabel.textContent = g.tension ? "tire in tension" : "tire kt";
    P.tireLabel.setAttribute("class", "car-label" + (g.tension ? " car-tension" : ""));
    P.tireLabel.setAttribute("y", (0.5 * (yPlate + yWheel + 26) + 4).toFixed(1));
    host.dataset.tension = g.tension ? "1" : "0";
    P.body.setAttribute("y", yBody.toFixed(1));
    P.bodyLabel.setAttribute("y", (yBody + 30).toFixed(1));
    P.spring.setAttribute("points", zigzag(85, yWheel, yBody + 50, 4, 12));
    P.springLabel.setAttribute("y", (0.5 * (yWheel + yBody + 50) + 4).toFixed(1));
    P.stator.setAttribute("y", (yWheel - 24).toFixed(1));
    P.rod.setAttribute("y", (yBody + 50).toFixed(1));
    P.rod.setAttribute("height", Math.max(0, yWheel - 24 - yBody - 50 + 8).toFixed(1));
    P.stator.setAttribute("fill", on ? "#009E73" : "#bbb");
    P.motorLabel.setAttribute("y", (yWheel - 8).toFixed(1));
    const len = Math.max(-FORCE_MAX_PX, Math.min(FORCE_MAX_PX, f * FORCE_PX_PER_N));
    const yMid = yBody + 25;
    P.arrow.setAttribute("y1", yMid.toFixed(1));
    P.arrow.setAttribute("y2", (yMid - len).toFixed(1));
    P.arrow.style.display = Math.abs(len) < 3 ? "none" : "";
    P.forceText.setAttribute("y", (yMid + (len >= 0 ? 22 : -12)).toFixed(1));
    P.forceText.textContent = "F " + f.toFixed(1) + " N";
    P.status.textContent = on ? "controller ON" : "controller OFF";
    P.status.setAttribute("class", "car-status " + (on ? "car-on" : "car-off"));
    P.clock.textContent = "t = " + t.toFixed(2) + " s";
    cursors(t);
  }

  function cursors(t) { overlay(t, "anim-cursor"); }

  /* A vertical cursor at time t (s) on the velocity and current graphs, drawn as an element
     over each graph from its own axes; cls names the cursor (the animation's, the rule
     viewer's); t = null hides it. */
  function overlay(t, cls) {
    ["response-graph", "current-graph"].forEach(function (gid) {
      const box = document.getElementById(gid);
      const gd = box && box.querySelector(".js-plotly-plot");
      const fl = gd && gd._fullLayout;
      let c = box && box.querySelector(":scope ." + cls);
      if (c && (t === null || t === undefined)) { c.style.display = "none"; return; }
      if (!fl || !fl.xaxis || !fl.xaxis.l2p || t === null || t === undefined) { return; }
      if (!c) {
        c = document.createElement("div");
        c.className = cls;
        c.setAttribute("aria-hidden", "true");
        box.style.position = "relative";
        box.appendChild(c);
      }
      const ax = fl.xaxis, r = ax.range;
      const ys = Object.keys(fl).filter(k => /^yaxis\d*$/.test(k)).map(k => fl[k]);
      const top = Math.min.apply(null, ys.map(y => y._offset));
      const bottom = Math.max.apply(null, ys.map(y => y._offset + y._length));
      const inside = t >= Math.min(r[0], r[1]) && t <= Math.max(r[0], r[1]);
      c.style.display = inside ? "" : "none";
      c.style.left = (ax._offset + ax.l2p(t)).toFixed(1) + "px";
      c.style.top = top.toFixed(1) + "px";
      c.style.height = (bottom - top).toFixed(1) + "px";
    });
  }

  function pushTime(now) {             // the scrub slider follows playback, ~8 times a second
    if (now - A.pushAt < 120 || !window.dash_clientside || !window.dash_clientside.set_props) {
      return;
    }
    A.pushAt = now;
    A.pushed = Math.round(A.t * 100) / 100;
    window.dash_clientside.set_props("anim-time", {value: A.pushed});
  }

  function frame(now) {
    if (!A.playing) { A.last = null; return; }
    if (A.last !== null && A.data) {
      A.t += (now - A.last) / 1000 * A.speed;
      if (A.t > A.data.duration_s) { A.t = 0; }
    }
    A.last = now;
    draw();
    pushTime(now);
    window.requestAnimationFrame(frame);
  }

  function setPlaying(on) {
    A.playing = on && !!A.data;
    const b = document.getElementById("anim-play");
    if (b) {
      b.textContent = A.playing ? "Pause" : "Play";
      b.setAttribute("aria-pressed", A.playing ? "true" : "false");
    }
    if (A.playing) { window.requestAnimationFrame(frame); }
  }

  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.classroom = Object.assign(ns.classroom || {}, {
    /* the run (anim-store), the speed, the scrub slider -> the scrub slider's max */
    animation: function (data, speed, dragged, value) {
      const nu = window.dash_clientside.no_update;
      const ctx = window.dash_clientside.callback_context;
      const trig = ctx && ctx.triggered && ctx.triggered.length ? ctx.triggered[0].prop_id : "";
      if (typeof speed === "number" && speed > 0) { A.speed = Math.min(1, Math.max(0.05, speed)); }
      let max = nu;
      if (trig.indexOf("anim-store") === 0 || A.data === null) {
        if (data && data.xs) {
          A.data = {fps: data.fps, duration_s: data.duration_s, on: data.on || [],
                    tension: data.tension || [],
                    cam_hz: data.cam_hz, xr: unpack(data.xr, POS_STEP),
                    xus: unpack(data.xus, POS_STEP), xs: unpack(data.xs, POS_STEP),
                    force: unpack(data.force, FORCE_STEP)};
          A.frame = carFrame(A.data);
          A.t = Math.min(A.t, A.data.duration_s);
          max = A.data.duration_s;
        } else {
          A.data = null;
          setPlaying(false);
        }
      } else if (trig.indexOf("anim-time") === 0) {
        const v = trig.indexOf("drag_value") > 0 ? dragged : value;
        if (typeof v === "number" && v !== A.pushed && A.data) {
          A.t = Math.max(0, Math.min(A.data.duration_s, v));
        }
      }
      window.requestAnimationFrame(draw);
      return max;
    }
  });

  /* step a parameter through its range: the next step only once the figures arrived */
  const sweep = {pid: null, k: 0, n: 9, btn: null, timer: null, start: null};

  function busy() {                    // a callback's answer is still awaited somewhere
    return !!document.querySelector("[data-dash-is-loading=true]");
  }

  /* a parameter's value as its control shows it (the number box of a log-scale one, the
     slider's thumb otherwise), or null */
  function controlValue(pid) {
    const el = document.getElementById(JSON.stringify({name: pid, type: "param"}));
    if (!el) { return null; }
    const thumb = el.tagName === "INPUT" ? null : el.querySelector("[role=slider]");
    const v = parseFloat(thumb ? thumb.getAttribute("aria-valuenow") : el.value);
    return Number.isFinite(v) ? v : null;
  }

  /* the sweep ends (its last step, or a second press): the parameter returns to the value
     it had when the sweep started */
  function stopSweep() {
    if (sweep.btn) {
      sweep.btn.setAttribute("aria-pressed", "false");
      sweep.btn.textContent = "▶";
    }
    clearTimeout(sweep.timer);
    if (sweep.pid && sweep.start !== null && sweep.k > 0) {
      window.dash_clientside.set_props({name: sweep.pid, type: "param"}, {value: sweep.start});
    }
    sweep.pid = null; sweep.btn = null; sweep.start = null;
  }

  function stepSweep() {
    if (!sweep.pid) { return; }
    // idle twice 100 ms apart: the state's answer and the figures' answer both arrived
    if (busy() || !sweep.idle) {
      sweep.idle = !busy();
      sweep.timer = setTimeout(stepSweep, 100);
      return;
    }
    sweep.idle = false;
    if (sweep.k >= sweep.n) { stopSweep(); return; }
    const b = sweep.btn, lo = parseFloat(b.dataset.min), hi = parseFloat(b.dataset.max);
    const log = b.dataset.log === "1", u = sweep.k / (sweep.n - 1);
    let v = log ? Math.log10(lo) + u * (Math.log10(hi) - Math.log10(lo)) : lo + u * (hi - lo);
    const step = parseFloat(b.dataset.step);
    if (!log && step > 0) { v = Math.round(v / step) * step; }
    const id = {name: sweep.pid, type: log ? "param-log" : "param"};
    window.dash_clientside.set_props(id, {value: Number(v.toPrecision(6))});
    sweep.k += 1;
    // a beat to watch each step, then wait for the answer before the next one
    sweep.timer = setTimeout(stepSweep, 700);
  }

  document.addEventListener("click", function (ev) {
    if (!ev.target.closest) { return; }
    if (ev.target.closest("#anim-play")) { setPlaying(!A.playing); return; }
    const b = ev.target.closest(".param-play");
    if (!b) { return; }
    const pid = b.dataset.param;
    const again = sweep.pid === pid;
    stopSweep();
    if (again) { return; }
    sweep.pid = pid; sweep.k = 0; sweep.btn = b; sweep.idle = false;
    sweep.start = controlValue(pid);
    b.setAttribute("aria-pressed", "true");
    b.textContent = "■";
    stepSweep();
  });
  window.qcarSweep = sweep;
})();
