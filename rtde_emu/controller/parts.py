"""The parts the controller is made of, and the view of it its collaborators get.

:class:`~rtde_emu.controller.controller.Controller` owns one of each, beside the mode machine
(modes.py), the registers (registers.py), the gripper (gripper.py), force control (force.py)
and the script API (script_api.py):

* :class:`ArmSetpoint`: the commanded arm. The joint setpoint the plant is sent, the motion
  that produces it (or a plan being made, controller/planning.py), the TCP and the payload.
* :class:`ProgramSlot`: the running program and its interpreter, the program the dashboard
  loaded, pause, and the programs the tick let go of (freed elsewhere).
* :class:`MessageLog`: the robot messages (text, key, safety, error codes, runtime exceptions)
  every primary client and the log read, numbered.

:class:`RobotCore` is what force control, the script API and the snapshot may use of the
controller: these parts and a few operations of the tick thread (publish a message, stop the
program, a protective stop, work for the next tick). They run inside ``Controller.tick()``,
so they read and change the parts directly; none of them imports the controller.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from typing import Any, Protocol

import numpy as np

from rtde_emu.controller.gripper import RobotiqGripper
from rtde_emu.controller.modes import ModeMachine
from rtde_emu.controller.planning import PendingAppend, PlannedMotion, PlanRefusal, submit_plan
from rtde_emu.controller.registers import Registers
from rtde_emu.physics.blend import SequenceMotion
from rtde_emu.physics.plant import Plant
from rtde_emu.physics.robots import RobotModel
from rtde_emu.physics.trajectory import MotionError, plan_stop
from rtde_emu.script import Interpreter, Program
from rtde_emu.state import TICK_S, MessageKind, RobotMessage, RobotState, RuntimeState

ZERO6 = np.zeros(6)
ZERO6.setflags(write=False)  # shared by every hold: nobody may write into it

PLAN_TIME_DECAY = 0.8
"""What a plan's duration still counts in :attr:`ArmSetpoint.plan_s` once the next one is
ready: a slower machine is followed at once, a faster one within a few plans."""
RETIRED_MAX = 64  # programs kept for take_retired() when nobody takes them
MESSAGE_BACKLOG = 1000


class ArmSetpoint:
    """The commanded arm: setpoint, the motion producing it, TCP and payload."""

    __slots__ = (
        "target_q",
        "target_qd",
        "target_qdd",
        "motion",
        "tcp",
        "payload",
        "payload_cog",
        "held_q",
        "jumped",
        "pending_append",
        "pending_zones",
        "plan_s",
    )

    def __init__(
        self,
        q: Sequence[float],
        tcp: tuple[float, ...],
        payload: float,
        payload_cog: tuple[float, float, float],
    ) -> None:
        self.target_q = np.array(q, dtype=float)
        self.target_qd: np.ndarray = np.zeros(6)
        self.target_qdd: np.ndarray = np.zeros(6)
        # the motion that produces the setpoint each tick (physics.trajectory, .servo, .blend,
        # .circular), a PlannedMotion while its plan is made off the tick, or None: holding
        self.motion: Any = None
        self.tcp = tcp
        self.payload = payload
        self.payload_cog = payload_cog
        self.held_q: np.ndarray | None = None  # the setpoint the plant holds (identity)
        self.jumped = False  # the arm was put elsewhere this tick: no previous snapshot
        # the next segment of the running blended sequence, planned off the tick (planning.py)
        self.pending_append: PendingAppend | None = None
        # the knots of tool-space blends being made off the tick: (sequence, segment, plan)
        self.pending_zones: list[tuple[SequenceMotion, int, PlannedMotion]] = []
        # how long the plans made off the tick take on this machine, in robot seconds: the
        # longest of the recent ones (each older one counts PLAN_TIME_DECAY less); a blended
        # move's handle returns earlier by as much (controller/handles.py, blend_lead)
        self.plan_s = 0.0

    def begin_stop(self, decel: float) -> None:
        """Replace the motion by a stop at ``decel`` rad/s^2 from the current setpoint."""
        if self.motion is None and not np.any(self.target_qd):
            return
        self.motion = plan_stop(self.target_q, self.target_qd, decel)

    def halt_at(self, q: Sequence[float] | np.ndarray) -> None:
        """No motion, at rest at ``q`` (a collision, torque control, a tracking that ends)."""
        self.motion = None
        self.target_q = np.array(q, dtype=float)
        self.target_qd = np.zeros(6)
        self.target_qdd = np.zeros(6)

    def place(self, q: Sequence[float]) -> None:
        """The arm is put at ``q`` (boot state, ``emu reset``): the plant is told the hold
        again and the next snapshot has no previous one."""
        self.motion = None
        self.target_q = np.array(q, dtype=float)
        self.target_qd = ZERO6
        self.target_qdd = ZERO6
        self.held_q = None
        self.jumped = True

    def step(
        self, plant: Plant, powered: bool, speed_scale: float, force_sets_target: bool
    ) -> str | None:
        """One tick of the motion: its new setpoint goes to the plant (unless force mode or
        freedrive sets it this tick: ``force_sets_target``). Returns the reason for a
        protective stop when the motion cannot go on, else None.

        ``speed_scale`` is the speed slider times the pause ramp: it scales time, not the
        path (the motion reports its own scaled speeds)."""
        if self.pending_append is not None:
            self._settle_append(self.pending_append)
        if self.pending_zones:
            self._settle_zones()
        motion = self.motion
        if motion is None or not powered:
            if not powered:
                self.motion = None
            self._hold(plant, force_sets_target)
            return None
        if type(motion) is PlannedMotion:
            if not motion.poll():
                self._hold(plant, force_sets_target)  # planned off the tick (planning.py)
                return None
            self._took(motion)
            if motion.error is not None:
                self.motion = None
                self._hold(plant, force_sets_target)
                # a movec refused is a runtime error the motion handle raises at the call
                return motion.error if motion.refusal is PlanRefusal.PROTECTIVE_STOP else None
            motion = self.motion = motion.planned  # ready: it starts in this tick
        motion.speed_scale = speed_scale
        try:
            q, qd, qdd = motion.step(TICK_S)
        except MotionError as exc:
            self.motion = None
            self.target_qd = np.zeros(6)
            self.target_qdd = np.zeros(6)
            plant.set_joint_target(self.target_q, self.target_qd, self.target_qdd)
            return str(exc)
        if not _finite(q, qd):
            self.motion = None
            return "Motion planner produced a non-finite joint setpoint"
        self.target_q = np.asarray(q, dtype=float)
        self.target_qd = np.asarray(qd, dtype=float)
        self.target_qdd = np.asarray(qdd, dtype=float)
        if motion.done:
            self.motion = None
            self.target_qd = np.zeros(6)
            self.target_qdd = np.zeros(6)
        if not force_sets_target:  # else the force controller's setpoint replaces it
            plant.set_joint_target(self.target_q, self.target_qd, self.target_qdd)
        return None

    def _settle_append(self, pending: PendingAppend) -> None:
        """Attach the planned segment to its sequence once its plan is back (it starts in this
        tick); forget it when the sequence is no longer the motion or is stopping. A plan that
        failed is the runtime error its handle raises at the call."""
        seq = pending.seq
        assert isinstance(seq, SequenceMotion)
        if self.motion is seq and not seq.stopping:
            if not pending.plan.poll():
                return
            self._took(pending.plan)
            if pending.plan.error is None:
                pending.index = seq.attach(pending.plan.planned)  # type: ignore[arg-type]
                self.plan_zone(seq, pending.index, pending.planner)
        self.pending_append = None
        seq.pending = False

    def plan_zone(self, seq: SequenceMotion, index: int, planner: Executor | None) -> None:
        """Have the knots of the blend into segment ``index`` made, now that it is attached
        (physics/blend.py, "Knots in time"): on the planner's thread, taken by the first tick
        after they are ready (the ticks before solve the blend as ever); without a planner,
        in the call, as the segment was planned."""
        make = seq.zone_plan(index)
        if make is None:
            return
        plan = submit_plan(planner, make, PlanRefusal.RUNTIME_ERROR)
        if plan is None:
            seq.add_zone(index, make())
        else:
            self.pending_zones.append((seq, index, plan))

    def _settle_zones(self) -> None:
        """Give the sequence the knots made off the tick; forget those of a sequence that is no
        longer the motion or is stopping (their result is never used)."""
        waiting = []
        for seq, index, plan in self.pending_zones:
            if self.motion is not seq or seq.stopping:
                continue
            if not plan.poll():
                waiting.append((seq, index, plan))
                continue
            self._took(plan)
            if plan.error is None:
                seq.add_zone(index, plan.planned)  # type: ignore[arg-type]
        self.pending_zones = waiting

    def _took(self, plan: PlannedMotion) -> None:
        """A plan made off the tick is ready: how long it took goes into :attr:`plan_s`."""
        self.plan_s = max(self.plan_s * PLAN_TIME_DECAY, plan.ticks * TICK_S)

    def finish_append(self) -> None:
        """Wait for the segment being planned and attach it now (a second blended move comes
        while one is planned: from another thread; the order of the moves is kept)."""
        pending = self.pending_append
        if pending is not None:
            pending.plan.wait()
            self._settle_append(pending)

    def _hold(self, plant: Plant, force_sets_target: bool) -> None:
        if force_sets_target:  # force mode or freedrive sets the setpoint instead
            self.target_qdd = ZERO6
            return
        self.hold(plant)

    def hold(self, plant: Plant) -> None:
        """Holding still: tell the plant once (it holds its last setpoint), so a robot at rest
        costs nothing here and the plant may sleep (physics/mujoco_plant.py)."""
        if self.held_q is not self.target_q or self.target_qd is not ZERO6:
            self.target_qd = ZERO6
            self.target_qdd = ZERO6
            plant.set_joint_target(self.target_q, ZERO6, ZERO6)
            self.held_q = self.target_q


def _finite(q: np.ndarray | Sequence[float], qd: np.ndarray | Sequence[float]) -> bool:
    """Every value of ``q`` and ``qd`` finite: a NaN or an infinity makes their sum NaN or
    infinite (a sum of finite values of joint size cannot overflow). About 1 us, against
    numpy's ``all(isfinite)`` at 10 us on this machine; it runs every tick of a move."""
    a = q.tolist() if isinstance(q, np.ndarray) else q
    b = qd.tolist() if isinstance(qd, np.ndarray) else qd
    return math.isfinite(sum(a) + sum(b))


