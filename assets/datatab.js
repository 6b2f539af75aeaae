/* The Data tab's upload gate (qcar_web/ui/panels/layout.py, callbacks.py): a file over the cap
   (data-limits store, dataview.MAX_UPLOAD_BYTES) stays in the browser; the server is told
   only its size and answers with the sentence that names the limit and the library call
   for bigger files (dataview.too_large).  The room's lesson upload passes through it too
   (classroom.lessonFile, the room-lesson-limits store). */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  ns.datatab = Object.assign(ns.datatab || {}, {
    gate: function (contents, filename, limits) {
      if (typeof contents !== "string" || !contents) { return null; }
      const body = contents.slice(contents.indexOf(",") + 1);
      const pad = body.endsWith("==") ? 2 : body.endsWith("=") ? 1 : 0;
      const bytes = Math.floor(body.length * 3 / 4) - pad;
      const max = limits && typeof limits.max_bytes === "number" ? limits.max_bytes : Infinity;
      if (bytes > max) { return {too_large_bytes: bytes, filename: filename || ""}; }
      return {contents: contents, filename: filename || ""};
    }
  });
})();
