"""The thesis's four controllers (Section III), each a frozen dataclass that yields a LoopForm.

The registry of controller kinds (parameters, loops, exports) is :mod:`qcar_web.kinds`;
``CONTROLLERS`` and ``THESIS_ATTENUATION_PCT`` are read from there.
"""
from .base import Controller
from .fuzzy import Fuzzy, FuzzyInference
from .leadlag import LeadLag
from .lq import TIRE_DEFLECTION_STATE, LQDesign, LQServo
from .smc import SlidingMode


def __getattr__(name):
    # the registry's names, from the kinds (imported late: the kinds import these classes)
    if name in ("CONTROLLERS", "THESIS_ATTENUATION_PCT"):
        from .. import kinds
        return getattr(kinds, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
           "TIRE_DEFLECTION_STATE",
           "Controller",
           "Fuzzy",
           "FuzzyInference",
           "LQDesign",
           "LQServo",
           "LeadLag",
           "SlidingMode",
]
