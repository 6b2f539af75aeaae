"""What every controller of the package provides (a structural protocol, no base class needed)."""
from __future__ import annotations

from functools import lru_cache
from typing import ClassVar, Protocol, runtime_checkable

from ..loopform import LoopForm
from ..plant import QuarterCar


@runtime_checkable
class Controller(Protocol):
    """A controller design: a frozen dataclass of parameters that yields a :class:`LoopForm`.

    ``key`` is the short name used in the UI and the report (``leadlag``, ``lq``, ``fuzzy``,
    ``smc``).  ``loop(plant=None, dt_s=1e-3)`` does all design work for ``plant`` (default
    ``QuarterCar()``) at the sample period ``dt_s`` (it may raise ``ValueError`` with the reason
    a setting cannot be designed) and returns the arrays the 1 kHz kernel runs.
    """

    key: ClassVar[str]
    label: ClassVar[str]

    def loop(self, plant: QuarterCar | None = None, dt_s: float = 1e-3) -> LoopForm:
        """The sampled controller for ``plant`` at ``dt_s`` (see the class docstring)."""


def is_controller(obj) -> bool:
    """Whether ``obj``'s class is a :class:`Controller`: string ``key`` and ``label`` and a
    callable ``loop`` on the class (stricter than the runtime protocol, which accepts any
    attribute, on the instance too), decided once per class: a runtime protocol check costs
    ~25 us, a tenth of a 1 s run."""
    return _is_controller_class(type(obj))


@lru_cache(maxsize=256)
def _is_controller_class(cls) -> bool:
    return (isinstance(getattr(cls, "key", None), str)
            and isinstance(getattr(cls, "label", None), str)
            and callable(getattr(cls, "loop", None)))
