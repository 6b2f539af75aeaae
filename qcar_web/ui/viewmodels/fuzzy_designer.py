"""The fuzzy designer's pure part: the sets and rules as table rows, dragged breakpoints, the
run seen through the controller, and the designer's figures.  No Dash here.

- :func:`set_rows` / :func:`rule_rows` and back, :func:`fuzzy_from_rows`: the editable tables
  (SI units: m/s for the input sets, N for the output sets); :func:`add_set` /
  :func:`remove_set`: a set added beside or removed, the rules following;
- :func:`sets_figure`: the input and output sets with one draggable handle per breakpoint
  (:func:`qcar_web.ui.plots.handles.handle_shape`, named :func:`handle_name`), and
  :func:`apply_moves`: a drag (``handles.moved_handles``) -> the edited system;
- :func:`run_trace`: the error the controller saw and the force it commanded, per sample;
- :func:`map_figure`: F(e) with the mirrored negative side as a ghost and the run's
  trajectory on it; :func:`rule_view`: the rules at one instant (strengths, clipped output
  sets, their sum, the defuzzified force).

Every edit goes through :class:`~qcar_web.controllers.Fuzzy`'s validation, so a bad edit is a
``ValueError`` naming the set or rule, shown beside the tables, and the design is kept.
"""
from __future__ import annotations

import numpy as np

from ...controllers import fuzzytext
from ...controllers.fis import read_fis, to_fis
from ...controllers.fuzzy import MAX_RULES, MAX_SETS, SHAPES, Fuzzy, FuzzyRule, FuzzySet
from ...loopform import MEAS_SPRUNG_VEL
from ...params import ALL_PARAMS, controller_from_params, parse_number, scenario_from_params
from ...simulation import simulate
from ..plots import handles
from ..plots.figures import (
    _AXIS,
    COLORWAY,
    OKABE_ITO,
    _f32,
    _figure,
    _finite,
    _line,
    empty_figure,
    symmetric_ghost,
)
from .views import DESIGN_ERRORS

#: Columns of the sets table (``d`` is empty for a triangle) and of the rules table.
SET_COLUMNS = ("variable", "name", "shape", "a", "b", "c", "d")
RULE_COLUMNS = ("input", "output", "weight")
VARIABLES = ("input", "output")
#: Breakpoints written back from a drag are rounded to this fraction of their domain.
DRAG_RESOLUTION = 1e-4
#: Most trajectory points drawn on the F(e) map.
MAX_TRAJECTORY_POINTS = 600
#: A command this far from F(e), N, was cut by the current limit (the kernel's table itself is
#: within 0.01 N of eq. (20), ``Fuzzy.table_max_error_n``).
LIMIT_CUT_N = 0.05


# --- tables ------------------------------------------------------------------------------------
def set_rows(fuzzy: Fuzzy) -> list[dict]:
    """One row per set: ``variable`` ("input"/"output"), ``name``, ``shape``, ``a`` .. ``d``."""
    rows = []
    for var, sets in (("input", fuzzy.inputs), ("output", fuzzy.outputs)):
        for s in sets:
            pts = list(s.points) + [None] * (4 - len(s.points))
            rows.append(dict(variable=var, name=s.name, shape=s.shape,
                             **dict(zip("abcd", pts, strict=True))))
    return rows


def rule_rows(fuzzy: Fuzzy) -> list[dict]:
    """One row per rule: ``input``, ``output``, ``weight``."""
    return [dict(input=r.input, output=r.output, weight=r.weight) for r in fuzzy.rules]


def _cell(row: dict, key: str, what: str) -> float:
    x = parse_number(row.get(key))
    if x is None:
        raise ValueError(f"{what}: breakpoint {key} is not a number")
    return x


