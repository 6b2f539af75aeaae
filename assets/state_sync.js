/* The state bookkeeping of a parameter change, in the browser
   (qcar_web/ui/panels/state_sync.py).

   A parameter's control (a slider, its entry box, a log-scale parameter's number box or
   log10 slider, radio items) changed to a value the browser can validate: `change` writes
   the design store, the URL's search and the permalink exactly as the server's state
   callback would (qcar_web/ui/viewmodels/views.py sync_state, state.to_query), with no
   request.  Any other value (out of range, not a number, a non-integer for an integer
   parameter, a fuzzy design text, a fuzzy knob that rebuilds edited sets, a switch-off time
   outside the run) is handed to the server's state callback through the sync-handoff store:
   it cleans it and says why, as before.  The table of ranges comes from the server
   (views.client_spec).  `page` passes on the URL searches this file did not write itself:
   the server's state callback, the pins, the room and the lesson read links from it, so a
   slider change costs them no request.  tests/ui/panels/test_state_sync.py runs these
   functions in node against the Python they copy. */
(function (root) {
  "use strict";

  /* Python's repr(float): the shortest digits that read back to x (toExponential() gives
     them), fixed notation for 1e-4 <= |x| < 1e16, else d.ddde+XX with two exponent digits. */
  function pyFloat(x) {
    if (Number.isNaN(x)) { return "nan"; }
    if (!Number.isFinite(x)) { return x > 0 ? "inf" : "-inf"; }
    if (x === 0) { return Object.is(x, -0) ? "-0.0" : "0.0"; }
    const sign = x < 0 ? "-" : "";
    const parts = Math.abs(x).toExponential().split("e");
    const digits = parts[0].replace(".", "");
    const n = parseInt(parts[1], 10);
    if (n < -4 || n >= 16) {
      const mant = digits[0] + (digits.length > 1 ? "." + digits.slice(1) : "");
      const e = Math.abs(n);
      return sign + mant + "e" + (n < 0 ? "-" : "+") + (e < 10 ? "0" : "") + e;
    }
    if (n < 0) { return sign + "0." + "0".repeat(-n - 1) + digits; }
    const whole = digits.slice(0, n + 1).padEnd(n + 1, "0");
    return sign + whole + "." + (digits.slice(n + 1) || "0");
  }

  /* state._fmt: repr for a float parameter, str otherwise. */
  function fmt(row, v) {
    if (row && row.kind === "float" && typeof v === "number") { return pyFloat(v); }
    if (typeof v === "number" && Number.isInteger(v)) { return BigInt(v).toString(); }
    return String(v);
  }

  /* state._equal: math.isclose(a, b, rel_tol=1e-12) for numbers, == otherwise. */
  function equal(a, b) {
    if (typeof a === "number" && typeof b === "number") {
      if (a === b) { return true; }
      if (!Number.isFinite(a) || !Number.isFinite(b)) { return false; }
      return Math.abs(a - b) <= 1e-12 * Math.max(Math.abs(a), Math.abs(b));
    }
    return a === b;
  }

  /* urllib.parse.quote_plus: letters, digits and _.-~ kept, space as +, UTF-8 %XX. */
  function quotePlus(s) {
    return encodeURIComponent(String(s)).replace(/[!'()*]/g, function (c) {
      return "%" + c.charCodeAt(0).toString(16).toUpperCase();
    }).replace(/%20/g, "+");
  }

  function unquotePlus(s) {
    const t = s.replace(/\+/g, " ");
    try { return decodeURIComponent(t); } catch (e) { return t; }   // Python keeps bad %XX
  }

  /* urllib.parse.parse_qsl(search.lstrip("?"), keep_blank_values=False). */
  function parseQsl(search) {
    const out = [];
    search.replace(/^\?+/, "").split("&").forEach(function (item) {
      const i = item.indexOf("=");
      if (!item || i < 0 || i === item.length - 1) { return; }
      out.push([unquotePlus(item.slice(0, i)), unquotePlus(item.slice(i + 1))]);
    });
    return out;
  }

  /* state.classroom_query: the classroom's keys of a search, in their order. */
  function classroomQuery(spec, search) {
    if (typeof search !== "string" || search.length > spec.max_query_len) { return []; }
    const pairs = new Map();                       // dict(...): the last one wins
    parseQsl(search).forEach(function (kv) { pairs.set(kv[0], kv[1]); });
    const re = new RegExp("^(?:" + spec.classroom_value + ")$");
    return spec.classroom_keys.filter(function (k) {
      return pairs.has(k) && re.test(pairs.get(k));
    }).map(function (k) { return [k, pairs.get(k)]; });
  }

  /* state._named_reading: a named reading's two choices as `assumptions=NAME` where the
     first of them stood (the default reading writes nothing). */
  function namedReading(spec, items, params) {
    const r = spec.reading;
    if (!r || !r.params.every(function (p) { return own(params, p); })) { return items; }
    let name = null;
    r.named.forEach(function (nv) {
      if (name === null && nv[1].every(function (v, k) { return params[r.params[k]] === v; })) {
        name = nv[0];
      }
    });
    if (name === null || name === r.default) { return items; }
    const at = items.findIndex(function (kv) { return r.params.indexOf(kv[0]) >= 0; });
    const rest = items.filter(function (kv) { return r.params.indexOf(kv[0]) < 0; });
    return rest.slice(0, at).concat([[r.key, name]], rest.slice(at));
  }

  /* state.to_query: the controller, the parameters off their defaults, the tab, `keep`. */
  function toQuery(spec, controller, params, tab, keep) {
    const items = [["controller", controller]];
    spec.order.forEach(function (pid) {
      const row = spec.params[pid];
      if (Object.prototype.hasOwnProperty.call(params, pid) && !equal(params[pid], row.default)) {
        items.push([pid, fmt(row, params[pid])]);
      }
    });
    const named = namedReading(spec, items, params);
    if (spec.tabs.indexOf(tab) >= 0 && tab !== spec.default_tab) {
      named.push([spec.tab_param, tab]);
    }
    return "?" + named.concat(keep || []).map(function (kv) {
      return quotePlus(kv[0]) + "=" + quotePlus(kv[1]);
    }).join("&");
  }

  /* float(f"{x:.4g}") for 0 < x < 1e21: toPrecision(100) spells x's binary value exactly
     in this range, rounded here half to even on those digits as Python does (toPrecision(4)
     would round an exact tie up). */
  function round4g(x) {
    const parts = x.toPrecision(100).split("e");
    const s = parts[0];
    const point = s.indexOf(".");
    const all = s.replace(".", "");
    const lead = all.search(/[1-9]/);
    const sig = all.slice(lead);
    let head = parseInt(sig.slice(0, 4), 10);
    const rest = sig.slice(4);
    if (rest[0] > "5" || (rest[0] === "5" && (/[1-9]/.test(rest.slice(1)) || head % 2 === 1))) {
      head += 1;
    }
    const intDigits = (point < 0 ? all.length : point) - lead;
    const exp = intDigits - 4 + (parts[1] ? parseInt(parts[1], 10) : 0);
    return Number(String(head) + "e" + exp);
  }

  /* state.from_slider: a log-scale parameter's value at slider position `pos`; null when
     the position is no number (the server then uses the default, and says nothing). */
  function fromSlider(spec, pid, pos) {
    const row = spec.params[pid];
    if (typeof pos !== "number" || !Number.isFinite(pos)) { return null; }
    const x = Math.pow(10, pos);
    if (!Number.isFinite(x) || x <= 0) { return null; }
    return Math.min(Math.max(round4g(x), row.min), row.max);
  }

  /* state.to_slider: the slider position of a log-scale parameter's value. */
  function toSlider(spec, pid, v) {
    const row = spec.params[pid];
    return Math.log10(Math.min(Math.max(Number(v), row.min), row.max));
  }

  /* {ok, value}: a control's value the server's ParamSpec.clean keeps as it is, no notice. */
  function clean(spec, row, v) {
    if (row.kind === "float" || row.kind === "int") {
      const ok = typeof v === "number" && Number.isFinite(v) &&
        v >= row.min && v <= row.max && (row.kind === "float" || Number.isInteger(v));
      return {ok: ok, value: v};
    }
    if (row.kind === "choice") {
      return {ok: typeof v === "string" && v.length <= spec.max_string_len &&
              row.choices.indexOf(v) >= 0, value: v};
    }
    return {ok: false, value: v};     // a design text: only the server checks it
  }

  function own(o, k) { return !!o && Object.prototype.hasOwnProperty.call(o, k); }

  /* One change of the parameters' controls -> what the server's sync_state would answer,
     or a hand-off.  `triggers`: the ids that fired ({type, name}); `values`/`sliders`:
     {pid: value} of every control / log10 slider; `store`: the design store now.
     Returns {handoff: id} (the server must judge), {same: true} (the design did not move:
     the controls follow a store set elsewhere), or {store, search (null: unchanged),
     permalink, values, sliders} (the controls to set). */
  function decide(spec, triggers, values, sliders, store, search, controller, tab) {
    const first = triggers.length ? triggers[0] : null;
    const handoff = {handoff: first};
    if (!store || typeof store !== "object" || !store.params || typeof store.params !== "object"
        || typeof controller !== "string" || spec.controllers.indexOf(controller) < 0
        || store.controller !== controller || !values || typeof values !== "object") {
      return handoff;
    }
    const old = store.params;
    const raw = {};
    for (const pid of spec.order) {
      if (!own(values, pid)) { return handoff; }
      raw[pid] = values[pid];
    }
    let dragged = null, typed = null;
    for (const t of triggers) {
      const row = t && own(spec.params, t.name) ? spec.params[t.name] : null;
      if (!row) { return handoff; }
      if (row.log && t.type === spec.log_type) {
        const pos = own(sliders, t.name) ? sliders[t.name] : null;
        if (typeof pos === "number" && own(old, t.name) && typeof old[t.name] === "number" &&
            Math.abs(pos - toSlider(spec, t.name, old[t.name])) <= 1e-9) {
          continue;      // the slider stands where the design's value puts it: no move
        }
        const v = fromSlider(spec, t.name, pos);
        if (v === null || dragged !== null) { return {handoff: t}; }
        dragged = t.name;
        raw[dragged] = v;
      } else if (row.log && t.type === spec.param_type && triggers.length === 1) {
        typed = t.name;
      }
      if (spec.shape_knobs.indexOf(t.name) >= 0 && old[spec.fuzzy_sets]) {
        return handoff;  // rebuilds an edited fuzzy design: the server replaces it, says so
      }
    }
    const params = {};
    let same = true;
    for (const pid of spec.order) {
      const v = raw[pid];
      if (own(old, pid) && v === old[pid]) { params[pid] = v; continue; }   // as validated
      const c = clean(spec, spec.params[pid], v);
      if (!c.ok) { return handoff; }
      params[pid] = c.value;
      same = false;
    }
    const so = spec.switch_off;
    const dur = params[so[1]];
    if (!(so[2] * dur <= params[so[0]] && params[so[0]] <= so[3] * dur)) { return handoff; }
    if (same && typed === null) { return {same: true}; }
    const tabNow = spec.tabs.indexOf(tab) >= 0 ? tab : spec.default_tab;
    const query = toQuery(spec, controller, params, tabNow, classroomQuery(spec, search));
    const controls = {}, positions = {};
    for (const pid of spec.order) {
      if (params[pid] !== values[pid]) { controls[pid] = params[pid]; }
      if (spec.params[pid].log && (own(controls, pid) || pid === typed) && pid !== dragged) {
        positions[pid] = toSlider(spec, pid, params[pid]);
      }
    }
    return {store: {controller: controller, params: params},
            search: query === search ? null : query,
            permalink: "/" + toQuery(spec, controller, params, tabNow, []),
            values: controls, sliders: positions, same: same};
  }

  /* "{...}.value" -> the id object, or null. */
  function propId(propIdText) {
    const i = typeof propIdText === "string" ? propIdText.lastIndexOf(".") : -1;
    if (i <= 0 || propIdText[0] !== "{") { return null; }
    try { return JSON.parse(propIdText.slice(0, i)); } catch (e) { return null; }
  }

  function byName(list) {
    const out = {};
    (Array.isArray(list) ? list : []).forEach(function (e) {
      if (e && e.id && typeof e.id.name === "string") { out[e.id.name] = e.value; }
    });
    return out;
  }

  /* --- the design tools' bookkeeping (qcar_web/ui/viewmodels/designtools.py), no request --- */

  function plain(o) { return !!o && typeof o === "object" && !Array.isArray(o); }

  /* Python's len() of a string: code points, not UTF-16 units. */
  function pyLen(s) { return Array.from(s).length; }

  /* designtools._clean_history. */
  function cleanHistory(spec, h) {
    h = plain(h) ? h : {};
    const lim = spec.history_limit, max = spec.max_query_len;
    const qs = function (v) {
      return Array.isArray(v) ? v.filter(function (q) {
        return typeof q === "string" && pyLen(q) <= max;
      }) : [];
    };
    const past = qs(h.past), future = qs(h.future);
    const out = {past: past.slice(Math.max(0, past.length - lim)), future: future.slice(0, lim),
                 now: typeof h.now === "string" && pyLen(h.now) <= max ? h.now : null};
    if (typeof h.key === "string" && pyLen(h.key) <= 64 && typeof h.t === "number" &&
        Number.isFinite(h.t)) {
      out.key = h.key;
      out.t = h.t;
    }
    return out;
  }

  /* designtools._changed_key: the one link key `after` changes against `before`, or null. */
  function changedKey(before, after) {
    if (before === null) { return null; }
    const a = new Map(parseQsl(before)), b = new Map(parseQsl(after));
    const keys = new Set(Array.from(a.keys()).concat(Array.from(b.keys())));
    const diff = Array.from(keys).filter(function (k) { return a.get(k) !== b.get(k); });
    return diff.length === 1 ? diff[0] : null;
  }

  /* designtools.history_record(history, query, at_s). */
  function historyRecord(spec, history, query, at) {
    const h = cleanHistory(spec, history);
    if (h.now === query) { return h; }
    const key = changedKey(h.now, query);
    const stamp = key !== null && typeof at === "number" ? {key: key, t: at} : null;
    const t0 = typeof h.t === "number" ? h.t : -Infinity;
    if (stamp && h.key === key && at - t0 >= 0 && at - t0 <= spec.coalesce_s) {
      return Object.assign({past: h.past, future: [], now: query}, stamp);
    }
    const past = h.past.concat(h.now !== null ? [h.now] : []);
    return Object.assign({past: past.slice(Math.max(0, past.length - spec.history_limit)),
                          future: [], now: query}, stamp || {});
  }

  /* designtools.history_step(history, "undo" | "redo") -> [history, query or null]. */
  function historyStep(spec, history, direction) {
    const h = cleanHistory(spec, history), lim = spec.history_limit;
    if (direction === "undo" && h.past.length && h.now !== null) {
      return [{past: h.past.slice(0, -1), future: [h.now].concat(h.future).slice(0, lim),
               now: h.past[h.past.length - 1]}, h.past[h.past.length - 1]];
    }
    if (direction === "redo" && h.future.length && h.now !== null) {
      const past = h.past.concat([h.now]);
      return [{past: past.slice(Math.max(0, past.length - lim)), future: h.future.slice(1),
               now: h.future[0]}, h.future[0]];
    }
    return [h, null];
  }

  /* design_panel._tabbed: a query with the tab and the classroom keys of `search` kept. */
  function tabbed(spec, query, tab, search) {
    const extra = spec.tabs.indexOf(tab) >= 0 && tab !== spec.default_tab ?
      [[spec.tab_param, tab]] : [];
    const all = extra.concat(classroomQuery(spec, search));
    return query + (all.length ? "&" + all.map(function (kv) {
      return quotePlus(kv[0]) + "=" + quotePlus(kv[1]);
    }).join("&") : "");
  }

  /* Python's str.strip() (its whitespace, not JavaScript's). */
  const PY_SPACE = "[\\t\\n\\v\\f\\r\\x1c-\\x20\\x85\\xa0\\u1680\\u2000-\\u200a" +
    "\\u2028\\u2029\\u202f\\u205f\\u3000]";
  const STRIP = new RegExp("^" + PY_SPACE + "+|" + PY_SPACE + "+$", "g");
  function pyStrip(s) { return s.replace(STRIP, ""); }
  const SPACES = new RegExp(PY_SPACE + "+", "g");
  const OTHER = /^\p{C}$/u;             // unicodedata.category(c)[0] == "C"

  /* designtools.clean_pins. */
  function cleanPins(spec, pins) {
    const out = [];
    for (const p of Array.isArray(pins) ? pins : []) {
      if (!plain(p)) { continue; }
      const q = p.query, name = p.name;
      if (typeof q !== "string" || pyLen(q) > spec.max_query_len || q[0] !== "?") { continue; }
      // no control characters (Unicode category C), whitespace runs as one space
      const shown = typeof name === "string" ? Array.from(name)
        .slice(0, 4 * spec.max_pin_name).filter(function (c) { return !OTHER.test(c); })
        .join("") : null;
      const kept = shown !== null && pyStrip(shown) ?
        Array.from(pyStrip(shown).split(SPACES).join(" ")).slice(0, spec.max_pin_name)
          .join("") :
        "pin " + (out.length + 1);
      out.push({name: kept, query: q});
      if (out.length === spec.max_pins) { break; }
    }
    return out;
  }

  /* json.dumps(x, separators=(",", ":")) (ensure_ascii: every character outside space..~
     as \uXXXX, as Python writes it). */
  function pyJson(x) {
    return JSON.stringify(x).replace(/[\u007f-\uffff]/g, function (c) {
      return "\\u" + c.charCodeAt(0).toString(16).padStart(4, "0");
    });
  }

  /* designtools.pins_link: the design and every pin in one link, or the design alone when
     they do not fit the longest link. */
  function pinsLink(spec, controller, params, pins, tab) {
    const base = toQuery(spec, controller, params, tab, []);
    const kept = cleanPins(spec, pins);
    if (!kept.length) { return base; }
    const blob = pyJson(kept.map(function (p) { return [p.name, p.query]; }));
    const link = base + "&" + quotePlus(spec.pins_param) + "=" + quotePlus(blob);
    return pyLen(link) <= spec.max_query_len ? link : base;
  }

  /* A design store the server could have written: {controller, params} of the table. */
  function validStore(spec, store) {
    return plain(store) && plain(store.params) && typeof store.controller === "string" &&
      spec.controllers.indexOf(store.controller) >= 0;
  }

  const lib = {pyFloat: pyFloat, quotePlus: quotePlus, parseQsl: parseQsl,
               classroomQuery: classroomQuery, toQuery: toQuery, round4g: round4g,
               fromSlider: fromSlider, toSlider: toSlider, decide: decide,
               historyRecord: historyRecord, historyStep: historyStep, tabbed: tabbed,
               cleanPins: cleanPins, pinsLink: pinsLink};
  const ns = (root.dash_clientside = root.dash_clientside || {});
  ns.state_sync = Object.assign(ns.state_sync || {}, {
    lib: lib,
    /* Inputs: every parameter control's value, every log10 slider's value; states: the
       design store, the URL's search, the controller, the tab, the table.  Outputs: the
       controls, the sliders, the search, the store, the notices, the permalink, the
       hand-off, the search written (for `page`). */
    change: function (_values, _sliders, store, search, controller, tab, spec) {
      const dc = root.dash_clientside, nu = dc.no_update, ctx = dc.callback_context;
      const outs = ctx.outputs_list;
      const none = function (group) {
        return (Array.isArray(group) ? group : []).map(function () { return nu; });
      };
      const result = [none(outs[0]), none(outs[1]), nu, nu, nu, nu, nu, nu];
      const triggers = (ctx.triggered || []).map(function (t) { return propId(t.prop_id); })
        .filter(function (t) { return t !== null; });
      if (!triggers.length || !spec) { return result; }
      const d = decide(spec, triggers, byName(ctx.inputs_list[0]), byName(ctx.inputs_list[1]),
                       store, search, controller, tab);
      if (d.handoff !== undefined) {
        result[6] = {trigger: d.handoff, at: Date.now()};
        return result;
      }
      if (d.same && !Object.keys(d.sliders || {}).length) { return result; }
      const pick = function (group, changes) {
        return (Array.isArray(group) ? group : []).map(function (o) {
          return own(changes, o.id.name) ? changes[o.id.name] : nu;
        });
      };
      result[0] = pick(outs[0], d.values);
      result[1] = pick(outs[1], d.sliders);
      if (d.same) { return result; }        // a box typed to the value it had: its slider only
      result[2] = d.search === null ? nu : d.search;
      result[3] = d.store;
      result[4] = null;
      result[5] = d.permalink;
      result[7] = d.search === null ? nu : d.search;
      return result;
    },
    /* The design store -> a tab's own copy (spec.view_tabs names the tab of each), only
       while that tab is shown: the Compare and Data tabs cost a slider change no request. */
    onTab: function (tab, data, spec) {
      const dc = root.dash_clientside, ctx = dc.callback_context;
      const out = ctx && ctx.outputs_list;
      const id = out && (Array.isArray(out) ? out[0] : out).id;
      const tabs = spec && spec.view_tabs;
      return tabs && own(tabs, id) && tab === tabs[id] ? data : dc.no_update;
    },
    /* The design store -> fuzzy-design while the fuzzy controller is selected, and once
       more when it is left (so the designer hides): other controllers' slider changes send
       the fuzzy designer no request. */
    onFuzzy: function (data, last) {
      const fz = d => !!d && typeof d === "object" && d.controller === "fuzzy";
      return (fz(data) || fz(last)) ? data : root.dash_clientside.no_update;
    },
    /* The undo history (design_panel): a new design is a step (or replaces the step of
       the same parameter moved within spec.coalesce_s); Undo and Redo set the URL's search
       (a link: the state callback loads it).  Outputs: the history, the search, the two
       buttons' disabled. */
    history: function (store, _undo, _redo, history, tab, search, spec) {
      const dc = root.dash_clientside, nu = dc.no_update, ctx = dc.callback_context;
      const trig = ctx && ctx.triggered_id;
      if (!spec) { return [nu, nu, nu, nu]; }
      let h, url = nu;
      if (trig === "undo" || trig === "redo") {
        const step = historyStep(spec, history, trig);
        h = step[0];
        if (step[1] !== null) { url = tabbed(spec, step[1], tab, search); }
      } else if (validStore(spec, store)) {
        h = historyRecord(spec, history, toQuery(spec, store.controller, store.params, null, []),
                          Date.now() / 1000);
      } else {
        h = cleanHistory(spec, history);
      }
      return [h, url, !h.past.length, !h.future.length];
    },
    /* The link holding the design and its pins (design_panel, designtools.pins_link). */
    pinsLink: function (pins, store, tab, spec) {
      const nu = root.dash_clientside.no_update;
      if (!spec || !validStore(spec, store)) { return nu; }
      return "/" + pinsLink(spec, store.controller, store.params, pins, tab);
    },
    /* The why box: shown on the roads it speaks of (views.why_applies); its design copy
       (the server's input, views.breakdown: four more runs) written only while it is open
       (an odd number of clicks on its summary), its lines cleared while closed.  Outputs:
       the copy, the lines, the box's hidden. */
    why: function (clicks, store, spec) {
      const nu = root.dash_clientside.no_update;
      const applies = !!spec && validStore(spec, store) &&
        spec.why_roads.indexOf(store.params.road) >= 0;
      const open = typeof clicks === "number" && Number.isInteger(clicks) && clicks % 2 === 1;
      return applies && open ? [store, nu, false] : [nu, [], !applies];
    },
    /* The selected controller's panel and the chosen road's rows shown (outputs: each
       controller's panel, then each road row, as callbacks.py lists them). */
    panels: function (controller, road, spec) {
      const outs = root.dash_clientside.callback_context.outputs_list || [];
      const keyOf = {};
      Object.keys(spec ? spec.panels : {}).forEach(function (k) { keyOf[spec.panels[k]] = k; });
      const key = spec && spec.controllers.indexOf(controller) >= 0 ? controller :
        (spec ? spec.default_controller : null);
      const shown = spec && spec.params.road.choices.indexOf(road) >= 0 ? road :
        (spec ? spec.params.road.default : null);
      return outs.map(function (o) {
        if (own(keyOf, o.id)) { return keyOf[o.id] !== key; }
        const roads = spec && own(spec.road_rows, o.id) ? spec.road_rows[o.id] : [];
        return roads.indexOf(shown) < 0;
      });
    },
    /* The pins' rows: the first len(pins) shown, each name box holding its pin's name. */
    pinRows: function (pins, spec) {
      const outs = root.dash_clientside.callback_context.outputs_list || [[], []];
      const kept = spec ? cleanPins(spec, pins) : [];
      return [outs[0].map(function (_o, i) { return i >= kept.length; }),
              outs[1].map(function (_o, i) { return i < kept.length ? kept[i].name : ""; })];
    },
    /* The page's search -> a view's copy (spec.search_views: the pins, the lesson, the
       room), only when it or the copy before it carries one of that view's keys (so the
       view also sees the link that leaves it). */
    searchFor: function (search, last) {
      const dc = root.dash_clientside, ctx = dc.callback_context;
      const spec = arguments[2];
      const out = ctx && ctx.outputs_list;
      const id = out && (Array.isArray(out) ? out[0] : out).id;
      const keys = spec && spec.search_views && own(spec.search_views, id) ?
        spec.search_views[id] : [];
      const has = function (s) {
        return typeof s === "string" && parseQsl(s).some(function (kv) {
          return keys.indexOf(kv[0]) >= 0;
        });
      };
      // the room's copy also carries a teacher's recovery link (#teach=..., no room key)
      const recovery = id === "room-search" && typeof window !== "undefined" &&
        String(window.location.hash || "").indexOf("#teach=") === 0;
      return has(search) || has(last) || recovery ? search : dc.no_update;
    },
    /* A store -> its copy while it holds something, and once when it is emptied. */
    follow: function (data, last) {
      const none = function (d) { return d === null || d === undefined; };
      return none(data) && none(last) ? root.dash_clientside.no_update : data;
    },
    /* The pins -> the figures' copy, once the page holds a design (the state callback has
       written it): the local store's first write on load alone asks for no figures. */
    pinsShown: function (pins, store, last) {
      const dc = root.dash_clientside, ctx = dc.callback_context;
      const trig = ((ctx && ctx.triggered) || []).map(function (t) { return t.prop_id; });
      if (!plain(store)) { return dc.no_update; }
      const fromPins = trig.some(function (p) { return p.indexOf("pins-store.") === 0; });
      if (!fromPins && JSON.stringify(pins === undefined ? null : pins) ===
          JSON.stringify(last === undefined ? null : last)) {
        return dc.no_update;     // a design change: the figures follow the store already
      }
      return pins === undefined ? null : pins;
    },
    /* A graph's relayout -> its copy only when it moved a shape (the sets' handles): the
       autosize, zoom and pan relayouts cost no request. */
    shapeMoves: function (relayout) {
      const hit = plain(relayout) && Object.keys(relayout).some(function (k) {
        return k === "shapes" || k.indexOf("shapes[") === 0;
      });
      return hit ? relayout : root.dash_clientside.no_update;
    },
    /* The permalink -> qr-link, only while the QR code is shown (an odd number of clicks). */
    qrLink: function (link, clicks) {
      const shown = typeof clicks === "number" && clicks % 2 === 1;
      return shown ? link : root.dash_clientside.no_update;
    },
    /* The URL's search -> the page-search store, unless `change` wrote it (then the marker
       is cleared: a later visit to the same search, e.g. by Back, is a link again). */
    page: function (search, written) {
      const nu = root.dash_clientside.no_update;
      const mine = typeof written === "string" && search === written;
      return [mine ? nu : (search === undefined ? null : search),
              written === null || written === undefined ? nu : null];
    }
  });
  if (typeof module !== "undefined" && module.exports) { module.exports = lib; }
})(typeof window !== "undefined" ? window : globalThis);
