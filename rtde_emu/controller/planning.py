"""Moves planned off the tick: the arm holds until the plan is ready.

Planning a tool-space move checks its whole path first (inverse kinematics and joint speeds
at up to 64 points of a movel or movep, more for a movec): several milliseconds of Python,
which inside the tick would make that tick late for every client of the 500 Hz streams. A
real controller also plans a move before it starts it. So, when the controller has a planner
(:attr:`Controller.planner`, an executor the app gives it: one daemon thread), ``movel``,
``movep`` and ``movec`` hand their planning to it and return at once; the motion slot holds a
:class:`PlannedMotion` while the plan is being made, and the arm holds still (its target does
not change, zero speed). The first tick after the plan is ready puts the planned motion in the
slot and steps it: the move runs exactly as if it had been planned in that tick, only later by
the planning time (a few ticks).

A plan that fails is answered as the synchronous call answers it: a tool-space move the arm
cannot make ends in a protective stop (``PlanRefusal.PROTECTIVE_STOP``), a movec it cannot make is
a runtime error at the movec (``PlanRefusal.RUNTIME_ERROR``, raised by the motion handle, which the
script is waiting on there).

Without a planner (the default: tests that step ticks by hand, tools) the move is planned in
the call, as before; the figures are the same, only the start is not delayed.

Anything that replaces the motion slot while a plan is being made (a stop, a protective stop,
another move from another script thread) drops the plan: its result is never used.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from concurrent.futures import Executor, Future
from typing import Any

from rtde_emu.physics.trajectory import MotionError


class PlanRefusal(enum.Enum):
    """How a failed plan is answered (see the module docstring)."""

    PROTECTIVE_STOP = "protective stop"
    RUNTIME_ERROR = "runtime error"


class PlannedMotion:
    """The motion slot's occupant while a plan is being made off the tick."""

    __slots__ = ("_future", "refusal", "error", "planned")

    def __init__(self, future: Future[Any], refusal: PlanRefusal) -> None:
        self._future = future
        self.refusal = refusal
        self.error: str | None = None  # the plan's MotionError / ValueError text, once failed
        self.planned: object | None = None  # the motion, once ready

    def poll(self) -> bool:
        """True once the plan has come back (``planned`` or ``error`` set)."""
        if self.planned is not None or self.error is not None:
            return True
        if not self._future.done():
            return False
        try:
            self.planned = self._future.result()
        except MotionError as exc:  # the arm cannot make the move
            self.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - a bad argument (ValueError): the call's error
            self.error = str(exc)
            self.refusal = PlanRefusal.RUNTIME_ERROR
        return True


def submit_plan(
    planner: Executor | None, plan: Callable[[], object], refusal: PlanRefusal
) -> PlannedMotion | None:
    """``plan`` on the planner's thread, or None when there is none (plan in the call)."""
    if planner is None:
        return None
    try:
        return PlannedMotion(planner.submit(plan), refusal)
    except RuntimeError:  # the planner was shut down (the emulator is stopping)
        return None