class ProgramSlot:
    """The running program, the loaded one, pause; and what the tick let go of."""

    __slots__ = (
        "program",
        "interp",
        "runtime",
        "name",
        "loaded",
        "paused",
        "pause_scale",
        "waiting",
        "generation",
        "_retired",
    )

    def __init__(self) -> None:
        self.interp: Interpreter | None = None  # None: no program runs
        self.waiting: Program | None = None  # sent while the brakes were releasing
        self.generation = 0  # bumped by stop: a pending External Control play is void
        self._retired: collections.deque[object] = collections.deque()
        self.program: Program | None = None
        self.loaded: Any = None  # the dashboard's loaded program (controller/programs.py)
        self._idle()

    def _idle(self) -> None:
        self.runtime = RuntimeState.STOPPED
        self.name = ""
        self.paused = False
        self.pause_scale = 1.0  # ramps to 0 on pause: motion slows down along its path

    def clear(self) -> None:
        """No program and none loaded, as at boot (``emu reset``, after the running program
        was stopped); both are retired. The stop generation goes on."""
        self.retire(self.loaded)
        self.loaded = None
        self.retire(self.program)
        self.program = None
        self._idle()

    def retire(self, obj: object) -> None:
        """Keep a program or interpreter the tick lets go of, for :meth:`take_retired`: freeing
        a large one (its syntax tree: 10 ms for 300 KB of script) is not the tick's work."""
        if obj is not None:
            self._retired.append(obj)
            if len(self._retired) > RETIRED_MAX:  # nobody takes them (the controller alone)
                self._retired.popleft()

    def take_retired(self) -> list[object]:
        """Programs and interpreters no longer used, to be freed elsewhere (any thread)."""
        out = []
        while self._retired:
            out.append(self._retired.popleft())
        return out


