"""The motion handles the script API returns: the interpreter polls ``is_done()`` once a tick.

A handle is done when its motion is no longer the arm's active one (another replaced it, it
ended, a stop took over), or earlier by its own rule: after ``t`` of the motion's own time
(servoj, speed with ``t``), once a condition holds (speed reached, within the blend radius),
at the blend entry of a blended move, after one control cycle (direct_torque). Cancelling a
handle (its thread was killed) stops the motion if it is still the active one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from rtde_emu.controller.parts import ArmSetpoint
from rtde_emu.controller.planning import PendingAppend, PlannedMotion, PlanRefusal
from rtde_emu.physics.blend import SequenceMotion
from rtde_emu.script import RobotApiError
from rtde_emu.state import TICK_S

CANCEL_DECEL = 10.0  # rad/s^2: stop of a motion whose thread was killed


class MotionHandleImpl:
    """Motion handle returned to the interpreter: done when its motion is no longer active."""

    __slots__ = ("_arm", "_motion")

    def __init__(self, arm: ArmSetpoint, motion: object) -> None:
        self._arm = arm
        self._motion = motion

    def is_done(self) -> bool:
        return self._arm.motion is not self._motion

    def cancel(self) -> None:
        arm = self._arm
        if arm.motion is self._motion and not getattr(self._motion, "done", False):
            arm.begin_stop(CANCEL_DECEL)


class PlannedHandle(MotionHandleImpl):
    """The handle of a move planned off the tick (controller/planning.py): done when neither
    the plan nor the motion it became is in the slot; a plan refused with a runtime error
    raises it here, at the call the script is waiting on."""

    __slots__ = ()

    def is_done(self) -> bool:
        m = self._motion
        assert isinstance(m, PlannedMotion)
        if m.error is not None and m.refusal is PlanRefusal.RUNTIME_ERROR:
            raise RobotApiError(m.error)
        cur = self._arm.motion
        return not (cur is m or (m.planned is not None and cur is m.planned))

    def cancel(self) -> None:
        arm = self._arm
        m = self._motion
        assert isinstance(m, PlannedMotion)
        if arm.motion is m or (m.planned is not None and arm.motion is m.planned):
            arm.begin_stop(CANCEL_DECEL)


class TimedHandle(MotionHandleImpl):
    """Done after ``t`` seconds of the motion's own time (servoj, speed with ``t``), or when its
    motion is gone.

    The motion's clock runs at the speed slider (and stops while paused): at 25 % a
    ``speedj(qd, a, 0.002)`` blocks for four ticks and still covers its whole step, as on the
    controller; a driver that steps its own trajectory with such calls (UR's External Control
    splines) then follows it at a quarter of the speed without falling behind it.
    """

    __slots__ = ("_motion_until",)

    def __init__(self, arm: ArmSetpoint, motion: object, seconds: float) -> None:
        super().__init__(arm, motion)
        elapsed = float(getattr(motion, "elapsed", 0.0))
        self._motion_until = elapsed + max(float(seconds), TICK_S) - 1e-9

    def is_done(self) -> bool:
        if super().is_done():
            return True
        return float(getattr(self._motion, "elapsed", math.inf)) >= self._motion_until


class CycleHandle:
    """Done once the controller has run the tick after its creation (direct_torque: one
    control cycle per call)."""

    __slots__ = ("_clock", "_step")

    def __init__(self, clock: Callable[[], int]) -> None:
        self._clock = clock  # the controller's tick count
        self._step = clock()

    def is_done(self) -> bool:
        return self._clock() > self._step

    def cancel(self) -> None:
        return None


class UntilHandle(MotionHandleImpl):
    """Done when ``ready()`` holds, or when its motion is gone."""

    __slots__ = ("_ready",)

    def __init__(self, arm: ArmSetpoint, motion: object, ready: Callable[[], bool]) -> None:
        super().__init__(arm, motion)
        self._ready = ready

    def is_done(self) -> bool:
        return super().is_done() or self._ready()


class BlendHandle:
    """Handle of a move in a blended sequence: done once the arm enters its blend zone (or the
    sequence ends, or another motion replaces it)."""

    __slots__ = ("_arm", "_seq", "_at")

    def __init__(self, arm: ArmSetpoint, seq: SequenceMotion, at: float) -> None:
        self._arm = arm
        self._seq = seq
        self._at = at

    def is_done(self) -> bool:
        seq = self._seq
        return self._arm.motion is not seq or seq.elapsed >= self._at


BLEND_LEAD_S = 0.02
"""How long before the arm enters a blend zone a blended move planned off the tick returns
at least (controller/planning.py): the next move, planned off the tick too, is then ready by
the time its blend begins, and the path is the one planned in the call (a plan takes a few
milliseconds on an idle machine: ``bench/headroom.py --only 8``). A real controller, too,
plans the next waypoint before the arm reaches the blend and runs the program ahead of the
arm there; its exact lead is not documented, so this is the emulator's choice. A move without
a blend radius returns when it ends, as ever, and without a planner (tests stepping the
controller) a blended move returns at the blend's entry, with no lead."""

