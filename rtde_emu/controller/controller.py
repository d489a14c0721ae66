"""The one owner of mutable robot state.

Theory of operation
-------------------
``Controller.tick()`` advances the robot by exactly one 2 ms period and publishes an immutable
:class:`~rtde_emu.state.RobotState`. Nothing else mutates joints, modes, registers, the gripper
or the program. Other threads (the servers) talk to the controller in two ways only:

* they read ``snapshot()``, the state published by the last tick (an atomic reference swap);
* they call command methods, which put a closure on a thread-safe inbox and return a
  :class:`concurrent.futures.Future`. The next tick runs the closures first, in arrival order,
  and resolves the futures. A server that must answer its peer with the command's outcome
  (dashboard replies, gripper ``ack``) awaits that future, so the reply reflects the new state.

Script programs are compiled in the caller's thread (compiling a large program takes far
longer than a tick) and only the compiled program crosses into the tick. URScript threads are
generators stepped once per tick by the interpreter; motion commands return handles that the
interpreter polls, so blocking moves, ``sleep`` and ``sync`` cost nothing between ticks.

Order inside one tick (:meth:`Controller.prepare_tick`, the plant's step,
:meth:`Controller.finish_tick`): the inbox; the mode timers; the script API's duties (joint
history, devices and sockets, encoders, RTDE watchdogs); the program step (every script cycle:
every tick, every fourth on a CB3); the motion setpoint; the tracking offsets; force control;
the gripper command; the physics step; the gripper's readback; collisions and force limits;
the snapshot. Robot time is ``step / 500`` seconds, an exact 2 ms grid.

The controller is composed of parts it owns (controller/parts.py: the arm's setpoint and
motion, the program slot, the message log; beside the mode machine, registers, gripper,
control policy, force control and the script API); docs/architecture.md draws who owns what.
"""

from __future__ import annotations

import collections
import dataclasses
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np

from rtde_emu.controller.external_control import DEFAULT_HOST, DEFAULT_PORT, request_program
from rtde_emu.controller.force import ForceControl
from rtde_emu.controller.gripper import RobotiqGripper
from rtde_emu.controller.modes import (
    PROTECTIVE_STOP_CODE,
    IllegalTransition,
    ModeMachine,
    RobotEvent,
    SafetyEvent,
)
from rtde_emu.controller.parts import ArmSetpoint, MessageLog, ProgramSlot
from rtde_emu.controller.policy import ControlPolicy, Entry, Refusal
from rtde_emu.controller.programs import (
    LoadedProgram,
    ProgramInvalid,
    ProgramStore,
    compile_cached,
)
from rtde_emu.controller.registers import InputClaims, Registers
from rtde_emu.controller.script_api import ScriptApi
from rtde_emu.controller.snapshot import SnapshotDerivation, build_snapshot
from rtde_emu.controller.start_state import StartState, resolve_start
from rtde_emu.controller.world import (
    CollisionWatch,
    WorldSnapshot,
    capture_world,
    collision_message,
)
from rtde_emu.physics.plant import Plant
from rtde_emu.physics.robots import UR3E, RobotModel
from rtde_emu.script import (
    RUNTIME_TOO_MUCH_BEHIND,
    Interpreter,
    Program,
    RobotApi,
    ScriptRuntimeError,
    ScriptSyntaxError,
)
from rtde_emu.state import (
    SOFTWARE_VERSION,
    TICK_S,
    GripperState,
    MessageKind,
    RobotMessage,
    RobotMode,
    RobotState,
    RuntimeState,
    SafetyMode,
)
from rtde_emu.versions import controller_hz

T = TypeVar("T")

HOME_Q = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
"""Joint positions the arm boots in: elbow up, tool pointing down, clear of the table."""


PROTECTIVE_STOP_DECEL = 15.0  # rad/s^2: a category-2 stop brings the arm to rest quickly
PAUSE_RAMP_S = 0.3  # s: a paused program's motion slows to rest (and resumes) over this time
PROGRAM_REPLACED_DECEL = 10.0  # rad/s^2: stop of the motion a replaced program owned


