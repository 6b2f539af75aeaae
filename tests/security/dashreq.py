"""Build ``/_dash-update-component`` bodies the way the Dash renderer does, from the app's own
``/_dash-dependencies`` and ``/_dash-layout`` (no knowledge of the callbacks is hard-coded)."""
from __future__ import annotations

UPDATE = "/_dash-update-component"


def component_props(layout) -> dict:
    """``{component id: props}`` for every component with a string id in a layout JSON tree."""
    out, stack = {}, [layout]
    while stack:
        node = stack.pop()
        if isinstance(node, list):
            stack.extend(node)
        elif isinstance(node, dict):
            props = node.get("props") if "type" in node else None
            if isinstance(props, dict):
                if isinstance(props.get("id"), str):
                    out[props["id"]] = props
                stack.extend(v for v in props.values() if isinstance(v, (dict, list)))
    return out


def parse_outputs(output: str):
    """The renderer's ``outputs`` for a dependency's ``output`` string."""
    def one(spec):
        cid, prop = spec.rsplit(".", 1)
        return {"id": cid, "property": prop}
    if output.startswith(".."):
        return [one(s) for s in output[2:-2].split("...")]
    return one(output)


class Callback:
    """One callback of the app: its dependency entry and a body builder."""

    def __init__(self, dep: dict, props: dict):
        self.dep = dep
        self.output = dep["output"]
        self.inputs = [(i["id"], i["property"]) for i in dep["inputs"]]
        self.state = [(s["id"], s["property"]) for s in dep.get("state", [])]
        self.props = props
        self.background = bool(dep.get("background"))

    @property
    def name(self) -> str:
        return self.output if len(self.output) < 60 else self.output[:57] + "..."

    def value(self, cid, prop, overrides):
        key = f"{cid}.{prop}"
        if key in overrides:
            return overrides[key]
        return self.props.get(cid, {}).get(prop)

    def body(self, overrides=None, changed=None) -> dict:
        """A request body; ``overrides``: ``{"id.prop": value}``; ``changed``: the trigger."""
        overrides = overrides or {}
        inputs = [{"id": c, "property": p, "value": self.value(c, p, overrides)}
                  for c, p in self.inputs]
        body = {"output": self.output, "outputs": parse_outputs(self.output),
                "inputs": inputs,
                "changedPropIds": [changed or f"{self.inputs[0][0]}.{self.inputs[0][1]}"]}
        if self.state:
            body["state"] = [{"id": c, "property": p, "value": self.value(c, p, overrides)}
                             for c, p in self.state]
        return body


def discover(client) -> list[Callback]:
    """Every callback of the app served by the Flask test ``client``."""
    return from_json(client.get("/_dash-dependencies").get_json(),
                     client.get("/_dash-layout").get_json())


def from_json(deps, layout) -> list[Callback]:
    """Every server-side callback, from the ``/_dash-dependencies`` and ``/_dash-layout`` JSON."""
    props = component_props(layout)
    return [Callback(d, props) for d in deps if not d.get("clientside_function")]
