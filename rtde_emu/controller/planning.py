"""Moves planned off the tick: the arm holds until the plan is ready.

Planning a tool-space move checks its whole path first (inverse kinematics and joint speeds
at up to 64 points of a movel or movep, more for a movec): several milliseconds of Python,
which inside the tick would make that tick late for every client of the 500 Hz streams. A
real controller also plans a move before it starts it. So, when the controller has a planner
(:attr:`Controller.planner`, an executor the app gives it: one daemon thread), ``movel``,
``movep``, ``movec`` and a ``movej`` from rest hand their planning to it and return at once;
the motion slot holds a :class:`PlannedMotion` while the plan is being made, and the arm holds
still (its target does not change, zero speed). The first tick after the plan is ready puts the
planned motion in the slot and steps it: the move runs exactly as if it had been planned in
that tick, only later by the planning time (a few ticks). A movej's plan is short (a
trapezoid), but in the tick that also starts the program and wakes the arm's physics it is
what made that tick late; a movej that takes over a moving arm is still planned in the call,
from the speed the arm has (holding still meanwhile would jerk it).

Blended moves (``r > 0``) are planned off the tick too. The first one starts a sequence as a
lone move does (the arm holds until it is planned). Each next one is a segment appended to the
running sequence (physics/blend.py): the tick only admits it (the overlapping-blend check), the
planner plans it (:class:`PendingAppend`), and the first tick after the plan is ready attaches
it, where it starts at once or where its blend begins if that is later. Meanwhile the arm goes
on along the sequence. A blended move planned so returns a little before the arm enters its
blend zone, so that the next move is planned by the time the blend begins: the path is then
the one planned in the call. How early (``handles.blend_lead``): 20 ms plus twice as long as
the recent plans took (counted in ticks, :attr:`PlannedMotion.ticks`), at most 0.3 s, so that
on a loaded machine, where a plan takes longer, the program runs further ahead of the arm
rather than the arm stopping at a corner the program blends. A plan later than that starts
the blend late (a shorter blend, within the same zone); one that comes after the arm has
reached the last waypoint makes the arm wait there at rest, and the segment starts from it:
what a controller does when the next waypoint comes too late. Before, the whole planning ran
in the tick: 5-25 ms, that tick late for every client.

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
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future, wait
from typing import Any

from rtde_emu.physics import pacing
from rtde_emu.physics.trajectory import MotionError


class PlanRefusal(enum.Enum):
    """How a failed plan is answered (see the module docstring)."""

    PROTECTIVE_STOP = "protective stop"
    RUNTIME_ERROR = "runtime error"


class PlannedMotion:
    """The motion slot's occupant while a plan is being made off the tick."""

    __slots__ = ("_future", "refusal", "error", "planned", "ticks")

    def __init__(self, future: Future[Any], refusal: PlanRefusal) -> None:
        self._future = future
        self.refusal = refusal
        self.error: str | None = None  # the plan's MotionError / ValueError text, once failed
        self.planned: object | None = None  # the motion, once ready
        self.ticks = 0  # the ticks that found it not ready (one poll a tick): how long it took

    def wait(self) -> None:
        """Block until the plan has come back (its result is read by :meth:`poll`); from the
        tick, which the plan would otherwise wait for (:class:`TickGate`)."""
        TICK_GATE.hurry(lambda: wait([self._future]))

    def poll(self) -> bool:
        """True once the plan has come back (``planned`` or ``error`` set)."""
        if self.planned is not None or self.error is not None:
            return True
        if not self._future.done():
            self.ticks += 1
            return False
        try:
            self.planned = self._future.result()
        except MotionError as exc:  # the arm cannot make the move
            self.error = str(exc)
        except Exception as exc:  # noqa: BLE001 - a bad argument (ValueError): the call's error
            self.error = str(exc)
            self.refusal = PlanRefusal.RUNTIME_ERROR
        return True


class PendingAppend:
    """A segment of a blended sequence being planned off the tick (see the module docstring):
    the sequence, the plan, and the segment's index once the tick attached it."""

    __slots__ = ("seq", "plan", "index", "planner")

    def __init__(self, seq: object, plan: PlannedMotion, planner: Executor | None) -> None:
        self.seq = seq
        self.plan = plan
        self.index: int | None = None
        self.planner = planner  # the one that plans it: its blend's knots are made there too


class TickGate:
    """The ticks in progress in this process (every runner's: controller/runner.py enters it
    around a tick, its streams and its settle). A plan on the planner's thread waits at its
    checkpoints (physics/pacing.py) until none is: the planning never competes with a tick
    for the interpreter lock, and takes the time between ticks instead. Entering and leaving
    cost the tick about 1 us."""

    def __init__(self) -> None:
        self._cond = threading.Condition(threading.Lock())
        self._busy = 0
        self._hurry = 0  # a tick waits for a plan (PlannedMotion.wait): plans do not give way

    def __enter__(self) -> None:
        with self._cond:
            self._busy += 1

    def __exit__(self, *exc: object) -> None:
        with self._cond:
            self._busy -= 1
            if not self._busy:
                self._cond.notify_all()

    def wait_idle(self) -> None:
        """Return once no tick is in progress (at once when none is), or a tick waits for a
        plan."""
        if not self._busy:  # read without the lock: at worst one checkpoint's work late
            return
        with self._cond:
            while self._busy and not self._hurry:
                self._cond.wait()

    def hurry(self, wait: Callable[[], object]) -> None:
        """``wait()`` for a plan from inside a tick: the plans stop giving way meanwhile (they
        would wait for this very tick)."""
        with self._cond:
            self._hurry += 1
            self._cond.notify_all()
        try:
            wait()
        finally:
            with self._cond:
                self._hurry -= 1


TICK_GATE = TickGate()
_paced = threading.local()  # .on: this thread's plan gives way to the ticks


def _give_way() -> None:
    if getattr(_paced, "on", False):
        TICK_GATE.wait_idle()


def _paced_plan(plan: Callable[[], object]) -> object:
    _paced.on = True
    try:
        return plan()
    finally:
        _paced.on = False


def submit_plan(
    planner: Executor | None, plan: Callable[[], object], refusal: PlanRefusal
) -> PlannedMotion | None:
    """``plan`` on the planner's thread, giving way to the ticks at its checkpoints; or None
    when there is no planner (plan in the call)."""
    if planner is None:
        return None
    pacing.set_checkpoint(_give_way)
    try:
        return PlannedMotion(planner.submit(_paced_plan, plan), refusal)
    except RuntimeError:  # the planner was shut down (the emulator is stopping)
        return None
