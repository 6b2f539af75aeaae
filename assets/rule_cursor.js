/* The fuzzy rule viewer's time cursor (#time-cursor) drawn on the velocity and current graphs,
   in the browser (animation.js's overlay: no relayout, no server round trip).  It follows the
   slider, a redraw of the graphs, and hides while the designer is hidden. */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.fuzzy = Object.assign(ns.fuzzy || {}, {
    ruleCursor: function (timeS, _figure, hidden) {
      const draw = function () {
        if (!window.qcarAnim || !window.qcarAnim.overlay) { return; }
        const on = !hidden && typeof timeS === "number" && isFinite(timeS);
        window.qcarAnim.overlay(on ? timeS : null, "rule-cursor");
      };
      // after Plotly has drawn the new figure: its axes place the cursor
      window.requestAnimationFrame(function () { window.requestAnimationFrame(draw); });
      return typeof timeS === "number" ? timeS : null;
    }
  });
})();
