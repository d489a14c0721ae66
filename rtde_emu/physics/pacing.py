"""Long computations that may run beside the control loop give way to it at checkpoints.

Moves are planned on a planner thread while the tick runs on its own (controller/planning.py).
In CPython the two share one interpreter lock. Every MuJoCo step of the tick lets go of it;
the planner then takes it, and the tick waits up to the interpreter's switch interval to get it
back, several times a tick: measured here, a tick of 0.5 ms took 2.8 ms of wall time beside a
busy Python thread. So the planning calls :func:`checkpoint` between its steps (an IK sample of
a path, a step of a bisection). The controller installs there a wait for the ticks in progress,
for its planner's thread only (``planning.submit_plan``); the tick then runs as if alone and the
planning takes the time between ticks. Without that (tests, tools, a plan made in the call) a
checkpoint does nothing.
"""

from __future__ import annotations

from collections.abc import Callable


def _nothing() -> None:
    return None


_hook: list[Callable[[], None]] = [_nothing]


def checkpoint() -> None:
    """Give way to the control loop if the caller's thread is asked to (see the module)."""
    _hook[0]()


def set_checkpoint(wait: Callable[[], None] | None) -> None:
    """What :func:`checkpoint` does from now on (None: nothing)."""
    _hook[0] = wait if wait is not None else _nothing
