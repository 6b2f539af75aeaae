/* The classroom in the browser: presentation mode and the controls' drawer
   (qcar_web/ui/panels/classroom.py).  No server request: the class on #app does it all. */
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
    /* The narrowed ("basics") view: the URL's search + the controller -> [bar hidden, its
       text, the link out].  show=ll-gain.road-freq keeps those parameters' controls (and the
       controller kinds and sections it names: requirements, tools); every other control,
       the other controllers' choices and the empty panels are hidden in the page (the
       server's link keeps show= through every change, qcar_web/ui/viewmodels/state.py). */
    narrow: function (search, controller) {
      const params = new URLSearchParams(search || "");
      const value = params.get("show");
      const words = value === null ? null : value.split(".").filter(Boolean);
      const keep = new Set(words || []);
      const narrowed = words !== null;
      function panelName(el) {
        const panel = el.closest("fieldset.panel");
        return panel ? panel.id.replace(/^panel-/, "") : "";
      }
      document.querySelectorAll(".sidebar .param").forEach(function (box) {
        const kept = keep.has(box.id) || keep.has(panelName(box));
        box.classList.toggle("narrowed-out", narrowed && !kept);
      });
      document.querySelectorAll(".sidebar fieldset.panel").forEach(function (panel) {
        const any = panel.querySelector(".param:not(.narrowed-out)") !== null;
        panel.classList.toggle("narrowed-out", narrowed && !any);
      });
      document.querySelectorAll("#controller input[type=radio]").forEach(function (input) {
        const label = input.closest("label") || input.parentElement;
        const own = input.value === controller || keep.has(input.value);
        label.classList.toggle("narrowed-out", narrowed && !own);
      });
      document.querySelectorAll(".design-tools").forEach(function (bar) {
        bar.classList.toggle("narrowed-out", narrowed && !keep.has("tools"));
      });
      params.delete("show");
      const rest = params.toString();
      const shown = document.querySelectorAll(".sidebar .param:not(.narrowed-out)").length;
      return [!narrowed,
              narrowed ? "Basics view: " + shown + " control" + (shown === 1 ? "" : "s") +
                " shown." : "",
              (window.location.pathname || "/") + (rest ? "?" + rest : "")];
    },
    /* the room store -> whether the live view's poll is off (on only in a room) */
    livePoll: function (data) {
      return !(data && typeof data === "object" && data.code);
    },
    /* the teacher's lesson file -> what the server is sent (the Data tab's gate: a file over
       the cap stays here, the server hears its size); the file input is emptied so that the
       same file chosen again (edited) is a new upload */
    lessonFile: function (contents, filename, limits) {
      const input = document.querySelector("#room-lesson-upload input[type=file]");
      if (input) { input.value = ""; }
      return window.dash_clientside.datatab.gate(contents, filename, limits);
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
