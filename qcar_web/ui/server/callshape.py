"""The shape of a ``/_dash-update-component`` body, checked against the callback it names.

Dash's dispatch trusts the body: an ``inputs`` list one item short raised ``IndexError``, a
missing ``state`` or a doubled input a ``CallbackException`` (500s with a traceback in the
log).  :func:`body_problem` compares a body with the callback's own declaration (its entry of
``app.callback_map``: ``inputs``, ``state``, the ``output`` string) and names the first
thing the Dash renderer could not have sent, before Dash sees the body:

- ``output`` one of the app's callbacks (else the caller answers 404);
- ``outputs``, ``inputs`` and ``state`` with exactly one item per declared dependency, in
  order: for a plain id, an object ``{"id": that id, "property": that property, "value"}``;
  for a pattern with ``ALL``/``ALLSMALLER``, a list of such objects whose ids are objects with
  the pattern's keys, its fixed values, scalar wildcard values and no id twice (any number of
  them: the matching components may come and go); for ``MATCH``, one such object;
- ``changedPropIds``: each one once, each naming an input (or a state) of the body.

Values are not looked at here (the callbacks clean every value).  No Dash import, no I/O.
"""
from __future__ import annotations

import json

#: Wildcards as the callback map writes them inside a pattern id.
_MULTI = (["ALL"], ["ALLSMALLER"])
_ONE = (["MATCH"],)
#: Longest component id or property accepted, characters.
MAX_ID_CHARS = 1000


def _split_outputs(output: str) -> list[tuple[str, str]]:
    specs = output[2:-2].split("...") if output.startswith("..") else [output]
    return [tuple(s.rsplit(".", 1)) for s in specs]


def _bare(prop: str) -> str:
    """A property without its ``@hash`` (``allow_duplicate`` outputs carry one)."""
    return prop.split("@", 1)[0]


def _dep(cid: str):
    """A declared id: a dict for a pattern (its JSON), else the string."""
    if isinstance(cid, str) and cid.startswith("{"):
        return json.loads(cid)
    return cid


class Shape:
    """One callback's declared dependencies: ``[(id or pattern dict, property), ...]`` for
    its outputs, inputs and state, and whether it has several outputs."""

    def __init__(self, output: str, entry: dict):
        self.output = output
        self.multi = output.startswith("..")
        self.outputs = [(_dep(c), _bare(p)) for c, p in _split_outputs(output)]
        self.inputs = [(_dep(d["id"]), d["property"]) for d in entry.get("inputs", [])]
        self.state = [(_dep(d["id"]), d["property"]) for d in entry.get("state", [])]


def shapes_of(callback_map: dict) -> dict:
    """``{output string: Shape}`` of a Dash app's ``callback_map``."""
    return {out: Shape(out, entry) for out, entry in callback_map.items()}


def _scalar(v) -> bool:
    return (isinstance(v, str) and len(v) <= MAX_ID_CHARS) or \
        (isinstance(v, (int, float)) and not isinstance(v, bool))


def _id_fits(pattern: dict, cid) -> bool:
    if not isinstance(cid, dict) or set(cid) != set(pattern):
        return False
    for k, want in pattern.items():
        got = cid[k]
        if want in _MULTI or want in _ONE:
            if not _scalar(got):
                return False
        elif got != want or isinstance(got, bool) != isinstance(want, bool):
            return False
    return True


def _entry_problem(item, cid, prop, what: str) -> str | None:
    if not isinstance(item, dict) or "id" not in item:
        return f"{what} is not an {{id, property, value}} object"
    if not isinstance(item.get("property"), str) or _bare(item["property"]) != prop:
        return f"{what} names another property than {prop!r}"
    if isinstance(cid, dict):
        if not _id_fits(cid, item.get("id")):
            return f"{what} has an id that does not fit the callback's pattern"
    elif item.get("id") != cid:
        return f"{what} names another component than {cid!r}"
    return None            # no "value" is fine: the renderer leaves out an undefined one


def _item_problem(item, dep, what: str) -> str | None:
    cid, prop = dep
    multi = isinstance(cid, dict) and any(v in _MULTI for v in cid.values())
    if not multi:
        return _entry_problem(item, cid, prop, what)
    if not isinstance(item, list):
        return f"{what} is not a list (its id is a pattern with ALL)"
    seen = set()
    for k, e in enumerate(item):
        problem = _entry_problem(e, cid, prop, f"{what}, entry {k + 1},")
        if problem:
            return problem
        key = json.dumps(e["id"], sort_keys=True)
        if key in seen:
            return f"{what} names one component twice"
        seen.add(key)
    return None


def _group_problem(items, deps, field: str) -> str | None:
    if not isinstance(items, list):
        return f"'{field}' is not a list"
    if len(items) != len(deps):
        return (f"'{field}' has {len(items)} items; the callback has {len(deps)}")
    for k, (item, dep) in enumerate(zip(items, deps, strict=True)):
        problem = _item_problem(item, dep, f"'{field}' item {k + 1}")
        if problem:
            return problem
    return None


def _changed_ok(changed: str, deps: list, items: list) -> bool:
    """Whether ``changedPropIds`` entry ``changed`` names one of the body's ``items``
    (declared as ``deps``)."""
    cid_text, _, prop = changed.rpartition(".")
    if not cid_text or len(changed) > MAX_ID_CHARS:
        return False
    if cid_text.startswith("{"):
        try:
            cid = json.loads(cid_text)
        except (ValueError, RecursionError):
            return False
        if not isinstance(cid, dict):
            return False
    else:
        cid = cid_text
    for (_dep_id, dep_prop), item in zip(deps, items, strict=True):
        if dep_prop != prop:
            continue
        entries = item if isinstance(item, list) else [item]
        if any(e["id"] == cid for e in entries):
            return True
    return False


def body_problem(body: dict, shape: Shape) -> str | None:
    """Why ``body`` (a JSON object whose ``output`` is ``shape``'s) is no request the Dash
    renderer sends for that callback: a short clause, or None."""
    if shape.multi:
        problem = _group_problem(body.get("outputs"), shape.outputs, "outputs")
    else:
        problem = _item_problem(body.get("outputs"), shape.outputs[0], "'outputs'")
    if problem:
        return problem
    problem = _group_problem(body.get("inputs"), shape.inputs, "inputs")
    if problem:
        return problem
    if shape.state or "state" in body:
        problem = _group_problem(body.get("state", []), shape.state, "state")
        if problem:
            return problem
    changed = body.get("changedPropIds", [])
    if not isinstance(changed, list) or not all(isinstance(c, str) for c in changed):
        return "'changedPropIds' is not a list of strings"
    deps = shape.inputs + shape.state
    items = body["inputs"] + (body.get("state") or [])
    width = sum(len(i) if isinstance(i, list) else 1 for i in items)
    if len(changed) > width or len(set(changed)) != len(changed):
        return "'changedPropIds' names more changes than the callback has inputs"
    if not all(_changed_ok(c, deps, items) for c in changed):
        return "a 'changedPropIds' entry names no input or state of the callback"
    return None
