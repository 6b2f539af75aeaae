/* The classroom in the browser: presentation mode and the controls' drawer
   (qcar_web/ui/classroom.py).  No server request: the class on #app does it all. */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.classroom = Object.assign(ns.classroom || {}, {
    /* present-toggle value + the URL's search -> [toggle value, search, #app class]. */
    present: function (value, search) {
      const nu = window.dash_clientside.no_update;
      const ctx = window.dash_clientside.callback_context;
      const trig = ctx && ctx.triggered && ctx.triggered.length ? ctx.triggered[0].prop_id : "";
      const params = new URLSearchParams(search || "");
      const inUrl = params.get("view") === "present";
      const checked = Array.isArray(value) && value.indexOf("present") >= 0;
      const on = trig.indexOf("present-toggle") === 0 ? checked : inUrl;
      if (on) { params.set("view", "present"); } else { params.delete("view"); }
      const s = params.toString();
      return [checked === on ? nu : (on ? ["present"] : []),
              inUrl === on ? nu : (s ? "?" + s : ""),
              on ? "app present" : "app"];
    },
    /* figure signatures + the applied lesson step -> the goal check's trigger; nothing (no
       server request) while no lesson step is applied. */
    goalTrigger: function (signatures, applied) {
      if (!Array.isArray(applied)) { return window.dash_clientside.no_update; }
      return {signatures: signatures || null, applied: applied};
    }
  });

  document.addEventListener("click", function (ev) {
    const btn = ev.target.closest ? ev.target.closest("#drawer-toggle") : null;
    if (!btn) { return; }
    const app = document.getElementById("app");
    const open = !app.classList.contains("drawer-open");
    app.classList.toggle("drawer-open", open);
    btn.setAttribute("aria-expanded", open ? "true" : "false");
  });
})();
