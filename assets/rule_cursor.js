/* The fuzzy rule viewer's time cursor (#time-cursor) drawn on the velocity and current graphs,
   in the browser (animation.js's overlay: no relayout, no server round trip).  It follows the
   slider, a redraw of the graphs, and hides while the designer is hidden. */
window.dash_clientside = Object.assign({}, window.dash_clientside, {
  fuzzy: {
    ruleCursor: function (timeS, _figure, hidden) {
      var draw = function () {
        if (!window.qcarAnim || !window.qcarAnim.overlay) { return; }
        var on = !hidden && typeof timeS === "number" && isFinite(timeS);
        window.qcarAnim.overlay(on ? timeS : null, "rule-cursor");
      };
      // after Plotly has drawn the new figure: its axes place the cursor
      window.requestAnimationFrame(function () { window.requestAnimationFrame(draw); });
      return typeof timeS === "number" ? timeS : null;
    }
  }
});
