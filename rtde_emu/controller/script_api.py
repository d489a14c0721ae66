"""The controller as URScript sees it: the ``rtde_emu.script.RobotApi`` implementation.

Every method runs inside ``Controller.tick()`` (the interpreter is stepped there), so it may
read and change the controller's parts directly (controller/parts.py: the arm's setpoint and
motion, the program slot). Errors a script should see as runtime exceptions are raised as
:class:`RobotApiError`; the interpreter adds the line and column.

Theory of operation
-------------------
* **Motions.** Point-to-point moves (movej, movel, stops) come from ``physics.trajectory``;
  streaming ones (speedj, speedl, servoj, servoc) from ``physics.servo``. A streaming
  command re-targets the active motion of the same kind, so a URScript loop that calls
  ``servoj`` every cycle drives one continuous motion. The handles a motion returns are
  controller/handles.py; movel, movep and movec are planned off the tick when the controller
  has a planner (controller/planning.py).
* **Per-tick duties** (:meth:`ScriptApi.on_tick`, called by the controller before the
  program step): the actual joint history for ``get_actual_joint_positions_history``, the
  parts' own duties, and the RTDE input watchdogs of ``rtde_set_watchdog``
  (controller/watchdogs.py).
* **Simplified builtins** (what they change is what a client can read back):
  ``force_mode``, ``freedrive_mode``, ``teach_mode``, ``direct_torque``, ``zero_ftsensor``
  and the sensor behind ``get_tcp_force`` are controller/force.py (real force regulation on
  MuJoCo's measurement); ``get_freedrive_status`` answers from the wrist singularity distance;
  ``ft_rtde_input_enable`` / ``enable_external_ft_sensor`` record their settings;
  ``tool_contact`` reports contacts of the tool bodies that the plant sees (the kinematic
  plant sees none); ``set_gravity`` is stored but does not change the physics;
  ``get_joint_torques`` is the external torque (``physics.dynamics`` plus the push and the
  payload error, controller/force.py).
* **Parts.** Settings, readings, IO, client sockets, Modbus and XML-RPC are
  :class:`~rtde_emu.controller.script_devices.Devices`; encoders, conveyor tracking, path
  offsets and the world model :class:`~rtde_emu.controller.tracking.Tracking`. Each owns
  its state; the ScriptApi answers their part of ``RobotApi`` with their bound methods.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

import numpy as np

from rtde_emu.controller.force import ForceControl
from rtde_emu.controller.handles import (
    CANCEL_DECEL,
    BlendHandle,
    CycleHandle,
    DoneHandle,
    MotionHandleImpl,
    PlannedBlendHandle,
    PlannedHandle,
    StoppedHandle,
    TimedHandle,
    UntilHandle,
)
from rtde_emu.controller.modes import SCRIPT_PROTECTIVE_STOP_CODE
from rtde_emu.controller.parts import RobotCore
from rtde_emu.controller.planning import PendingAppend, PlanRefusal, submit_plan
from rtde_emu.controller.script_devices import Devices
from rtde_emu.controller.tracking import Tracking
from rtde_emu.controller.watchdogs import RtdeWatchdogs
from rtde_emu.physics import dynamics
from rtde_emu.physics import kinematics as kin
from rtde_emu.physics.blend import MoveSpec, SequenceMotion, plan_sequence
from rtde_emu.physics.circular import plan_movec
from rtde_emu.physics.servo import (
    ServoJointMotion,
    ServoLinearMotion,
    SpeedJointMotion,
    SpeedLinearMotion,
)
from rtde_emu.physics.trajectory import (
    LinearMotion,
    MotionError,
    plan_movej,
    plan_movel,
    plan_movep,
    plan_stop,
    plan_stopl,
)
from rtde_emu.script import MotionHandle, RobotApiError
from rtde_emu.state import TICK_S, MessageKind

T = TypeVar("T")
M = TypeVar("M")


HISTORY_CYCLES = 1000
"""Cycles of actual joint positions kept for ``get_actual_joint_positions_history`` (2 s)."""


class ScriptApi:
    """The controller as URScript sees it (``rtde_emu.script.RobotApi``). Runs inside tick().

    Motion, kinematics, registers, payload, force and messages are answered here; the other
    methods of ``RobotApi`` are the bound methods of its parts, set on the instance at
    construction (no forwarding call in between): :attr:`devices` (settings, readings, IO,
    sockets, Modbus, XML-RPC) and :attr:`tracking` (encoders, conveyors, path offsets, the
    world model), each naming what it answers in its ``SCRIPT_API``.
    """

    def __init__(self, core: RobotCore, force: ForceControl) -> None:
        self._c = core
        self._force = force
        self.watchdogs = RtdeWatchdogs(core)
        self.tracking = Tracking(core)
        self.devices = Devices(core, force, self.tracking)
        for part in (self.devices, self.tracking):
            for name in part.SCRIPT_API:
                setattr(self, name, getattr(part, name))
        self._reset_state()

    def reset(self) -> None:
        """Back to boot (``emu reset``): the program's sockets, Modbus signals and XML-RPC
        handles go (the objects that own their worker threads stay: nothing is leaked or
        started anew), settings, history, watchdogs and trackings are those of boot."""
        self.devices.reset()
        self.tracking.reset()
        self.watchdogs.reset()
        self._reset_state()

    def _reset_state(self) -> None:
        self._history: collections.deque[tuple[float, ...]] = collections.deque(
            maxlen=HISTORY_CYCLES
        )
        self._warned = 0  # blend warnings of the running sequence already published
        self.payload_inertia: tuple[float, ...] = (0.0,) * 6
        self.force_mode_params: tuple[object, ...] | None = None
        self.ft_inputs: dict[bool, tuple[object, ...]] = {}
        self._contact_since: int | None = None

    # ---- per-tick duties (called by the controller before the program step)
    def note_inputs(self, names: Iterable[str]) -> None:
        """RTDE input fields updated in this cycle (for the watchdogs)."""
        self.watchdogs.note_inputs(names)

    def on_tick(self) -> None:
        c = self._c
        self._history.appendleft(c.snapshot().actual_q)
        running = c.slot.interp is not None
        self.devices.tick(running)
        self.tracking.tick(running)
        self.watchdogs.tick()

    def _start(self, motion: object) -> MotionHandle:
        arm = self._c.arm
        arm.motion = motion
        return MotionHandleImpl(arm, motion)

    # ---- motion
    def _ik(self, pose: Sequence[float], q_near: Sequence[float] | None = None) -> np.ndarray:
        c = self._c
        near = c.arm.target_q if q_near is None else np.asarray(q_near, dtype=float)
        q = kin.ik_nearest(c.model, list(pose), near, tcp=c.arm.tcp)
        if q is None:
            raise RobotApiError(
                "Inverse kinematics failed: no solution for pose "
                + "p["
                + ", ".join(f"{x:.6g}" for x in pose)
                + "]"
            )
        return q

    def movej(
        self, target: list[float], is_pose: bool, a: float, v: float, t: float, r: float
    ) -> MotionHandle:
        c = self._c
        if r > 0.0 or self._blending():
            return self._blend("movej", target, is_pose, a, v, t, r)
        goal = self._ik(target) if is_pose else np.asarray(target, dtype=float)
        _check_vector(goal, "movej")
        if not any(c.arm.target_qd.tolist()):
            # from rest: planned off the tick as a movel is (controller/planning.py); a movej
            # that takes over a moving arm is planned here, from the speed it has now (the
            # arm must not hold still in between)
            model, q0 = c.model, c.arm.target_q.copy()
            held = self._plan_off_tick(
                lambda: plan_movej(q0, goal, a, v, t, model=model), PlanRefusal.RUNTIME_ERROR
            )
            if held is not None:
                return held
        try:
            motion = plan_movej(
                c.arm.target_q, goal, a, v, t, qd_start=c.arm.target_qd, model=c.model
            )
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return self._start(motion)

    def movel(
        self,
        target: list[float],
        is_pose: bool,
        a: float,
        v: float,
        t: float,
        r: float,
    ) -> MotionHandle:
        c = self._c
        if r > 0.0 or self._blending():
            return self._blend("movel", target, is_pose, a, v, t, r)
        pose = target if is_pose else list(kin.fk_tcp(c.model, target, c.arm.tcp))
        _check_vector(np.asarray(pose), "movel")
        model, q0, tcp = c.model, c.arm.target_q.copy(), c.arm.tcp
        held = self._plan_off_tick(
            lambda: plan_movel(model, q0, pose, a, v, t, tcp=tcp), PlanRefusal.PROTECTIVE_STOP
        )
        if held is not None:
            return held
        try:
            motion = plan_movel(c.model, c.arm.target_q, pose, a, v, t, tcp=c.arm.tcp)
        except MotionError as exc:
            return self._refuse_linear(str(exc))
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        return self._start(motion)

    def movep(
        self, target: list[float], is_pose: bool, a: float, v: float, r: float
    ) -> MotionHandle:
        c = self._c
        if r > 0.0 or self._blending():
            return self._blend("movep", target, is_pose, a, v, 0.0, r)
        pose = target if is_pose else list(kin.fk_tcp(c.model, target, c.arm.tcp))
        _check_vector(np.asarray(pose), "movep")
        model, q0, tcp = c.model, c.arm.target_q.copy(), c.arm.tcp
        held = self._plan_off_tick(
            lambda: plan_movep(model, q0, pose, a, v, tcp=tcp), PlanRefusal.PROTECTIVE_STOP
        )
        if held is not None:
            return held
        try:
            motion = plan_movep(c.model, c.arm.target_q, pose, a, v, tcp=c.arm.tcp)
        except MotionError as exc:
            return self._refuse_linear(str(exc))
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        return self._start(motion)

    def _plan_off_tick(
        self, plan: Callable[[], object], refusal: PlanRefusal
    ) -> MotionHandle | None:
        """The move ``plan`` makes, planned on the planner's thread while the arm holds
        (controller/planning.py); None without a planner: the caller plans it in the call."""
        planned = submit_plan(self._c.planner, plan, refusal)
        if planned is None:
            return None
        arm = self._c.arm
        arm.motion = planned  # the arm holds until the plan is ready
        return PlannedHandle(arm, planned)

    def _refuse_linear(self, reason: str) -> MotionHandle:
        # A tool-space move the arm cannot make (pose out of reach, a singularity or a joint
        # speed limit on the path) ends in a protective stop with a warning error code, as on
        # URSim (UR's client library: movel(p[10,0,0,0,0,0]) "will trigger a warning and
        # protective stop"); a movej to an unreachable pose stays a runtime error.
        c = self._c

        def stop() -> None:
            c.enter_protective_stop(reason)
            c.end_program("protective stop")  # in case the safety mode refused the stop

        c.later(stop)
        return StoppedHandle()

    def movec(
        self, pose_via: list[float], pose_to: list[float], a: float, v: float, r: float, mode: int
    ) -> MotionHandle:
        c = self._c
        _check_vector(np.asarray(pose_via), "movec")
        _check_vector(np.asarray(pose_to), "movec")
        model, q0, tcp = c.model, c.arm.target_q.copy(), c.arm.tcp
        held = self._plan_off_tick(
            lambda: plan_movec(model, q0, pose_via, pose_to, a, v, r, mode=int(mode), tcp=tcp),
            PlanRefusal.RUNTIME_ERROR,
        )
        if held is not None:
            return held
        try:
            motion = plan_movec(
                c.model, c.arm.target_q, pose_via, pose_to, a, v, r, mode=int(mode), tcp=c.arm.tcp
            )
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return self._start(motion)

    # ---- blends: URScript issues one move at a time; a move with r > 0 returns when the arm
    # enters its blend zone (with a planner: handles.blend_lead before), and the next move
    # is appended to the running sequence there (planned off the tick: controller/planning.py)
    def _blending(self) -> bool:
        m = self._c.arm.motion
        return isinstance(m, SequenceMotion) and not m.done and m.last_r > 0.0

    def _blend(
        self,
        kind: str,
        target: list[float],
        is_pose: bool,
        a: float,
        v: float,
        t: float,
        r: float,
    ) -> MotionHandle:
        c = self._c
        arm = c.arm
        _check_vector(np.asarray(target, dtype=float), kind)
        try:
            spec = MoveSpec(kind=kind, target=tuple(target), is_pose=is_pose, a=a, v=v, t=t, r=r)
            if self._blending():
                arm.finish_append()  # one being planned (another thread's move) goes first
            seq = arm.motion
            if self._blending():
                assert isinstance(seq, SequenceMotion)
                admitted = seq.admit(spec)
                for text, (code, arg) in zip(
                    seq.warnings[self._warned :], seq.warning_codes[self._warned :], strict=True
                ):
                    c.publish(MessageKind.ERROR_CODE, text, code=code, argument=arg, level=2)
                self._warned = len(seq.warnings)
                if not admitted:  # overlapping blend: this waypoint is skipped
                    return DoneHandle()
                appending = seq
                planned = submit_plan(
                    c.planner, lambda: appending.plan_next(spec), PlanRefusal.RUNTIME_ERROR
                )
                if planned is not None:  # the arm goes on meanwhile (controller/planning.py)
                    seq.pending = True
                    arm.pending_append = PendingAppend(seq, planned, c.planner)
                    return PlannedBlendHandle(arm, r, pending=arm.pending_append)
                index = seq.attach(seq.plan_next(spec))
                arm.plan_zone(seq, index, None)  # no planner: its blend's knots in the call too
                return BlendHandle(arm, seq, seq.blend_entry_time(index, r))
            model, q0, tcp = c.model, arm.target_q.copy(), arm.tcp

            def plan() -> SequenceMotion:
                first = plan_sequence(model, q0, [spec], tcp=tcp)
                first.last_r = r
                first.blend_entry_time(0, r)  # its blend zone, found here rather than in a tick
                return first

            self._warned = 0
            first = submit_plan(c.planner, plan, PlanRefusal.RUNTIME_ERROR)
            if first is not None:  # the arm holds until it is planned, as for a lone move
                arm.motion = first
                return PlannedBlendHandle(arm, r, first=first)
            seq = plan()
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        self._start(seq)
        return BlendHandle(arm, seq, seq.blend_entry_time(0, r))

    def stopj(self, a: float) -> MotionHandle:
        c = self._c
        if c.arm.motion is None and not any(c.arm.target_qd.tolist()):
            return DoneHandle()
        return self._start(plan_stop(c.arm.target_q, c.arm.target_qd, max(float(a), 1e-3)))

    def stopl(self, a: float) -> MotionHandle:
        c = self._c
        motion = c.arm.motion
        if motion is None and not any(c.arm.target_qd.tolist()):
            return DoneHandle()
        acc = max(float(a), 1e-4)
        if isinstance(motion, LinearMotion | SpeedLinearMotion):
            motion.stop(acc)
            return MotionHandleImpl(c.arm, motion)
        try:
            stop = plan_stopl(c.model, c.arm.target_q, c.arm.target_qd, acc, tcp=c.arm.tcp)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return self._start(stop)

    # ---- streaming motion: a command re-targets the active motion of its kind, so a loop
    # that calls servoj every cycle drives one continuous motion
    def _stream(self, kind: type[M], make: Callable[[], M], command: Callable[[M], None]) -> M:
        motion = self._c.arm.motion
        if not isinstance(motion, kind):
            motion = make()
            self._start(motion)
        try:
            command(motion)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return motion

    def _until(self, motion: object, t: float, ready: Callable[[], bool]) -> MotionHandle:
        arm = self._c.arm
        return TimedHandle(arm, motion, t) if t > 0 else UntilHandle(arm, motion, ready)

    def speedj(self, qd: list[float], a: float, t: float) -> MotionHandle:
        c = self._c
        arm = c.arm
        motion = self._stream(
            SpeedJointMotion,
            lambda: SpeedJointMotion(arm.target_q, arm.target_qd, model=c.model),
            lambda m: m.command(qd, a, t),
        )
        return self._until(motion, t, lambda: motion.reached)

    def speedl(self, xd: list[float], a: float, t: float, a_rot: float) -> MotionHandle:
        c = self._c
        arm = c.arm
        motion = self._stream(
            SpeedLinearMotion,
            lambda: SpeedLinearMotion(arm.target_q, arm.target_qd, tcp=arm.tcp, model=c.model),
            lambda m: m.command(xd, a, t, a_rot),
        )
        return self._until(motion, t, lambda: motion.reached)

    def servoj(
        self, q: list[float], a: float, v: float, t: float, lookahead_time: float, gain: float
    ) -> MotionHandle:
        c = self._c
        arm = c.arm
        motion = self._stream(
            ServoJointMotion,
            lambda: ServoJointMotion(arm.target_q, arm.target_qd, model=c.model),
            lambda m: m.command(q, t, lookahead_time, gain),
        )
        return TimedHandle(arm, motion, t)

    def servoc(self, pose: list[float], a: float, v: float, r: float) -> MotionHandle:
        c = self._c
        arm = c.arm
        motion = self._stream(
            ServoLinearMotion,
            lambda: ServoLinearMotion(arm.target_q, arm.target_qd, tcp=arm.tcp, model=c.model),
            lambda m: m.command(pose, a, v),
        )
        return UntilHandle(arm, motion, lambda: motion.reached(r))

    def direct_torque(self, torque: list[float], friction_comp: bool) -> MotionHandle:
        """Torque control for this cycle (controller/force.py): the motors give ``torque`` plus
        gravity compensation; without a new command next cycle the arm holds where it is."""
        c = self._c
        if not hasattr(c.plant, "set_joint_torque"):
            if c.arm.motion is not None:  # a plant without dynamics: the arm holds
                c.arm.begin_stop(CANCEL_DECEL)
            return TimedHandle(c.arm, c.arm.motion, 1)
        self._force.direct_torque(torque, friction_comp)
        return CycleHandle(lambda: c.step_count)

    # ---- messages
    def textmsg(self, text: str) -> None:
        self._c.publish(MessageKind.TEXT, text)

    def popup(self, text: str, title: str, warning: bool, error: bool, blocking: bool) -> None:
        self._c.publish(
            MessageKind.POPUP, text, title=title, level=3 if error else 2 if warning else 1
        )

    # ---- kinematics
    def set_tcp(self, pose: list[float]) -> None:
        _check_vector(np.asarray(pose), "set_tcp")
        self._c.arm.tcp = tuple(float(x) for x in pose)

    def get_tcp_offset(self) -> list[float]:
        return list(self._c.arm.tcp)

    def get_inverse_kin(
        self,
        x: list[float],
        qnear: list[float] | None,
        max_position_error: float,
        max_orientation_error: float,
        tcp: list[float] | None,
    ) -> list[float]:
        c = self._c
        near = c.arm.target_q if qnear is None else np.asarray(qnear, dtype=float)
        q = kin.ik_nearest(
            c.model,
            list(x),
            near,
            tcp=c.arm.tcp if tcp is None else tcp,
            max_position_error=max_position_error,
            max_orientation_error=max_orientation_error,
        )
        if q is None:
            raise RobotApiError("get_inverse_kin: no solution found for the pose")
        return [float(v) for v in q]

    def get_forward_kin(self, q: list[float] | None, tcp: list[float] | None) -> list[float]:
        c = self._c
        qq = c.snapshot().actual_q if q is None else q
        return list(kin.fk_tcp(c.model, qq, c.arm.tcp if tcp is None else tcp))

    def get_actual_joint_positions(self) -> list[float]:
        return list(self._c.snapshot().actual_q)

    def get_target_joint_positions(self) -> list[float]:
        return [float(x) for x in self._c.arm.target_q]

    def get_actual_joint_speeds(self) -> list[float]:
        return list(self._c.snapshot().actual_qd)

    def get_target_joint_speeds(self) -> list[float]:
        return [float(x) for x in self._c.arm.target_qd]

    def get_actual_tcp_pose(self) -> list[float]:
        return list(self._c.snapshot().actual_TCP_pose)

    def get_target_tcp_pose(self) -> list[float]:
        return list(self._c.snapshot().target_TCP_pose)

    def get_actual_tcp_speed(self) -> list[float]:
        return list(self._c.snapshot().actual_TCP_speed)

    def get_target_tcp_speed(self) -> list[float]:
        return list(self._c.snapshot().target_TCP_speed)

    def get_steptime(self) -> float:
        return TICK_S * self._c.script_cycle_ticks  # 0.008 on a CB3

    # ---- registers
    def _reg(self, fn: Callable[[], T]) -> T:
        try:
            return fn()
        except (IndexError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc

    def read_input_boolean_register(self, n: int) -> bool:
        return self._reg(lambda: self._c.registers.read_input_bit(n))

    def read_input_integer_register(self, n: int) -> int:
        return self._reg(lambda: self._c.registers.read_input_int(n))

    def read_input_float_register(self, n: int) -> float:
        return self._reg(lambda: self._c.registers.read_input_double(n))

    def read_output_boolean_register(self, n: int) -> bool:
        return self._reg(lambda: self._c.registers.read_output_bit(n))

    def read_output_integer_register(self, n: int) -> int:
        return self._reg(lambda: self._c.registers.read_output_int(n))

    def read_output_float_register(self, n: int) -> float:
        return self._reg(lambda: self._c.registers.read_output_double(n))

    def write_output_boolean_register(self, n: int, value: bool) -> None:
        self._reg(lambda: self._c.registers.write_output_bit(n, bool(value)))

    def write_output_integer_register(self, n: int, value: int) -> None:
        self._reg(lambda: self._c.registers.write_output_int(n, value))

    def write_output_float_register(self, n: int, value: float) -> None:
        self._reg(lambda: self._c.registers.write_output_double(n, value))

    # ---- more state
    def get_target_joint_accelerations(self) -> list[float]:
        return [float(x) for x in self._c.arm.target_qdd]

    def get_actual_tool_flange_pose(self) -> list[float]:
        c = self._c
        return list(kin.fk_tcp(c.model, c.snapshot().actual_q))

    def get_tcp_force(self) -> list[float]:
        return list(self._force.wrench())

    def get_actual_joint_positions_history(self, steps: int) -> list[float]:
        if steps < 0 or steps >= HISTORY_CYCLES:
            raise RobotApiError(
                f"get_actual_joint_positions_history: steps must be in 0..{HISTORY_CYCLES - 1}"
            )
        if not self._history:
            return self.get_actual_joint_positions()
        return list(self._history[min(steps, len(self._history) - 1)])

    def get_target_waypoint(self) -> list[float]:
        c = self._c
        motion = c.arm.motion
        if isinstance(motion, LinearMotion):
            return list(kin.matrix_to_pose(motion.tcp_pose_at(motion.duration)))
        q_target = getattr(motion, "q_target", None)
        if q_target is not None:
            return list(kin.fk_tcp(c.model, q_target, c.arm.tcp))
        return list(c.snapshot().target_TCP_pose)

    def is_steady(self) -> bool:
        c = self._c
        return (
            c.arm.motion is None
            and not any(c.arm.target_qd.tolist())
            and float(np.max(np.abs(c.snapshot().actual_qd))) < 1e-3
        )

    def is_within_safety_limits(self, target: list[float], is_pose: bool) -> bool:
        c = self._c
        if is_pose:
            q = kin.ik_nearest(c.model, list(target), c.arm.target_q, tcp=c.arm.tcp)
            if q is None:
                return False
        else:
            q = np.asarray(target, dtype=float)
        lo, hi = np.asarray(c.model.q_min), np.asarray(c.model.q_max)
        return bool(np.all(np.isfinite(q)) and np.all(q >= lo) and np.all(q <= hi))

    # ---- dynamics
    def get_joint_torques(self) -> list[float]:
        c = self._c
        tau = self._force.external_joint_torques(dynamics.external_joint_torques(c.plant))
        return [float(x) + 0.0 for x in tau]

    def get_mass_matrix(
        self, q: list[float] | None = None, include_rotors_inertia: bool = False
    ) -> list[list[float]]:
        """``include_rotors_inertia`` is accepted; the model's mass matrix has no rotor terms."""
        c = self._c
        qq = c.snapshot().actual_q if q is None else q
        return dynamics.mass_matrix(c.plant, qq, model=c.model).tolist()

    def get_coriolis_and_centrifugal_torques(
        self, q: list[float] | None = None, qd: list[float] | None = None
    ) -> list[float]:
        c = self._c
        s = c.snapshot()
        tau = dynamics.coriolis_and_centrifugal_torques(
            c.plant,
            s.actual_q if q is None else q,
            s.actual_qd if qd is None else qd,
            model=c.model,
        )
        return [float(x) for x in tau]

    def get_jacobian(
        self, q: list[float] | None = None, tcp: list[float] | None = None
    ) -> list[list[float]]:
        c = self._c
        qq = c.snapshot().actual_q if q is None else q
        return kin.jacobian(c.model, qq, c.arm.tcp if tcp is None else tcp).tolist()

    def get_jacobian_time_derivative(
        self,
        q: list[float] | None = None,
        qd: list[float] | None = None,
        tcp: list[float] | None = None,
    ) -> list[list[float]]:
        c = self._c
        s = c.snapshot()
        return dynamics.jacobian_time_derivative(
            c.model,
            s.actual_q if q is None else q,
            s.actual_qd if qd is None else qd,
            c.arm.tcp if tcp is None else tcp,
        ).tolist()

    def set_pos(self, q: list[float]) -> None:
        """The arm is placed at ``q`` at once (the manual's simulation-only function).

        Simplified: the plant is reset there, so in the MuJoCo scene loose objects go back to
        their start poses too; the gripper keeps its width.
        """
        c = self._c
        _check_vector(np.asarray(q, dtype=float), "set_pos")
        try:
            c.plant.reset(list(q), gripper_width_m=c.plant.gripper().width_m)
        except ValueError as exc:
            raise RobotApiError(f"set_pos: {exc}") from None
        c.arm.motion = None
        c.arm.target_q = np.asarray(q, dtype=float)
        c.arm.target_qd = np.zeros(6)
        c.arm.target_qdd = np.zeros(6)

    # ---- configuration
    def _payload(self, mass: float, cog: list[float] | None, inertia: list[float] | None) -> None:
        if not (math.isfinite(mass) and mass >= 0.0):
            raise RobotApiError(f"payload mass must be a non-negative number, got {mass!r}")
        c = self._c
        if cog is not None:
            _check_finite(cog, "payload centre of gravity")
            c.arm.payload_cog = (float(cog[0]), float(cog[1]), float(cog[2]))
        if inertia is not None:
            _check_finite(inertia, "payload inertia")
            self.payload_inertia = tuple(float(x) for x in inertia)
        c.arm.payload = float(mass)

    def set_tool_voltage(self, voltage: int) -> None:
        if int(voltage) not in (0, 12, 24):
            raise RobotApiError(f"set_tool_voltage: {voltage} V is not 0, 12 or 24")
        self._c.tool_voltage = int(voltage)

    def set_payload(self, mass: float, cog: list[float] | None) -> None:
        self._payload(mass, cog, None)

    def set_target_payload(
        self, mass: float, cog: list[float], inertia: list[float] | None
    ) -> None:
        self._payload(mass, cog, inertia if inertia is not None else [0.0] * 6)

    def get_target_payload(self) -> float:
        return float(self._c.arm.payload)

    def get_target_payload_cog(self) -> list[float]:
        return list(self._c.arm.payload_cog)

    def get_target_payload_inertia(self) -> list[float]:
        return list(self.payload_inertia)

    def set_gravity(self, direction: list[float]) -> None:
        _check_finite(direction, "gravity direction")
        self.devices.gravity = (float(direction[0]), float(direction[1]), float(direction[2]))

    # ---- force, teach, freedrive, contact, safety (simplified: see the module docstring)
    def force_mode(
        self,
        frame: list[float],
        selection: list[int],
        wrench: list[float],
        kind: int,
        limits: list[float],
    ) -> None:
        params = (tuple(frame), tuple(selection), tuple(wrench), kind, tuple(limits))
        if params != self.force_mode_params:  # a repeated call keeps the stored tuple (and the
            self.force_mode_params = params  # snapshot's target_base_wrench memo on it)
        self._force.force_mode(frame, selection, wrench, kind, limits)

    def end_force_mode(self) -> None:
        self.force_mode_params = None
        self._force.end_force_mode()

    def force_mode_set_damping(self, damping: float) -> None:
        if not 0.0 <= damping <= 1.0:
            raise RobotApiError(f"force_mode_set_damping: damping must be in [0, 1], got {damping}")
        self._force.damping = float(damping)

    def force_mode_set_gain_scaling(self, scaling: float) -> None:
        if not 0.0 <= scaling <= 2.0:
            raise RobotApiError(
                f"force_mode_set_gain_scaling: scaling must be in [0, 2], got {scaling}"
            )
        self._force.gain_scaling = float(scaling)

    def zero_ftsensor(self) -> None:
        self._force.zero_sensor()

    def ft_input(
        self, external: bool, enable: bool, mass: float, offset: list[float], cog: list[float]
    ) -> None:
        if enable:
            self.ft_inputs[external] = (mass, tuple(offset), tuple(cog))
        else:
            self.ft_inputs.pop(external, None)

    def teach_mode(self, enable: bool) -> None:
        self._force.teach(enable)

    def freedrive_mode(self, enable: bool, free_axes: list[int], feature: list[float]) -> None:
        self.devices.freedrive = tuple(free_axes) if enable else None
        self._force.freedrive(enable, free_axes, feature)

    def get_freedrive_status(self) -> int:
        """0 normal, 1 near a singularity, 2 too close to one (UR's codes)."""
        c = self._c
        q = c.snapshot().actual_q
        if kin.singularity(c.model, q, shoulder_tol=0.02, elbow_tol=0.02, wrist_tol=0.02):
            return 2
        if kin.singularity(c.model, q, shoulder_tol=0.05, elbow_tol=0.05, wrist_tol=0.05):
            return 1
        return 0

    def tool_contact(self, direction: list[float] | None) -> int:
        c = self._c
        touching = any(
            "hande" in body or "wrist_3" in body or "tool" in body
            for body, _other in c.plant.arm_collisions()
        )
        if not touching:
            self._contact_since = None
            return 0
        if self._contact_since is None:
            self._contact_since = c.step_count
        return max(1, c.step_count - self._contact_since)

    def protective_stop(self) -> None:
        c = self._c
        # Takes effect at the start of the next cycle: the program cannot be stopped from
        # inside its own step.
        c.later(
            lambda: c.enter_protective_stop(
                "Protective stop: the program called protective_stop",
                code=SCRIPT_PROTECTIVE_STOP_CODE,
            )
        )

    def rtde_set_watchdog(self, field: str, min_frequency: float, action: str) -> None:
        self.watchdogs.set(field, min_frequency, action)


def _check_finite(values: Sequence[float], what: str) -> None:
    if not all(math.isfinite(float(x)) for x in values):
        raise RobotApiError(f"{what} must be finite")


def _check_vector(v: np.ndarray, what: str) -> None:
    # in floats: this runs in the tick that issues a move, where numpy's reductions, cold,
    # cost tens of microseconds each
    if v.shape != (6,):
        raise RobotApiError(f"{what}: expected 6 finite numbers")
    values = v.tolist()
    if not all(math.isfinite(x) for x in values):
        raise RobotApiError(f"{what}: expected 6 finite numbers")
    if what.startswith("move") and max(abs(x) for x in values) > 1e3 * math.pi:
        raise RobotApiError(f"{what}: value out of range")
