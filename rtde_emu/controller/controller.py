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

Order inside one tick: inbox, mode timers, program step, motion setpoint, gripper command,
physics step, readback, snapshot. Robot time is ``step / 500`` seconds, an exact 2 ms grid.
"""

from __future__ import annotations

import collections
import dataclasses
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any, TypeVar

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
from rtde_emu.controller.planning import PlannedMotion, PlanRefusal
from rtde_emu.controller.policy import ControlPolicy, Entry, Refusal
from rtde_emu.controller.programs import (
    LoadedProgram,
    ProgramInvalid,
    ProgramStore,
    compile_cached,
)
from rtde_emu.controller.registers import InputClaims, Registers
from rtde_emu.controller.script_api import MotionHandleImpl, ScriptApi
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
from rtde_emu.physics.trajectory import MotionError, plan_stop
from rtde_emu.script import (
    RUNTIME_TOO_MUCH_BEHIND,
    Interpreter,
    MotionHandle,
    Program,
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

_ZERO6 = np.zeros(6)
_ZERO6.setflags(write=False)  # shared by every hold: nobody may write into it

PROTECTIVE_STOP_DECEL = 15.0  # rad/s^2: a category-2 stop brings the arm to rest quickly
PAUSE_RAMP_S = 0.3  # s: a paused program's motion slows to rest (and resumes) over this time
PROGRAM_REPLACED_DECEL = 10.0  # rad/s^2: stop of the motion a replaced program owned
MESSAGE_BACKLOG = 1000
RETIRED_MAX = 64  # programs kept for take_retired() when nobody takes them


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
        self._inbox: collections.deque[Callable[[], None]] = collections.deque()
        self._outcomes: list[tuple[Future[Any], bool, object]] = []  # resolved by settle()
        self._messages: collections.deque[RobotMessage] = collections.deque(maxlen=MESSAGE_BACKLOG)
        self._msg_seq = 0
        self._drained: tuple[tuple[int, int], tuple[RobotMessage, ...]] = ((-1, -1), ())
        self._step = 0
        self._modes = ModeMachine()
        self._modes.listener = self._on_mode_event
        self._waiting_program: Program | None = None  # sent while the brakes were releasing
        self._play_generation = 0  # bumped by stop: a pending External Control play is void
        if cold_boot:
            self._modes.robot_mode = RobotMode.POWER_OFF
        self._regs = Registers()
        self._gripper = RobotiqGripper(start_activated=gripper_activated)
        # force mode, freedrive, direct torque and the flange sensor (controller/force.py); a
        # scene or installation that declares no payload boots with the simulated tool's own
        self._force = ForceControl(self)
        if not start.payload_declared:
            boot_payload = self._force.boot_payload()
            if boot_payload is not None:
                start = dataclasses.replace(
                    start, payload=boot_payload[0], payload_cog=boot_payload[1],
                    payload_declared=True,
                )  # fmt: skip
                self.start = start
        self._tcp = start.tcp
        self.tool_voltage = start.tool_voltage  # URScript set_tool_voltage (0, 12 or 24 V)
        self._payload = start.payload
        self._payload_cog = start.payload_cog
        self._target_q = np.array(start.q, dtype=float)
        self._target_qd = np.zeros(6)
        self._target_qdd = np.zeros(6)
        self._motion: Any = None
        # where movel/movep/movec are planned: an executor (the app's planner thread), or None
        # to plan in the call (controller/planning.py)
        self.planner: Executor | None = None
        self._program: Program | None = None
        self._interp: Interpreter | None = None
        self._runtime = RuntimeState.STOPPED
        self._program_name = ""
        self.programs = ProgramStore(programs_dir)  # dashboard load/play (controller/programs.py)
        self._loaded: LoadedProgram | None = None
        self._retired: collections.deque[object] = collections.deque()  # freed elsewhere
        self._paused = False
        self._pause_scale = 1.0  # ramps to 0 on pause: motion slows down along its path
        self._api = ScriptApi(self)
        self._api.gravity = start.gravity  # the installation's mounting
        self._collisions = CollisionWatch()
        self._derivation = SnapshotDerivation(model)
        self._held_q: np.ndarray | None = None  # the setpoint the plant holds (identity)
        self._jumped = False  # the arm was put elsewhere this tick: no previous snapshot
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
        """Messages with ``seq > after_seq`` (callers keep the last seq they saw).

        Every primary client asks for the same messages after every tick that published some:
        the answer is remembered for the next caller with the same ``after_seq``, and the
        backlog is not walked in Python (200 clients and a 1,000-message backlog cost the loop
        0.2 s per second when each call filtered the whole backlog).
        """
        if self._drained[0] == (after_seq, self._msg_seq):
            return self._drained[1]
        # The tick appends while servers call this: the answer is read off one copy of the
        # backlog (list(deque) is one C call), never off ``_msg_seq`` read before the copy
        # (a message appended in between pushed the oldest wanted one out of a slice counted
        # from it: 1 of 120 refusals never reached a primary client on a loaded machine).
        # Sequence numbers are consecutive in the backlog.
        backlog = list(self._messages)
        if not backlog or backlog[-1].seq <= after_seq:
            return ()
        last = backlog[-1].seq
        out = tuple(backlog[-min(last - after_seq, len(backlog)) :])
        self._drained = ((after_seq, last), out)
        return out

    @property
    def last_message_seq(self) -> int:
        return self._msg_seq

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
            self._regs.apply_rtde_inputs(values)
            self._api.note_inputs(values)  # for rtde_set_watchdog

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
        interp = Interpreter(program, self._api)
        return self.submit(lambda: self._start_program(program, interp))

    def refuse_script(self, message: str, line: int = 1, column: int = 1) -> Future[str]:
        """Publish why a script will not run, as the runtime exception a compile error gives
        (also for script the servers could not hand over: a program over their size limit)."""

        def report() -> str:
            self._publish(MessageKind.RUNTIME_EXCEPTION, message, line=line, column=column)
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
                lambda: self._publish(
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
            if not self._modes.powered:
                self._robot_event(RobotEvent.POWER_ON)
            return self._robot_event(RobotEvent.BRAKE_RELEASE)

        return self.submit(run)

    def power_off(self) -> Future[bool]:
        def run() -> bool:
            self._stop_program("power off")
            self._motion = None
            stopped = self._modes.safety_mode is SafetyMode.PROTECTIVE_STOP
            ok = self._robot_event(RobotEvent.POWER_OFF)
            if (
                stopped and self._modes.safety_mode is SafetyMode.NORMAL
            ):  # modes.py: power off ends it
                self._publish(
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
            if self._modes.safety_mode is not SafetyMode.PROTECTIVE_STOP:
                return True
            if lockout and not self._modes.can_unlock(self.time_s):
                return False
            self._modes.safety_event(
                SafetyEvent.UNLOCK_PROTECTIVE_STOP, self.time_s, lockout=lockout
            )
            self._publish(
                MessageKind.SAFETY, "Protective stop released", code=int(SafetyMode.NORMAL)
            )
            return True

        return self.submit(run)

    def restart_safety(self) -> Future[bool]:
        """Dashboard ``restart safety``: clears safety faults and leaves the arm powered off."""

        def run() -> bool:
            self._stop_program("restart safety")
            self._motion = None
            try:
                self._modes.safety_event(SafetyEvent.RESTART_SAFETY, self.time_s)
            except IllegalTransition:
                return False
            return True

        return self.submit(run)

    def protective_stop(self, reason: str) -> Future[None]:
        return self.submit(lambda: self._protective_stop(reason))

    # -- fault injection (dashboard "emu ..." commands, ``rtde-emu fault``): stops a client
    # must survive. Each publishes a safety-mode robot message, like the real controller.
    def safeguard_stop(self, reason: str = "Safeguard stop") -> Future[bool]:
        """Category 2 stop: the arm stays powered; a running program pauses."""

        def run() -> bool:
            try:
                self._modes.safety_event(SafetyEvent.SAFEGUARD_STOP, self.time_s)
            except IllegalTransition:
                return False
            if self._interp is not None and not self._paused:
                self._paused = True
                self._runtime = RuntimeState.PAUSING
                self._publish(MessageKind.KEY, self._program_name, title="PROGRAM_XXX_PAUSED")
            elif self._interp is None:
                self._begin_stop(PROTECTIVE_STOP_DECEL)
            self._publish(MessageKind.SAFETY, reason, code=int(SafetyMode.SAFEGUARD_STOP), level=2)
            return True

        return self.submit(run)

    def safeguard_reset(self) -> Future[bool]:
        """The safeguard input is closed again: safety NORMAL, a paused program waits for play."""

        def run() -> bool:
            try:
                self._modes.safety_event(SafetyEvent.SAFEGUARD_RESET, self.time_s)
            except IllegalTransition:
                return False
            self._publish(MessageKind.SAFETY, "Safeguard stop reset", code=int(SafetyMode.NORMAL))
            return True

        return self.submit(run)

    def emergency_stop(self, reason: str = "Robot emergency stop") -> Future[bool]:
        """The program stops and the arm is powered off where it stands."""

        def run() -> bool:
            if self._modes.safety_mode is SafetyMode.ROBOT_EMERGENCY_STOP:
                return True
            try:
                self._modes.safety_event(SafetyEvent.EMERGENCY_STOP, self.time_s)
            except IllegalTransition:
                return False
            self._stop_program("emergency stop")
            self._motion = None
            self._publish(
                MessageKind.SAFETY, reason, code=int(SafetyMode.ROBOT_EMERGENCY_STOP), level=3
            )
            return True

        return self.submit(run)

    def emergency_release(self) -> Future[bool]:
        """The emergency stop button is released: safety NORMAL, the arm stays powered off."""

        def run() -> bool:
            try:
                self._modes.safety_event(SafetyEvent.EMERGENCY_RELEASE, self.time_s)
            except IllegalTransition:
                return False
            self._publish(
                MessageKind.SAFETY, "Emergency stop released", code=int(SafetyMode.NORMAL)
            )
            return True

        return self.submit(run)

    def stop_program(self) -> Future[bool]:
        """Stop the running program (dashboard ``stop``, primary ``stop program``); a program
        still fetching its External Control script does not start."""

        def run() -> bool:
            self._play_generation += 1
            return self._stop_program("stopped")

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
        self._play_generation += 1  # a play still fetching External Control is void
        self._stop_program("reset")
        self._motion = None
        self._retire(self._loaded)
        self._loaded = None
        self._retire(self._program)
        self._program = None
        self._program_name = ""
        self._runtime = RuntimeState.STOPPED
        self._paused = False
        self._pause_scale = 1.0
        self._modes.reset(cold_boot=cold_boot)
        self.policy.remote_control = remote_control
        self._regs.reset()
        self._gripper.reset()
        self._api.reset()
        self._apply_installation()
        self.tool_voltage = start.tool_voltage
        self._target_q = np.array(start.q, dtype=float)
        self._target_qd = _ZERO6
        self._target_qdd = _ZERO6
        self._held_q = None  # the plant is told the hold again
        self.plant.reset(start.q)
        self._collisions.check(self.plant.arm_collisions(), armed=False)  # boot contacts
        self._jumped = True
        self._publish(MessageKind.TEXT, "Robot reset to its start state (emulator)")

    def _apply_installation(self) -> None:
        # The installation's TCP, payload and mounting (gravity). PolyScope's translation of a
        # program begins with them (set_tcp, set_payload, set_gravity), so every program played
        # from the programs folder starts with these, whatever an earlier script set; a script
        # sent to 30001-30003 has no such header and keeps what the last one set, as on the
        # controller. Choice: the installation is the one the robot booted with
        # (--installation, else the scene's); the dashboard's `load installation` does not
        # replace it here.
        start = self.start
        self._api.gravity = start.gravity
        self._tcp = start.tcp
        self._payload = start.payload
        self._payload_cog = start.payload_cog

    @property
    def script_cycle_ticks(self) -> int:
        """Ticks per controller cycle, the URScript step: 1 (500 Hz), 4 on a CB3 (125 Hz, 8 ms)."""
        return 500 // controller_hz(self.software_version)

    # -- dashboard programs: load / play / pause (bookkeeping in controller/programs.py)
    @property
    def loaded_program(self) -> LoadedProgram | None:
        return self._loaded

    def load_program(self, name: str) -> Future[LoadedProgram]:
        """Compile a program from the programs folder (caller's thread) and make it the loaded one.

        Raises (through the future or at once): ProgramNotFound, ProgramInvalid.
        """
        loaded = self.programs.load(name, self.software_version)

        def run() -> LoadedProgram:
            self._retire(self._loaded)
            self._loaded = loaded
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
            if self._paused and self._interp is not None:
                if not self._modes.can_move:
                    result.set_result(False)  # e.g. still safeguard stopped
                    return
                self._paused = False
                self._runtime = RuntimeState.RESUMING
                result.set_result(True)
                return
            if self._interp is not None:
                result.set_result(True)
                return
            loaded = self._loaded
            if loaded is None or not self._modes.can_move:
                result.set_result(False)
                return
            if loaded.program is not None:
                self._apply_installation()
                self._start_program(loaded.program)
                result.set_result(self._interp is not None)
                return
            threading.Thread(
                target=self._fetch_external_control,
                args=(loaded, result, self._play_generation),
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
                self._publish(MessageKind.RUNTIME_EXCEPTION, err, level=3)
                result.set_result(False)

            self._inbox.append(report)
            return

        def start() -> None:
            if (
                self._loaded is not loaded
                or self._play_generation != generation  # stopped meanwhile
                or self._interp is not None
                or not self._modes.can_move
            ):
                result.set_result(self._interp is not None)
                return
            self._apply_installation()
            self._start_program(program)
            result.set_result(self._interp is not None)

        self._inbox.append(start)

    def pause_program(self) -> Future[bool]:
        """Dashboard ``pause``: the program stops stepping and its motion ramps down to rest."""

        def run() -> bool:
            if self._interp is None:
                return False
            if not self._paused:
                self._paused = True
                self._runtime = RuntimeState.PAUSING
                self._publish(MessageKind.KEY, self._program_name, title="PROGRAM_XXX_PAUSED")
            return True

        return self.submit(run)

    def gripper_set(self, pairs: Sequence[tuple[str, int]]) -> Future[None]:
        def run() -> None:
            for name, value in pairs:
                self._gripper.set(name, value)

        return self.submit(run)

    def push(self, wrench: Sequence[float], seconds: float | None = None) -> Future[None]:
        """An external wrench ``(Fx, Fy, Fz, Tx, Ty, Tz)`` (base frame, N, Nm) on the TCP for
        ``seconds`` of robot time (None: until replaced; zeros: away). Fault injection
        (``emu push``): a hand guiding the arm, a collision the scene does not model."""
        w = [float(v) for v in wrench]
        if len(w) != 6 or not all(np.isfinite(w)):
            raise ValueError(f"push needs six finite values, got {wrench!r}")
        return self.submit(lambda: self._force.push(w, seconds))

    def world_snapshot(self) -> Future[WorldSnapshot]:
        """Object poses and a copy of the simulation state, taken before the next tick."""
        return self.submit(lambda: capture_world(self.plant, self._step))

    def gripper_state(self) -> Future[GripperState]:
        """The gripper registers after every SET queued before this call has been applied."""
        return self.submit(self._gripper.snapshot)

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
        self._modes.update(now)
        self._api.on_tick()  # joint history, RTDE input watchdogs (controller/script_api.py)
        if self._step % self.script_cycle_ticks == 0:  # a CB3 runs URScript at 125 Hz
            self._step_program()
        self._step_motion()
        self._api.apply_offsets()  # conveyor/path/frame tracking (controller/tracking.py)
        self._force.before_step()  # force mode, freedrive, direct torque (controller/force.py)
        width, speed, force = self._gripper.command()
        self.plant.set_gripper_target(width, speed, force)

    def finish_tick(self, *, settle: bool = True) -> RobotState:
        """The second half of :meth:`tick`, after the plant stepped: readings, safety, snapshot."""
        g = self.plant.gripper()
        self._gripper.tick(TICK_S, g.width_m, g.velocity_m_s, g.blocked)
        pairs = self.plant.arm_collisions()
        hit = self._collisions.check(
            pairs, armed=self._modes.can_move, tolerate=self._force.tolerated(pairs)
        )
        over_limit = self._force.after_step()  # force and torque-control limits
        if hit is not None or over_limit is not None:
            self._protective_stop(collision_message(hit) if hit is not None else str(over_limit))
            # a collision halts the arm where it is (motors braking at their torque limits),
            # not where a planned stop would have taken it: into the obstacle
            self._motion = None
            self._target_q = self.plant.joint_positions()
            self._target_qd = np.zeros(6)
            self._target_qdd = np.zeros(6)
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
            self._modes.robot_event(event, self.time_s)
        except IllegalTransition:
            return False
        return True

    def _protective_stop(self, reason: str, code: int = PROTECTIVE_STOP_CODE) -> None:
        first = self._modes.safety_mode is not SafetyMode.PROTECTIVE_STOP
        try:
            self._modes.safety_event(SafetyEvent.PROTECTIVE_STOP, self.time_s)
        except IllegalTransition:
            return
        self._stop_program("protective stop")
        self._begin_stop(PROTECTIVE_STOP_DECEL)
        if first:
            self._publish(MessageKind.SAFETY, reason, code=int(SafetyMode.PROTECTIVE_STOP), level=3)
            # and the warning-level error code a real controller reports with it (UR's stop
            # recovery guide: "the error codes following this message ... can be the C153 or C157")
            self._publish(MessageKind.ERROR_CODE, reason, code=code, argument=0, level=2)

    # ------------------------------------------------------------------ internals: program
    def _start_program(self, program: Program, interp: Interpreter | None = None) -> None:
        interp = interp or Interpreter(program, self._api)
        if program.kind == "sec":
            # A secondary program runs to completion within this tick, beside the main program.
            interp.step()
            if not interp.finished:
                interp.kill()
                self._publish(
                    MessageKind.RUNTIME_EXCEPTION,
                    "Secondary program did not finish within one control cycle",
                )
            elif interp.error is not None:
                self._report_error(interp.error)
            self._retire(interp)  # last: it is freed elsewhere from now on
            return None
        if not self._modes.can_move and self._modes.heading_to_running:
            # Sent while the brakes are being released (UR's client library sends "brake
            # release" and its script back to back): it starts once the arm is RUNNING.
            self._waiting_program = program
            return None
        if not self._modes.can_move:
            # UR refuses to start a program unless the arm is running and the safety state normal.
            self._publish(
                MessageKind.RUNTIME_EXCEPTION,
                f"Cannot start program {program.name}: robot is in "
                f"{self._modes.robot_mode.name} / {self._modes.safety_mode.name}",
            )
            return None
        if self._interp is not None:
            self._stop_program("replaced")
        if self._program is not program:
            self._retire(self._program)
        self._program = program
        self._interp = interp
        self._program_name = program.name
        self._runtime = RuntimeState.PLAYING
        self._publish(MessageKind.KEY, program.name, title="PROGRAM_XXX_STARTED")
        return None

    def _on_mode_event(self, event: str) -> None:
        # called by the mode machine from its timers (controller/modes.py)
        if event == "running" and self._waiting_program is not None:
            program, self._waiting_program = self._waiting_program, None
            self._start_program(program)

    def _stop_program(self, why: str) -> bool:
        self._waiting_program = None
        if self._interp is None:
            return True
        self._interp.kill()
        self._retire(self._interp)
        self._interp = None
        if self._motion is not None and why != "protective stop":
            self._begin_stop(PROGRAM_REPLACED_DECEL)
        self._runtime = RuntimeState.STOPPED
        self._paused = False
        self._pause_scale = 1.0
        self._publish(MessageKind.KEY, self._program_name, title="PROGRAM_XXX_STOPPED")
        return True

    def _step_program(self) -> None:
        interp = self._interp
        if interp is None:
            return
        if self._paused or self._pause_scale < 1.0:
            step = -TICK_S / PAUSE_RAMP_S if self._paused else TICK_S / PAUSE_RAMP_S
            self._pause_scale = min(1.0, max(0.0, self._pause_scale + step))
            if self._paused:
                if self._pause_scale == 0.0:
                    self._runtime = RuntimeState.PAUSED
                return
            if self._pause_scale == 1.0:
                self._runtime = RuntimeState.PLAYING
        try:
            interp.step()
        except Exception as exc:  # noqa: BLE001 - an interpreter fault must not stop the loop
            self._publish(MessageKind.RUNTIME_EXCEPTION, f"Internal error: {exc!r}")
            self._stop_program("error")
            return
        if interp.finished:
            if interp.error is not None:
                self._report_error(interp.error)
            self._retire(interp)
            self._interp = None
            self._runtime = RuntimeState.STOPPED
            self._publish(MessageKind.KEY, self._program_name, title="PROGRAM_XXX_STOPPED")

    def _retire(self, obj: object) -> None:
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

    def _report_error(self, err: ScriptRuntimeError) -> None:
        self._publish(
            MessageKind.RUNTIME_EXCEPTION, err.message, line=err.line, column=err.column, level=3
        )
        if self._motion is not None:
            self._begin_stop(PROGRAM_REPLACED_DECEL)
        if err.message == RUNTIME_TOO_MUCH_BEHIND:
            # UR answers a thread that overran its time slice with a protective stop too
            self.submit(lambda: self._protective_stop(RUNTIME_TOO_MUCH_BEHIND))

    # ------------------------------------------------------------------ internals: motion
    def _begin_stop(self, decel: float) -> None:
        if self._motion is None and not np.any(self._target_qd):
            return
        self._motion = plan_stop(self._target_q, self._target_qd, decel)

    def _start_motion(self, motion: object) -> MotionHandle:
        self._motion = motion
        return MotionHandleImpl(self, motion)

    def _hold(self) -> None:
        # holding still: tell the plant once (it holds its last setpoint), so a robot at
        # rest costs nothing here and the plant may sleep (physics/mujoco_plant.py); in
        # force mode or freedrive the force controller sets the setpoint instead
        if self._force.sets_target:
            self._target_qdd = _ZERO6
            return
        if self._held_q is not self._target_q or self._target_qd is not _ZERO6:
            self._target_qd = _ZERO6
            self._target_qdd = _ZERO6
            self.plant.set_joint_target(self._target_q, _ZERO6, _ZERO6)
            self._held_q = self._target_q

    def _step_motion(self) -> None:
        motion = self._motion
        if motion is None or not self._modes.powered:
            if not self._modes.powered:
                self._motion = None
            self._hold()
            return
        if type(motion) is PlannedMotion:
            if not motion.poll():
                self._hold()  # the plan is being made off the tick (controller/planning.py)
                return
            if motion.error is not None:
                self._motion = None
                if motion.refusal is PlanRefusal.PROTECTIVE_STOP:
                    self._protective_stop(motion.error)
                # else the motion handle raises the error at the call (script_api.py)
                self._hold()
                return
            motion = self._motion = motion.planned  # ready: it starts in this tick
        # The speed slider scales time, not the path: the motion reports its own scaled speeds.
        slider = self._regs.speed_slider if self._regs.speed_slider is not None else 1.0
        motion.speed_scale = slider * self._pause_scale  # pause/resume ramp (dashboard pause)
        try:
            q, qd, qdd = motion.step(TICK_S)
        except MotionError as exc:
            self._motion = None
            self._target_qd = np.zeros(6)
            self._target_qdd = np.zeros(6)
            self._protective_stop(str(exc))
            self.plant.set_joint_target(self._target_q, self._target_qd, self._target_qdd)
            return
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            self._motion = None
            self._protective_stop("Motion planner produced a non-finite joint setpoint")
            return
        self._target_q = np.asarray(q, dtype=float)
        self._target_qd = np.asarray(qd, dtype=float)
        self._target_qdd = np.asarray(qdd, dtype=float)
        if motion.done:
            self._motion = None
            self._target_qd = np.zeros(6)
            self._target_qdd = np.zeros(6)
        if not self._force.sets_target:  # else the force controller's setpoint replaces it
            self.plant.set_joint_target(self._target_q, self._target_qd, self._target_qdd)

    # ------------------------------------------------------------------ internals: messages
    def _publish(self, kind: MessageKind, text: str, **extra: Any) -> None:
        self._msg_seq += 1
        self._messages.append(
            RobotMessage(seq=self._msg_seq, timestamp=self.time_s, kind=kind, text=text, **extra)
        )

    # ------------------------------------------------------------------ snapshot
    def _build_snapshot(self) -> RobotState:
        snap = build_snapshot(self, self._derivation)
        self._jumped = False
        return snap
