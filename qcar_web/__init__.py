"""qcar_web: the quarter-car active-suspension test bed of Lee (2009) as a library.

No Dash in here: parameters are frozen dataclasses, results are numpy arrays, SI units.

>>> import qcar_web as qw
>>> res = qw.simulate(qw.LeadLag(), road=qw.CamRoad(freq_hz=3.5, amplitude_m=0.03))
>>> round(res.attenuation_pct) > 0
True
"""
from . import analysis, export, metrics
from .actuator import Actuator, drive, forward_park, inverse_park
from .batch import monte_carlo
from .calibration import fit
from .controllers import Fuzzy, LeadLag, LQServo, SlidingMode
from .kinds import CONTROLLERS, KINDS
from .loopform import LoopForm
from .plant import QuarterCar
from .record import Record
from .road import BumpRoad, CamRoad, IsoRoad, StepRoad
from .sensors import Sensors
from .simulation import Results, run, simulate

__all__ = [
           "CONTROLLERS",
           "KINDS",
           "Actuator",
           "BumpRoad",
           "CamRoad",
           "Fuzzy",
           "IsoRoad",
           "LQServo",
           "LeadLag",
           "LoopForm",
           "QuarterCar",
           "Record",
           "Results",
           "Sensors",
           "SlidingMode",
           "StepRoad",
           "analysis",
           "drive",
           "export",
           "fit",
           "forward_park",
           "inverse_park",
           "metrics",
           "monte_carlo",
           "run",
           "simulate",
]
