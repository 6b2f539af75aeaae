"""The dashboard's side of each controller kind (:class:`~qcar_web.ui.kinds.base.UIKind`).

One module per kind, named for its key and holding ``UI``; the registry is the library's
(:data:`qcar_web.kinds.KINDS`), so a kind added there is found here by its key.  Pure (no
Dash).
"""
from importlib import import_module

from ...kinds import KINDS
from .base import UIKind

#: Every kind's dashboard side by key, in the registry's order.
UI_KINDS: dict[str, UIKind] = {key: import_module(f".{key}", __name__).UI for key in KINDS}

__all__ = ["UI_KINDS", "UIKind"]
