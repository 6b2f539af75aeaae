/* Slider drags throttled to what the server keeps up with (qcar_web/ui/panels/throttle.py).
   Sliders report their position while dragged as drag_value and their value on release.
   `forward` turns a drag position into the slider's value (what state_sync.js writes into
   the design store) only when no answer is outstanding; otherwise it notes which slider
   moved.  `release` runs when the figures' answer arrives (the readout is redrawn): it sends
   that slider's newest position if it still differs from its value.  So one change at a time
   is on its way and every position in between is dropped, never queued. */
(function () {
  "use strict";
  const ns = (window.dash_clientside = window.dash_clientside || {});
  /* An answer older than this no longer holds the gate (a lost or failed request). */
  const HOLD_MS = 3000;

  function key(id) {
    if (typeof id !== "object" || id === null) { return String(id); }
    return JSON.stringify(Object.keys(id).sort().reduce(function (o, k) {
      o[k] = id[k]; return o;
    }, {}));
  }

  function flat(list) {
    const out = [];
    (list || []).forEach(function (e) {
      if (Array.isArray(e)) { e.forEach(function (x) { out.push(x); }); } else { out.push(e); }
    });
    return out;
  }

  function busy(gate) {
    return !!(gate && gate.busy && Date.now() - (gate.since || 0) < HOLD_MS);
  }

  function send(id, value) {
    ns.set_props(id, {value: value});
    return {busy: true, since: Date.now(), waiting: null};
  }

  ns.throttle = Object.assign(ns.throttle || {}, {
    /* Any slider's drag_value -> the gate; sets that slider's value when the gate is open.
       A drag_value equal to the value is no drag (a slider set by a link, an import or a
       reset follows its value): nothing to send. */
    forward: function () {
      const nu = ns.no_update;
      const ctx = ns.callback_context;
      const id = ctx && ctx.triggered_id;
      if (id === undefined || id === null) { return nu; }
      const gate = ctx.states_list[0] ? ctx.states_list[0].value : null;
      const mine = function (e) { return key(e.id) === key(id); };
      const entry = flat(ctx.inputs_list).filter(mine)[0];
      const value = flat(ctx.states_list.slice(1)).filter(mine)[0];
      if (!entry || typeof entry.value !== "number") { return nu; }
      if (value && value.value === entry.value) { return nu; }
      if (busy(gate)) { return {busy: true, since: gate.since, waiting: id}; }
      return send(id, entry.value);
    },
    /* The figures answered: send the waiting slider's newest position, or open the gate
       and hand the settled design to the parameter notes. */
    release: function () {
      const ctx = ns.callback_context;
      const gate = arguments[1], store = arguments[2];
      const waiting = gate && gate.waiting;
      const settled = [{busy: false, since: 0, waiting: null}, store];
      if (!waiting) { return settled; }
      const states = flat(ctx.states_list);
      const find = function (prop) {
        return states.filter(function (e) {
          return key(e.id) === key(waiting) && e.property === prop;
        })[0];
      };
      const drag = find("drag_value"), value = find("value");
      if (!drag || typeof drag.value !== "number" || (value && value.value === drag.value)) {
        return settled;
      }
      return [send(waiting, drag.value), ns.no_update];
    }
  });
})();
