"""The controller as URScript sees it: the ``rtde_emu.script.RobotApi`` implementation.

Every method runs inside ``Controller.tick()`` (the interpreter is stepped there), so it may
read and change the controller's state directly. Errors a script should see as runtime
exceptions are raised as :class:`RobotApiError`; the interpreter adds the line and column.

Theory of operation
-------------------
* **Motions.** Point-to-point moves (movej, movel, stops) come from ``physics.trajectory``;
  streaming ones (speedj, speedl, servoj, servoc) from ``physics.servo``. A streaming
  command re-targets the active motion of the same kind, so a URScript loop that calls
  ``servoj`` every cycle drives one continuous motion. Handles are done when their motion
  is no longer the active one, or: after ``t`` (servoj, speed with ``t``), when the target
  speed is reached (speed without ``t``), when within the blend radius (servoc). Cancelling
  a handle (its thread was killed) stops the motion if it is still the active one.
* **Per-tick duties** (:meth:`ScriptApi.on_tick`, called by the controller before the
  program step): the actual joint history for ``get_actual_joint_positions_history`` and
  the RTDE input watchdogs of ``rtde_set_watchdog`` ("stop" stops the program with a runtime
  exception, "pause" pauses it like the dashboard's pause, "ignore" does nothing). Watchdogs
  are removed when the program stops, as on the robot.
* **Simplified builtins** (what they change is what a client can read back):
  ``force_mode``, ``freedrive_mode``, ``teach_mode``, ``direct_torque``, ``zero_ftsensor``
  and the sensor behind ``get_tcp_force`` are controller/force.py (real force regulation on
  MuJoCo's measurement); ``get_freedrive_status`` answers from the wrist singularity distance;
  ``ft_rtde_input_enable`` / ``enable_external_ft_sensor`` record their settings;
  ``tool_contact`` reports contacts of the tool bodies that the plant sees (the kinematic
  plant sees none); ``set_gravity`` is stored but does not change the physics;
  ``get_joint_torques`` is the external torque (``physics.dynamics`` plus the push and the
  payload error, controller/force.py).
* **Client sockets** of ``socket_open`` etc. are :class:`ScriptSockets` (loopback only, never
  blocking the tick); they close when the program stops.
* Settings, readings, ports, Modbus and XML-RPC are in ``script_devices.py``; encoders,
  conveyor tracking, path offsets and the world model in ``tracking.py`` (mixins of
  :class:`ScriptApi`).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from rtde_emu.controller.modes import SCRIPT_PROTECTIVE_STOP_CODE
from rtde_emu.controller.planning import PlannedMotion, PlanRefusal, submit_plan
from rtde_emu.controller.registers import Registers
from rtde_emu.controller.script_devices import DevicesMixin
from rtde_emu.controller.script_sockets import ScriptSockets
from rtde_emu.controller.tracking import TrackingMixin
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
from rtde_emu.protocol.rtde_fields import INPUT_FIELDS
from rtde_emu.script import MotionHandle, RobotApiError
from rtde_emu.state import TICK_S, MessageKind

if TYPE_CHECKING:
    from rtde_emu.controller.controller import Controller

T = TypeVar("T")


HISTORY_CYCLES = 1000
"""Cycles of actual joint positions kept for ``get_actual_joint_positions_history`` (2 s)."""

CANCEL_DECEL = 10.0  # rad/s^2: stop of a motion whose thread was killed
WATCHDOG_ACTIONS = ("ignore", "pause", "stop")


class MotionHandleImpl:
    """Motion handle returned to the interpreter: done when its motion is no longer active."""

    __slots__ = ("_controller", "_motion")

    def __init__(self, controller: Controller, motion: object) -> None:
        self._controller = controller
        self._motion = motion

    def is_done(self) -> bool:
        return self._controller._motion is not self._motion

    def cancel(self) -> None:
        c = self._controller
        if c._motion is self._motion and not getattr(self._motion, "done", False):
            c._begin_stop(CANCEL_DECEL)


class _PlannedHandle(MotionHandleImpl):
    """The handle of a move planned off the tick (controller/planning.py): done when neither
    the plan nor the motion it became is in the slot; a plan refused with a runtime error
    raises it here, at the call the script is waiting on."""

    __slots__ = ()

    def is_done(self) -> bool:
        m = self._motion
        assert isinstance(m, PlannedMotion)
        if m.error is not None and m.refusal is PlanRefusal.RUNTIME_ERROR:
            raise RobotApiError(m.error)
        cur = self._controller._motion
        return not (cur is m or (m.planned is not None and cur is m.planned))

    def cancel(self) -> None:
        c = self._controller
        m = self._motion
        assert isinstance(m, PlannedMotion)
        if c._motion is m or (m.planned is not None and c._motion is m.planned):
            c._begin_stop(CANCEL_DECEL)


class _TimedHandle(MotionHandleImpl):
    """Done after ``t`` seconds of the motion's own time (servoj, speed with ``t``), or when its
    motion is gone.

    The motion's clock runs at the speed slider (and stops while paused): at 25 % a
    ``speedj(qd, a, 0.002)`` blocks for four ticks and still covers its whole step, as on the
    controller; a driver that steps its own trajectory with such calls (UR's External Control
    splines) then follows it at a quarter of the speed without falling behind it.
    """

    __slots__ = ("_motion_until",)

    def __init__(self, controller: Controller, motion: object, seconds: float) -> None:
        super().__init__(controller, motion)
        elapsed = float(getattr(motion, "elapsed", 0.0))
        self._motion_until = elapsed + max(float(seconds), TICK_S) - 1e-9

    def is_done(self) -> bool:
        if super().is_done():
            return True
        return float(getattr(self._motion, "elapsed", math.inf)) >= self._motion_until


class _CycleHandle:
    """Done once the controller has run the tick after its creation (direct_torque: one
    control cycle per call)."""

    __slots__ = ("_controller", "_step")

    def __init__(self, controller: Controller) -> None:
        self._controller = controller
        self._step = controller.step_count

    def is_done(self) -> bool:
        return self._controller.step_count > self._step

    def cancel(self) -> None:
        return None


class _UntilHandle(MotionHandleImpl):
    """Done when ``ready()`` holds, or when its motion is gone."""

    __slots__ = ("_ready",)

    def __init__(self, controller: Controller, motion: object, ready: Callable[[], bool]) -> None:
        super().__init__(controller, motion)
        self._ready = ready

    def is_done(self) -> bool:
        return super().is_done() or self._ready()


@dataclass(slots=True)
class _Watchdog:
    period_s: float
    action: str
    last_update: float


class BlendHandle:
    """Handle of a move in a blended sequence: done once the arm enters its blend zone (or the
    sequence ends, or another motion replaces it)."""

    __slots__ = ("_controller", "_seq", "_at")

    def __init__(self, controller: Controller, seq: object, at: float) -> None:
        self._controller = controller
        self._seq = seq
        self._at = at

    def is_done(self) -> bool:
        seq = self._seq
        return self._controller._motion is not seq or seq.elapsed >= self._at  # type: ignore[attr-defined]


class _DoneHandle:
    __slots__ = ()

    def is_done(self) -> bool:
        return True


class _StoppedHandle:
    """A move the controller refused with a protective stop: it never completes (the stop ends
    the program at the start of the next cycle)."""

    __slots__ = ()

    def is_done(self) -> bool:
        return False


class ScriptApi(DevicesMixin, TrackingMixin):
    """The controller as URScript sees it (``rtde_emu.script.RobotApi``). Runs inside tick()."""

    def __init__(self, controller: Controller) -> None:
        self._c = controller
        self.sockets = ScriptSockets()
        self._init_devices()
        self._reset_state()

    def reset(self) -> None:
        """Back to boot (``emu reset``): the program's sockets, Modbus signals and XML-RPC
        handles go (the objects that own their worker threads stay: nothing is leaked or
        started anew), settings, history, watchdogs and trackings are those of boot."""
        self.sockets.close_all()
        self.modbus.clear()
        self.rpc.close_all()
        self._reset_state()

    def _reset_state(self) -> None:
        self._history: collections.deque[tuple[float, ...]] = collections.deque(
            maxlen=HISTORY_CYCLES
        )
        self._watchdogs: dict[str, _Watchdog] = {}
        self._warned = 0  # blend warnings of the running sequence already published
        self._updated: dict[str, float] = {}
        self.payload_inertia: tuple[float, ...] = (0.0,) * 6
        self.gravity = (0.0, 0.0, 9.82)
        self.force_mode_params: tuple[object, ...] | None = None
        self.force_damping = 0.005
        self.force_gain_scaling = 1.0
        self.ft_offset: tuple[float, ...] = (0.0,) * 6
        self.ft_inputs: dict[bool, tuple[object, ...]] = {}
        self.teach = False
        self.freedrive: tuple[int, ...] | None = None
        self._contact_since: int | None = None
        self._reset_devices()
        self._init_tracking()

    # ---- per-tick duties (called by the controller before the program step)
    def note_inputs(self, names: Iterable[str]) -> None:
        """RTDE input fields updated in this cycle (for the watchdogs)."""
        now = self._c.time_s
        for n in names:
            self._updated[n] = now

    def on_tick(self) -> None:
        c = self._c
        self._history.appendleft(c._snapshot.actual_q)
        running = c._interp is not None
        self._devices_tick(running)
        self._tracking_tick(running)
        if len(self.sockets):
            if c._interp is None:
                self.sockets.close_all()  # the program's sockets close when it stops
            else:
                self.sockets.poll()
        if not self._watchdogs:
            return
        if c._interp is None:
            self._watchdogs.clear()
            return
        now = c.time_s
        for name, wd in list(self._watchdogs.items()):
            last = max(wd.last_update, self._updated.get(name, -math.inf))
            if now - last <= wd.period_s + 1e-9:
                continue
            if wd.action == "ignore":
                wd.last_update = now
                continue
            text = (
                f"RTDE input watchdog: {name} was not updated for {now - last:.3f} s "
                f"(minimum frequency {1.0 / wd.period_s:g} Hz)"
            )
            if wd.action == "pause":
                # the program pauses (play resumes it); the watchdog waits for fresh input
                wd.last_update = now
                c._publish(MessageKind.TEXT, text, level=2)
                c.pause_program()
                return
            self._watchdogs.clear()
            c._publish(MessageKind.RUNTIME_EXCEPTION, text, level=3)
            c._stop_program("watchdog")
            return

    # ---- motion
    def _ik(self, pose: Sequence[float], q_near: Sequence[float] | None = None) -> np.ndarray:
        c = self._c
        near = c._target_q if q_near is None else np.asarray(q_near, dtype=float)
        q = kin.ik_nearest(c.model, list(pose), near, tcp=c._tcp)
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
        try:
            motion = plan_movej(c._target_q, goal, a, v, t, qd_start=c._target_qd, model=c.model)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return c._start_motion(motion)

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
        pose = target if is_pose else list(kin.fk_tcp(c.model, target, c._tcp))
        _check_vector(np.asarray(pose), "movel")
        model, q0, tcp = c.model, c._target_q.copy(), c._tcp
        planned = submit_plan(
            c.planner,
            lambda: plan_movel(model, q0, pose, a, v, t, tcp=tcp),
            PlanRefusal.PROTECTIVE_STOP,
        )
        if planned is not None:
            return self._start_planned(planned)
        try:
            motion = plan_movel(c.model, c._target_q, pose, a, v, t, tcp=c._tcp)
        except MotionError as exc:
            return self._refuse_linear(str(exc))
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        return c._start_motion(motion)

    def movep(
        self, target: list[float], is_pose: bool, a: float, v: float, r: float
    ) -> MotionHandle:
        c = self._c
        if r > 0.0 or self._blending():
            return self._blend("movep", target, is_pose, a, v, 0.0, r)
        pose = target if is_pose else list(kin.fk_tcp(c.model, target, c._tcp))
        _check_vector(np.asarray(pose), "movep")
        model, q0, tcp = c.model, c._target_q.copy(), c._tcp
        planned = submit_plan(
            c.planner,
            lambda: plan_movep(model, q0, pose, a, v, tcp=tcp),
            PlanRefusal.PROTECTIVE_STOP,
        )
        if planned is not None:
            return self._start_planned(planned)
        try:
            motion = plan_movep(c.model, c._target_q, pose, a, v, tcp=c._tcp)
        except MotionError as exc:
            return self._refuse_linear(str(exc))
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        return c._start_motion(motion)

    def _start_planned(self, planned: PlannedMotion) -> MotionHandle:
        c = self._c
        c._motion = planned  # the arm holds until the plan is ready (controller/planning.py)
        return _PlannedHandle(c, planned)

    def _refuse_linear(self, reason: str) -> MotionHandle:
        # A tool-space move the arm cannot make (pose out of reach, a singularity or a joint
        # speed limit on the path) ends in a protective stop with a warning error code, as on
        # URSim (UR's client library: movel(p[10,0,0,0,0,0]) "will trigger a warning and
        # protective stop"); a movej to an unreachable pose stays a runtime error.
        c = self._c

        def stop() -> None:
            c._protective_stop(reason)
            c._stop_program("protective stop")  # in case the safety mode refused the stop

        c.submit(stop)
        return _StoppedHandle()

    def movec(
        self, pose_via: list[float], pose_to: list[float], a: float, v: float, r: float, mode: int
    ) -> MotionHandle:
        c = self._c
        _check_vector(np.asarray(pose_via), "movec")
        _check_vector(np.asarray(pose_to), "movec")
        model, q0, tcp = c.model, c._target_q.copy(), c._tcp
        planned = submit_plan(
            c.planner,
            lambda: plan_movec(model, q0, pose_via, pose_to, a, v, r, mode=int(mode), tcp=tcp),
            PlanRefusal.RUNTIME_ERROR,
        )
        if planned is not None:
            return self._start_planned(planned)
        try:
            motion = plan_movec(
                c.model, c._target_q, pose_via, pose_to, a, v, r, mode=int(mode), tcp=c._tcp
            )
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return c._start_motion(motion)

    # ---- blends: URScript issues one move at a time; a move with r > 0 returns when the arm
    # enters its blend zone, and the next move is appended to the running sequence there.
    def _blending(self) -> bool:
        m = self._c._motion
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
        _check_vector(np.asarray(target, dtype=float), kind)
        try:
            spec = MoveSpec(kind=kind, target=tuple(target), is_pose=is_pose, a=a, v=v, t=t, r=r)
            seq = c._motion
            if self._blending():
                assert isinstance(seq, SequenceMotion)
                index = seq.append(spec)
                for text, (code, arg) in zip(
                    seq.warnings[self._warned :], seq.warning_codes[self._warned :], strict=True
                ):
                    c._publish(MessageKind.ERROR_CODE, text, code=code, argument=arg, level=2)
                self._warned = len(seq.warnings)
                if index is None:  # overlapping blend: this waypoint is skipped
                    return _DoneHandle()
                return BlendHandle(c, seq, seq.blend_entry_time(index, r))
            seq = plan_sequence(c.model, c._target_q, [spec], tcp=c._tcp)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        seq.last_r = r
        self._warned = 0
        c._start_motion(seq)
        return BlendHandle(c, seq, seq.blend_entry_time(0, r))

    def stopj(self, a: float) -> MotionHandle:
        c = self._c
        if c._motion is None and not np.any(c._target_qd):
            return _DoneHandle()
        return c._start_motion(plan_stop(c._target_q, c._target_qd, max(float(a), 1e-3)))

    def stopl(self, a: float) -> MotionHandle:
        c = self._c
        motion = c._motion
        if motion is None and not np.any(c._target_qd):
            return _DoneHandle()
        acc = max(float(a), 1e-4)
        if isinstance(motion, LinearMotion | SpeedLinearMotion):
            motion.stop(acc)
            return MotionHandleImpl(c, motion)
        try:
            stop = plan_stopl(c.model, c._target_q, c._target_qd, acc, tcp=c._tcp)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return c._start_motion(stop)

    # ---- streaming motion
    def _streaming(self, kind: type, make: Callable[[], object]) -> object:
        c = self._c
        motion = c._motion
        if not isinstance(motion, kind):
            motion = make()
            c._start_motion(motion)
        return motion

    def speedj(self, qd: list[float], a: float, t: float) -> MotionHandle:
        c = self._c
        motion = self._streaming(
            SpeedJointMotion, lambda: SpeedJointMotion(c._target_q, c._target_qd, model=c.model)
        )
        assert isinstance(motion, SpeedJointMotion)
        try:
            motion.command(qd, a, t)
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        if t > 0:
            return _TimedHandle(c, motion, t)
        return _UntilHandle(c, motion, lambda: motion.reached)

    def speedl(self, xd: list[float], a: float, t: float, a_rot: float) -> MotionHandle:
        c = self._c
        motion = self._streaming(
            SpeedLinearMotion,
            lambda: SpeedLinearMotion(c._target_q, c._target_qd, tcp=c._tcp, model=c.model),
        )
        assert isinstance(motion, SpeedLinearMotion)
        try:
            motion.command(xd, a, t, a_rot)
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        if t > 0:
            return _TimedHandle(c, motion, t)
        return _UntilHandle(c, motion, lambda: motion.reached)

    def servoj(
        self, q: list[float], a: float, v: float, t: float, lookahead_time: float, gain: float
    ) -> MotionHandle:
        c = self._c
        motion = self._streaming(
            ServoJointMotion, lambda: ServoJointMotion(c._target_q, c._target_qd, model=c.model)
        )
        assert isinstance(motion, ServoJointMotion)
        try:
            motion.command(q, t, lookahead_time, gain)
        except ValueError as exc:
            raise RobotApiError(str(exc)) from exc
        return _TimedHandle(c, motion, t)

    def servoc(self, pose: list[float], a: float, v: float, r: float) -> MotionHandle:
        c = self._c
        motion = self._streaming(
            ServoLinearMotion,
            lambda: ServoLinearMotion(c._target_q, c._target_qd, tcp=c._tcp, model=c.model),
        )
        assert isinstance(motion, ServoLinearMotion)
        try:
            motion.command(pose, a, v)
        except (MotionError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc
        return _UntilHandle(c, motion, lambda: motion.reached(r))

    def direct_torque(self, torque: list[float], friction_comp: bool) -> MotionHandle:
        """Torque control for this cycle (controller/force.py): the motors give ``torque`` plus
        gravity compensation; without a new command next cycle the arm holds where it is.
        ``last_direct_torque`` keeps the command."""
        c = self._c
        self.last_direct_torque = tuple(float(x) for x in torque)
        if not hasattr(c.plant, "set_joint_torque"):
            if c._motion is not None:  # a plant without dynamics: the arm holds
                c._begin_stop(CANCEL_DECEL)
            return _TimedHandle(c, c._motion, 1)
        c._force.direct_torque(self.last_direct_torque, friction_comp)
        return _CycleHandle(c)

    # ---- messages
    def textmsg(self, text: str) -> None:
        self._c._publish(MessageKind.TEXT, text)

    def popup(self, text: str, title: str, warning: bool, error: bool, blocking: bool) -> None:
        self._c._publish(
            MessageKind.POPUP, text, title=title, level=3 if error else 2 if warning else 1
        )

    # ---- kinematics
    def set_tcp(self, pose: list[float]) -> None:
        _check_vector(np.asarray(pose), "set_tcp")
        self._c._tcp = tuple(float(x) for x in pose)

    def get_tcp_offset(self) -> list[float]:
        return list(self._c._tcp)

    def get_inverse_kin(
        self,
        x: list[float],
        qnear: list[float] | None,
        max_position_error: float,
        max_orientation_error: float,
        tcp: list[float] | None,
    ) -> list[float]:
        c = self._c
        near = c._target_q if qnear is None else np.asarray(qnear, dtype=float)
        q = kin.ik_nearest(
            c.model,
            list(x),
            near,
            tcp=c._tcp if tcp is None else tcp,
            max_position_error=max_position_error,
            max_orientation_error=max_orientation_error,
        )
        if q is None:
            raise RobotApiError("get_inverse_kin: no solution found for the pose")
        return [float(v) for v in q]

    def get_forward_kin(self, q: list[float] | None, tcp: list[float] | None) -> list[float]:
        c = self._c
        qq = c._snapshot.actual_q if q is None else q
        return list(kin.fk_tcp(c.model, qq, c._tcp if tcp is None else tcp))

    def get_actual_joint_positions(self) -> list[float]:
        return list(self._c._snapshot.actual_q)

    def get_target_joint_positions(self) -> list[float]:
        return [float(x) for x in self._c._target_q]

    def get_actual_joint_speeds(self) -> list[float]:
        return list(self._c._snapshot.actual_qd)

    def get_target_joint_speeds(self) -> list[float]:
        return [float(x) for x in self._c._target_qd]

    def get_actual_tcp_pose(self) -> list[float]:
        return list(self._c._snapshot.actual_TCP_pose)

    def get_target_tcp_pose(self) -> list[float]:
        return list(self._c._snapshot.target_TCP_pose)

    def get_actual_tcp_speed(self) -> list[float]:
        return list(self._c._snapshot.actual_TCP_speed)

    def get_target_tcp_speed(self) -> list[float]:
        return list(self._c._snapshot.target_TCP_speed)

    def get_steptime(self) -> float:
        return TICK_S * self._c.script_cycle_ticks  # 0.008 on a CB3

    # ---- registers
    def _reg(self, fn: Callable[[], T]) -> T:
        try:
            return fn()
        except (IndexError, ValueError) as exc:
            raise RobotApiError(str(exc)) from exc

    def read_input_boolean_register(self, n: int) -> bool:
        return self._reg(lambda: self._c._regs.read_input_bit(n))

    def read_input_integer_register(self, n: int) -> int:
        return self._reg(lambda: self._c._regs.input_int[Registers._check(n, 48)])

    def read_input_float_register(self, n: int) -> float:
        return self._reg(lambda: self._c._regs.input_double[Registers._check(n, 48)])

    def read_output_boolean_register(self, n: int) -> bool:
        return self._reg(lambda: self._c._regs.read_output_bit(n))

    def read_output_integer_register(self, n: int) -> int:
        return self._reg(lambda: self._c._regs.output_int[Registers._check(n, 48)])

    def read_output_float_register(self, n: int) -> float:
        return self._reg(lambda: self._c._regs.output_double[Registers._check(n, 48)])

    def write_output_boolean_register(self, n: int, value: bool) -> None:
        self._reg(lambda: self._c._regs.write_output_bit(n, bool(value)))

    def write_output_integer_register(self, n: int, value: int) -> None:
        self._reg(lambda: self._c._regs.write_output_int(n, value))

    def write_output_float_register(self, n: int, value: float) -> None:
        self._reg(lambda: self._c._regs.write_output_double(n, value))

    # ---- more state
    def get_target_joint_accelerations(self) -> list[float]:
        return [float(x) for x in self._c._target_qdd]

    def get_actual_tool_flange_pose(self) -> list[float]:
        c = self._c
        return list(kin.fk_tcp(c.model, c._snapshot.actual_q))

    def get_tcp_force(self) -> list[float]:
        return [float(x) for x in self._c._force.wrench()]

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
        motion = c._motion
        if isinstance(motion, LinearMotion):
            return list(kin.matrix_to_pose(motion.tcp_pose_at(motion.duration)))
        q_target = getattr(motion, "q_target", None)
        if q_target is not None:
            return list(kin.fk_tcp(c.model, q_target, c._tcp))
        return list(c._snapshot.target_TCP_pose)

    def is_steady(self) -> bool:
        c = self._c
        return (
            c._motion is None
            and not np.any(c._target_qd)
            and float(np.max(np.abs(c._snapshot.actual_qd))) < 1e-3
        )

    def is_within_safety_limits(self, target: list[float], is_pose: bool) -> bool:
        c = self._c
        if is_pose:
            q = kin.ik_nearest(c.model, list(target), c._target_q, tcp=c._tcp)
            if q is None:
                return False
        else:
            q = np.asarray(target, dtype=float)
        lo, hi = np.asarray(c.model.q_min), np.asarray(c.model.q_max)
        return bool(np.all(np.isfinite(q)) and np.all(q >= lo) and np.all(q <= hi))

    # ---- dynamics
    def get_joint_torques(self) -> list[float]:
        c = self._c
        tau = c._force.external_joint_torques(dynamics.external_joint_torques(c.plant))
        return [float(x) + 0.0 for x in tau]

    def get_mass_matrix(
        self, q: list[float] | None = None, include_rotors_inertia: bool = False
    ) -> list[list[float]]:
        """``include_rotors_inertia`` is accepted; the model's mass matrix has no rotor terms."""
        c = self._c
        qq = c._snapshot.actual_q if q is None else q
        return dynamics.mass_matrix(c.plant, qq, model=c.model).tolist()

    def get_coriolis_and_centrifugal_torques(
        self, q: list[float] | None = None, qd: list[float] | None = None
    ) -> list[float]:
        c = self._c
        s = c._snapshot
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
        qq = c._snapshot.actual_q if q is None else q
        return kin.jacobian(c.model, qq, c._tcp if tcp is None else tcp).tolist()

    def get_jacobian_time_derivative(
        self,
        q: list[float] | None = None,
        qd: list[float] | None = None,
        tcp: list[float] | None = None,
    ) -> list[list[float]]:
        c = self._c
        s = c._snapshot
        return dynamics.jacobian_time_derivative(
            c.model,
            s.actual_q if q is None else q,
            s.actual_qd if qd is None else qd,
            c._tcp if tcp is None else tcp,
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
        c._motion = None
        c._target_q = np.asarray(q, dtype=float)
        c._target_qd = np.zeros(6)
        c._target_qdd = np.zeros(6)

    # ---- configuration
    def _payload(self, mass: float, cog: list[float] | None, inertia: list[float] | None) -> None:
        if not (math.isfinite(mass) and mass >= 0.0):
            raise RobotApiError(f"payload mass must be a non-negative number, got {mass!r}")
        c = self._c
        if cog is not None:
            _check_finite(cog, "payload centre of gravity")
            c._payload_cog = (float(cog[0]), float(cog[1]), float(cog[2]))
        if inertia is not None:
            _check_finite(inertia, "payload inertia")
            self.payload_inertia = tuple(float(x) for x in inertia)
        c._payload = float(mass)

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
        return float(self._c._payload)

    def get_target_payload_cog(self) -> list[float]:
        return list(self._c._payload_cog)

    def get_target_payload_inertia(self) -> list[float]:
        return list(self.payload_inertia)

    def set_gravity(self, direction: list[float]) -> None:
        _check_finite(direction, "gravity direction")
        self.gravity = (float(direction[0]), float(direction[1]), float(direction[2]))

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
        self._c._force.force_mode(frame, selection, wrench, kind, limits)

    def end_force_mode(self) -> None:
        self.force_mode_params = None
        self._c._force.end_force_mode()

    def force_mode_set_damping(self, damping: float) -> None:
        if not 0.0 <= damping <= 1.0:
            raise RobotApiError(f"force_mode_set_damping: damping must be in [0, 1], got {damping}")
        self.force_damping = damping
        self._c._force.damping = float(damping)

    def force_mode_set_gain_scaling(self, scaling: float) -> None:
        if not 0.0 <= scaling <= 2.0:
            raise RobotApiError(
                f"force_mode_set_gain_scaling: scaling must be in [0, 2], got {scaling}"
            )
        self.force_gain_scaling = scaling
        self._c._force.gain_scaling = float(scaling)

    def zero_ftsensor(self) -> None:
        force = self._c._force
        force.zero_sensor()
        self.ft_offset = tuple(float(x) for x in force.zero)

    def ft_input(
        self, external: bool, enable: bool, mass: float, offset: list[float], cog: list[float]
    ) -> None:
        if enable:
            self.ft_inputs[external] = (mass, tuple(offset), tuple(cog))
        else:
            self.ft_inputs.pop(external, None)

    def teach_mode(self, enable: bool) -> None:
        self.teach = enable
        self._c._force.teach(enable)

    def freedrive_mode(self, enable: bool, free_axes: list[int], feature: list[float]) -> None:
        self.freedrive = tuple(free_axes) if enable else None
        self._c._force.freedrive(enable, free_axes, feature)

    def get_freedrive_status(self) -> int:
        """0 normal, 1 near a singularity, 2 too close to one (UR's codes)."""
        c = self._c
        q = c._snapshot.actual_q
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
        c.submit(
            lambda: c._protective_stop(
                "Protective stop: the program called protective_stop",
                code=SCRIPT_PROTECTIVE_STOP_CODE,
            )
        )

    def rtde_set_watchdog(self, field: str, min_frequency: float, action: str) -> None:
        action = action.strip().lower()  # the controller takes "PAUSE" as "pause"
        if action not in WATCHDOG_ACTIONS:
            raise RobotApiError(f"rtde_set_watchdog: unknown action {action!r}")
        if field not in INPUT_FIELDS:
            raise RobotApiError(f"rtde_set_watchdog: {field} is not an RTDE input field")
        if min_frequency <= 0:
            self._watchdogs.pop(field, None)
            return
        self._watchdogs[field] = _Watchdog(1.0 / min_frequency, action, self._c.time_s)


def _check_finite(values: Sequence[float], what: str) -> None:
    if not all(math.isfinite(float(x)) for x in values):
        raise RobotApiError(f"{what} must be finite")


def _check_vector(v: np.ndarray, what: str) -> None:
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise RobotApiError(f"{what}: expected 6 finite numbers")
    if what.startswith("move") and float(np.max(np.abs(v))) > 1e3 * math.pi:
        raise RobotApiError(f"{what}: value out of range")
