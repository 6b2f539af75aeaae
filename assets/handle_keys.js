/* The loop graph's handles by keyboard (qcar_web/ui/panels/design_panel.py handle_keys_layer).
 *
 * One focusable slider per handle shape of the loop view, placed over the shape: Tab (and
 * Shift+Tab) goes from one to the next, so handles drawn on top of each other (the lead-lag's
 * p1 and p2) are each reached. On a focused handle:
 *   ArrowRight / ArrowUp    one step up (1/20 decade: x 1.122, 1 dB of the gain)
 *   ArrowLeft / ArrowDown   one step down
 *   Shift + an arrow        a fine step (1/200 decade: x 1.0116, 0.1 dB)
 *   Home / End              the parameter's range ends
 * A key moves the handle as a drag does: it relayouts the shape to its new position, the
 * graph reports the relayout, and handleMove (design_tools.js) and the server's drop
 * (designtools.moves_to_params, then the state path's clamps) set the parameter. When the
 * next figure arrives the line under the graph says the parameter's value as set (e.g.
 * "Zero z1 at 12.3 rad/s").
 *
 * handleKeys: the clientside callback of the loop-tools store ({"handles", "clicks",
 *   "keys": {pid: {label, unit, value, min, max, log, move}}}): redraws the sliders and
 *   announces a key's move once its design is back.
 */