class MessageLog:
    """Robot messages, numbered from 1, the last :data:`MESSAGE_BACKLOG` kept."""

    __slots__ = ("_messages", "_seq", "_drained")

    def __init__(self) -> None:
        self._messages: collections.deque[RobotMessage] = collections.deque(maxlen=MESSAGE_BACKLOG)
        self._seq = 0
        self._drained: tuple[tuple[int, int], tuple[RobotMessage, ...]] = ((-1, -1), ())

    @property
    def last_seq(self) -> int:
        return self._seq

    def publish(self, timestamp: float, kind: MessageKind, text: str, **extra: Any) -> None:
        self._seq += 1
        self._messages.append(
            RobotMessage(seq=self._seq, timestamp=timestamp, kind=kind, text=text, **extra)
        )

    def drain(self, after_seq: int) -> Sequence[RobotMessage]:
        """Messages with ``seq > after_seq`` (callers keep the last seq they saw).

        Every primary client asks for the same messages after every tick that published some:
        the answer is remembered for the next caller with the same ``after_seq``, and the
        backlog is not walked in Python (200 clients and a 1,000-message backlog cost the loop
        0.2 s per second when each call filtered the whole backlog).
        """
        if self._drained[0] == (after_seq, self._seq):
            return self._drained[1]
        # The tick appends while servers call this: the answer is read off one copy of the
        # backlog (list(deque) is one C call), never off ``_seq`` read before the copy (a
        # message appended in between pushed the oldest wanted one out of a slice counted
        # from it: 1 of 120 refusals never reached a primary client on a loaded machine).
        # Sequence numbers are consecutive in the backlog.
        backlog = list(self._messages)
        if not backlog or backlog[-1].seq <= after_seq:
            return ()
        last = backlog[-1].seq
        out = tuple(backlog[-min(last - after_seq, len(backlog)) :])
        self._drained = ((after_seq, last), out)
        return out


class RobotCore(Protocol):
    """What force control, the script API and the snapshot use of the controller (tick
    thread only)."""

    model: RobotModel
    plant: Plant
    arm: ArmSetpoint
    slot: ProgramSlot
    modes: ModeMachine
    registers: Registers
    gripper: RobotiqGripper
    planner: Executor | None
    tool_voltage: int
    script_host: str | None
    modbus_port: int

    @property
    def time_s(self) -> float: ...

    @property
    def step_count(self) -> int: ...

    @property
    def script_cycle_ticks(self) -> int: ...

    @property
    def remote_control(self) -> bool: ...

    def snapshot(self) -> RobotState: ...

    def publish(self, kind: MessageKind, text: str, **extra: Any) -> None: ...

    def later(self, fn: Callable[[], object]) -> None: ...

    def end_program(self, why: str) -> bool: ...

    def pause_now(self) -> bool: ...

    def enter_protective_stop(self, reason: str, code: int = ...) -> None: ...

    def power_off(self) -> object: ...
