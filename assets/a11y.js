/* Accessibility of what Dash and Plotly render (no server request):
   - dcc.Tabs' divs become an ARIA tablist: role=tab, aria-selected, a roving tabindex,
     arrow keys / Home / End move and select, Enter / Space select;
   - slider handles get the accessible name of their parameter (and log sliders the value
     as text);
   - Plotly's toolbar buttons leave the Tab order (the graphs' data are in the readout,
     the table and the CSV export);
   - the "?" toggletips open on tap / click and close with Escape. */
(function () {
  "use strict";
  let queued = false;

  function label(el) {
    const box = el.closest(".param, .anim-row");
    let lab = box ? box.querySelector(".param-label, .anim-label") : null;
    // else the <label for=...> of the component around it (a dcc.Slider's id is on its
    // container, which the label names)
    for (let up = el.parentElement; !lab && up; up = up.parentElement) {
      if (up.id) { lab = document.querySelector("label[for='" + CSS.escape(up.id) + "']"); }
    }
    return lab ? lab.textContent.trim() : null;
  }

  function fixTabs() {
    document.querySelectorAll(".tab-container").forEach(function (bar) {
      if (bar.getAttribute("role") !== "tablist") { bar.setAttribute("role", "tablist"); }
      bar.querySelectorAll(":scope > .tab").forEach(function (tab, k) {
        const sel = tab.classList.contains("tab--selected");
        if (tab.getAttribute("role") !== "tab") { tab.setAttribute("role", "tab"); }
        if (!tab.id) { tab.id = (bar.id || "tabs") + "-tab-" + k; }
        if (tab.getAttribute("aria-selected") !== String(sel)) {
          tab.setAttribute("aria-selected", String(sel));
        }
        const ti = sel ? "0" : "-1";
        if (tab.getAttribute("tabindex") !== ti) { tab.setAttribute("tabindex", ti); }
      });
      const panel = bar.parentElement && bar.parentElement.querySelector(":scope > .tab-content");
      const cur = bar.querySelector(".tab--selected");
      if (panel && panel.getAttribute("role") !== "tabpanel") {
        panel.setAttribute("role", "tabpanel");
      }
      if (panel && cur && panel.getAttribute("aria-labelledby") !== cur.id) {
        panel.setAttribute("aria-labelledby", cur.id);
      }
    });
  }

  function fixSliders() {
    document.querySelectorAll("[role=slider]").forEach(function (th) {
      if (!th.getAttribute("aria-label")) {
        const name = label(th);
        if (name) { th.setAttribute("aria-label", name); }
      }
      const box = th.closest(".log-row");
      if (box) {
        const v = Math.pow(10, parseFloat(th.getAttribute("aria-valuenow")));
        const txt = isFinite(v) ? String(Number(v.toPrecision(4))) : "";
        if (txt && th.getAttribute("aria-valuetext") !== txt) {
          th.setAttribute("aria-valuetext", txt);
        }
      }
    });
  }

  function fixToolbars() {
    document.querySelectorAll(".modebar-btn:not([tabindex='-1'])").forEach(function (b) {
      b.setAttribute("tabindex", "-1");
    });
  }

  /* Dash 4 draws radio items and checklists as listbox/option around native inputs (a
     nested-interactive pattern): the native radios and checkboxes carry the semantics, so
     the container becomes a radiogroup / group and the options plain labels. */
  function fixOptionLists() {
    const lists = ".dash-options-list.dash-radioitems, .dash-options-list.dash-checklist";
    document.querySelectorAll(".dash-options-list[role=listbox]").forEach(function (list) {
      if (!list.matches(lists)) { return; }
      const radio = list.classList.contains("dash-radioitems");
      list.setAttribute("role", radio ? "radiogroup" : "group");
      const box = list.closest(".param, .selector");
      const lab = box ? box.querySelector(".param-label") : null;
      if (lab && !list.getAttribute("aria-label")) {
        list.setAttribute("aria-label", lab.textContent.trim());
      }
    });
    const options = ".dash-options-list-option[role=option], " +
      ".dash-options-list-option[aria-selected]";
    document.querySelectorAll(options).forEach(function (o) {
      if (o.parentElement && o.parentElement.matches(lists)) {
        o.removeAttribute("role"); o.removeAttribute("aria-selected");
      }
    });
  }

  /* inputs Dash renders without a name: a slider's entry box, the upload's file input,
     the dropdown's keyboard focus target (which Dash also hides from assistive technology) */
  function fixInputs() {
    const unnamed = ":is(.param, .anim-row) input:not([aria-label])" +
      ":not([type=radio]):not([type=checkbox])";
    document.querySelectorAll(unnamed).forEach(function (inp) {
      if (inp.id && document.querySelector("label[for='" + CSS.escape(inp.id) + "']")) {
        return;
      }
      const name = label(inp);
      if (name) { inp.setAttribute("aria-label", name); }
    });
    document.querySelectorAll("input[type=file]:not([aria-label])").forEach(function (inp) {
      inp.setAttribute("aria-label", "Import design (JSON)");
    });
    document.querySelectorAll(".dash-dropdown-focus-target[aria-hidden]").forEach(function (inp) {
      const btn = inp.parentElement && inp.parentElement.querySelector("button.dash-dropdown");
      inp.removeAttribute("aria-hidden");
      if (btn && btn.getAttribute("aria-labelledby")) {
        inp.setAttribute("aria-labelledby", btn.getAttribute("aria-labelledby"));
      }
    });
  }

  function fixAll() {
    queued = false;
    if (document.documentElement.lang !== "en") { document.documentElement.lang = "en"; }
    fixTabs(); fixSliders(); fixToolbars(); fixOptionLists(); fixInputs();
  }

  function queue() {
    if (!queued) { queued = true; window.requestAnimationFrame(fixAll); }
  }

  function move(tab, step) {
    const tabs = Array.prototype.slice.call(tab.parentElement.querySelectorAll(":scope > .tab"));
    const k = tabs.indexOf(tab);
    const n = tabs.length;
    const next = step === "first" ? tabs[0]
      : step === "last" ? tabs[n - 1] : tabs[(k + step + n) % n];
    next.click();
    next.focus();
  }

  document.addEventListener("keydown", function (ev) {
    const t = ev.target;
    if (t && t.getAttribute && t.getAttribute("role") === "tab") {
      const keys = {ArrowRight: 1, ArrowLeft: -1, Home: "first", End: "last"};
      if (ev.key in keys) { ev.preventDefault(); move(t, keys[ev.key]); return; }
      if (ev.key === "Enter" || ev.key === " ") { ev.preventDefault(); t.click(); return; }
    }
    if (ev.key === "Escape") {
      document.querySelectorAll(".tip[aria-expanded=true]").forEach(function (b) {
        b.setAttribute("aria-expanded", "false");
      });
    }
  });

  document.addEventListener("click", function (ev) {
    const tip = ev.target.closest ? ev.target.closest(".tip") : null;
    document.querySelectorAll(".tip[aria-expanded=true]").forEach(function (b) {
      if (b !== tip) { b.setAttribute("aria-expanded", "false"); }
    });
    if (tip) {
      const open = tip.getAttribute("aria-expanded") === "true";
      tip.setAttribute("aria-expanded", open ? "false" : "true");
    }
  });

  function start() {
    new MutationObserver(queue).observe(document.body, {
      childList: true, subtree: true, attributes: true,
      attributeFilter: ["class", "aria-valuenow", "aria-selected", "role", "aria-hidden"]});
    queue();
  }
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else { start(); }
})();