(function () {
  "use strict";
  const STEP_DECADES = 0.05;
  const FINE_DECADES = 0.005;
  const KEYS = {ArrowRight: 1, ArrowUp: 1, ArrowLeft: -1, ArrowDown: -1};
  let tools = null;
  let pending = null;           // the parameter a key moved, announced when it comes back

  function layer() { return document.getElementById("handle-keys"); }
  function announcer() { return document.getElementById("handle-announce"); }
  function plotDiv() {
    const el = document.getElementById("loop-graph");
    return el ? el.querySelector(".js-plotly-plot") : null;
  }

  function fmt(v) { return isFinite(v) ? String(Number(v.toPrecision(4))) : "?"; }

  function valueText(k, v) { return fmt(v) + (k.unit ? " " + k.unit : ""); }

  function say(text) {
    const a = announcer();
    if (!a) { return; }
    // the same words twice are still read: clear first, then write on the next frame
    a.textContent = "";
    window.requestAnimationFrame(function () { a.textContent = text; });
  }

  function axisOf(gd, ref, letter) {
    const id = String(ref || letter).split(" ")[0];
    const name = letter + "axis" + id.slice(1);
    return gd._fullLayout ? gd._fullLayout[name] : null;
  }

  /* the pixel centre of a handle shape, relative to the layer */
  function pixelOf(gd, shape, box) {
    const xa = axisOf(gd, shape.xref, "x"), ya = axisOf(gd, shape.yref, "y");
    if (!xa || !ya || !xa.c2p || !ya.c2p) { return null; }
    const px = xa._offset + xa.c2p(shape.xanchor), py = ya._offset + ya.c2p(shape.yanchor);
    if (!isFinite(px) || !isFinite(py)) { return null; }
    const g = gd.getBoundingClientRect();
    return {left: g.left - box.left + px, top: g.top - box.top + py};
  }

  function render() {
    const lay = layer(), gd = plotDiv();
    if (!lay) { return; }
    const keys = (tools && tools.keys) || {};
    const handles = ((tools && tools.handles) || []).filter(function (s) {
      return s && keys[s.name];
    });
    const names = handles.map(function (s) { return s.name; });
    Array.prototype.slice.call(lay.children).forEach(function (el) {
      if (names.indexOf(el.dataset.pid) < 0) { el.remove(); }
    });
    if (gd && !gd.qcarHandleKeys && gd.on) {
      gd.qcarHandleKeys = true;
      gd.on("plotly_afterplot", render);
    }
    const box = lay.getBoundingClientRect();
    handles.forEach(function (shape, i) {
      const k = keys[shape.name];
      let el = lay.querySelector("[data-pid='" + CSS.escape(shape.name) + "']");
      if (!el) {
        el = document.createElement("div");
        el.className = "handle-key";
        el.dataset.pid = shape.name;
        el.tabIndex = 0;
        el.setAttribute("role", "slider");
        el.addEventListener("keydown", onKey);
      }
      if (lay.children[i] !== el) { lay.insertBefore(el, lay.children[i] || null); }
      el.setAttribute("aria-label", k.label + " (handle)");
      el.setAttribute("aria-valuemin", String(k.min));
      el.setAttribute("aria-valuemax", String(k.max));
      el.setAttribute("aria-valuenow", String(k.value));
      el.setAttribute("aria-valuetext", valueText(k, k.value));
      const at = gd ? pixelOf(gd, shape, box) : null;
      el.style.left = at ? at.left + "px" : "0px";
      el.style.top = at ? at.top + "px" : "0px";
    });
  }

  /* the shape's position for the value v of its parameter (as the drop reads it back) */
  function positionFor(gd, shape, k, v) {
    if (k.move === "x") { return {x: v, y: shape.yanchor}; }
    if (k.move === "gain") {
      return {x: shape.xanchor, y: shape.yanchor + 20 * Math.log10(v / k.value)};
    }
    return pathPoint(gd, shape, v);
  }

  /* ln(x + jy) of a pole-map point (x = -Re s, y = Im s), as loopviews._log_plane */
  function logPlane(x, y) { return [0.5 * Math.log(x * x + y * y), Math.atan2(y, x)]; }

  /* an LQ weight's handle: the point of its drawn pole path (the branch the handle is on)
     where the weight is v, log-linearly between the sweep's samples and on along the end
     segments past them (up to one segment), as loopviews.lq_weight_at reads it back */
  function pathPoint(gd, shape, v) {
    const clicks = (tools && tools.clicks) || {};
    const here = logPlane(shape.xanchor, shape.yanchor);
    let best = null;
    (gd._fullData || []).forEach(function (tr, i) {
      if (clicks[String(i)] !== shape.name || !tr.x || !tr.customdata) { return; }
      const pts = [];
      for (let j = 0; j < tr.x.length; j++) {
        if (tr.x[j] > 0 && tr.customdata[j] > 0) {
          pts.push({q: logPlane(tr.x[j], tr.y[j]), lw: Math.log(tr.customdata[j])});
        }
      }
      if (pts.length < 2) { return; }
      const d = Math.min.apply(null, pts.map(function (p) {
        return Math.hypot(p.q[0] - here[0], p.q[1] - here[1]);
      }));
      if (!best || d < best.d) { best = {d: d, pts: pts}; }
    });
    if (!best) { return null; }
    const pts = best.pts.slice().sort(function (a, b) { return a.lw - b.lw; });
    const lw = Math.log(v), n = pts.length;
    let k = 0;
    while (k < n - 2 && lw > pts[k + 1].lw) { k++; }
    const a = pts[k], b = pts[k + 1];
    const t = Math.max(-1, Math.min(2, (lw - a.lw) / ((b.lw - a.lw) || 1)));
    const re = a.q[0] + t * (b.q[0] - a.q[0]), im = a.q[1] + t * (b.q[1] - a.q[1]);
    return {x: Math.exp(re) * Math.cos(im), y: Math.exp(re) * Math.sin(im)};
  }

  function onKey(ev) {
    const el = ev.currentTarget, gd = plotDiv();
    const k = tools && tools.keys ? tools.keys[el.dataset.pid] : null;
    const dir = KEYS[ev.key];
    if (!k || !gd || (dir === undefined && ev.key !== "Home" && ev.key !== "End")) { return; }
    ev.preventDefault();
    const shapes = (gd.layout && gd.layout.shapes) || [];
    const i = shapes.findIndex(function (s) { return s && s.name === el.dataset.pid; });
    if (i < 0) { return; }
    let v = ev.key === "Home" ? k.min : ev.key === "End" ? k.max
      : k.value * Math.pow(10, dir * (ev.shiftKey ? FINE_DECADES : STEP_DECADES));
    v = Math.min(k.max, Math.max(k.min, v));
    if (Math.abs(v - k.value) <= 1e-9 * Math.abs(k.value)) {
      say(k.label + " at " + valueText(k, k.value) + ", the end of its range");
      return;
    }
    const at = positionFor(gd, shapes[i], k, v);
    if (!at || !isFinite(at.x) || !isFinite(at.y)) { return; }
    pending = el.dataset.pid;
    const update = {};
    update["shapes[" + i + "].xanchor"] = at.x;
    update["shapes[" + i + "].yanchor"] = at.y;
    window.Plotly.relayout(gd, update);
  }

  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.qcar = Object.assign(ns.qcar || {}, {
    handleKeys: function (data) {
      tools = data && typeof data === "object" ? data : null;
      window.requestAnimationFrame(render);
      const k = pending && tools && tools.keys ? tools.keys[pending] : null;
      if (k) {
        say(k.label + " at " + valueText(k, k.value));
        pending = null;
      }
      return window.dash_clientside.no_update;
    }
  });

  window.addEventListener("resize", function () { window.requestAnimationFrame(render); });
})();
