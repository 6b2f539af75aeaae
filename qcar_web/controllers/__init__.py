"""The thesis's four controllers (Section III), each a frozen dataclass that yields a LoopForm."""
from .base import THESIS_ATTENUATION_PCT, Controller
from .fuzzy import Fuzzy, FuzzyInference
from .leadlag import LeadLag
from .lq import TIRE_DEFLECTION_STATE, LQDesign, LQServo
from .smc import SlidingMode

#: Registry by UI/report key, in the thesis's order.
CONTROLLERS: dict[str, type[Controller]] = {"leadlag": LeadLag, "lq": LQServo, "fuzzy": Fuzzy,
                                            "smc": SlidingMode}

__all__ = [
           "CONTROLLERS",
           "THESIS_ATTENUATION_PCT",
           "TIRE_DEFLECTION_STATE",
           "Controller",
           "Fuzzy",
           "FuzzyInference",
           "LQDesign",
           "LQServo",
           "LeadLag",
           "SlidingMode",
]
