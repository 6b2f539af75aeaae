"""The controller kinds: one registry line per kind (:class:`~qcar_web.kinds.base.Kind`).

Everything in the package that differs between controllers asks the kind: the parameters
(:mod:`qcar_web.params`), the loops and margins, the exports, the report.  A new kind is one
module here (or a controller module with its ``KIND``), its dashboard side in
:mod:`qcar_web.ui.kinds`, and one entry below.  No Dash here.
"""
from . import fuzzy, leadlag, lq, skyhook, smc
from .base import Kind, registry

#: Every controller kind by key, in the order the dashboard lists them (the thesis's first).
KINDS: dict[str, Kind] = registry(leadlag.KIND, lq.KIND, fuzzy.KIND, smc.KIND, skyhook.KIND)

#: The controller classes by key (what ``qw.CONTROLLERS`` has always been).
CONTROLLERS = {key: kind.cls for key, kind in KINDS.items()}
#: Thesis Section IV, measured attenuation on the bed at 3.5 Hz, %, per kind it ran.
THESIS_ATTENUATION_PCT = {key: kind.thesis_attenuation_pct for key, kind in KINDS.items()
                          if kind.thesis_attenuation_pct is not None}


def kind_of(controller) -> Kind:
    """The kind of a controller instance (by its ``key``); ``ValueError`` naming the kinds."""
    key = getattr(controller, "key", None)
    if not isinstance(key, str) or key not in KINDS:
        raise ValueError(f"{type(controller).__name__} is not a registered controller kind; "
                         f"known: {', '.join(KINDS)}")
    return KINDS[key]


__all__ = ["CONTROLLERS", "KINDS", "THESIS_ATTENUATION_PCT", "Kind", "kind_of", "registry"]
