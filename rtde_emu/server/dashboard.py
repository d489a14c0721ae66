"""Port 29999: the dashboard server, a thin adapter over ``protocol.dashboard``.

The greeting goes out on connect (URBasic's constructor blocks until it arrives). Commands on
one connection are answered strictly in order, one line each. Commands that change the robot
are queued to the controller and answered once the controller has acted, so a ``robotmode``
sent right after ``power on`` already sees the change.

A paused program still counts as running: ``running`` answers ``Program running: true`` and
RTDE's ``robot_status_bits`` keeps bit 1 (program running) set until the program stops, while
``programState`` says ``PAUSED`` and RTDE ``runtime_state`` is PAUSING/PAUSED. Primary robot
mode data carries two flags and reports a paused program as ``isProgramPaused`` (with
``isProgramRunning`` false). Users report the same on URSim and real e-series arms (a paused
program keeps "program running" true; UniversalRobots/Universal_Robots_ROS2_Driver#1069).

Fault injection: the emulator's own ``emu ...`` commands (``EMULATOR_COMMANDS`` in
protocol/dashboard.py, also sent by ``rtde-emu fault``) raise and release protective,
safeguard and emergency stops, drop client connections, and ``emu reset`` puts the robot
back in its start state.
"""

from __future__ import annotations

import asyncio
import logging
import time
import zipfile
from collections.abc import Awaitable, Callable
from concurrent.futures import Future
from typing import Any

from rtde_emu.controller.policy import Entry
from rtde_emu.controller.programs import ProgramInvalid, ProgramNotFound
from rtde_emu.protocol import dashboard as db
from rtde_emu.protocol.dashboard import Reply
from rtde_emu.server.base import Hub, RequestReplyConnection
from rtde_emu.server.recorder import RecordingError, recordings
from rtde_emu.state import SOFTWARE_BUILD_DATE

log = logging.getLogger(__name__)
addtolog_log = logging.getLogger("rtde_emu.dashboard.addToLog")

Handler = Callable[["DashboardServerConnection", db.Command], Awaitable[bytes]]


async def _wait(fut: Future[object]) -> object:
    return await asyncio.wrap_future(fut)


class DashboardServerConnection(RequestReplyConnection):
    name = "dashboard"
    signals = (db.NEED_DATA, db.CLOSED)

    def __init__(self, hub: Hub) -> None:
        super().__init__(hub, db.DashboardConnection(version=hub.controller.software_version[:2]))

    def on_connect(self) -> None:
        self.write(db.greeting())
        super().on_connect()

    async def answer(self, event: db.Command) -> bytes | None:
        log.info("%s dashboard: %s", self.peer, event.raw)
        # remote-only commands (load, play, power on ...) ask the controller's local/remote
        # control policy (controller/policy.py); a refusal is this line and nothing else
        refusal = (
            self.controller.admit(Entry.DASHBOARD, event.name) if event.spec.remote_only else None
        )
        if refusal is not None:
            log.warning("%s dashboard: %s refused: %s", self.peer, event.raw, refusal.text)
            return db.render(Reply.NOT_IN_REMOTE_CONTROL)
        handler = HANDLERS.get(event.name)
        if handler is None:
            return db.not_understood(event.raw)
        reply = await handler(self, event)
        if event.name == "quit":
            self.write(reply)
            return None
        return reply


# ---------------------------------------------------------------------- handlers
# Each returns the one reply line. State comes from the controller snapshot; changes go through
# controller commands (futures resolved by the next tick).


async def _power_on(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    await _wait(c.controller.power_on())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.POWERING_ON)


async def _power_off(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    await _wait(c.controller.power_off())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.POWERING_OFF)


async def _brake_release(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    await _wait(c.controller.brake_release())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.BRAKE_RELEASING)


async def _unlock(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    ok = await _wait(c.controller.unlock_protective_stop())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.PROTECTIVE_STOP_RELEASING if ok else Reply.CANNOT_UNLOCK_PROTECTIVE_STOP)


async def _stop(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    if not c.controller.snapshot().is_program_running:
        return db.render(Reply.FAILED_TO_EXECUTE, command="stop")
    await _wait(c.controller.stop_program())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.STOPPED)


