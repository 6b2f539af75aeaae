/* Clientside callbacks of the design tools (qcar_web/ui/panels/design_panel.py).
 *
 * handleMove: forward a loop-graph relayout to the server only when it moved one of the
 *   handle shapes (the first shapes of the figure, listed in the loop-tools store), with
 *   those shapes: zooms, autoscales and the cursor's own relayouts cost no round trip.
 * linkCursor: hovering a frequency in one frequency view (Bode, sensitivity: the x axis is
 *   the frequency; Nyquist, Nichols: the curve's customdata is) marks the same frequency in
 *   the other graph, by a relayout of a "cursor" shape in the page (no server round trip).
 * loopHere: the toggle that puts the loop view where the run's graphs are (style.css
 *   ".tune.loop-first"), for a screen too low for both; pressed again, the graphs come back.
 */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.qcar = Object.assign(ns.qcar || {}, {
    loopHere: function (clicks) {
      const on = (clicks || 0) % 2 === 1;
      // a readout taller than usual (warnings) must not push the view off the screen
      window.requestAnimationFrame(function () {
        const cell = document.querySelector(on ? ".loop-cell" : ".grid-run");
        if (cell) { cell.scrollIntoView({block: "nearest"}); }
      });
      return [on ? "tune loop-first" : "tune", on ? "true" : "false",
              on ? "Show the run's graphs here" : "Show the loop view here"];
    },

    handleMove: function (relayout, tools) {
      const none = window.dash_clientside.no_update;
      if (!relayout || !tools || !tools.handles || !tools.handles.length) { return none; }
      const n = tools.handles.length;
      let hit = false;
      Object.keys(relayout).forEach(function (k) {
        const m = /^shapes\[(\d+)\]/.exec(k);
        if ((m && +m[1] < n) || k === "shapes") { hit = true; }
      });
      if (!hit) { return none; }
      return {relayout: relayout, handles: tools.handles, view: tools.view, at: Date.now()};
    },

    linkCursor: function (loopHover, detailHover) {
      const none = window.dash_clientside.no_update;
      const trig = (window.dash_clientside.callback_context.triggered || [])[0];
      if (!trig) { return none; }
      const fromLoop = trig.prop_id.indexOf("loop-graph") === 0;
      const hover = fromLoop ? loopHover : detailHover;
      const src = plotDiv(fromLoop ? "loop-graph" : "detail-graph");
      const dst = plotDiv(fromLoop ? "detail-graph" : "loop-graph");
      if (!hover || !hover.points || !hover.points.length || !src || !dst) { return none; }
      const w = frequencyOf(src, hover.points[0]);
      if (!(w > 0) || !dst.layout || !dst.layout.meta || !dst.layout.meta.freq) { return none; }
      markFrequency(dst, w);
      return w;
    }
  });

  function plotDiv(id) {
    const el = document.getElementById(id);
    return el ? el.querySelector(".js-plotly-plot") : null;
  }

  function frequencyOf(gd, pt) {
    const kind = gd.layout && gd.layout.meta && gd.layout.meta.freq;
    if (kind === "x") { return +pt.x; }
    if (kind === "customdata" && typeof pt.customdata === "number") { return pt.customdata; }
    return NaN;
  }

  function markFrequency(gd, w) {
    const shapes = (gd.layout.shapes || []);
    const kind = gd.layout.meta.freq, update = {}, at = shapes.length;
    let i;
    const add = [];
    if (kind === "x") {
      ["x", "x2"].forEach(function (ax) {
        const name = ax === "x" ? "xaxis" : "xaxis2";
        if (gd.layout[name]) {
          add.push({type: "line", name: "cursor", xref: ax, x0: w, x1: w, yref: "paper",
                    y0: 0, y1: 1, layer: "below", line: {color: "#ff6f00", width: 1.5}});
        }
      });
    } else {
      (gd._fullData || []).forEach(function (tr) {
        if (tr.meta !== "freq" || !tr.customdata || !tr.customdata.length) { return; }
        const cd = tr.customdata;
        let best = 0;
        for (i = 1; i < cd.length; i++) {
          if (Math.abs(Math.log(cd[i] / w)) < Math.abs(Math.log(cd[best] / w))) { best = i; }
        }
        add.push({type: "circle", name: "cursor", xref: "x", yref: "y", xsizemode: "pixel",
                  ysizemode: "pixel", xanchor: tr.x[best], yanchor: tr.y[best], x0: -6, x1: 6,
                  y0: -6, y1: 6, layer: "below", line: {color: "#ff6f00", width: 2}});
      });
    }
    // reuse the slots of the cursor shapes drawn before (keyed updates above the handles'
    // indices, so the handle filter ignores them), append the rest
    const slots = [];
    for (i = 0; i < shapes.length; i++) {
      if (shapes[i] && shapes[i].name === "cursor") { slots.push(i); }
    }
    add.forEach(function (shape, k) {
      update["shapes[" + (k < slots.length ? slots[k] : at + k - slots.length) + "]"] = shape;
    });
    window.Plotly.relayout(gd, update);
  }
})();