def fuzzy_from_rows(sets, rules, in_domain_m_s: float, out_domain_n: float) -> Fuzzy:
    """The system the two tables describe; ``ValueError`` names the row, set or rule."""
    if not isinstance(sets, list) or not isinstance(rules, list):
        raise ValueError("the sets and rules tables are not lists of rows")
    by_var = {"input": [], "output": []}
    for k, row in enumerate(sets[:64]):
        if not isinstance(row, dict):
            raise ValueError(f"sets table row {k + 1} is not a row")
        var = row.get("variable")
        name = row.get("name")
        what = f"sets table row {k + 1} ({str(name)[:12]})"
        if var not in VARIABLES:
            raise ValueError(f"{what}: variable must be input or output")
        shape = row.get("shape")
        if shape not in SHAPES:
            raise ValueError(f"{what}: shape must be tri or trap")
        pts = tuple(_cell(row, c, what) for c in "abcd"[:SHAPES[shape]])
        by_var[var].append(FuzzySet(str(name) if name is not None else "", shape, pts))
    out = []
    for k, row in enumerate(rules[:64]):
        if not isinstance(row, dict):
            raise ValueError(f"rules table row {k + 1} is not a row")
        w = parse_number(row.get("weight", 1.0))
        if w is None:
            raise ValueError(f"rules table row {k + 1}: weight is not a number")
        out.append(FuzzyRule(str(row.get("input"))[:16], str(row.get("output"))[:16], w))
    return Fuzzy(in_domain_m_s=in_domain_m_s, out_domain_n=out_domain_n,
                 inputs=tuple(by_var["input"]), outputs=tuple(by_var["output"]),
                 rules=tuple(out))


def edited_rows(rows, changes) -> list:
    """A table's rows after AG Grid's ``cellValueChanged`` (``[{rowIndex, data, ...}]``):
    each changed row replaced by its ``data`` (the grid may or may not have updated
    ``rowData`` already; this is the same either way)."""
    rows = [dict(r) if isinstance(r, dict) else {} for r in (rows if isinstance(rows, list)
                                                            else [])][:64]
    for ch in changes if isinstance(changes, list) else []:
        i = ch.get("rowIndex") if isinstance(ch, dict) else None
        if isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(rows) \
                and isinstance(ch.get("data"), dict):
            rows[i] = dict(ch["data"])
    return rows


# --- adding, removing and renaming sets: the rules follow ---------------------------------------
#: Prefix of a new set's name (``E1``, ``E2``, ... for the input, ``F1``, ... for the output).
NEW_SET_PREFIX = {"input": "E", "output": "F"}


def _sets_of(fuzzy: Fuzzy, variable: str) -> tuple:
    return fuzzy.inputs if variable == "input" else fuzzy.outputs


def selected_set(fuzzy: Fuzzy, selected) -> tuple[str, str]:
    """``(variable, name)`` of the sets table's selected row (AG Grid's ``selectedRows``);
    ``ValueError`` if none is selected or it names no set of the design."""
    row = selected[0] if isinstance(selected, list) and selected else None
    if not isinstance(row, dict):
        raise ValueError("select a set first (click its row in the sets table)")
    var, name = row.get("variable"), row.get("name")
    if var not in VARIABLES or name not in [x.name for x in _sets_of(fuzzy, var)]:
        what = f"{var} set" if var in VARIABLES else "set"
        raise ValueError(f"the design has no {what} named {str(name)[:12]!r}")
    return var, name


def _centre(s: FuzzySet) -> float:
    _, b, c, _ = s.trapezoid
    return 0.5 * (b + c)


def _arrow(r: FuzzyRule) -> str:
    return f"{r.input} → {r.output}"


def _with_sets(fuzzy: Fuzzy, variable: str, sets, rules) -> Fuzzy:
    """``fuzzy`` with ``variable``'s sets and the rules replaced (validated by :class:`Fuzzy`)."""
    ins, outs = (sets, fuzzy.outputs) if variable == "input" else (fuzzy.inputs, sets)
    return Fuzzy(fuzzy.in_domain_m_s, fuzzy.out_domain_n, tuple(ins), tuple(outs), tuple(rules))


