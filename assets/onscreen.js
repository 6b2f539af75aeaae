/* The detail box is drawn only while on screen (qcar_web/ui/panels/onscreen.py).  An
   IntersectionObserver watches #detail-box and writes whether any of it is in the viewport
   into the detail-on-screen store, only when that changes.  A MutationObserver follows the
   box when Dash replaces or removes it (a tab change): a removed box is off screen.  Without
   IntersectionObserver nothing is written and the store keeps its default, true: the
   detail is drawn with every answer, as before.  `shown` (a clientside callback) passes the
   flag's coming true on to detail-shown, the figures callback's input; its going false
   costs no request. */
(function (root) {
  "use strict";
  const BOX = "detail-box", FLAG = "detail-on-screen";

  function shown(flag) {
    return flag === true ? Date.now() : root.dash_clientside.no_update;
  }

  const ns = (root.dash_clientside = root.dash_clientside || {});
  ns.onscreen = Object.assign(ns.onscreen || {}, {shown: shown});

  if (typeof document === "undefined" || typeof root.IntersectionObserver === "undefined") {
    return;
  }
  let box = null, last = true;           // the store's default (onscreen.stores)

  function report(on) {
    const set = root.dash_clientside && root.dash_clientside.set_props;
    if (on === last || !set) { return; }
    last = on;
    set(FLAG, {data: on});
  }

  const io = new root.IntersectionObserver(function (entries) {
    entries.forEach(function (e) { if (e.target === box) { report(e.isIntersecting); } });
  });

  function follow() {
    const el = document.getElementById(BOX);
    if (el === box) { return; }
    if (box) { io.unobserve(box); }
    box = el;
    if (box) { io.observe(box); } else { report(false); }
  }

  function start() {
    new MutationObserver(follow).observe(document.body, {childList: true, subtree: true});
    follow();
  }
  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else { start(); }
})(typeof window !== "undefined" ? window : globalThis);