class Controller:
    """Sole owner of the robot's mutable state, advanced one tick per :meth:`tick` call."""

    def __init__(
        self,
        plant: Plant,
        model: RobotModel = UR3E,
        *,
        cold_boot: bool = False,
        gripper_activated: bool = False,
        remote_control: bool = True,
        home_q: Sequence[float] = HOME_Q,
        programs_dir: Path | None = None,
        start: StartState | None = None,
    ) -> None:
        self.model = model
        # the state it boots in and emu reset returns to (controller/start_state.py): joints,
        # TCP and payload (installation over scene), gravity, tool voltage, modes, gripper
        if start is None:
            start = resolve_start(
                model,
                home_q,
                scene_tcp=getattr(plant, "scene_tcp", None),
                scene_payload=getattr(plant, "scene_payload", None),
            )
        self.start = start
        self._boot = (cold_boot, remote_control)
        self.plant = plant
        self.claims = InputClaims()
        # local/remote control and what it refuses (controller/policy.py); Remote Control is
        # enabled in the settings by default (remote_control_enabled)
        self.policy = ControlPolicy(remote_control=remote_control)
        self.software_version: tuple[int, int, int, int] = SOFTWARE_VERSION  # reported version
        self.script_host: str | None = None  # the robot's own address for script sockets
        self.modbus_port = 502  # TCP port of the Modbus units URScript signals reach
        # where the External Control URCap node fetches its script (--external-control)
        self.external_control: tuple[str, int] = (DEFAULT_HOST, DEFAULT_PORT)
        self._inbox: collections.deque[Callable[[], object]] = collections.deque()
        self._outcomes: list[tuple[Future[Any], bool, object]] = []  # resolved by settle()
        self.log = MessageLog()  # robot messages for the primary clients and the log
        self._step = 0
        self.modes = ModeMachine()
        self.modes.listener = self._on_mode_event
        if cold_boot:
            self.modes.robot_mode = RobotMode.POWER_OFF
        self.slot = ProgramSlot()  # the running and the loaded program (controller/parts.py)
        self.registers = Registers()
        self.gripper = RobotiqGripper(start_activated=gripper_activated)
        # force mode, freedrive, direct torque and the flange sensor (controller/force.py); a
        # scene or installation that declares no payload boots with the simulated tool's own
        self.force = ForceControl(self)
        if not start.payload_declared:
            boot_payload = self.force.boot_payload()
            if boot_payload is not None:
                start = dataclasses.replace(
                    start, payload=boot_payload[0], payload_cog=boot_payload[1],
                    payload_declared=True,
                )  # fmt: skip
                self.start = start
        # the commanded arm: setpoint, motion, TCP and payload (controller/parts.py)
        self.arm = ArmSetpoint(start.q, start.tcp, start.payload, start.payload_cog)
        self.tool_voltage = start.tool_voltage  # URScript set_tool_voltage (0, 12 or 24 V)
        # where movel/movep/movec are planned: an executor (the app's planner thread), or None
        # to plan in the call (controller/planning.py)
        self.planner: Executor | None = None
        self.programs = ProgramStore(programs_dir)  # dashboard load/play (controller/programs.py)
        self.api = ScriptApi(self, self.force)  # the controller as URScript sees it
        # what the interpreter is given: the ScriptApi, assembled from its parts at run time
        # (script_api.py), which a type checker cannot see; a test checks every method is there
        self.robot_api = cast(RobotApi, self.api)
        self.api.devices.gravity = start.gravity  # the installation's mounting
        self._collisions = CollisionWatch()
        self._derivation = SnapshotDerivation(model)
        self.plant.reset(start.q)
        self._collisions.check(self.plant.arm_collisions(), armed=False)  # boot contacts
        self._snapshot = self._build_snapshot()

    # ------------------------------------------------------------------ reading
    def snapshot(self) -> RobotState:
        """The state published by the most recent tick (immutable)."""
        return self._snapshot

    @property
    def step_count(self) -> int:
        return self._step

    @property
    def time_s(self) -> float:
        return self._step / 500.0

    def drain_messages(self, after_seq: int) -> Sequence[RobotMessage]:
        """Messages with ``seq > after_seq`` (callers keep the last seq they saw)."""
        return self.log.drain(after_seq)

    @property
    def last_message_seq(self) -> int:
        return self.log.last_seq

    # ------------------------------------------------------------------ command plumbing
    def submit(self, fn: Callable[[], T]) -> Future[T]:
        """Run ``fn`` at the start of the next tick; its result (or exception) resolves the future.

        The future resolves when the tick is over (see :meth:`settle`), not inside it: a
        resolved future wakes the thread that waits for it, and that thread would compete for
        the GIL with the rest of the tick.
        """
        fut: Future[T] = Future()

        def run() -> None:
            if not fut.set_running_or_notify_cancel():
                return
            try:
                self._outcomes.append((fut, True, fn()))
            except BaseException as exc:  # noqa: BLE001 - handed to the waiting caller
                self._outcomes.append((fut, False, exc))

        self._inbox.append(run)
        return fut

    def later(self, fn: Callable[[], object]) -> None:
        """Run ``fn`` at the start of the next tick (tick thread: what cannot happen inside
        the program's own step, such as stopping it; no future to resolve)."""
        self._inbox.append(fn)

    def settle(self) -> None:
        """Resolve the futures of the commands the last tick ran (the runner calls it after the
        streams went out; :meth:`tick` does it itself unless told not to)."""
        outcomes, self._outcomes = self._outcomes, []
        for fut, ok, value in outcomes:
            if ok:
                fut.set_result(value)
            else:
                fut.set_exception(value)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ commands (any thread)
    def apply_rtde_inputs(self, values: dict[str, object]) -> None:
        """Apply one RTDE input package in the coming control cycle."""

        def apply() -> None:
            self.registers.apply_rtde_inputs(values)
            self.api.note_inputs(values)  # for rtde_set_watchdog

        self._inbox.append(apply)

    def load_script(self, text: str) -> Future[str | None]:
        """Compile URScript text (in the caller's thread) and run it from the next tick.

        ``def`` and bare programs replace the running program; ``sec`` programs run beside it.
        The future resolves to None on success, or to the error text after a compile error
        (which is also published as a runtime exception message).
        """
        try:
            program = compile_cached(text, self.software_version)  # drivers resend the same text
        except ScriptSyntaxError as exc:
            return self.refuse_script(exc.message, exc.line, exc.column)
        # Built here too: an interpreter analyses the whole program first (70 ms for a
        # 20,000-line one), which the tick must not wait for. It touches nothing until stepped.
        interp = Interpreter(program, self.robot_api, bind_ahead=True)
        return self.submit(lambda: self._start_program(program, interp))

    def refuse_script(self, message: str, line: int = 1, column: int = 1) -> Future[str | None]:
        """Publish why a script will not run, as the runtime exception a compile error gives
        (also for script the servers could not hand over: a program over their size limit)."""

        def report() -> str | None:
            self.publish(MessageKind.RUNTIME_EXCEPTION, message, line=line, column=column)
            return message

        return self.submit(report)

    # -- local/remote control (controller/policy.py): every script entry asks here first
    @property
    def remote_control(self) -> bool:
        """In remote control (False: ``--local-control``)."""
        return self.policy.remote_control

    @remote_control.setter
    def remote_control(self, value: bool) -> None:
        self.policy.remote_control = value

    @property
    def remote_control_enabled(self) -> bool:
        """Settings > System > Remote Control. Disabled, as on a fresh URSim: "is in remote
        control" answers false and nothing is refused for being in local control."""
        return self.policy.enabled

    @remote_control_enabled.setter
    def remote_control_enabled(self, value: bool) -> None:
        self.policy.enabled = value

    def admit(self, entry: Entry, what: str) -> Refusal | None:
        """None if a request from ``entry`` (script text, a control line, a dashboard command)
        may go ahead; else the refusal, which the server translates for its client. A refusal
        from a script port is also published as error code C210 (every 30001 client and the
        log see it; 30002 and 30003 have no message channel)."""
        refusal = self.policy.refusal(entry, what)
        if refusal is not None and refusal.published:
            self.submit(
                lambda: self.publish(
                    MessageKind.ERROR_CODE, refusal.text, code=refusal.code, level=2
                )
            )
        return refusal

    def power_on(self) -> Future[bool]:
        return self.submit(lambda: self._robot_event(RobotEvent.POWER_ON))

    def robotmode_run(self) -> Future[bool]:
        """The primary interface's ``set robotmode run``: bring the arm to RUNNING. UR's client
        library sends it after ``stop program`` and waits for RUNNING even when the arm is
        powered off, so from POWER_OFF it powers up first; the brake release then follows
        once IDLE is reached."""

        def run() -> bool:
            if not self.modes.powered:
                self._robot_event(RobotEvent.POWER_ON)
            return self._robot_event(RobotEvent.BRAKE_RELEASE)

        return self.submit(run)

    def power_off(self) -> Future[bool]:
        def run() -> bool:
            self.end_program("power off")
            self.arm.motion = None
            stopped = self.modes.safety_mode is SafetyMode.PROTECTIVE_STOP
            ok = self._robot_event(RobotEvent.POWER_OFF)
            if (
                stopped and self.modes.safety_mode is SafetyMode.NORMAL
            ):  # modes.py: power off ends it
                self.publish(
                    MessageKind.SAFETY,
                    "Protective stop cleared by power off",
                    code=int(SafetyMode.NORMAL),
                )
            return ok

        return self.submit(run)

    def brake_release(self) -> Future[bool]:
        return self.submit(lambda: self._robot_event(RobotEvent.BRAKE_RELEASE))

    def unlock_protective_stop(self, *, lockout: bool = True) -> Future[bool]:
        """Unlock a protective stop; False within 5 s of it (dashboard: "Cannot unlock
        protective stop until 5s after occurrence").

        ``lockout=False`` is the primary interface's ``set unlock protective stop``, which UR's
        client library sends right after the stop and expects to take effect within its 5 s
        wait (its sendScriptBlocking tests unlock ~0.1 s after the stop and pass on URSim; a
        5 s lockout there would leave them no margin).
        """

        def run() -> bool:
            if self.modes.safety_mode is not SafetyMode.PROTECTIVE_STOP:
                return True
            if lockout and not self.modes.can_unlock(self.time_s):
                return False
            self.modes.safety_event(
                SafetyEvent.UNLOCK_PROTECTIVE_STOP, self.time_s, lockout=lockout
            )
            self.publish(
                MessageKind.SAFETY, "Protective stop released", code=int(SafetyMode.NORMAL)
            )
            return True

        return self.submit(run)

    def restart_safety(self) -> Future[bool]:
        """Dashboard ``restart safety``: clears safety faults and leaves the arm powered off."""

        def run() -> bool:
            self.end_program("restart safety")
            self.arm.motion = None
            try:
                self.modes.safety_event(SafetyEvent.RESTART_SAFETY, self.time_s)
            except IllegalTransition:
                return False
            return True

        return self.submit(run)

    def protective_stop(self, reason: str) -> Future[None]:
        return self.submit(lambda: self.enter_protective_stop(reason))

    # -- fault injection (dashboard "emu ..." commands, ``rtde-emu fault``): stops a client
    # must survive. Each publishes a safety-mode robot message, like the real controller.
    def _safety_command(
        self,
        event: SafetyEvent,
        text: str,
        mode: SafetyMode,
        level: int = 1,
        then: Callable[[], None] | None = None,
        *,
        idempotent: bool = False,
    ) -> Future[bool]:
        """The mode machine takes ``event`` (False if it may not), ``then`` runs, and the
        safety message ``text`` is published with ``mode``'s code. ``idempotent``: already in
        ``mode`` is success, with nothing done."""

        def run() -> bool:
            if idempotent and self.modes.safety_mode is mode:
                return True
            try:
                self.modes.safety_event(event, self.time_s)
            except IllegalTransition:
                return False
            if then is not None:
                then()
            self.publish(MessageKind.SAFETY, text, code=int(mode), level=level)
            return True

        return self.submit(run)

    def safeguard_stop(self, reason: str = "Safeguard stop") -> Future[bool]:
        """Category 2 stop: the arm stays powered; a running program pauses."""

        def pause_or_stop() -> None:
            if self.slot.interp is None:
                self.arm.begin_stop(PROTECTIVE_STOP_DECEL)
            else:
                self.pause_now()

        return self._safety_command(
            SafetyEvent.SAFEGUARD_STOP, reason, SafetyMode.SAFEGUARD_STOP, 2, pause_or_stop
        )

    def safeguard_reset(self) -> Future[bool]:
        """The safeguard input is closed again: safety NORMAL, a paused program waits for play."""
        return self._safety_command(
            SafetyEvent.SAFEGUARD_RESET, "Safeguard stop reset", SafetyMode.NORMAL
        )

    def emergency_stop(self, reason: str = "Robot emergency stop") -> Future[bool]:
        """The program stops and the arm is powered off where it stands (again: nothing)."""

        def stop() -> None:
            self.end_program("emergency stop")
            self.arm.motion = None

        return self._safety_command(
            SafetyEvent.EMERGENCY_STOP, reason, SafetyMode.ROBOT_EMERGENCY_STOP, 3, stop,
            idempotent=True,
        )  # fmt: skip

    def emergency_release(self) -> Future[bool]:
        """The emergency stop button is released: safety NORMAL, the arm stays powered off."""
        return self._safety_command(
            SafetyEvent.EMERGENCY_RELEASE, "Emergency stop released", SafetyMode.NORMAL
        )

    def stop_program(self) -> Future[bool]:
        """Stop the running program (dashboard ``stop``, primary ``stop program``); a program
        still fetching its External Control script does not start."""

        def run() -> bool:
            self.slot.generation += 1
            return self.end_program("stopped")

        return self.submit(run)

    def reset(self) -> Future[None]:
        """Back to the start state (dashboard ``emu reset``, the emulator's own command: UR
        has none), as one command of the next tick: the program stops (its sockets, Modbus
        signals and RPC handles go) and none stays loaded; joints, targets and the plant's
        objects as at boot (the plant resets its MuJoCo data in place); robot mode, safety
        mode, local/remote control, registers and I/O, speed slider, gripper, TCP, payload
        and gravity as at boot. Robot time goes on (``step`` is not reset); messages keep
        their sequence; clients stay connected and their RTDE input claims stay."""
        return self.submit(self._reset)

    def _reset(self) -> None:
        # each part resets itself (modes.py, registers.py, gripper.py, script_api.py, the plant)
        start = self.start
        cold_boot, remote_control = self._boot
        self.slot.generation += 1  # a play still fetching External Control is void
        self.end_program("reset")
        self.slot.clear()
        self.modes.reset(cold_boot=cold_boot)
        self.policy.remote_control = remote_control
        self.policy.operational_mode = "NONE"
        self.registers.reset()
        self.gripper.reset()
        self.force.reset()
        self.api.reset()
        self._apply_installation()
        self.tool_voltage = start.tool_voltage
        self.arm.place(start.q)  # no motion; the plant is told the hold again
        self.plant.reset(start.q)
        self._collisions.check(self.plant.arm_collisions(), armed=False)  # boot contacts
        self.publish(MessageKind.TEXT, "Robot reset to its start state (emulator)")

    def _apply_installation(self) -> None:
        # The installation's TCP, payload and mounting (gravity). PolyScope's translation of a
        # program begins with them (set_tcp, set_payload, set_gravity), so every program played
        # from the programs folder starts with these, whatever an earlier script set; a script
        # sent to 30001-30003 has no such header and keeps what the last one set, as on the
        # controller. Choice: the installation is the one the robot booted with
        # (--installation, else the scene's); the dashboard's `load installation` does not
        # replace it here.
        start = self.start
        self.api.devices.gravity = start.gravity
        self.arm.tcp = start.tcp
        self.arm.payload = start.payload
        self.arm.payload_cog = start.payload_cog

    @property
    def script_cycle_ticks(self) -> int:
        """Ticks per controller cycle, the URScript step: 1 (500 Hz), 4 on a CB3 (125 Hz, 8 ms)."""
        return 500 // controller_hz(self.software_version)

    # -- dashboard programs: load / play / pause (bookkeeping in controller/programs.py)
    @property
    def loaded_program(self) -> LoadedProgram | None:
        return self.slot.loaded

    def load_program(self, name: str) -> Future[LoadedProgram]:
        """Compile a program from the programs folder (caller's thread) and make it the loaded one.

        Raises (through the future or at once): ProgramNotFound, ProgramInvalid.
        """
        loaded = self.programs.load(name, self.software_version)

        def run() -> LoadedProgram:
            self.slot.retire(self.slot.loaded)
            self.slot.loaded = loaded
            return loaded

        return self.submit(run)

    def play_program(self) -> Future[bool]:
        """Dashboard ``play``: resume a paused program, else start the loaded one.

        A program with an External Control node first fetches the driver's script on a worker
        thread (controller/external_control.py), then compiles and starts it; the future
        resolves once it has started (or failed to).
        """
        result: Future[bool] = Future()

        def run() -> None:
            if self.slot.paused and self.slot.interp is not None:
                if not self.modes.can_move:
                    result.set_result(False)  # e.g. still safeguard stopped
                    return
                self.slot.paused = False
                self.slot.runtime = RuntimeState.RESUMING
                result.set_result(True)
                return
            if self.slot.interp is not None:
                result.set_result(True)
                return
            loaded = self.slot.loaded
            if loaded is None or not self.modes.can_move:
                result.set_result(False)
                return
            if loaded.program is not None:
                self._apply_installation()
                self._start_program(loaded.program)
                result.set_result(self.slot.interp is not None)
                return
            threading.Thread(
                target=self._fetch_external_control,
                args=(loaded, result, self.slot.generation),
                name="external-control",
                daemon=True,
            ).start()

        self._inbox.append(run)
        return result

    def _fetch_external_control(
        self, loaded: LoadedProgram, result: Future[bool], generation: int
    ) -> None:
        # worker thread: blocking socket IO and compiling, never in the tick
        host, port = self.external_control
        try:
            program = self.programs.complete(
                loaded, request_program(host, port), self.software_version
            )
        except ProgramInvalid as exc:
            err = str(exc)

            def report() -> None:
                self.publish(MessageKind.RUNTIME_EXCEPTION, err, level=3)
                result.set_result(False)

            self._inbox.append(report)
            return

        def start() -> None:
            if (
                self.slot.loaded is not loaded
                or self.slot.generation != generation  # stopped meanwhile
                or self.slot.interp is not None
                or not self.modes.can_move
            ):
                result.set_result(self.slot.interp is not None)
                return
            self._apply_installation()
            self._start_program(program)
            result.set_result(self.slot.interp is not None)

        self._inbox.append(start)

    def pause_program(self) -> Future[bool]:
        """Dashboard ``pause``: the program stops stepping and its motion ramps down to rest."""
        return self.submit(self.pause_now)

    def pause_now(self) -> bool:
        """:meth:`pause_program` in this tick (tick thread)."""
        if self.slot.interp is None:
            return False
        if not self.slot.paused:
            self.slot.paused = True
            self.slot.runtime = RuntimeState.PAUSING
            self.publish(MessageKind.KEY, self.slot.name, title="PROGRAM_XXX_PAUSED")
        return True

    def gripper_set(self, pairs: Sequence[tuple[str, int]]) -> Future[None]:
        def run() -> None:
            for name, value in pairs:
                self.gripper.set(name, value)

        return self.submit(run)

    def push(self, wrench: Sequence[float], seconds: float | None = None) -> Future[None]:
        """An external wrench ``(Fx, Fy, Fz, Tx, Ty, Tz)`` (base frame, N, Nm) on the TCP for
        ``seconds`` of robot time (None: until replaced; zeros: away). Fault injection
        (``emu push``): a hand guiding the arm, a collision the scene does not model."""
        w = [float(v) for v in wrench]
        if len(w) != 6 or not all(np.isfinite(w)):
            raise ValueError(f"push needs six finite values, got {wrench!r}")
        return self.submit(lambda: self.force.push(w, seconds))

    def world_snapshot(self) -> Future[WorldSnapshot]:
        """Object poses and a copy of the simulation state, taken before the next tick."""
        return self.submit(lambda: capture_world(self.plant, self._step))

    def gripper_state(self) -> Future[GripperState]:
        """The gripper registers after every SET queued before this call has been applied."""
        return self.submit(self.gripper.snapshot)

    # ------------------------------------------------------------------ the tick
    def tick(self, *, settle: bool = True) -> RobotState:
        """Advance exactly one 2 ms period and publish the new snapshot.

        With ``settle`` (the default) the futures of the commands this tick ran resolve before
        it returns; the runner passes False and calls :meth:`settle` after the streams.
        """
        self.prepare_tick()
        self.plant.step_tick()
        return self.finish_tick(settle=settle)

    def prepare_tick(self) -> None:
        """The first half of :meth:`tick`: commands, program and motion, the plant's inputs.

        A cell (several arms in one MuJoCo world, controller/cell.py) prepares every arm, steps
        the world once, then finishes every arm; a lone arm does all three in :meth:`tick`.
        """
        inbox = self._inbox
        while inbox:
            inbox.popleft()()
        now = self.time_s
        self.modes.update(now)
        self.api.on_tick()  # joint history, RTDE input watchdogs (controller/script_api.py)
        if self._step % self.script_cycle_ticks == 0:  # a CB3 runs URScript at 125 Hz
            self._step_program()
        self._step_motion()
        self.api.tracking.apply_offsets()  # conveyor/path/frame tracking (controller/tracking.py)
        self.force.before_step()  # force mode, freedrive, direct torque (controller/force.py)
        width, speed, force = self.gripper.command()
        self.plant.set_gripper_target(width, speed, force)

    def finish_tick(self, *, settle: bool = True) -> RobotState:
        """The second half of :meth:`tick`, after the plant stepped: readings, safety, snapshot."""
        g = self.plant.gripper()
        self.gripper.tick(TICK_S, g.width_m, g.velocity_m_s, g.blocked)
        pairs = self.plant.arm_collisions()
        hit = self._collisions.check(
            pairs, armed=self.modes.can_move, tolerate=self.force.tolerated(pairs)
        )
        over_limit = self.force.after_step()  # force and torque-control limits
        if hit is not None or over_limit is not None:
            self.enter_protective_stop(
                collision_message(hit) if hit is not None else str(over_limit)
            )
            # a collision halts the arm where it is (motors braking at their torque limits),
            # not where a planned stop would have taken it: into the obstacle
            self.arm.halt_at(self.plant.joint_positions())
        self._step += 1
        self._snapshot = self._build_snapshot()
        if settle:
            self.settle()
        return self._snapshot

    def run_for(self, seconds: float) -> RobotState:
        """Tick for ``seconds`` of robot time (tests and tools)."""
        for _ in range(round(seconds / TICK_S)):
            self.tick()
        return self._snapshot

    # ------------------------------------------------------------------ internals: modes
    def _robot_event(self, event: RobotEvent) -> bool:
        try:
            self.modes.robot_event(event, self.time_s)
        except IllegalTransition:
            return False
        return True

    def enter_protective_stop(self, reason: str, code: int = PROTECTIVE_STOP_CODE) -> None:
        """Protective stop now (tick thread): the program stops, the arm brakes to rest."""
        first = self.modes.safety_mode is not SafetyMode.PROTECTIVE_STOP
        try:
            self.modes.safety_event(SafetyEvent.PROTECTIVE_STOP, self.time_s)
        except IllegalTransition:
            return
        self.end_program("protective stop")
        self.arm.begin_stop(PROTECTIVE_STOP_DECEL)
        if first:
            self.publish(MessageKind.SAFETY, reason, code=int(SafetyMode.PROTECTIVE_STOP), level=3)
            # and the warning-level error code a real controller reports with it (UR's stop
            # recovery guide: "the error codes following this message ... can be the C153 or C157")
            self.publish(MessageKind.ERROR_CODE, reason, code=code, argument=0, level=2)

    # ------------------------------------------------------------------ internals: program
    def _start_program(self, program: Program, interp: Interpreter | None = None) -> None:
        interp = interp or Interpreter(program, self.robot_api)
        if program.kind == "sec":
            # A secondary program runs to completion within this tick, beside the main program.
            interp.step()
            if not interp.finished:
                interp.kill()
                self.publish(
                    MessageKind.RUNTIME_EXCEPTION,
                    "Secondary program did not finish within one control cycle",
                )
            elif interp.error is not None:
                self._report_error(interp.error)
            self.slot.retire(interp)  # last: it is freed elsewhere from now on
            return None
        if not self.modes.can_move and self.modes.heading_to_running:
            # Sent while the brakes are being released (UR's client library sends "brake
            # release" and its script back to back): it starts once the arm is RUNNING.
            self.slot.waiting = program
            return None
        if not self.modes.can_move:
            # UR refuses to start a program unless the arm is running and the safety state normal.
            self.publish(
                MessageKind.RUNTIME_EXCEPTION,
                f"Cannot start program {program.name}: robot is in "
                f"{self.modes.robot_mode.name} / {self.modes.safety_mode.name}",
            )
            return None
        if self.slot.interp is not None:
            self.end_program("replaced")
        if self.slot.program is not program:
            self.slot.retire(self.slot.program)
        self.slot.program = program
        self.slot.interp = interp
        self.slot.name = program.name
        self.slot.runtime = RuntimeState.PLAYING
        self.publish(MessageKind.KEY, program.name, title="PROGRAM_XXX_STARTED")
        return None

    def _on_mode_event(self, event: str) -> None:
        # called by the mode machine from its timers (controller/modes.py)
        if event == "running" and self.slot.waiting is not None:
            program, self.slot.waiting = self.slot.waiting, None
            self._start_program(program)

    def end_program(self, why: str) -> bool:
        """Stop the running program now (tick thread); its motion stops unless a protective
        stop already brakes it."""
        self.slot.waiting = None
        if self.slot.interp is None:
            return True
        self.slot.interp.kill()
        self.slot.retire(self.slot.interp)
        self.slot.interp = None
        if self.arm.motion is not None and why != "protective stop":
            self.arm.begin_stop(PROGRAM_REPLACED_DECEL)
        self.slot.runtime = RuntimeState.STOPPED
        self.slot.paused = False
        self.slot.pause_scale = 1.0
        self.publish(MessageKind.KEY, self.slot.name, title="PROGRAM_XXX_STOPPED")
        return True

    def _step_program(self) -> None:
        interp = self.slot.interp
        if interp is None:
            return
        if self.slot.paused or self.slot.pause_scale < 1.0:
            step = -TICK_S / PAUSE_RAMP_S if self.slot.paused else TICK_S / PAUSE_RAMP_S
            self.slot.pause_scale = min(1.0, max(0.0, self.slot.pause_scale + step))
            if self.slot.paused:
                if self.slot.pause_scale == 0.0:
                    self.slot.runtime = RuntimeState.PAUSED
                return
            if self.slot.pause_scale == 1.0:
                self.slot.runtime = RuntimeState.PLAYING
        try:
            interp.step()
        except Exception as exc:  # noqa: BLE001 - an interpreter fault must not stop the loop
            self.publish(MessageKind.RUNTIME_EXCEPTION, f"Internal error: {exc!r}")
            self.end_program("error")
            return
        if interp.finished:
            if interp.error is not None:
                self._report_error(interp.error)
            self.slot.retire(interp)
            self.slot.interp = None
            self.slot.runtime = RuntimeState.STOPPED
            self.publish(MessageKind.KEY, self.slot.name, title="PROGRAM_XXX_STOPPED")

    def take_retired(self) -> list[object]:
        """Programs and interpreters no longer used, to be freed elsewhere (any thread)."""
        return self.slot.take_retired()

    def _report_error(self, err: ScriptRuntimeError) -> None:
        self.publish(
            MessageKind.RUNTIME_EXCEPTION, err.message, line=err.line, column=err.column, level=3
        )
        if self.arm.motion is not None:
            self.arm.begin_stop(PROGRAM_REPLACED_DECEL)
        if err.message == RUNTIME_TOO_MUCH_BEHIND:
            # UR answers a thread that overran its time slice with a protective stop too
            self.later(lambda: self.enter_protective_stop(RUNTIME_TOO_MUCH_BEHIND))

    # ------------------------------------------------------------------ internals: motion
    def _step_motion(self) -> None:
        # The speed slider scales time, not the path: the motion reports its own scaled speeds;
        # a paused program's motion ramps down (and up again) with the pause scale.
        slider = self.registers.speed_slider if self.registers.speed_slider is not None else 1.0
        stop = self.arm.step(
            self.plant, self.modes.powered, slider * self.slot.pause_scale, self.force.sets_target
        )
        if stop is not None:
            self.enter_protective_stop(stop)

    # ------------------------------------------------------------------ internals: messages
    def publish(self, kind: MessageKind, text: str, **extra: Any) -> None:
        """Publish a robot message now (tick thread; :meth:`drain_messages` hands it out)."""
        self.log.publish(self.time_s, kind, text, **extra)

    # ------------------------------------------------------------------ snapshot
    def _build_snapshot(self) -> RobotState:
        prev = getattr(self, "_snapshot", None)  # None while booting
        snap = build_snapshot(self, self.api, self.force, self._derivation, prev)
        self.arm.jumped = False
        return snap