async def _play(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    # resumes a paused program, else starts the loaded one (controller/programs.py)
    ok = await _wait(c.controller.play_program())  # type: ignore[arg-type]
    if not ok:
        return db.render(Reply.FAILED_TO_EXECUTE, command="play")
    await _next_snapshot(c)
    return db.render(Reply.STARTING_PROGRAM)


async def _pause(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    ok = await _wait(c.controller.pause_program())  # type: ignore[arg-type]
    if not ok:
        return db.render(Reply.FAILED_TO_EXECUTE, command="pause")
    await _next_snapshot(c)
    return db.render(Reply.PAUSING_PROGRAM)


async def _load(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    name = cmd.argument
    loop = asyncio.get_running_loop()
    try:
        # compiling can take longer than a tick: off the loop, on the script worker
        fut = await loop.run_in_executor(c.hub.script_worker, c.controller.load_program, name)
        await asyncio.wrap_future(fut)
    except ProgramNotFound:
        return db.render(Reply.FILE_NOT_FOUND, path=name)
    except ProgramInvalid as exc:
        log.info("%s dashboard: load %s failed: %s", c.peer, name, exc)
        return db.render(Reply.ERROR_LOADING_PROGRAM_BECAUSE, path=name, reason=exc)
    return db.render(Reply.LOADING_PROGRAM, path=name)


async def _next_snapshot(c: DashboardServerConnection, timeout_s: float = 1.0) -> None:
    # A command's future resolves inside a tick, before that tick publishes its snapshot: wait
    # until a snapshot newer than the ticks completed so far is out (bounded).
    ctl = c.controller
    seen = ctl.step_count
    deadline = asyncio.get_running_loop().time() + timeout_s
    while ctl.snapshot().step <= seen and asyncio.get_running_loop().time() < deadline:
        await asyncio.sleep(0.001)


async def _get_loaded_program(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    loaded = c.controller.loaded_program
    if loaded is None:
        return db.render(Reply.NO_PROGRAM_LOADED)
    return db.render(Reply.LOADED_PROGRAM, path=loaded.path)


def _loaded_name(c: DashboardServerConnection) -> str:
    loaded = c.controller.loaded_program
    return loaded.file_name if loaded is not None else ""


def _const(line: bytes) -> Handler:
    async def handler(c: DashboardServerConnection, cmd: db.Command) -> bytes:
        return line

    return handler


def _from_state(fn: Callable[[DashboardServerConnection], str]) -> Handler:
    async def handler(c: DashboardServerConnection, cmd: db.Command) -> bytes:
        return db.reply(fn(c))

    return handler


async def _add_to_log(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    if not cmd.argument:
        return db.render(Reply.NO_LOG_MESSAGE)
    addtolog_log.warning("%s", cmd.argument)
    return db.render(Reply.ADDED_LOG_MESSAGE)


async def _popup(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    log.info("%s dashboard popup: %s", c.peer, cmd.argument)
    return db.render(Reply.SHOWING_POPUP)


async def _shutdown(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    c.hub.request_shutdown()
    return db.render(Reply.SHUTTING_DOWN)


async def _restart_safety(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    await _wait(c.controller.restart_safety())  # type: ignore[arg-type]
    await _next_snapshot(c)
    return db.render(Reply.RESTARTING_SAFETY)


async def _set_operational_mode(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    mode = cmd.argument
    if not c.controller.policy.set_operational_mode(mode):
        return db.render(Reply.OPERATIONAL_MODE_SET_FAILED, mode=mode)
    return db.render(Reply.OPERATIONAL_MODE_SET, mode=mode)


async def _clear_operational_mode(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    c.controller.policy.operational_mode = "NONE"
    return db.render(Reply.OPERATIONAL_MODE_CLEARED, mode="NONE")


USER_ROLES = ("PROGRAMMER", "OPERATOR", "NONE", "LOCKED", "RESTRICTED")
"""CB3 user roles (setUserRole/getUserRole, PolyScope 3 only)."""


async def _set_user_role(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    role = cmd.argument
    if role.upper() not in USER_ROLES:
        return db.render(Reply.SETTING_USER_ROLE_FAILED, role=role)
    c.hub.user_role = role.upper()
    return db.render(Reply.SETTING_USER_ROLE, role=role)


def _state(c: DashboardServerConnection):
    return c.controller.snapshot()


async def _load_installation(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    # an installation is any file in the programs folder; there is nothing to apply
    try:
        c.controller.programs.resolve_file(cmd.argument)
    except ProgramNotFound:
        return db.render(Reply.FILE_NOT_FOUND, path=cmd.argument)
    return db.render(Reply.LOADING_INSTALLATION, path=cmd.argument)


async def _generate_support_file(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    # The zip goes into a directory inside the programs folder (nothing is written elsewhere);
    # it holds a summary of the robot state.
    try:
        folder = c.controller.programs.resolve_dir(cmd.argument)
    except ProgramNotFound:
        return db.reply(f"Error: directory not found: {cmd.argument}")
    s = c.controller.snapshot()
    stamp = time.strftime("%Y-%m-%d_%H-%M-%S", time.localtime())
    name = f"ur_{c.controller.model.serial_number}_{stamp}.zip"
    summary = (
        f"robot mode {s.robot_mode.name}\nsafety mode {s.safety_mode.name}\n"
        f"runtime state {s.runtime_state.name}\nactual_q {list(s.actual_q)}\n"
    )
    with zipfile.ZipFile(folder / name, "w") as z:
        z.writestr("rtde_emu_state.txt", summary)
    return db.render(Reply.SUPPORT_FILE_GENERATED, file=name)


# ---------------------------------------------------------------------- fault injection
# The emulator's own "emu ..." commands (protocol/dashboard.py EMULATOR_COMMANDS).


def _fault(
    start: Callable[[DashboardServerConnection, str], Future[Any]], ok: db.EmuReply
) -> Handler:
    async def handler(c: DashboardServerConnection, cmd: db.Command) -> bytes:
        done = await _wait(start(c, cmd.argument))
        if done is False:
            return db.render(db.EmuReply.FAILED, command=cmd.name)
        await _next_snapshot(c)
        return db.render(ok)

    return handler


_CONNECTION_GROUPS: dict[str, tuple[str, ...]] = {
    "rtde": ("rtde",),
    "realtime": ("realtime", "realtime-ro"),
    "primary": ("primary", "primary-ro"),
    "secondary": ("secondary", "secondary-ro"),
    "gripper": ("gripper",),
    "dashboard": ("dashboard",),
}


async def _drop_connections(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    which = (cmd.argument or "all").lower()
    if which != "all" and which not in _CONNECTION_GROUPS:
        return db.render(db.EmuReply.FAILED, command=cmd.raw.strip())
    names = None if which == "all" else _CONNECTION_GROUPS[which]
    victims = [
        conn
        for conn in list(c.hub.connections)
        if conn is not c and conn.name != "http" and (names is None or conn.name in names)
    ]
    for conn in victims:
        log.warning("fault injection: dropping %s connection from %s", conn.name, conn.peer)
        conn.close()
    return db.render(db.EmuReply.DROPPED_CONNECTIONS, count=len(victims))


async def _delay_rtde(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    """``emu delay rtde SECONDS``: every RTDE stream stalls for that long (0 < s <= 60), then
    resumes with fresh data; the packages of the stall are never sent, as when a real
    controller skips cycles. Tests client timeouts (ur_rtde gives up after 2.5 s)."""
    try:
        seconds = float(cmd.argument)
    except ValueError:
        seconds = float("nan")
    if not 0.0 < seconds <= 60.0:
        return db.render(db.EmuReply.FAILED, command=cmd.raw.strip())
    c.hub.rtde_stall_until = c.controller.snapshot().step + round(seconds * 500)
    log.warning("fault injection: RTDE streams stall for %.3f s", seconds)
    return db.render(db.EmuReply.DELAYING_RTDE, seconds=f"{seconds:g}")


async def _push(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    """``emu push FX FY FZ [TX TY TZ] [SECONDS]``: an external wrench on the TCP."""
    try:
        wrench, seconds = db.parse_push(cmd.argument)
        await _wait(c.controller.push(wrench, seconds))  # type: ignore[arg-type]
    except ValueError:
        return db.render(db.EmuReply.FAILED, command=cmd.raw.strip())
    log.warning("fault injection: push %s for %s", wrench, seconds or "ever")
    return db.render(db.EmuReply.PUSHING, wrench=" ".join(f"{v:g}" for v in wrench))


async def _record_start(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    """``emu record start [NAME]``: record to NAME (a plain file name) in the recording folder."""
    try:
        rec = recordings(c.hub).start_named(cmd.argument)
    except RecordingError as exc:
        return db.render(db.EmuReply.RECORDING_FAILED, reason=exc)
    return db.render(db.EmuReply.RECORDING_STARTED, path=rec.path)


async def _record_stop(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    try:
        summary = await recordings(c.hub).stop()
    except RecordingError as exc:
        return db.render(db.EmuReply.RECORDING_FAILED, reason=exc)
    return db.render(db.EmuReply.RECORDING_STOPPED, samples=summary.samples, path=summary.path)


async def _reset(c: DashboardServerConnection, cmd: db.Command) -> bytes:
    """``emu reset``: the robot back to its start state (``Controller.reset``, one command of
    the next tick; the operational mode is the controller's too), and a pending RTDE stall.
    Connections stay open; the reply follows the first snapshot after the reset."""
    await _wait(c.controller.reset())  # type: ignore[arg-type]
    c.hub.rtde_stall_until = 0
    log.info("%s dashboard: emu reset: the robot is back in its start state", c.peer)
    await _next_snapshot(c)
    return db.render(db.EmuReply.RESET)


def _version(c: DashboardServerConnection) -> str:
    return ".".join(str(n) for n in c.controller.software_version)


HANDLERS: dict[str, Handler] = {
    "power on": _power_on,
    "power off": _power_off,
    "brake release": _brake_release,
    "unlock protective stop": _unlock,
    "close safety popup": _const(db.render(Reply.CLOSING_SAFETY_POPUP)),
    "close popup": _const(db.render(Reply.CLOSING_POPUP)),
    "popup": _popup,
    "addToLog": _add_to_log,
    "stop": _stop,
    "play": _play,
    "pause": _pause,
    "load": _load,
    "quit": _const(db.render(Reply.DISCONNECTED)),
    "shutdown": _shutdown,
    "robotmode": _from_state(lambda c: db.format_robotmode(_state(c).robot_mode)),
    "safetymode": _from_state(lambda c: db.format_safetymode(_state(c).safety_mode)),
    "safetystatus": _from_state(lambda c: db.format_safetystatus(_state(c).safety_status)),
    "running": _from_state(lambda c: db.format_running(_state(c).is_program_running)),
    "programState": _from_state(
        lambda c: db.format_program_state(_state(c).runtime_state, _loaded_name(c))
    ),
    "get loaded program": _get_loaded_program,
    "isProgramSaved": _from_state(lambda c: db.format_is_program_saved(True, _loaded_name(c))),
    "PolyscopeVersion": _from_state(
        lambda c: db.format_polyscope_version(*c.controller.software_version, SOFTWARE_BUILD_DATE)
    ),
    "version": _from_state(lambda c: Reply.VERSION.format(version=_version(c))),
    "get robot model": _from_state(
        lambda c: Reply.ROBOT_MODEL.format(model=c.controller.model.dashboard_model)
    ),
    "get serial number": _from_state(lambda c: c.controller.model.serial_number),
    "is in remote control": _from_state(
        lambda c: db.format_bool(c.controller.policy.in_remote_control)
    ),
    "get operational mode": _from_state(lambda c: c.controller.policy.operational_mode),
    "set operational mode": _set_operational_mode,
    "clear operational mode": _clear_operational_mode,
    "setUserRole": _set_user_role,
    "getUserRole": _from_state(lambda c: Reply.USER_ROLE.format(role=c.hub.user_role)),
    "restart safety": _restart_safety,
    "saveLog": _const(db.render(Reply.LOG_SAVED)),
    "load installation": _load_installation,
    "generate support file": _generate_support_file,
    "generate flight report": _const(db.render(Reply.FLIGHT_REPORT_GENERATED, report_id="1")),
    # fault injection (emulator only)
    "emu protective stop": _fault(
        lambda c, why: c.controller.protective_stop(why or "Protective stop (fault injection)"),
        db.EmuReply.PROTECTIVE_STOP_TRIGGERED,
    ),
    "emu safeguard stop": _fault(
        lambda c, why: c.controller.safeguard_stop(why or "Safeguard stop (fault injection)"),
        db.EmuReply.SAFEGUARD_STOP_TRIGGERED,
    ),
    "emu safeguard reset": _fault(
        lambda c, _: c.controller.safeguard_reset(), db.EmuReply.SAFEGUARD_STOP_RESET
    ),
    "emu emergency stop": _fault(
        lambda c, why: c.controller.emergency_stop(why or "Emergency stop (fault injection)"),
        db.EmuReply.EMERGENCY_STOP_TRIGGERED,
    ),
    "emu emergency release": _fault(
        lambda c, _: c.controller.emergency_release(), db.EmuReply.EMERGENCY_STOP_RELEASED
    ),
    "emu drop connections": _drop_connections,
    "emu delay rtde": _delay_rtde,
    "emu record start": _record_start,
    "emu record stop": _record_stop,
    "emu reset": _reset,
    "emu push": _push,
}
