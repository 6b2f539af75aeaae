/* The keyboard shortcuts dialog (qcar_web/ui/viewmodels/shortcuts.py): "?" opens it (anywhere but a
   text box; so does the header's "Shortcuts (?)" button), modal: the rest of the page is inert
   and Tab stays inside it; Escape (the browser's own cancel of a modal dialog) or its Close
   button closes it and the focus goes back where it was. */
(function () {
  "use strict";
  let opener = null;

  function dialog() { return document.getElementById("shortcuts-dialog"); }

  function typing(t) {
    return !!t && (t.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(t.tagName));
  }

  function open() {
    const d = dialog();
    if (!d || d.open || !d.showModal) { return; }
    opener = document.activeElement;
    d.showModal();
    const close = document.getElementById("shortcuts-close");
    if (close) { close.focus(); }
  }

  function focusables(d) {
    return Array.prototype.slice.call(d.querySelectorAll(
      "button, [href], input, select, textarea, [tabindex]:not([tabindex='-1'])"));
  }

  document.addEventListener("keydown", function (ev) {
    const d = dialog();
    if (d && d.open && ev.key === "Tab") {
      // keep the focus inside the dialog: wrap around at either end
      const f = focusables(d);
      if (!f.length) { ev.preventDefault(); return; }
      const k = f.indexOf(document.activeElement);
      if (ev.shiftKey ? k <= 0 : k === f.length - 1 || k < 0) {
        ev.preventDefault();
        f[ev.shiftKey ? f.length - 1 : 0].focus();
      }
      return;
    }
    if (ev.key === "?" && !ev.ctrlKey && !ev.metaKey && !ev.altKey && !typing(ev.target)) {
      ev.preventDefault();
      open();
    }
  });

  document.addEventListener("click", function (ev) {
    const t = ev.target && ev.target.closest ?
      ev.target.closest("#shortcuts-open, #shortcuts-close") : null;
    if (!t) { return; }
    if (t.id === "shortcuts-open") { open(); } else if (dialog()) { dialog().close(); }
  });

  // "close" does not bubble: caught on the way down. The Escape key closes a modal dialog
  // by itself (its "cancel"), as does the Close button; either way the focus goes back.
  document.addEventListener("close", function (ev) {
    if (ev.target !== dialog()) { return; }
    const back = opener;
    opener = null;
    if (back && back.focus && document.contains(back)) { back.focus(); }
  }, true);
})();