def add_set(fuzzy: Fuzzy, variable: str, name: str) -> tuple[Fuzzy, str]:
    """A new triangular set beside set ``name`` of ``variable`` (after it in the table): its
    feet on the peak of ``name`` and of the next set to the right (or the range's edge; for a
    set whose peak is the right edge, the next set to the left), its peak half-way.

    A new input set gets a rule to the output set of ``name``'s first rule (a copy of it, so
    the new set fires something); a new output set gets none (a rule names it when the user
    picks it).  ``(system, sentence)``; ``ValueError`` naming why not: the variable already
    holds :data:`~qcar_web.controllers.fuzzy.MAX_SETS` sets (as a ``.fis`` import may), no
    room beside ``name``, or the rule table would pass its limit."""
    sets = list(_sets_of(fuzzy, variable))
    if len(sets) >= MAX_SETS:
        raise ValueError(f"the {variable} already has {MAX_SETS} sets, the most a design "
                         f"holds; remove one first")
    k = next(i for i, x in enumerate(sets) if x.name == name)
    dom = fuzzy.in_domain_m_s if variable == "input" else fuzzy.out_domain_n
    c = _centre(sets[k])
    right = [_centre(x) for x in sets if _centre(x) > c]
    lo, hi = (c, min(right)) if right else (c, dom)
    if hi - lo <= 1e-6 * dom:                   # the rightmost set at the edge: its left side
        left = [_centre(x) for x in sets if _centre(x) < c]
        lo, hi = (max(left) if left else -dom), c
    pts = (_rounded(lo, dom), _rounded(0.5 * (lo + hi), dom), _rounded(hi, dom))
    if not pts[0] < pts[1] < pts[2]:
        raise ValueError(f"there is no room beside {variable} set {name} for a new set; "
                         "move a set apart first")
    used = {x.name for x in sets}
    new_name = next(f"{NEW_SET_PREFIX[variable]}{n}" for n in range(1, MAX_SETS + 2)
                    if f"{NEW_SET_PREFIX[variable]}{n}" not in used)
    sets.insert(k + 1, FuzzySet(new_name, "tri", pts))
    rules, note = list(fuzzy.rules), ""
    if variable == "input":
        j = next((i for i, r in enumerate(rules) if r.input == name), None)
        if j is not None:
            rule = FuzzyRule(new_name, rules[j].output, rules[j].weight)
            if len(rules) >= MAX_RULES:
                raise ValueError(f"the rule table already has {MAX_RULES} rules, the most a "
                                 "design holds, so the new set could have no rule; remove "
                                 "one first")
            rules.insert(j + 1, rule)
            note = f", with the rule {_arrow(rule)} (a copy of {name}'s)"
        else:
            note = "; no rule names it yet"
    else:
        note = "; no rule names it yet: pick it as a rule's output"
    unit = "m/s" if variable == "input" else "N"
    return (_with_sets(fuzzy, variable, sets, rules),
            f"Added {variable} set {new_name} ({', '.join(f'{p:g}' for p in pts)} {unit}) "
            f"beside {name}{note}.")


def remove_set(fuzzy: Fuzzy, variable: str, name: str) -> tuple[Fuzzy, str]:
    """The system without set ``name`` of ``variable`` and without the rules that name it.

    ``(system, sentence)``; ``ValueError`` when the rest is no valid system, in the words of
    :class:`Fuzzy`'s own checks (the stretch of the input range no rule covers any more, an
    empty rule table), or when it is the variable's only set."""
    sets = [x for x in _sets_of(fuzzy, variable) if x.name != name]
    if not sets:
        raise ValueError(f"{name} is the only {variable} set; a design needs at least one")
    field = "input" if variable == "input" else "output"
    gone = [r for r in fuzzy.rules if getattr(r, field) == name]
    rules = [r for r in fuzzy.rules if getattr(r, field) != name]
    also = (f" and {'its rule' if len(gone) == 1 else 'the rules'} "
            f"{', '.join(_arrow(r) for r in gone)}") if gone else ""
    try:
        new = _with_sets(fuzzy, variable, sets, rules)
    except ValueError as exc:
        raise ValueError(f"without {variable} set {name}{also}, {exc}") from None
    return new, f"Removed {variable} set {name}{also}."


def renamed_rules(fuzzy: Fuzzy, rows) -> list[dict]:
    """The rules table after the sets table's ``rows`` renamed sets: a rule naming a set by its
    old name takes the new one (the row at the same place, same variable, another name)."""
    rules = rule_rows(fuzzy)
    old = set_rows(fuzzy)
    if not isinstance(rows, list) or len(rows) != len(old):
        return rules
    new_names = {"input": {}, "output": {}}
    for was, now in zip(old, rows, strict=True):
        if isinstance(now, dict) and now.get("variable") == was["variable"] \
                and isinstance(now.get("name"), str) and now["name"] != was["name"]:
            new_names[was["variable"]][was["name"]] = now["name"]
    for r in rules:
        r["input"] = new_names["input"].get(r["input"], r["input"])
        r["output"] = new_names["output"].get(r["output"], r["output"])
    return rules


# --- the sets with draggable breakpoints --------------------------------------------------------
def handle_name(variable: str, set_name: str, index: int) -> str:
    """The shape name of breakpoint ``index`` (0-based) of a set: ``input:NSE:2``."""
    return f"{variable}:{set_name}:{index}"


