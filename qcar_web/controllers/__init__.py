"""The thesis's four controllers (Section III), each a frozen dataclass that yields a LoopForm.

The registry of controller kinds (parameters, loops, exports), ``CONTROLLERS`` and
``THESIS_ATTENUATION_PCT`` among them, is :mod:`qcar_web.kinds`.
"""
from .base import Controller
from .fuzzy import Fuzzy, FuzzyInference
from .leadlag import LeadLag
from .lq import TIRE_DEFLECTION_STATE, LQDesign, LQServo
from .smc import SlidingMode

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
