/* The Studies tab's graph while it does not show the study asked for (qcar_web/ui/studies_tab.py):
   "Run" marks it stale (it still shows the previous study until the answer arrives), the
   answer's figure marks it current, and a cancel leaves it stale: dimmed, with the note
   saying whose graph it is. */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.studies = Object.assign(ns.studies || {}, {
    stale: function () {
      const ctx = window.dash_clientside.callback_context;
      const trig = ctx && ctx.triggered && ctx.triggered.length ? ctx.triggered[0].prop_id : "";
      return trig.indexOf("study-graph.") === 0 ? "study-graph" : "study-graph study-stale";
    }
  });
})();
