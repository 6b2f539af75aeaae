"""Dash's ``/_dash-update-component`` requests, built the way the Dash renderer builds them.

The one request replayer of the project: the service benchmark (:mod:`qcar_web.tools.perf`) and
the security tests (fuzzing, gunicorn faults) post these bodies.  Everything comes from the
app's own ``/_dash-layout`` and ``/_dash-dependencies`` JSON; nothing about the callbacks is
hard-coded.  Components are named by their page id (:func:`.ids.dom_id`: a pattern-matching
id as its compact JSON); a pattern-matching ``ALL`` input, state or output is expanded to
the matching components of the layout, as the renderer does.  No Dash import, no I/O.
"""
from __future__ import annotations

import json

from ..ids import dom_id

UPDATE = "/_dash-update-component"
#: How the dependencies JSON writes the ``ALL`` wildcard inside a pattern-matching id.
_ALL = ["ALL"]


def component_props(layout) -> dict:
    """``{page id: props}`` of every component with an id in a layout JSON tree, in page
    order (depth first, as the renderer walks it)."""
    out, stack = {}, [layout]
    while stack:
        node = stack.pop()
        if isinstance(node, list):
            stack.extend(reversed(node))
        elif isinstance(node, dict):
            props = node.get("props") if "type" in node else None
            if isinstance(props, dict):
                cid = props.get("id")
                if isinstance(cid, (str, dict)):
                    out[dom_id(cid)] = props
                stack.extend(reversed([v for v in props.values() if isinstance(v, (dict, list))]))
    return out


def _dep_id(text: str):
    """A dependency's id: a dict (wildcards as ``["ALL"]``) for a pattern, else the string."""
    if text.startswith("{"):
        return json.loads(text)
    return text


def _matches(pattern: dict, cid) -> bool:
    return (isinstance(cid, dict) and set(cid) == set(pattern)
            and all(v == _ALL or cid[k] == v for k, v in pattern.items()))


def parse_outputs(output: str) -> list[tuple[str, str]]:
    """``[(id as written, property), ...]`` of a dependency's ``output`` string."""
    specs = output[2:-2].split("...") if output.startswith("..") else [output]
    return [tuple(s.rsplit(".", 1)) for s in specs]


class Callback:
    """One server-side callback of the app: its dependency entry and a body builder.

    ``inputs``, ``state``: ``[(page id, property), ...]`` with every ``ALL`` expanded to the
    layout's components (the slots a request carries values for); ``outputs``: the same for
    the outputs.
    """

    def __init__(self, dep: dict, props: dict):
        self.dep = dep
        self.output = dep["output"]
        self.props = props
        self.background = bool(dep.get("background"))
        self.multi = self.output.startswith("..")
        self._ids = {k: p.get("id") for k, p in props.items()}
        self._in = [self._expand(i["id"], i["property"]) for i in dep["inputs"]]
        self._state = [self._expand(s["id"], s["property"]) for s in dep.get("state", [])]
        self._out = [self._expand(c, p) for c, p in parse_outputs(self.output)]
        self.inputs = [slot for group in self._in for slot in group[1]]
        self.state = [slot for group in self._state for slot in group[1]]
        self.outputs = [slot for group in self._out for slot in group[1]]

    def _expand(self, written: str, prop: str):
        """``(is a pattern, [(page id, prop), ...])`` for one dependency entry."""
        cid = _dep_id(written)
        if not isinstance(cid, dict) or _ALL not in cid.values():
            return False, [(dom_id(cid), prop)]
        return True, [(k, prop) for k, real in self._ids.items() if _matches(cid, real)]

    @property
    def fireable(self) -> bool:
        """Whether the page as laid out can fire this callback: the renderer sends a request
        for an input on the page only, so a callback whose inputs are all ``ALL`` lists
        matching no component (rows drawn later, such as a board's buttons) waits."""
        return bool(self.inputs)

    def instance(self) -> "Callback":
        """This callback as a page that has drawn one component for each ``ALL`` input
        matching none (its wildcards as ``1``, the input property ``1``): what the renderer
        sends once such a component appears.  ``self`` when every input has components."""
        extra = {}
        for i in self.dep["inputs"]:
            cid = _dep_id(i["id"])
            if isinstance(cid, dict) and _ALL in cid.values() and \
                    not any(_matches(cid, real) for real in self._ids.values()):
                real = {k: 1 if v == _ALL else v for k, v in cid.items()}
                extra[dom_id(real)] = {"id": real, i["property"]: 1}
        return Callback(self.dep, {**self.props, **extra}) if extra else self

    @property
    def name(self) -> str:
        return self.output if len(self.output) < 60 else self.output[:57] + "..."

    def listens_to(self, cid: str, prop: str) -> bool:
        """Whether the page id ``cid``'s ``prop`` is an input of this callback."""
        return (cid, prop) in self.inputs

    def value(self, cid, prop, overrides, values=None):
        """``overrides["id.prop"]``, else ``values[id][prop]`` (default: the layout's)."""
        key = f"{cid}.{prop}"
        if key in overrides:
            return overrides[key]
        return (self.props if values is None else values).get(cid, {}).get(prop)

    def _entry(self, cid, prop, overrides, values, with_value=True):
        e = {"id": self._ids.get(cid, cid), "property": prop}
        if with_value:
            e["value"] = self.value(cid, prop, overrides, values)
        return e

    def _group(self, group, overrides, values, with_value=True):
        pattern, slots = group
        entries = [self._entry(c, p, overrides, values, with_value) for c, p in slots]
        return entries if pattern else entries[0]

    def body(self, overrides=None, changed=None, values=None) -> dict:
        """A request body.

        ``overrides``: ``{"page id.prop": value}``; ``changed``: the trigger (default: the
        first input); ``values``: ``{page id: props}`` held by a client (default: the
        layout's).
        """
        overrides = overrides or {}
        outputs = [self._group(g, overrides, values, with_value=False) for g in self._out]
        first = self.inputs[0] if self.inputs else ("", "")
        body = {"output": self.output, "outputs": outputs if self.multi else outputs[0],
                "inputs": [self._group(g, overrides, values) for g in self._in],
                "changedPropIds": [changed or f"{first[0]}.{first[1]}"]}
        if self._state:
            body["state"] = [self._group(g, overrides, values) for g in self._state]
        return body


def apply(values: dict, response: dict) -> None:
    """Write a callback answer's ``{"response": {page id: {prop: value}}}`` into ``values``."""
    for cid, props in (response.get("response") or {}).items():
        values.setdefault(cid, {}).update(props)


def from_json(deps, layout) -> list[Callback]:
    """Every server-side callback, from the ``/_dash-dependencies`` and ``/_dash-layout`` JSON."""
    props = component_props(layout)
    return [Callback(d, props) for d in deps if not d.get("clientside_function")]


def discover(client) -> list[Callback]:
    """Every callback of the app served by the Flask test ``client``."""
    return from_json(client.get("/_dash-dependencies").get_json(),
                     client.get("/_dash-layout").get_json())