PLAN_LEAD_FACTOR = 2.0
MAX_BLEND_LEAD_S = 0.3


def blend_lead(plan_s: float) -> float:
    """The lead of a blended move's handle: :data:`BLEND_LEAD_S` plus ``PLAN_LEAD_FACTOR``
    times how long the recent plans took (``ArmSetpoint.plan_s``, robot seconds), at most
    :data:`MAX_BLEND_LEAD_S`. On a loaded machine a plan can take longer than the fixed lead
    (its IK checks run at the pace the machine gives the planner thread): the next segment
    then came after its blend should have begun, the blend started late or, once the arm had
    reached the waypoint, not at all (the arm stopped at a corner the program blends). With
    the lead following the plans, the program runs that much further ahead of the arm, as a
    controller's look-ahead does, and the path stays the one planned in the call."""
    return min(BLEND_LEAD_S + PLAN_LEAD_FACTOR * plan_s, MAX_BLEND_LEAD_S)


class PlannedBlendHandle:
    """Handle of a blended move planned off the tick (controller/planning.py): the first of a
    sequence (``first``: the plan is the sequence, the slot holds it meanwhile) or a segment
    appended to the running one (``pending``). Not done while planned; then done
    :func:`blend_lead` of the sequence's time before the arm enters its blend zone (at its
    end when ``r`` is 0). A plan that failed raises its runtime error here, at the call."""

    __slots__ = ("_arm", "_plan", "_pending", "_r")

    def __init__(
        self,
        arm: ArmSetpoint,
        r: float,
        *,
        first: PlannedMotion | None = None,
        pending: PendingAppend | None = None,
    ) -> None:
        self._arm = arm
        self._r = r
        self._pending = pending
        plan = first if pending is None else pending.plan
        assert plan is not None
        self._plan = plan

    def is_done(self) -> bool:
        plan = self._plan
        if plan.error is not None:
            raise RobotApiError(plan.error)
        cur = self._arm.motion
        pending = self._pending
        index: int | None
        if pending is None:  # the first move: the plan is the sequence
            if cur is plan:
                return False
            seq, index = plan.planned, 0
        else:
            seq, index = pending.seq, pending.index
            if cur is seq and index is None:
                return False  # being planned: the arm goes on along the sequence meanwhile
        if seq is None or cur is not seq or index is None:
            return True  # replaced (a stop, another move), or dropped with its sequence
        assert isinstance(seq, SequenceMotion)
        lead = blend_lead(self._arm.plan_s) if self._r > 0.0 else 0.0
        return seq.elapsed >= seq.blend_entry_time(index, self._r) - lead


class DoneHandle:
    __slots__ = ()

    def is_done(self) -> bool:
        return True


class StoppedHandle:
    """A move the controller refused with a protective stop: it never completes (the stop ends
    the program at the start of the next cycle)."""

    __slots__ = ()

    def is_done(self) -> bool:
        return False
