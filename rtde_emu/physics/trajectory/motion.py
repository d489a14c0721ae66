"""What every motion shares: the :class:`Motion` protocol the controller drives, its setpoint
type, the planner's error and the argument check of every planning call.

Speed slider: ``speed_scale`` (0..1) scales time: each ``step(dt)`` advances the profile by
``dt * speed_scale`` and reports velocities times ``speed_scale`` and accelerations times
``speed_scale^2``. A stop issued while scaled converts ``a`` so the wall-clock deceleration is
``a``. Note: changes of the scale act instantly here; UR ramps the slider, which the controller
may emulate by ramping ``speed_scale``.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]
Setpoint = tuple[Vec, Vec, Vec]

# Controller period [s]; the default step.
TICK = 0.002


class MotionError(Exception):
    """A move cannot be planned or continued; the message is UR-style text for the log."""


class JointSpeedError(MotionError):
    """A path would need a joint faster than its safety limit; ``ratio`` is by how much."""

    def __init__(self, text: str, ratio: float) -> None:
        super().__init__(text)
        self.ratio = ratio


@runtime_checkable
class Motion(Protocol):
    """What the controller drives every tick."""

    speed_scale: float

    @property
    def done(self) -> bool: ...

    @property
    def duration(self) -> float: ...

    @property
    def elapsed(self) -> float: ...

    def step(self, dt: float = TICK) -> Setpoint: ...

    def stop(self, a: float) -> None: ...


def check_positive(what: str, **values: float) -> None:
    """Raise ValueError naming the first of ``values`` that is not a positive finite number."""
    for name, val in values.items():
        if not (val > 0.0 and math.isfinite(val)):
            raise ValueError(f"{what}: {name} must be a positive number, got {val}")


__all__ = [
    "TICK",
    "JointSpeedError",
    "Motion",
    "MotionError",
    "Setpoint",
    "Vec",
    "check_positive",
]