def _heights(s: FuzzySet) -> tuple:
    return (0.0, 1.0, 0.0) if s.shape == "tri" else (0.0, 1.0, 1.0, 0.0)


def sets_figure(fuzzy: Fuzzy, title: str = "Membership functions (drag a breakpoint)") -> dict:
    """Input sets (top) and output sets (bottom) as polylines, one draggable handle per
    breakpoint (a handle beyond the range sits at its edge + 5 %; the input is clipped to the
    range, so what lies beyond never fires)."""
    traces, shapes = [], []
    rows = (("input", fuzzy.inputs, fuzzy.in_domain_m_s, "x", "y"),
            ("output", fuzzy.outputs, fuzzy.out_domain_n, "x2", "y2"))
    for var, sets, dom, xa, ya in rows:
        for k, s in enumerate(sets):
            color = COLORWAY[k % len(COLORWAY)]
            x = np.array(s.points, float)
            y = np.array(_heights(s))
            xs = np.concatenate([[min(x[0], -dom)], x, [max(x[-1], dom)]])
            ys = np.concatenate([[0.0], y, [0.0]])
            traces.append(_line(xs, ys, s.name, color, 2.0, showlegend=False, xaxis=xa,
                                yaxis=ya, hovertemplate=f"{s.name} %{{x:.4g}}<extra></extra>"))
            for j, (px, py) in enumerate(zip(s.points, _heights(s), strict=True)):
                shapes.append(handles.handle_shape(
                    handle_name(var, s.name, j), float(np.clip(px, -1.05 * dom, 1.05 * dom)),
                    py, xref=xa, yref=ya, symbol="diamond" if py else "square", color=color,
                    size_px=6.0))
    ann = [dict(text=s.name, x=float(np.clip(s.points[len(s.points) // 2], -dom, dom)),
                y=1.08, xref=xa, yref=ya, showarrow=False, font=dict(size=11))
           for _, sets, dom, xa, ya in rows for s in sets]
    return _figure(traces, title, shapes=shapes, annotations=ann, hovermode="closest",
                   showlegend=False, margin=dict(l=50, r=20, t=50, b=45),
                   xaxis=dict(_AXIS, domain=[0, 1], anchor="y", title=dict(text="e (m/s)"),
                              range=[-1.05 * fuzzy.in_domain_m_s, 1.05 * fuzzy.in_domain_m_s]),
                   yaxis=dict(_AXIS, domain=[0.58, 1.0], anchor="x", range=[-0.05, 1.18],
                              fixedrange=True),
                   xaxis2=dict(_AXIS, domain=[0, 1], anchor="y2", title=dict(text="F (N)"),
                               range=[-1.05 * fuzzy.out_domain_n, 1.05 * fuzzy.out_domain_n]),
                   yaxis2=dict(_AXIS, domain=[0.0, 0.38], anchor="x2", range=[-0.05, 1.18],
                               fixedrange=True))


def _rounded(x: float, dom: float) -> float:
    """``x`` on a decimal step of at most :data:`DRAG_RESOLUTION` of the domain ``dom``."""
    step = 10.0 ** np.floor(np.log10(DRAG_RESOLUTION * dom))
    return round(round(x / step) * step, 12)


def apply_moves(fuzzy: Fuzzy, moved: dict) -> Fuzzy:
    """The system after breakpoint handles moved (``{handle name: (x, y)}``): each moved
    breakpoint takes the new x, kept between its set's neighbouring breakpoints (so the order
    holds) and, for an output set, inside the force range; rounded to a decimal step of at
    most :data:`DRAG_RESOLUTION` of the domain.  ``ValueError`` if the result is not a valid
    system (a gap in the input range, say); unknown names are ignored."""
    sets = {"input": list(fuzzy.inputs), "output": list(fuzzy.outputs)}
    doms = {"input": fuzzy.in_domain_m_s, "output": fuzzy.out_domain_n}
    for name, (x, _y) in moved.items():
        parts = str(name).split(":")
        if len(parts) != 3 or parts[0] not in sets or not parts[2].isdigit():
            continue
        var, set_name, j = parts[0], parts[1], int(parts[2])
        idx = next((i for i, s in enumerate(sets[var]) if s.name == set_name), None)
        if idx is None or j >= len(sets[var][idx].points):
            continue
        s = sets[var][idx]
        dom = doms[var]
        pts = list(s.points)
        lo = pts[j - 1] if j > 0 else -np.inf
        hi = pts[j + 1] if j + 1 < len(pts) else np.inf
        if var == "output":
            lo, hi = max(lo, -dom), min(hi, dom)
        pts[j] = float(np.clip(_rounded(float(x), dom), lo, hi))
        sets[var][idx] = FuzzySet(s.name, s.shape, tuple(pts))
    return Fuzzy(fuzzy.in_domain_m_s, fuzzy.out_domain_n, tuple(sets["input"]),
                 tuple(sets["output"]), fuzzy.rules)


# --- the run through the controller -------------------------------------------------------------
def run_trace(res, fuzzy: Fuzzy) -> dict:
    """Per sample: ``t`` (s), ``e`` (the error the controller saw, ``-xs'`` measured, m/s),
    ``force_n`` (F(e) as the kernel computed it: the run's table, within
    ``Fuzzy.table_max_error_n`` (< 0.01 N) of eq. (20); eq. (20) itself if the run carries no
    table), ``command_n`` (after the design current limit, N) and ``on`` (controller on)."""
    e = -np.asarray(res.measurements[:, MEAS_SPRUNG_VEL], float)
    lf = res.loop
    if lf is not None and np.size(getattr(lf, "table_y_n", ())) >= 2:
        grid = lf.table_x0 + lf.table_dx * np.arange(lf.table_y_n.size)
        f = np.interp(e, grid, lf.table_y_n)
    else:
        f = fuzzy.force(e)
    return dict(t=np.asarray(res.t, float), e=e, force_n=f,
                command_n=np.asarray(res.force_command, float),
                on=np.asarray(res.controller_on, bool))


def cursor_index(trace: dict, time_s) -> int:
    """The sample at ``time_s`` (clamped to the run; a non-number gives the first sample)."""
    t = trace["t"]
    x = parse_number(time_s)
    if x is None or t.size == 0:
        return 0
    return int(np.clip(np.searchsorted(t, x), 0, t.size - 1))


def cursor_from_click(click, duration_s) -> float | None:
    """The time a click on the velocity graph picks (``clickData``), clamped to the run;
    None when the click holds no time."""
    pts = click.get("points") if isinstance(click, dict) else None
    x = parse_number(pts[0].get("x")) if isinstance(pts, list) and pts and isinstance(
        pts[0], dict) else None
    dur = parse_number(duration_s)
    if x is None or dur is None:
        return None
    return float(min(max(x, 0.0), dur))


def map_figure(fuzzy: Fuzzy, trace: dict | None = None, time_s=None,
               title: str = "F(e), eq. (20), and the run on it") -> dict:
    """F(e) over the input range (and 10 % beyond, where the input is clipped), the negative
    side mirrored as a ghost (:func:`figures.symmetric_ghost`), and the run's (e, F) points
    with the controller on, those the current limit cut shown at the command actually sent."""
    d = fuzzy.in_domain_m_s
    e = np.linspace(-d, d, 401)
    f = fuzzy.force(e)
    ghost = symmetric_ghost(e, f)
    if not _finite(f, ghost):
        return empty_figure("The fuzzy controller gives non-finite values here.", title)
    tr = [_line(e, ghost, "negative side mirrored", "#999", 1.5, "dash"),
          _line(e, f, "F(e)", OKABE_ITO["green"], 2.5)]
    if trace is not None and trace["t"].size:
        idx = np.flatnonzero(trace["on"])
        idx = idx[:: max(1, -(-idx.size // MAX_TRAJECTORY_POINTS))]
        if idx.size and _finite(trace["e"][idx], trace["command_n"][idx]):
            tr.append(dict(type="scatter", mode="markers", name="run (controller on)",
                           x=_f32(trace["e"][idx]), y=_f32(trace["force_n"][idx]),
                           marker=dict(size=4, color="rgba(31,119,180,0.35)")))
            cut = idx[np.abs(trace["command_n"][idx] - trace["force_n"][idx]) > LIMIT_CUT_N]
            if cut.size:
                tr.append(dict(type="scatter", mode="markers", name="sent (current limit)",
                               x=_f32(trace["e"][cut]), y=_f32(trace["command_n"][cut]),
                               marker=dict(size=4, color="rgba(214,39,40,0.5)")))
        if time_s is not None:
            k = cursor_index(trace, time_s)
            tr.append(dict(type="scatter", mode="markers", name=f"t = {trace['t'][k]:.3f} s",
                           x=[float(trace["e"][k])], y=[float(trace["force_n"][k])],
                           marker=dict(size=11, color=OKABE_ITO["vermillion"], symbol="x")))
    return _figure(tr, title, hovermode="closest",
                   xaxis=dict(_AXIS, title=dict(text="e = -xs' (m/s)")),
                   yaxis=dict(_AXIS, title=dict(text="F (N)")))


def rule_view(fuzzy: Fuzzy, error_m_s: float, time_s: float | None = None) -> tuple[dict, list]:
    """The rules at one error: ``(figure, fired)``.

    The figure has each rule's strength (left) and, over the output range (right), every
    fired rule's clipped output set, their sum (eq. (20)'s aggregate) and the defuzzified
    force.  ``fired``: ``[(input, output, strength), ...]`` of the rules that fire."""
    inf = fuzzy.inference(error_m_s)
    d = fuzzy.out_domain_n
    outs = {s.name: s for s in fuzzy.outputs}
    y = [np.linspace(-d, d, 401)]
    for r, h in zip(fuzzy.rules, inf.firing, strict=True):
        a, b, c, dd = outs[r.output].trapezoid
        y.append(np.array([a, b, c, dd, a + h * (b - a), dd - h * (dd - c)]))
    y = np.unique(np.clip(np.concatenate(y), -d, d))
    mu = {s.name: m for s, m in zip(fuzzy.outputs, fuzzy.output_memberships(y), strict=True)}
    labels = [f"{r.input}→{r.output}" for r in fuzzy.rules]
    tr = [dict(type="bar", x=labels, y=_f32(inf.firing), name="strength", showlegend=False,
               marker=dict(color=[OKABE_ITO["blue"] if h > 0 else "#ccc" for h in inf.firing]),
               hovertemplate="%{x}: %{y:.3f}<extra></extra>")]
    total = np.zeros_like(y)
    fired = []
    for k, (r, h) in enumerate(zip(fuzzy.rules, inf.firing, strict=True)):
        if h <= 0:
            continue
        clipped = np.minimum(h, mu[r.output])
        total += clipped
        fired.append((r.input, r.output, float(h)))
        tr.append(_line(y, clipped, labels[k], COLORWAY[k % len(COLORWAY)], 1.5, xaxis="x2",
                        yaxis="y2", fill="tozeroy"))
    tr.append(_line(y, total, "sum (eq. 20)", "#333", 2.0, "dot", xaxis="x2", yaxis="y2"))
    shapes = [dict(type="line", x0=inf.force_n, x1=inf.force_n, y0=0, y1=1, xref="x2",
                   yref="y2 domain", line=dict(color=OKABE_ITO["vermillion"], width=2))]
    when = f"t = {time_s:.3f} s, " if time_s is not None else ""
    fig = _figure(tr, f"Rule viewer: {when}e = {error_m_s:+.4f} m/s → F = {inf.force_n:+.2f} N",
                  shapes=shapes, hovermode="closest",
                  xaxis=dict(_AXIS, domain=[0, 0.36], anchor="y", tickangle=-45),
                  yaxis=dict(_AXIS, domain=[0, 1], anchor="x", range=[0, 1.05],
                             title=dict(text="strength")),
                  xaxis2=dict(_AXIS, domain=[0.46, 1.0], anchor="y2", range=[-d, d],
                              title=dict(text="F (N)")),
                  yaxis2=dict(_AXIS, domain=[0, 1], anchor="x2", rangemode="tozero"))
    return fig, fired


# --- the views the callbacks memoize and call ----------------------------------------------------
def _design(params: dict) -> Fuzzy:
    return controller_from_params("fuzzy", params)


def designer_view(dkey: tuple) -> dict:
    """The designer for a :func:`views.design_key` of the fuzzy controller (what is cached):
    ``sets`` and ``map`` figures, ``set_rows``/``rule_rows``, the run's ``trace``
    (:func:`run_trace`, None if the run diverged) and ``error`` (a sentence, or None)."""
    params = dict(dkey[1:])
    try:
        fz = _design(params)
        res = simulate(fz, **scenario_from_params(params).kwargs())
    except DESIGN_ERRORS as exc:
        msg = f"This design cannot be built or run: {exc}"
        return dict(error=msg, sets=empty_figure(msg), map=empty_figure(msg), set_rows=[],
                    rule_rows=[], trace=None)
    trace = None if res.diverged else run_trace(res, fz)
    return dict(error=None if trace is not None else "The run diverged: no trajectory.",
                sets=sets_figure(fz), map=map_figure(fz, trace), set_rows=set_rows(fz),
                rule_rows=rule_rows(fz), trace=trace)


def viewer(view: dict, params: dict, time_s) -> tuple[dict, list[str]]:
    """The rule viewer at ``time_s`` of a :func:`designer_view`: ``(figure, lines)``, the
    lines naming e at that instant and each fired rule with its strength."""
    trace = view.get("trace")
    if view.get("error") and trace is None:
        return empty_figure(view["error"]), [view["error"]]
    fz = _design(params)
    k = cursor_index(trace, time_s)
    t, e = float(trace["t"][k]), float(trace["e"][k])
    fig, fired = rule_view(fz, e, t)
    lines = [f"t = {t:.3f} s: e = {e:+.4f} m/s, F = {float(trace['force_n'][k]):+.2f} N "
             f"(sent {float(trace['command_n'][k]):+.2f} N)"
             + ("" if trace["on"][k] else "; the controller is off at this instant")]
    lines += [f"{a} → {b}: {h:.3f}" for a, b, h in fired]
    return fig, lines


def _edit_of(fz: Fuzzy) -> dict:
    return {"fz-sets": fuzzytext.encode(fz), "fz-in-domain": fz.in_domain_m_s,
            "fz-out-domain": fz.out_domain_n}


def apply_edit(params: dict, kind: str, payload) -> tuple[dict | None, str]:
    """One edit of the designer -> ``(the parameters it sets, or None, a sentence)``.

    ``kind``: ``"drag"`` (``payload = (relayoutData, the figure's shapes)``), ``"sets"`` /
    ``"rules"`` (the edited table's rows; a set renamed in the sets table is renamed in the
    rules too), ``"add-rule"`` / ``"remove-rule"``, ``"add-set"`` / ``"remove-set"``
    (``payload``: the sets table's selected rows, :func:`add_set` / :func:`remove_set`),
    ``"fis"`` (the uploaded text).  A bad edit gives None and the reason (the design stays as
    it was)."""
    try:
        fz = _design(params)
        note = ""
        if kind == "drag":
            relayout, shapes = payload
            moved = handles.moved_handles(relayout, shapes if isinstance(shapes, list) else [])
            if not moved:
                return None, ""
            new = apply_moves(fz, moved)
            note = "Moved " + ", ".join(sorted(moved)) + "."
        elif kind == "sets":
            new = fuzzy_from_rows(payload, renamed_rules(fz, payload), fz.in_domain_m_s,
                                  fz.out_domain_n)
        elif kind == "rules":
            new = fuzzy_from_rows(set_rows(fz), payload, fz.in_domain_m_s, fz.out_domain_n)
        elif kind == "add-rule":
            new = Fuzzy(fz.in_domain_m_s, fz.out_domain_n, fz.inputs, fz.outputs,
                        (*fz.rules, fz.rules[-1]))
            note = "Added a rule (a copy of the last one): edit it in the table."
        elif kind in ("add-set", "remove-set"):
            change = add_set if kind == "add-set" else remove_set
            new, note = change(fz, *selected_set(fz, payload))
        elif kind == "remove-rule":
            new = Fuzzy(fz.in_domain_m_s, fz.out_domain_n, fz.inputs, fz.outputs,
                        fz.rules[:-1])
            note = "Removed the last rule."
        elif kind == "fis":
            read = read_fis(payload)
            new = read.fuzzy
            for pid, v in (("fz-in-domain", new.in_domain_m_s), ("fz-out-domain",
                                                                new.out_domain_n)):
                spec = ALL_PARAMS[pid]
                if not spec.min <= v <= spec.max:
                    raise ValueError(f"its range +-{v:g} {spec.unit} is outside the "
                                     f"{spec.label.lower()} this dashboard offers "
                                     f"[{spec.min:g}, {spec.max:g}]")
            note = " ".join([f"Loaded the .fis system {read.name!r}.", *read.notes])
        else:
            return None, ""
    except DESIGN_ERRORS as exc:
        what = "The .fis file was not loaded" if kind == "fis" else "Edit not applied"
        return None, f"{what}: {exc}."
    return _edit_of(new), note


def fis_text(params: dict) -> str:
    """The design's fuzzy system as ``.fis`` text."""
    return to_fis(_design(params))
